"""Shared fixtures: loopback-only discovery, a private rclpy.Context per test, bounded spins."""

import os
import signal
import subprocess
import sys
import time

import pytest

# DDS discovery never leaves this machine's loopback; each test process gets its own domain.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 101 + 1))   # safe range 0-101


#: The repository root (the package is imported from here in subprocesses).
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def subprocess_env(**extra):
    """Environment of a test's child process: loopback-only discovery, the test run's
    ``ROS_DOMAIN_ID`` and the repository on ``PYTHONPATH``; ``extra`` overrides."""
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    env['PYTHONPATH'] = REPO + (os.pathsep + env['PYTHONPATH'] if env.get('PYTHONPATH') else '')
    env.update(extra)
    return env


def wait_for_text(path, text, proc, timeout):
    """Poll the file ``path`` until it contains ``text`` (False if ``proc`` ends first)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with open(path, errors='replace') as fh:
            if text in fh.read():
                return True
        if proc.poll() is not None:
            return False
        time.sleep(0.05)
    return False


def spin_until(executor, predicate, timeout, step=0.01):
    """Spin ``executor`` until ``predicate()`` is true or ``timeout`` s pass.

    :returns: the final value of ``predicate()``.
    """
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        executor.spin_once(timeout_sec=step)
    return bool(predicate())


@pytest.fixture
def ros_context():
    """An initialised ``rclpy.Context`` of the test's own, shut down afterwards."""
    import rclpy
    from rclpy.context import Context
    context = Context()
    rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']))
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


def start(args, log, ready, timeout=90.0):
    """Start ``python -m args`` with stderr to ``log`` and wait for ``ready`` in it."""
    with open(log, 'w') as fh:
        proc = subprocess.Popen([sys.executable, '-m'] + args, cwd=REPO, env=subprocess_env(),
                                stdout=subprocess.PIPE, stderr=fh, text=True)
    if not wait_for_text(log, ready, proc, timeout):
        stop(proc)
        pytest.fail(f'{args[0]} did not start: {open(log).read()}')
    return proc


def stop(proc, sig=signal.SIGINT, timeout=5.0):
    """Signal ``proc`` and return ``(exit code, stdout)``; kill it if it hangs."""
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
        pytest.fail(f'{proc.args} did not exit within {timeout} s of {sig!r}')
    return proc.returncode, out
