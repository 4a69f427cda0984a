"""A parameter table -> ROS descriptors, coercion of set values, validation of a whole set.

Table-driven: :class:`ParameterBridge` takes any tuple of
:class:`~bolt_vib_ros.core.parameters.ParameterSpec` rows and a whole-set validator, so
``sim_node`` (the core's table) and ``bolt_monitor`` (the monitor's table) declare, coerce
and validate their parameters the same way. No ROS state: a node calls it from its
constructor and its pre-set / on-set / post-set callbacks.
"""

import functools
import re

from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.parameter import Parameter

from bolt_vib_ros.core.parameters import ParameterError

_PARAM_TYPES = {bool: Parameter.Type.BOOL, str: Parameter.Type.STRING,
                float: Parameter.Type.DOUBLE, int: Parameter.Type.INTEGER}

#: A plain decimal number: what a YAML 1.1 reader leaves as text (``1e-6``) but a person
#: means as a number. No spaces, no ``inf`` / ``nan``, no hex.
_NUMBER = re.compile(r'[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?\Z')


def descriptor_for(spec):
    """ParameterDescriptor of one table row (unit, range and description)."""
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


def locked(method):
    """Run a node callback under the node's state lock ``self._lock``."""
    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        with self._lock:
            return method(self, *args, **kwargs)
    return wrapper


class LockedParameters:
    """Mixin (before ``Node``): set_parameters under ``self._lock``, so validation, store
    and apply of a change are one step for the other callbacks holding the lock."""

    def set_parameters(self, parameter_list):
        """rclpy's set_parameters under the state lock."""
        with self._lock:
            return super().set_parameters(parameter_list)

    def set_parameters_atomically(self, parameter_list):
        """rclpy's set_parameters_atomically under the state lock."""
        with self._lock:
            return super().set_parameters_atomically(parameter_list)


class ParameterBridge:
    """One node's parameter table bound to its whole-set validator.

    :param specs: the rows declared as ROS parameters, in declaration order.
    :param validate_set: ``validate_set(values)`` -> the validated settings for a complete
        ``{name: value}`` set whose rows each passed their own check; raises
        :class:`ParameterError` for a combination that is not allowed.
    :param guards: ``{name: guard}`` for parameters outside the table (rclpy's own, such as
        ``use_sim_time``): ``guard(value)`` returns ``None`` or the reason it is refused.
    """

    def __init__(self, specs, validate_set, guards=None):
        self.specs = tuple(specs)
        self.by_name = {spec.name: spec for spec in self.specs}
        self._validate_set = validate_set
        self._guards = dict(guards or {})

    # ------------------------------------------------------------------ start-up

    def declare(self, node):
        """Declare every row on ``node``; return the current ``{name: value}``.

        Integer or plain-number text overrides of floating-point parameters become doubles
        first (rclpy has no public API for the overrides, hence the private dict).

        :raises ParameterError: when a guarded parameter has a refused value.
        """
        overrides = getattr(node, '_parameter_overrides', None) or {}
        for name, param in list(overrides.items()):
            overrides[name] = self.coerce_parameter(param)
        for name, guard in self._guards.items():
            if node.has_parameter(name):
                reason = guard(node.get_parameter(name).value)
                if reason is not None:
                    raise ParameterError(reason)
        for spec in self.specs:
            node.declare_parameter(spec.name, coerce(spec, spec.default), descriptor_for(spec))
        return {spec.name: node.get_parameter(spec.name).value for spec in self.specs}

    def validate(self, values):
        """Check a complete ``{name: value}`` set: each row, then the whole set.

        :returns: what the whole-set validator returns.
        :raises ParameterError: naming the first offending parameter.
        """
        for spec in self.specs:
            reason = spec.check(values[spec.name])
            if reason is not None:
                raise ParameterError(reason)
        return self._validate_set(values)

    # ------------------------------------------------------------------ changes

    def coerce_parameter(self, param):
        """A ``Parameter`` with :func:`coerce` applied (the same object if nothing changes)."""
        spec = self.by_name.get(param.name)
        if spec is None or param.type_ not in (Parameter.Type.INTEGER, Parameter.Type.STRING):
            return param
        value = coerce(spec, param.value)
        if isinstance(value, float):
            return Parameter(param.name, Parameter.Type.DOUBLE, value)
        return param

    def pre_set(self, parameters):
        """The pre-set callback: :meth:`coerce_parameter` on each."""
        return [self.coerce_parameter(p) for p in parameters]

    def check_change(self, values, changes):
        """Validate a change of some parameters against the current complete set.

        :param values: ``{name: value}`` of every table parameter now.
        :param changes: ``[(name, value)]`` as rclpy hands them over (after :meth:`pre_set`).
        :returns: ``None`` if the change is allowed, else the reason (text).
        """
        candidate = dict(values)
        for name, value in changes:
            guard = self._guards.get(name)
            if guard is not None:
                reason = guard(value)
                if reason is not None:
                    return reason
                continue
            spec = self.by_name.get(name)
            if spec is None:
                continue
            if not spec.runtime:
                return f'{name} is read-only while the node runs'
            value = coerce(spec, value)
            reason = spec.check(value)
            if reason is not None:
                return reason
            candidate[name] = value
        try:
            self.validate(candidate)
        except ParameterError as exc:
            return str(exc)
        return None

    def on_set(self, values, parameters):
        """The on-set callback's result for rclpy ``parameters`` against ``values``."""
        reason = self.check_change(values, [(p.name, p.value) for p in parameters])
        return SetParametersResult(successful=reason is None, reason=reason or '')

    def changed_values(self, values, parameters):
        """``(new values, set of changed names)`` after accepted rclpy ``parameters``."""
        new = dict(values)
        for p in parameters:
            if p.name in new:
                new[p.name] = coerce(self.by_name[p.name], p.value)
        return new, {n for n in new if new[n] != values[n]}

    def help_lines(self):
        """One ``--help`` line per row: name, default, allowed range, description."""
        lines = []
        for spec in self.specs:
            ro = '' if spec.runtime else ' (read-only while running)'
            unit = f' [{spec.unit}]' if spec.unit else ''
            lines.append(f'  {spec.name} = {spec.default!r}: {spec.range_text()}{ro}; '
                         f'{spec.description}{unit}')
        return lines
