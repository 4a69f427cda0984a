"""Watch a running sim_node without the ros2 CLI: topic rates, stamps and a diagnostics sample.

Usage (with the node running, e.g. ``make run`` in another shell, same ROS_DOMAIN_ID)::

    python scripts/probe.py [--seconds 10] [--namespace /] [--sensor-qos]

Prints, per topic, the messages received, their rate in wall time (from the
first message on) and in simulated (stamp) time, the largest stamp gap, and
the last /diagnostics status. A Python subscriber takes about 3,000 messages
a second at most: at the default 1 kHz on three topics it lags behind the node
(the wall rate then reads below the simulated rate while no stamp is missing).
With ``--sensor-qos`` it subscribes as ``ros2 topic echo`` / ``hz`` do
(``qos_profile_sensor_data``: best effort, keep last 5), and the largest stamp gap shows
the samples such a subscriber loses (``python -m bolt_vib_ros.bench node`` measures that
with one process per topic).
"""

import argparse
import os
import time

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

import rclpy  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import Vector3Stamped, WrenchStamped  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402


def _ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


class Probe(Node):
    def __init__(self, namespace, sensor_qos=False):
        super().__init__('bolt_probe', namespace=namespace)
        qos = (qos_profile_sensor_data if sensor_qos
               else QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        self.stats = {}
        self.last_diag = None
        for topic, kind in (('clamp_force', WrenchStamped), ('bolt_twist', JointState),
                            ('contact_forces', Vector3Stamped)):
            self.stats[topic] = dict(n=0, first=None, last=None, gap=0, value=None)
            self.create_subscription(kind, topic, self._cb(topic), qos)
        self.stats['/clock'] = dict(n=0, first=None, last=None, gap=0, value=None)
        self.create_subscription(Clock, '/clock', self._on_clock, 10)
        self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 10)
        self.t_wall = time.monotonic()

    def _record(self, topic, stamp_ns, value):
        st = self.stats[topic]
        if st['last'] is not None:
            st['gap'] = max(st['gap'], stamp_ns - st['last'])
        if st['first'] is None:
            st['first'] = stamp_ns
            st['wall_first'] = time.monotonic()
        st['last'] = stamp_ns
        st['n'] += 1
        st['value'] = value

    def _cb(self, topic):
        def cb(msg):
            if topic == 'clamp_force':
                value = f'F_c = {msg.wrench.force.z:.3f} N'
            elif topic == 'bolt_twist':
                value = f'theta = {msg.position[0]:.4e} rad'
            else:
                value = (f'N_t = {msg.vector.x:.2f}, N_h = {msg.vector.y:.2f}, '
                         f'N_i = {msg.vector.z:.2f} N')
            self._record(topic, _ns(msg.header.stamp), value)
        return cb

    def _on_clock(self, msg):
        self._record('/clock', _ns(msg.clock), '')

    def _on_diag(self, msg):
        if msg.status:
            self.last_diag = msg.status[0]


def main():
    parser = argparse.ArgumentParser(description='watch a running sim_node')
    parser.add_argument('--seconds', type=float, default=10.0)
    parser.add_argument('--namespace', default='/')
    parser.add_argument('--sensor-qos', action='store_true',
                        help='best effort, keep last 5 (as ros2 topic echo / hz)')
    args = parser.parse_args()
    rclpy.init()
    probe = Probe(args.namespace, args.sensor_qos)
    end = time.monotonic() + args.seconds
    while time.monotonic() < end:
        rclpy.spin_once(probe, timeout_sec=0.05)
    now = time.monotonic()
    print(f'{"topic":16s} {"msgs":>7s} {"wall Hz":>9s} {"sim Hz":>9s} {"max gap ms":>10s}  last')
    for topic, st in probe.stats.items():
        sim = (st['last'] - st['first']) * 1e-9 if st['n'] > 1 else 0.0
        rate_sim = (st['n'] - 1) / sim if sim > 0 else 0.0
        wall = now - st.get('wall_first', now)
        rate_wall = (st['n'] - 1) / wall if wall > 0 else 0.0
        print(f'{topic:16s} {st["n"]:7d} {rate_wall:9.1f} {rate_sim:9.1f} '
              f'{st["gap"] * 1e-6:10.3f}  {st["value"] or ""}')
    d = probe.last_diag
    if d is not None:
        print(f'\n/diagnostics: {d.name} level {int.from_bytes(d.level, "little")} '
              f'({d.message}), hardware_id {d.hardware_id}')
        for kv in d.values:
            print(f'  {kv.key} = {kv.value}')
    probe.destroy_node()
    rclpy.try_shutdown()


if __name__ == '__main__':
    main()
