"""Shared helpers of the test_node_* tests: node + probe in one executor, collectors."""

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy

from conftest import spin_until

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

#: Probe subscription QoS: reliable and deep enough for 1 kHz bursts.
PROBE_QOS = QoSProfile(depth=2000, reliability=ReliabilityPolicy.RELIABLE)


def stamp_ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


class Harness:
    """A BoltSimNode and a probe node spun by one SingleThreadedExecutor.

    :param context: the test's rclpy Context.
    :param params: ``{name: value}`` parameter overrides of the node.
    """

    def __init__(self, context, params=None, name='bolt_sim', subscribe=True):
        from bolt_vib_ros.sim.node import BoltSimNode
        overrides = [Parameter(k, value=v) for k, v in (params or {}).items()]
        self.probe = rclpy.create_node('probe', context=context)
        self.clamp, self.twist, self.contact, self.diag, self.clock = [], [], [], [], []
        if subscribe:
            self.probe.create_subscription(WrenchStamped, 'clamp_force', self.clamp.append,
                                           PROBE_QOS)
            self.probe.create_subscription(JointState, 'bolt_twist', self.twist.append,
                                           PROBE_QOS)
            self.probe.create_subscription(Vector3Stamped, 'contact_forces',
                                           self.contact.append, PROBE_QOS)
            self.probe.create_subscription(DiagnosticArray, '/diagnostics', self.diag.append,
                                           PROBE_QOS)
            self.probe.create_subscription(Clock, '/clock', self.clock.append, PROBE_QOS)
        self.node = BoltSimNode(name, context=context, parameter_overrides=overrides)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.executor.add_node(self.probe)

    def spin_until(self, predicate, timeout):
        return spin_until(self.executor, predicate, timeout)

    def spin_for(self, seconds):
        import time
        deadline = time.monotonic() + seconds
        spin_until(self.executor, lambda: time.monotonic() >= deadline, seconds + 1.0)

    def call(self, client, request, timeout=5.0):
        assert client.wait_for_service(timeout_sec=timeout)
        future = client.call_async(request)
        assert self.spin_until(future.done, timeout)
        return future.result()

    def set_params(self, **values):
        """Set parameters through the node's own parameter service (like ``ros2 param set``)."""
        from rcl_interfaces.srv import SetParametersAtomically
        client = self.probe.create_client(SetParametersAtomically,
                                          f'/{self.node.get_name()}/set_parameters_atomically')
        req = SetParametersAtomically.Request()
        req.parameters = [Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]
        result = self.call(client, req).result
        self.probe.destroy_client(client)
        return result

    def last_status(self, after=0):
        return self.diag[-1].status[0] if len(self.diag) > after else None

    def wait_status(self, predicate, timeout):
        """Wait for a diagnostics status (published after now) that satisfies ``predicate``."""
        start = len(self.diag)
        found = []

        def check():
            for msg in self.diag[start:]:
                if predicate(msg.status[0]):
                    found.append(msg.status[0])
                    return True
            return False
        self.spin_until(check, timeout)
        return found[0] if found else None

    def close(self):
        self.executor.remove_node(self.node)
        self.executor.remove_node(self.probe)
        self.node.destroy_node()
        self.probe.destroy_node()
        self.executor.shutdown()


def values(status):
    """Key-values of a DiagnosticStatus as a dict."""
    return {kv.key: kv.value for kv in status.values}
