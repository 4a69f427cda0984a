"""The layouts are declared once: docs tables, packed parameters and kernels agree with them."""

import os
import re

import numpy as np
import pytest

from bolt_vib_ros.core import BoltParameters
from bolt_vib_ros.core import layouts
from bolt_vib_ros.core.layouts import LAYOUTS, PARAMETER

_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
_CORE = os.path.join(_ROOT, 'bolt_vib_ros', 'core')


def _docs_tables(path):
    """{layout key: [(name, unit, description), ...]} read back from the Markdown rows."""
    text = open(path).read()
    tables = {}
    for key, body in re.findall(r'<!-- layout: (\w+) -->\n(.*?)\n<!-- end layout -->', text,
                                re.S):
        rows = []
        for line in body.splitlines()[2:]:
            cells = [c.strip() for c in line.strip().strip('|').split('|')]
            rows.append((cells[0].strip('`'), cells[1], cells[2]))
        tables[key] = rows
    return tables


def test_docs_layout_tables_match_the_declarations_by_value():
    tables = _docs_tables(os.path.join(_ROOT, 'docs', 'model.md'))
    assert set(tables) == set(LAYOUTS)
    for key, layout in LAYOUTS.items():
        assert tables[key] == [(f.name, f.unit, f.description) for f in layout.fields], key


def test_packed_parameters_follow_the_layout():
    params = BoltParameters(preload=35.0, beta=0.07)
    p = params.to_array()
    assert p.shape == (len(PARAMETER),)
    assert p[PARAMETER.delta_i0] == pytest.approx(35.0 / params.k_i, rel=1e-15)
    assert p[PARAMETER.sin_beta] == pytest.approx(np.sin(0.07), rel=1e-15)
    assert p[PARAMETER.inv_m_b] * params.m_b == pytest.approx(1.0, rel=1e-15)


def test_every_packed_parameter_is_read_by_a_kernel():
    # A packed value nothing reads (P_PRELOAD was one) is dead weight that looks meaningful.
    source = ''
    for name in os.listdir(_CORE):
        if name.endswith('.py') and name not in ('layouts.py', 'parameters.py'):
            source += open(os.path.join(_CORE, name)).read()
    for field in PARAMETER.fields:
        constant = 'P_' + field.name.upper()
        uses = re.findall(r'\bp\[' + constant + r'\]', source)
        aliases = {'P_SIN_BETA': 'P_SIN_B', 'P_COS_BETA': 'P_COS_B',
                   'P_INV_SIN_BETA': 'P_INV_SIN_B'}
        if not uses and constant in aliases:
            uses = re.findall(r'\bp\[' + aliases[constant] + r'\]', source)
        assert uses, f'{field.name} is packed but no kernel reads p[{constant}]'


def test_layout_rejects_unknown_names():
    with pytest.raises(AttributeError, match='no column'):
        layouts.SAMPLE.no_such_column
    with pytest.raises(ValueError, match='duplicate'):
        layouts.Layout('x', [('a', '', ''), ('a', '', '')])
