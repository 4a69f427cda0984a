"""Shared fixtures: loopback-only discovery, a private rclpy.Context per test, bounded spins."""

import os
import time

import pytest

# DDS discovery never leaves this machine's loopback; each test process gets its own domain.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 101 + 1))   # safe range 0-101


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
