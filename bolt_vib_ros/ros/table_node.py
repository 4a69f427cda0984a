"""The base of every node: one declarative parameter table, declared, checked and applied.

:class:`TableNode` declares the rows of the node's Settings subclass, coerces set values
(pre-set), validates the whole candidate set (on-set) and hands an accepted change to
:meth:`TableNode.apply` (post-set); ``--help`` comes from the table."""

import functools
import re
import threading

from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from bolt_vib_ros.core.parameters import ParameterError
from bolt_vib_ros.ros import process
from bolt_vib_ros.ros.settings import Settings, change_text
from bolt_vib_ros.ros.wire import DrainedGroup

_PARAM_TYPES = {bool: Parameter.Type.BOOL, str: Parameter.Type.STRING,
                float: Parameter.Type.DOUBLE, int: Parameter.Type.INTEGER}

#: A plain decimal number that a YAML 1.1 reader leaves as text (``1e-6``); no inf, nan, hex.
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
    """The value a floating-point parameter means: integers and plain-number text as floats;
    anything else unchanged (then refused by the type or range check)."""
    if type(spec.default) is float and not isinstance(value, bool) and (
            isinstance(value, int) or isinstance(value, str) and _NUMBER.match(value)):
        return float(value)
    return value


def coerce_parameter(specs, param):
    """An rclpy ``Parameter`` with :func:`coerce` applied for its row among ``specs``."""
    spec = next((s for s in specs if s.name == param.name), None)
    if spec is not None and param.type_ in (Parameter.Type.INTEGER, Parameter.Type.STRING):
        value = coerce(spec, param.value)
        if isinstance(value, float):
            return Parameter(param.name, Parameter.Type.DOUBLE, value)
    return param


def check_change(settings, changes, guards=None):
    """``None`` if ``[(name, value)]`` may be set on ``settings``, else the reason: each
    row and whether it is read-only, ``guards`` (``{name: guard(value) -> reason or None}``)
    of parameters outside the table, then the whole candidate set."""
    guards, candidate = guards or {}, settings.as_dict()
    specs = {s.name: s for s in settings.specs}
    for name, value in changes:
        if name in guards:
            reason = guards[name](value)
        elif name not in specs:
            continue
        elif not specs[name].runtime:
            reason = f'{name} is read-only while the node runs'
        else:
            candidate[name] = value = coerce(specs[name], value)
            reason = specs[name].check(value)
        if reason is not None:
            return reason
    try:
        type(settings).validated(candidate)
    except ParameterError as exc:
        return str(exc)
    return None


def locked(method):
    """Run a node callback under the node's state lock ``self._lock``."""
    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        with self._lock:
            return method(self, *args, **kwargs)
    return wrapper


class TableNode(Node):
    """A node whose parameters are its :attr:`SETTINGS` table; :attr:`settings` changes only
    after rclpy stored an accepted change; set_parameters holds the re-entrant ``_lock``, as
    should every callback that touches the node's state (:func:`locked`)."""

    #: The node's Settings subclass, and guards of rclpy's own parameters (``use_sim_time``).
    SETTINGS, GUARDS = Settings, {}
    #: Default node name; ``--help``: executable, module, what the node is, interface, reference.
    NODE_NAME = PROG = MODULE = REFERENCE = ''
    ABOUT = INTERFACE = ()

    def __init__(self, node_name=None, **kwargs):
        self._lock = threading.RLock()
        super().__init__(node_name or self.NODE_NAME, **kwargs)
        self.settings = self.SETTINGS.validated(self._declare())
        self.add_pre_set_parameters_callback(self._pre_set)
        self.add_on_set_parameters_callback(self.check_parameters)
        self.add_post_set_parameters_callback(self._post_set)

    def _declare(self):
        # rclpy has no public API for the overrides, hence the private dict.
        overrides = getattr(self, '_parameter_overrides', None) or {}
        for name, param in list(overrides.items()):
            overrides[name] = coerce_parameter(self.SETTINGS.specs, param)
        for name, guard in self.GUARDS.items():
            if self.has_parameter(name):
                reason = guard(self.get_parameter(name).value)
                if reason is not None:
                    raise ParameterError(reason)
        for spec in self.SETTINGS.specs:
            self.declare_parameter(spec.name, spec.default, descriptor_for(spec))
        return {s.name: self.get_parameter(s.name).value for s in self.SETTINGS.specs}

    def _pre_set(self, parameters):
        return [coerce_parameter(self.SETTINGS.specs, p) for p in parameters]

    @locked
    def set_parameters(self, parameter_list):
        return super().set_parameters(parameter_list)

    @locked
    def set_parameters_atomically(self, parameter_list):
        return super().set_parameters_atomically(parameter_list)

    @locked
    def check_parameters(self, parameters):
        """The on-set callback: validate a change; nothing is applied here."""
        reason = check_change(self.settings, [(p.name, p.value) for p in parameters],
                              self.GUARDS)
        return SetParametersResult(successful=reason is None, reason=reason or '')

    @locked
    def _post_set(self, parameters):
        old = self.settings
        values = old.as_dict()
        specs = {s.name: s for s in self.SETTINGS.specs}
        for p in parameters:
            if p.name in values:
                values[p.name] = coerce(specs[p.name], p.value)
        changed = frozenset(n for n in values if values[n] != getattr(old, n))
        if changed:
            self.settings = self.SETTINGS.validated(values)
            self.apply(old, changed)

    def drained_subscription(self, msg_type, topic, qos):
        """A raw subscription read in bulk by ``wire.drain``, never by the executor."""
        return self.create_subscription(msg_type, topic, lambda _: None, qos, raw=True,
                                        callback_group=DrainedGroup())

    def apply(self, old, changed):
        """Act on an accepted change (``self.settings`` is new, ``old`` the one before,
        ``changed`` the names); the base logs it."""
        self.get_logger().info(change_text(old, self.settings, changed))

    @classmethod
    def usage(cls):
        """The ``--help`` text: how to run, what the node is, its interface, its table."""
        return '\n'.join([
            f'usage: ros2 run bolt_vib_ros {cls.PROG} [--ros-args -p NAME:=VALUE ... '
            '--params-file FILE -r __ns:=/NS -r __node:=NAME]',
            f'       python -m {cls.MODULE} [same arguments]', '', *cls.ABOUT, '',
            *cls.INTERFACE, '', 'parameters (name, default, allowed range, description):',
            *cls.SETTINGS.help_lines(), '', f'Full reference: {cls.REFERENCE}'])


def main_for(cls, factory=None):
    """The ``main(args=None, node_factory=...)`` of a node class (:func:`process.run`)."""
    def main(args=None, node_factory=factory or cls):
        return process.run(node_factory, args, cls.NODE_NAME, cls.usage)
    main.__doc__ = f'Entry point of {cls.PROG} (see :func:`main_for`).'
    return main
