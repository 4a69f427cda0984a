"""docs/node.md, README and config/params.yaml against the code, by value."""

import os
import re

import yaml

from bolt_vib_ros.sim.interface import NODE_SPECS, SPECS as PARAMETERS
from bolt_vib_ros.sim import diagnostics
from bolt_vib_ros.sim.outputs import CHANNELS

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DOC = os.path.join(REPO, 'docs', 'node.md')
PARAMS = os.path.join(REPO, 'config', 'params.yaml')


def _doc():
    with open(DOC) as fh:
        return fh.read()


def _section(text, title):
    start = text.index(f'## {title}\n')
    end = text.find('\n## ', start + 1)
    return text[start:end if end > 0 else None]


def _table(section, first_header):
    """Rows (lists of cells) of the Markdown table whose header starts with first_header."""
    lines = section.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(f'| {first_header} |'))
    rows = []
    for line in lines[start + 2:]:
        if not line.startswith('|'):
            break
        rows.append([c.strip() for c in line.strip().strip('|').split('|')])
    return rows


def _unquote(cell):
    return cell.strip('`')


def _fmt_default(value):
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, str):
        return repr(value)
    return f'{value:g}'


def test_parameters_table_matches_the_table_by_value():
    rows = _table(_section(_doc(), 'Parameters'), 'name')
    documented = {_unquote(r[0]): r for r in rows}
    assert list(documented) == [s.name for s in NODE_SPECS]
    for spec in NODE_SPECS:
        name, group, default, unit, rng, runtime, desc = documented[spec.name]
        assert group == spec.group, spec.name
        assert default == _fmt_default(spec.default), (spec.name, default)
        assert unit == (spec.unit or '-'), (spec.name, unit)
        assert rng == spec.range_text(), (spec.name, rng)
        assert runtime.startswith('yes' if spec.runtime else 'no'), (spec.name, runtime)
        assert desc == spec.description, spec.name


def test_topics_table_matches_the_channels():
    rows = _table(_section(_doc(), 'Published topics'), 'topic')
    topics = {_unquote(r[0]): _unquote(r[1]) for r in rows}
    for c in CHANNELS:
        kind = c.msg_type.__module__.split('.')[0] + '/' + c.msg_type.__name__
        assert topics.pop(c.topic) == kind, c.topic
    assert topics == {'/diagnostics': 'diagnostic_msgs/DiagnosticArray',
                      '/clock': 'rosgraph_msgs/Clock'}


def test_diagnostics_keys_table_matches_the_key_list():
    rows = _table(_section(_doc(), 'Diagnostics'), 'key')
    documented = set()
    for row in rows:
        documented |= set(re.findall(r'`([a-z_]+)`', row[0]))
    keys = {key for key, _ in diagnostics.KEYS + diagnostics.INPUT_KEYS}
    assert len(keys) > 40
    assert documented == keys, (documented - keys, keys - documented)


def test_params_file_holds_every_parameter_at_its_default_for_any_node():
    with open(PARAMS) as fh:
        doc = yaml.safe_load(fh)
    assert list(doc) == ['/**']            # every node name and namespace
    values = doc['/**']['ros__parameters']
    assert set(values) == {spec.name for spec in NODE_SPECS}
    for name, value in values.items():
        default = PARAMETERS[name].default
        assert value == default and type(value) is type(default), name
    with open(PARAMS) as fh:
        for ref in re.findall(r'docs/[\w.]+', fh.read()):
            assert os.path.exists(os.path.join(REPO, ref)), ref


def test_node_docs_and_readme_name_no_missing_file():
    for path in (DOC, os.path.join(REPO, 'README.md')):
        with open(path) as fh:
            text = fh.read()
        for ref in set(re.findall(r'\]\(((?:\.\./)?(?:docs/)?[\w./-]+\.md)', text)):
            base = os.path.dirname(path)
            assert os.path.exists(os.path.normpath(os.path.join(base, ref))), (path, ref)
