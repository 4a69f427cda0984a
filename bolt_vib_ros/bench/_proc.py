"""What every bench shares: the loopback environment, the CPU of a process, starting and
stopping a child, validated arguments and an rclpy session that always shuts down in order."""

import argparse
import os
import pathlib
import signal
import subprocess
import sys
import threading
import time

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


class BenchError(RuntimeError):
    """A bench could not measure (a node did not start, ...): printed without a traceback."""


def loopback_env(checkout=None, **extra):
    """Set the environment of the bench and its children: loopback discovery, the
    ``ROS_DOMAIN_ID`` given (else one from the pid, in 1-101), the repository on PYTHONPATH.
    Return a copy with ``extra`` and the top folder ``checkout`` first on PYTHONPATH."""
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 101 + 1))
    path = os.environ.get('PYTHONPATH', '')
    if REPO not in path.split(os.pathsep):
        os.environ['PYTHONPATH'] = REPO + (os.pathsep + path if path else '')
    env = dict(os.environ, **extra)
    if checkout:
        env['PYTHONPATH'] = checkout + os.pathsep + env['PYTHONPATH']
    return env


def cpu_seconds(pid):
    """User + system CPU time of process ``pid`` in s (``/proc/<pid>/stat``)."""
    with open(f'/proc/{pid}/stat') as fh:
        fields = fh.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def cpu_meter(pid=None):
    """A function giving the cores (CPU s per wall s) process ``pid`` (else this one) has used
    since this call."""
    pid = pid or os.getpid()
    cpu0, wall0 = cpu_seconds(pid), time.monotonic()
    return lambda: (cpu_seconds(pid) - cpu0) / max(time.monotonic() - wall0, 1e-9)


def load(values=None):
    """The load average (``values`` of an earlier ``os.getloadavg()``, else now) as text."""
    return ' '.join(f'{x:.2f}' for x in values or os.getloadavg())


def start(args, log=os.devnull, ready=None, timeout=90.0, **popen):
    """``python -m args`` as a child in the repository (``popen``: other Popen arguments), its
    stdout discarded and its stderr written to the file ``log``; with ``ready``, wait until
    that text is in the log (BenchError if the child exits or ``timeout`` s pass first)."""
    with open(log, 'w') as fh:
        proc = subprocess.Popen([sys.executable, '-m', *args], **{
            'cwd': REPO, 'stdout': subprocess.DEVNULL, 'stderr': fh, **popen})
    deadline = time.monotonic() + timeout
    while ready is not None and ready not in pathlib.Path(log).read_text(errors='replace'):
        if proc.poll() is not None or time.monotonic() > deadline:
            stop(proc)
            text = pathlib.Path(log).read_text(errors='replace')
            raise BenchError(f'{args[0]} did not start: {text[-3000:]}')
        time.sleep(0.1)
    return proc


def stop(proc, sig=signal.SIGINT, timeout=10.0):
    """Signal a child (if it still runs), wait for it, kill it if it hangs; its exit code."""
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        return proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.wait()


def number(kind, low, high=None, low_open=False):
    """An argparse ``type=``: a ``kind`` (int or float) in ``[low, high]`` (``(low, high]``
    with ``low_open``); else a message with the allowed range (argparse: exit 2)."""
    bound = (('> ' if low_open else '>= ') + f'{low:g}' if high is None else
             f'in {"(" if low_open else "["}{low:g}, {high:g}]')

    def parse(text):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f'{text!r} is not a number of type '
                                             f'{kind.__name__} ({bound})') from None
        if not (value > low if low_open else value >= low) or (high is not None and value > high):
            raise argparse.ArgumentTypeError(f'{text} is out of range: must be {bound}')
        return value
    return parse


POSITIVE = number(float, 0.0, low_open=True)
NON_NEGATIVE = number(float, 0.0)
COUNT = number(int, 1)


def folder(text):
    """An argparse ``type=``: a folder, created if missing, refused if not writable."""
    try:
        os.makedirs(text, exist_ok=True)
    except OSError as exc:
        raise argparse.ArgumentTypeError(f'cannot create {text}: {exc.strerror}') from None
    if not os.access(text, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError(f'{text} is not writable')
    return text


def stamped(node, msg_type, topic, qos, clock=time.perf_counter):
    """Subscribe ``node`` to ``topic``: the list of ``(clock(), header stamp ns)`` per message."""
    got = []
    node.create_subscription(msg_type, topic, lambda m: got.append(
        (clock(), m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec)), qos)
    return got


def bolt_rtf(node):
    """Subscribe ``node`` to /diagnostics: the list of /bolt_sim's ``(perf_counter(), rtf)``."""
    from diagnostic_msgs.msg import DiagnosticArray
    got = []

    def on_diag(msg):
        got.extend((time.perf_counter(), float(kv.value)) for st in msg.status
                   if st.name == '/bolt_sim' for kv in st.values if kv.key == 'real_time_factor')
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 10)
    return got


class Session:
    """A fresh rclpy context with one executor (optionally spun by a thread) and its nodes.
    :meth:`close` (by ``with``, also on an error or Ctrl-C) tears them down in order, so an
    error never ends in a C++ ``terminate``; no rclpy signal handler."""

    def __init__(self):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions
        self.context = rclpy.Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.nodes, self._thread, self._stop = [], None, threading.Event()

    def add(self, node):
        """Spin ``node`` (made with ``context=self.context``) in the executor; ``node``."""
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def node(self, name):
        import rclpy
        return self.add(rclpy.create_node(name, context=self.context))

    def spin_until(self, predicate, timeout, step=0.01):
        """Spin until ``predicate()`` is true or ``timeout`` s pass; its last value."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not predicate():
            self.executor.spin_once(timeout_sec=step)
        return predicate()

    def spin_for(self, seconds, step=0.01):
        """Spin for ``seconds`` s."""
        self.spin_until(lambda: False, seconds, step)

    def spin_in_thread(self):
        def spin():
            while not self._stop.is_set():
                self.executor.spin_once(timeout_sec=0.05)
        self._thread = threading.Thread(target=spin, daemon=True)
        self._thread.start()

    def close(self):
        import rclpy
        self._stop.set()
        if self._thread is not None:
            self.executor.wake()
            self._thread.join(timeout=5.0)
        for node in self.nodes:
            self.executor.remove_node(node)
            node.destroy_node()
        self.executor.shutdown()
        rclpy.try_shutdown(context=self.context)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
