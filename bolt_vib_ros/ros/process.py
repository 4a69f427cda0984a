"""Process side of a node: ``--help``, spinning until SIGINT / SIGTERM, exit codes.

Not rclpy's signal handler, whose ``KeyboardInterrupt`` could land a second Ctrl-C (``ros2
launch`` forwards one more) in ``destroy_node()``: a signal only sets a flag and wakes the
executor, and the node and context are shut down in order."""

import signal
import sys
import threading

import rclpy
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from bolt_vib_ros.core.parameters import ParameterError

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class StopFlag:
    """Set by SIGINT / SIGTERM; calls ``wake()`` (the executor's) at once."""

    def __init__(self, wake=None):
        self.event = threading.Event()
        self._wake = wake

    def __call__(self, signum, frame):
        self.event.set()
        if self._wake is not None:
            self._wake()

    def install(self):
        for s in SIGNALS:
            signal.signal(s, self)

    def ignore_further(self):
        """From here on (shutdown), signals are swallowed without running Python code."""
        for s in SIGNALS:
            signal.signal(s, signal.SIG_IGN)

    @property
    def set(self):
        return self.event.is_set()


def run(node_factory, argv, name, help_text=None):
    """Run ``node_factory(context=...)``'s node (or list of nodes) until SIGINT / SIGTERM: exit
    code 0 (also after printing ``help_text()`` for ``-h`` / ``--help`` before ``--ros-args``),
    2 for invalid start-up parameters (logged as ``name``); any other error propagates."""
    argv = sys.argv if argv is None else argv
    own = argv[1:argv.index('--ros-args')] if '--ros-args' in argv[1:] else argv[1:]
    if help_text is not None and ('-h' in own or '--help' in own):
        print(help_text())
        return 0
    context = rclpy.Context()
    rclpy.init(args=argv, context=context, signal_handler_options=SignalHandlerOptions.NO)
    executor = SingleThreadedExecutor(context=context)
    stop = StopFlag(executor.wake)              # a signal wakes spin_once at once
    stop.install()
    nodes, code = [], 0
    try:
        made = node_factory(context=context)
        nodes = list(made) if isinstance(made, (list, tuple)) else [made]
        for node in nodes:
            executor.add_node(node)
        while not stop.set:
            executor.spin_once(timeout_sec=0.1)
    except (ParameterError, InvalidParameterTypeException, InvalidParameterValueException) as exc:
        rclpy.logging.get_logger(name).fatal(f'invalid parameters: {exc}')
        code = 2
    finally:
        stop.ignore_further()
        for node in nodes:
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=context)
    return code
