"""Parameter table -> ROS descriptors, coercion of set values, validation of a whole set.

No ROS state: the node calls these from its declaration loop and its pre-set / on-set
callbacks.
"""

import re

from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.parameter import Parameter

from bolt_vib_ros.core.parameters import (
    MODEL_PARAMETER_NAMES, PARAMETER_TABLE, PARAMETERS, BoltParameters, ParameterError)

#: Groups of PARAMETER_TABLE rows that are parameters of the node.
NODE_GROUPS = ('model', 'run', 'node')
#: The rows declared as ROS parameters, in table order.
NODE_SPECS = tuple(spec for spec in PARAMETER_TABLE if spec.group in NODE_GROUPS)

_PARAM_TYPES = {bool: Parameter.Type.BOOL, str: Parameter.Type.STRING,
                float: Parameter.Type.DOUBLE, int: Parameter.Type.INTEGER}

#: A plain decimal number: what a YAML 1.1 reader leaves as text (``1e-6``) but a person
#: means as a number. No spaces, no ``inf`` / ``nan``, no hex.
_NUMBER = re.compile(r'[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?\Z')

#: Reason given when ``use_sim_time`` is set to true.
SIM_TIME_REASON = (
    'use_sim_time is not supported: sim_node is paced by the wall clock and is itself the '
    'source of simulated time (/clock, publish_clock); with use_sim_time its timers would '
    'wait for a /clock that only its own timer publishes')


def descriptor_for(spec):
    """ParameterDescriptor of one PARAMETER_TABLE row (unit, range and description)."""
    kind = type(spec.default)
    unit = f' [{spec.unit}]' if spec.unit else ''
    d = ParameterDescriptor(
        name=spec.name, type=_PARAM_TYPES[kind].value,
        description=f'{spec.description}{unit}',
        additional_constraints=f'allowed: {spec.range_text()}'
        + ('' if spec.runtime else '; read-only while the node runs'),
        read_only=not spec.runtime)
    if kind is float and spec.low is not None and spec.high is not None:
        d.floating_point_range = [FloatingPointRange(
            from_value=float(spec.low), to_value=float(spec.high), step=0.0)]
    return d


def coerce(spec, value):
    """The value a floating-point parameter means: integers and plain-number text as floats.

    Anything else is returned unchanged (and then rejected by type or range checks).
    """
    if type(spec.default) is not float or isinstance(value, bool):
        return value
    if isinstance(value, int):
        return float(value)
    if isinstance(value, str) and _NUMBER.match(value):
        return float(value)
    return value


def coerce_parameter(param):
    """A ``Parameter`` with :func:`coerce` applied (the same object if nothing changes)."""
    spec = PARAMETERS.get(param.name)
    if spec is None or spec.group not in NODE_GROUPS:
        return param
    if param.type_ not in (Parameter.Type.INTEGER, Parameter.Type.STRING):
        return param
    value = coerce(spec, param.value)
    if isinstance(value, float):
        return Parameter(param.name, Parameter.Type.DOUBLE, value)
    return param


def validate(values):
    """Check a complete parameter set.

    :returns: ``(BoltParameters, dt)``.
    :raises ParameterError: naming the first offending parameter.
    """
    for spec in NODE_SPECS:
        reason = spec.check(values[spec.name])
        if reason is not None:
            raise ParameterError(reason)
    model = BoltParameters(**{n: values[n] for n in MODEL_PARAMETER_NAMES})
    dt = model.check_dt(values['dt'])
    return model, dt


def check_change(values, changes):
    """Validate a change of some parameters against the current complete set.

    :param values: ``{name: value}`` of every node parameter now.
    :param changes: ``[(name, value)]`` as rclpy hands them over (after the pre-set coercion).
    :returns: ``None`` if the change is allowed, else the reason (text).
    """
    candidate = dict(values)
    for name, value in changes:
        if name == 'use_sim_time':
            if value is True:
                return SIM_TIME_REASON
            continue
        spec = PARAMETERS.get(name)
        if spec is None or spec.group not in NODE_GROUPS:
            continue
        if not spec.runtime:
            return f'{name} is read-only while the node runs'
        value = coerce(spec, value)
        reason = spec.check(value)
        if reason is not None:
            return reason
        candidate[name] = value
    try:
        validate(candidate)
    except ParameterError as exc:
        return str(exc)
    return None


def changed_values(values, changes):
    """``(new values, set of changed names)`` after an accepted change."""
    new = dict(values)
    for name, value in changes:
        if name in new:
            new[name] = coerce(PARAMETERS[name], value)
    return new, {n for n in new if new[n] != values[n]}
