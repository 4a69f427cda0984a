"""Process side of a node: ``--help``, spinning until SIGINT / SIGTERM, exit codes.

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
import sys
import threading

import rclpy
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from bolt_vib_ros.core.parameters import ParameterError

SIGNALS = (signal.SIGINT, signal.SIGTERM)


def wants_help(argv):
    """Whether ``-h`` / ``--help`` is among the arguments before ``--ros-args``."""
    own = []
    for a in argv[1:]:
        if a == '--ros-args':
            break
        own.append(a)
    return any(a in ('-h', '--help') for a in own)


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


def run(node_factory, argv, name, help_text=None):
    """Run a node (or several in one executor) until SIGINT / SIGTERM; the exit code.

    ``--help`` prints ``help_text()`` (0). Invalid start-up parameters: 2, with the reason.
    Any other error propagates (traceback, non-zero), also one raised during shutdown.

    :param node_factory: ``node_factory(context=...)`` makes the node, or a list of nodes.
    :param argv: the process's arguments (``argv[0]`` the program); ``None``: ``sys.argv``.
    :param name: logger name for the start-up error.
    :param help_text: callable returning the ``--help`` text; ``None`` when the caller
        handles ``--help`` itself.
    """
    argv = sys.argv if argv is None else argv
    if help_text is not None and wants_help(argv):
        print(help_text())
        return 0
    context = rclpy.Context()
    rclpy.init(args=argv, context=context, signal_handler_options=SignalHandlerOptions.NO)
    executor = SingleThreadedExecutor(context=context)
    stop = StopFlag(executor.wake)              # a signal wakes spin_once at once
    stop.install()
    nodes = []
    code = 0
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
