"""sim_node's interface as data: its rows of the parameter table bound to the bridge, and
the ``--help`` text (topics, services, parameters).

No node: :mod:`bolt_vib_ros.sim.node` declares, validates and applies through
:data:`BRIDGE`; ``main()`` prints :func:`usage`.
"""

from bolt_vib_ros.core.parameters import MODEL_PARAMETER_NAMES, PARAMETER_TABLE, BoltParameters
from bolt_vib_ros.ros import process
from bolt_vib_ros.sim.outputs import CHANNELS
from bolt_vib_ros.ros.params import ParameterBridge

#: The rows of PARAMETER_TABLE that are parameters of the node, in table order.
NODE_SPECS = tuple(spec for spec in PARAMETER_TABLE if spec.group in ('model', 'run', 'node'))
#: Reason given when ``use_sim_time`` is set to true.
SIM_TIME_REASON = (
    'use_sim_time is not supported: sim_node is paced by the wall clock and is itself the '
    'source of simulated time (/clock, publish_clock); with use_sim_time its timers would '
    'wait for a /clock that only its own timer publishes')


def _model_and_dt(values):
    """A complete node parameter set -> ``(BoltParameters, dt)`` (model consistency and
    step stability)."""
    model = BoltParameters(**{n: values[n] for n in MODEL_PARAMETER_NAMES})
    return model, model.check_dt(values['dt'])


#: Declares, coerces and validates the node's parameters (the one table, NODE_SPECS).
BRIDGE = ParameterBridge(NODE_SPECS, _model_and_dt, guards={
    'use_sim_time': lambda value: SIM_TIME_REASON if value is True else None})
validate = BRIDGE.validate


def usage():
    """The ``--help`` text: how to run, the parameters (table), topics, services, docs."""
    topics = [f'  {c.topic:<16} {c.msg_type.__module__.split(".")[0]}/{c.msg_type.__name__}: '
              f'{c.doc}' for c in CHANNELS]
    return process.usage('sim_node', 'bolt_vib_ros.sim.node', [
        'The virtual bolt: the Basava-Hess single-bolt assembly model integrated in (scaled)',
        'real time, publishing clamp force, bolt twist and contact forces (SI units).'], [
        'published topics (relative to the namespace; reliable, keep last 1000):', *topics,
        '  /diagnostics     diagnostic_msgs/DiagnosticArray: contact, stick and slip '
        'fractions, real-time factor, input state',
        '  /clock           rosgraph_msgs/Clock: simulated time (publish_clock, clock_rate)',
        'subscribed (excitation: topic): base_accel  geometry_msgs/AccelStamped or '
        'sensor_msgs/Imu (input_type, input_axis), m/s^2',
        'services: ~/reset (std_srvs/Trigger), ~/pause (std_srvs/SetBool)'], BRIDGE,
        'docs/node.md of bolt_vib_ros (interface, parameters, diagnostics keys, reliability).')
