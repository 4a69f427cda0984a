"""Process side of ``sim_node``: ``--help``, and spinning until SIGINT / SIGTERM.

Signals are handled here rather than by rclpy's handler: that handler shuts the context
down beside the Python thread and then raises ``KeyboardInterrupt`` wherever the main
thread is, so a second Ctrl-C (a terminal sends SIGINT to the whole process group and
``ros2 launch`` forwards another) could land inside ``destroy_node()`` and end the process
with a traceback. Here a signal only sets a flag and wakes the executor; the loop then
returns, the node is destroyed and the context shut down in order, and any further
signal just sets the flag again. Errors are not hidden: an exception from a callback or
from the shutdown itself propagates with its message and a non-zero exit code.
"""

import signal
import threading

import rclpy
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from bolt_vib_ros.core.parameters import ParameterError

from bolt_vib_ros.node.outputs import CHANNELS
from bolt_vib_ros.node.parameter_bridge import NODE_SPECS

SIGNALS = (signal.SIGINT, signal.SIGTERM)


def wants_help(argv):
    """Whether ``-h`` / ``--help`` is among the arguments before ``--ros-args``."""
    own = []
    for a in argv[1:]:
        if a == '--ros-args':
            break
        own.append(a)
    return any(a in ('-h', '--help') for a in own)


def usage(prog='sim_node'):
    """The ``--help`` text: how to run, the parameters (table), topics, services, docs."""
    lines = [
        f'usage: ros2 run bolt_vib_ros {prog} [--ros-args -p NAME:=VALUE ... '
        '--params-file FILE -r __ns:=/NS -r __node:=NAME]',
        '       python -m bolt_vib_ros.sim_node [same arguments]',
        '',
        'The virtual bolt: the Basava-Hess single-bolt assembly model integrated in (scaled)',
        'real time, publishing clamp force, bolt twist and contact forces (SI units).',
        '',
        'published topics (relative to the namespace; reliable, keep last 100):',
    ]
    lines += [f'  {c.topic:<16} {c.msg_type.__module__.split(".")[0]}/{c.msg_type.__name__}: '
              f'{c.doc}' for c in CHANNELS]
    lines += [
        '  /diagnostics     diagnostic_msgs/DiagnosticArray: contact, stick and slip '
        'fractions, real-time factor, input state',
        '  /clock           rosgraph_msgs/Clock: simulated time (publish_clock, clock_rate)',
        'subscribed (excitation: topic): base_accel  geometry_msgs/AccelStamped or '
        'sensor_msgs/Imu (input_type, input_axis), m/s^2',
        'services: ~/reset (std_srvs/Trigger), ~/pause (std_srvs/SetBool)',
        '',
        'parameters (name, default, allowed range, description):',
    ]
    for spec in NODE_SPECS:
        ro = '' if spec.runtime else ' (read-only while running)'
        unit = f' [{spec.unit}]' if spec.unit else ''
        lines.append(f'  {spec.name} = {spec.default!r}: {spec.range_text()}{ro}; '
                     f'{spec.description}{unit}')
    lines += ['', 'Full reference: docs/node.md of bolt_vib_ros (interface, parameters, '
              'diagnostics keys, reliability).']
    return '\n'.join(lines)


class StopFlag:
    """Set by SIGINT / SIGTERM; wakes the executor through a guard condition.

    :param wake: callable that wakes the executor (a guard condition's ``trigger``).
    """

    def __init__(self, wake=None):
        self.event = threading.Event()
        self.signals = []
        self._wake = wake
        self._previous = {}

    def __call__(self, signum, frame):
        self.signals.append(signum)
        self.event.set()
        if self._wake is not None:
            self._wake()

    def install(self):
        for s in SIGNALS:
            self._previous[s] = signal.signal(s, self)

    def ignore_further(self):
        """From here on (shutdown), signals are swallowed without running Python code."""
        for s in SIGNALS:
            signal.signal(s, signal.SIG_IGN)

    @property
    def set(self):
        return self.event.is_set()


def run(node_factory, argv, name):
    """Run a node until SIGINT / SIGTERM; the process's exit code.

    ``--help`` prints :func:`usage` (0). Invalid start-up parameters: 2, with the reason.
    Any other error propagates (traceback, non-zero), also one raised during shutdown.

    :param node_factory: ``node_factory(context=...)`` makes the node.
    :param name: logger name for the start-up error.
    """
    if wants_help(argv):
        print(usage())
        return 0
    context = rclpy.Context()
    rclpy.init(args=argv, context=context, signal_handler_options=SignalHandlerOptions.NO)
    executor = SingleThreadedExecutor(context=context)
    stop = StopFlag(executor.wake)              # a signal wakes spin_once at once
    stop.install()
    node = None
    code = 0
    try:
        node = node_factory(context=context)
        executor.add_node(node)
        while not stop.set:
            executor.spin_once(timeout_sec=0.1)
    except (ParameterError, InvalidParameterTypeException, InvalidParameterValueException) as exc:
        rclpy.logging.get_logger(name).fatal(f'invalid parameters: {exc}')
        code = 2
    finally:
        stop.ignore_further()
        if node is not None:
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=context)
    return code
