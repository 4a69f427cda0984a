"""Which nodes the launch files start, without the ``launch`` packages (tested alone).

Bolts are named ``bolts:=bolt_1,rig/bolt_2`` or ``count:=3``; a node's parameters are the
params file, then only the arguments given (later entries win, so an absent one keeps the
file's value)."""

import re

import yaml

#: Main parameters exposed as launch arguments (default: the params file's value).
MAIN_PARAMETERS = (
    ('preload', 'initial pre-load P in N'),
    ('accel_amplitude', 'base acceleration amplitude in m/s^2'),
    ('frequency', 'excitation frequency in Hz'),
    ('excitation', "'sine', 'sweep', 'random', 'sine_on_random', 'shock' or 'topic' "
                   '(base_accel); docs/excitation.md'),
    ('real_time_factor', 'simulated s per wall s; 0 = as fast as possible'),
)
#: Launch-argument default that means "not given".
UNSET = ''
#: A namespace token of a ROS name: a letter, then letters, digits or underscores.
_TOKEN = re.compile(r'[A-Za-z][A-Za-z0-9_]*\Z')


def typed(spec, text):
    """The value of launch argument ``text`` for table row ``spec``, read as YAML like ``ros2
    launch`` (numbers as floats for a float row); ValueError naming it for a wrong kind."""
    name, kind = spec.name, type(spec.default)
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        value = text
    if kind is float and isinstance(value, (int, str)) and not isinstance(value, bool):
        try:
            value = float(value)
        except ValueError:
            raise ValueError(f'launch argument {name}:={text} is not a number '
                             f'({spec.unit})') from None
    elif kind is str and not isinstance(value, str):
        value = str(text)
    if type(value) is not kind:
        raise ValueError(f'launch argument {name}:={text} must be a {kind.__name__}')
    return value


def node_parameters(params_file, arguments, specs):
    """``[params_file, {given ones}]`` of one sim_node: the MAIN_PARAMETERS ``arguments`` not
    ``UNSET``, typed by ``specs`` (no dict when none is given)."""
    given = {name: typed(specs[name], text) for name, text in arguments.items()
             if text != UNSET and name in dict(MAIN_PARAMETERS)}
    return [params_file] + ([given] if given else [])


def _split(text):
    return [item.strip() for item in str(text).split(',') if item.strip()]


def bolt_namespaces(bolts=UNSET, count=UNSET, default_count=1):
    """Absolute namespaces of the bolts: named by ``bolts`` (``'bolt_1,rig/bolt_2'``) or
    numbered by ``count``, else ``default_count`` bolts; ValueError naming a bad one."""
    if str(bolts) != UNSET and str(count) != UNSET:
        raise ValueError('give bolts (namespaces) or count, not both')
    if str(bolts) == UNSET:
        text = default_count if str(count) == UNSET else count
        count = int(text) if str(text).strip().isdigit() else 0
        if count < 1:
            raise ValueError(f'count must be a whole number of at least 1, got {text!r}')
        return [f'/bolt_{i}' for i in range(1, count + 1)]
    out = []
    for ns in _split(bolts):
        tokens = ns.strip('/').split('/')
        if not all(_TOKEN.match(t) for t in tokens):
            raise ValueError(f'bolt namespace {ns!r} is not a valid ROS namespace (letters, '
                             'digits and underscores, starting with a letter, / between)')
        ns = '/' + '/'.join(tokens)
        if ns in out:
            raise ValueError(f'bolt namespace {ns!r} is given twice')
        out.append(ns)
    if not out:
        raise ValueError('bolts must name at least one namespace, e.g. bolts:=bolt_1,bolt_2')
    return out


def multi_bolt_nodes(namespaces, params_file, arguments, specs, clock='first'):
    """``[(namespace, parameters)]`` of several bolts in one graph, of which one at most
    publishes the graph's one ``/clock``: the first (``clock: first``) or none."""
    if clock not in ('first', 'none'):
        raise ValueError(f"clock must be 'first' or 'none', got {clock!r}")
    return [(ns, node_parameters(params_file, arguments, specs)
             + [{'publish_clock': clock == 'first' and i == 0}])
            for i, ns in enumerate(namespaces)]


def _numbers(name, text, count):
    items = _split(text)
    if not items:
        return [None] * count
    try:
        values = [float(item) for item in items]
    except ValueError:
        raise ValueError(f'{name} must be numbers separated by commas, got {text!r}') from None
    if len(values) == 1:
        return values * count
    if len(values) != count:
        raise ValueError(f'{name} has {len(values)} values for {count} bolts: give one value '
                         'or one per bolt')
    return values


def monitored_bolts(namespaces, preloads='', accel_amplitudes='', real_time_factor='',
                    monitor=None):
    """A ``bolt_sim`` and its ``bolt_monitor`` per namespace: ``[{'namespace', 'sim': {...},
    'monitor': {...}}]``; ``preloads`` (N), ``accel_amplitudes`` (m/s^2): one value or one per
    bolt; ``real_time_factor``: one for all; ValueError naming a bad argument."""
    plan = [{'namespace': ns, 'sim': {}, 'monitor': dict(monitor or {})} for ns in namespaces]
    for key, text in (('preload', preloads), ('accel_amplitude', accel_amplitudes)):
        for entry, value in zip(plan, _numbers(key + 's', text, len(plan))):
            if value is not None:
                entry['sim'][key] = value
    rtf = _numbers('real_time_factor', real_time_factor, 1)[0]
    for entry in plan if rtf is not None else ():
        entry['sim']['real_time_factor'] = rtf
    return plan
