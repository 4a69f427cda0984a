"""docs/node.md documents every node parameter and diagnostics key."""

import os
import re

from bolt_vib_ros import sim_node

DOC = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), 'docs',
                   'node.md')


def _doc():
    with open(DOC) as fh:
        return fh.read()


def test_node_parameters_are_documented():
    text = _doc()
    for spec in sim_node.NODE_SPECS:
        if spec.group in ('run', 'node'):
            assert f'| `{spec.name}` |' in text, spec.name


def test_diagnostics_keys_are_documented():
    text = _doc()
    source = open(sim_node.__file__).read()
    keys = {k for k in re.findall(r"kv\('([a-z_]+)'", source) if not k.endswith('_')}
    keys |= {'input_dropped_' + r.replace('-', '_')
             for r in sim_node.DROP_REASONS.values()}
    assert len(keys) > 30
    for key in keys:
        assert f'`{key}`' in text, key


def test_params_file_holds_every_parameter_at_its_default():
    import yaml
    from bolt_vib_ros.core.parameters import PARAMETERS
    path = os.path.join(os.path.dirname(DOC), '..', 'config', 'params.yaml')
    with open(path) as fh:
        values = yaml.safe_load(fh)['bolt_sim']['ros__parameters']
    names = {spec.name for spec in sim_node.NODE_SPECS}
    assert set(values) == names
    for name, value in values.items():
        default = PARAMETERS[name].default
        if name == 'dt':
            from bolt_vib_ros.core.simulate import DEFAULT_DT
            default = DEFAULT_DT
        assert value == default and type(value) is type(default), name
