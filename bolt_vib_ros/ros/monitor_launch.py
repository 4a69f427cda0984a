"""Which nodes ``launch/monitored.launch.py`` starts: one bolt and its monitor per namespace.

Kept free of the ``launch`` packages so that it is tested without them
(``test/test_monitor_launch.py``); the launch file only turns the plan into actions.
"""

import re

#: A namespace token of a ROS name: a letter, then letters, digits or underscores.
_TOKEN = re.compile(r'[A-Za-z][A-Za-z0-9_]*\Z')


def _split(text):
    return [item.strip() for item in str(text).split(',') if item.strip()]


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


def monitored_bolts(bolts='bolt_1', preloads='', accel_amplitudes='', real_time_factor='',
                    monitor=None):
    """Plan the nodes of the monitored launch.

    :param bolts: namespaces separated by commas (``'bolt_1,bolt_2'``); ``'bolt_1/rig_a'``
        nests. Each gets a ``bolt_sim`` and a ``bolt_monitor`` watching its ``clamp_force``.
    :param preloads: pre-loads in N, one for all or one per bolt ('' keeps the default).
    :param accel_amplitudes: excitation amplitudes in m/s^2, likewise.
    :param real_time_factor: real-time factor of every sim node ('' keeps the default).
    :param monitor: ``{name: value}`` monitor parameters for every monitor.
    :returns: ``[{'namespace': str, 'sim': {name: value}, 'monitor': {name: value}}]``.
    :raises ValueError: naming the bad argument.
    """
    names = _split(bolts)
    if not names:
        raise ValueError('bolts must name at least one namespace, e.g. bolts:=bolt_1,bolt_2')
    plan = []
    seen = set()
    for ns in names:
        tokens = ns.strip('/').split('/')
        if not all(_TOKEN.match(t) for t in tokens):
            raise ValueError(f'bolt namespace {ns!r} is not a valid ROS namespace (letters, '
                             'digits and underscores, starting with a letter, / between)')
        ns = '/' + '/'.join(tokens)
        if ns in seen:
            raise ValueError(f'bolt namespace {ns!r} is given twice')
        seen.add(ns)
        plan.append({'namespace': ns, 'sim': {}, 'monitor': dict(monitor or {})})
    for key, text in (('preload', preloads), ('accel_amplitude', accel_amplitudes)):
        for entry, value in zip(plan, _numbers(key + 's', text, len(plan))):
            if value is not None:
                entry['sim'][key] = value
    rtf = _numbers('real_time_factor', real_time_factor, 1)[0]
    if rtf is not None:
        for entry in plan:
            entry['sim']['real_time_factor'] = rtf
    return plan
