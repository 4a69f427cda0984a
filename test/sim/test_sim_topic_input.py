"""sim_node with excitation = topic: base_accel samples drive the base.

The reference is the core with its internal sine at the same level (the node's
internal excitation equals the core, test_node_interface). At 40 N and
750 m/s^2 the joint loosens quickly by about 0.39 N (mean clamp force 39.61 N
over 0.5-1.0 s). The topic path differs from the generated sine only by the
cubic interpolation of 8 samples per period (-0.1 % amplitude at 4 kHz), the
high-pass (1.7 degree lead, 0.015 % at 5 Hz corner) and the start-up
transient of the integrator; offline (bolt_vib_ros.core.base_input without ROS) the
mean over 0.5-1.0 s is 39.597 N. The loosening is sensitive to the level
(0.3 % less amplitude: -0.04 N), so the tolerance is 0.06 N, 15 % of the
loosening, which still rejects linear interpolation (-5 % amplitude,
-0.3 N) or a missing high-pass.
"""

import math

import numpy as np

from node_harness import Harness, stamp_ns, values

from bolt_vib_ros.core import BoltParameters, Simulator
from bolt_vib_ros.core.layouts import SAMPLE

RATE = 4000.0
A = 750.0
F = 500.0


class SinePublisher:
    """Publishes a base_accel sine stamped on the probe's clock, in real time.

    ``limit`` (optional, a function giving seconds): the sine stops that far past the
    stamp of the first sample, so a caller can pace it on the node's simulated time.
    """

    def __init__(self, probe, kind='accel', axis='z', rate=RATE, limit=None):
        from geometry_msgs.msg import AccelStamped
        from sensor_msgs.msg import Imu
        from rclpy.qos import QoSProfile
        self.kind = kind
        self.axis = axis
        self.msg_type = Imu if kind == 'imu' else AccelStamped
        self.pub = probe.create_publisher(self.msg_type, 'base_accel', QoSProfile(depth=1000))
        self.clock = probe.get_clock()
        self.rate = rate
        self.t0 = self.clock.now().nanoseconds
        self.k = 0
        self.enabled = True
        self.limit = limit
        self.timer = probe.create_timer(0.005, self.publish_due)

    def stamp(self, k):
        return self.t0 + int(round(k * 1e9 / self.rate))

    def message(self, stamp, value):
        from builtin_interfaces.msg import Time
        msg = self.msg_type()
        msg.header.stamp = Time(sec=stamp // 1_000_000_000, nanosec=stamp % 1_000_000_000)
        vec = msg.linear_acceleration if self.kind == 'imu' else msg.accel.linear
        setattr(vec, self.axis, float(value))
        if self.kind == 'imu' and self.axis != 'z':
            vec.z = 9.81          # gravity on another axis: must be ignored
        return msg

    def publish_due(self):
        if not self.enabled:
            return
        now = self.clock.now().nanoseconds
        if self.limit is not None:
            now = min(now, self.t0 + int(self.limit() * 1e9))
        while self.stamp(self.k) <= now:
            t = self.k / self.rate
            self.pub.publish(self.message(self.stamp(self.k), -A * math.sin(2 * math.pi * F * t)))
            self.k += 1


def _reference_mean(preload):
    sim = Simulator(BoltParameters(preload=preload, accel_amplitude=A, frequency=F), 1e-6)
    f = sim.advance(1_000_000, 1000).samples[:, SAMPLE.clamp_force]
    return f[500:].mean()


def _run_topic(ros_context, kind, axis):
    params = {'excitation': 'topic', 'preload': 40.0, 'accel_amplitude': 0.0,
              'input_type': 'imu' if kind == 'imu' else 'accel_stamped', 'input_axis': axis,
              'publish_rate': 1000.0, 'publish_clock': False, 'diagnostics_rate': 2.0,
              # The sine comes from a timer of the same test process; on a loaded machine
              # (load 5 on 2 cores) it paused past the default 0.5 s, the input went stale
              # and restarted 3 times (segments 4). This test is about the interpolation,
              # the stale path is test_follows_stamps_holds_when_stale_and_drops_bad_samples.
              'input_timeout': 5.0}
    h = Harness(ros_context, params)
    try:
        node = h.node

        def lead():
            # A node slower than real time (CI, busy machine: RTF 0.4 seen) fell more than
            # 1 s behind a wall-clock sine and restarted its input segment; paced on the
            # node's simulated time the sine stays 0.1 s ahead of it on any machine.
            first = node.input.segment_t0
            return 0.1 if first is None else node.sim.time - first + 0.1
        src = SinePublisher(h.probe, kind, axis, limit=lead)

        def reached():
            first = node.input.segment_t0      # the first sample that arrived
            return first is not None and node.sim.time > first + 1.0
        assert h.spin_until(reached, 30.0), (node.sim.time, node.input.accepted)
        assert node.input.segments == 1
        t_first = node.start_stamp_ns + round(node.input.segment_t0 * 1e9)
        v = values(h.last_status())
        # The probe reads one message per executor cycle: let it catch up.
        src.enabled = False
        assert h.spin_until(lambda: h.clamp and stamp_ns(h.clamp[-1].header.stamp)
                            >= t_first + 1.0e9, 15.0)
        window = [m for m in h.clamp if 0.5e9 < stamp_ns(m.header.stamp) - t_first <= 1.0e9]
        force = np.array([m.wrench.force.z for m in window])
        # The loss the design allows is none: the node's samples lie on its 1 ms grid and the
        # probe's reliable reader holds 2000 per topic, more than the 1 s the test runs, so
        # every sample of the window (0.5, 1.0] s arrives, once, in order.
        gaps = np.diff([stamp_ns(m.header.stamp) for m in window])
        assert force.size == 500 and np.all(gaps == 1_000_000), (force.size, set(gaps))
        assert v['input_state'] == 'live'
        assert int(v['input_dropped_non_finite']) == 0
        assert int(v['input_dropped_out_of_order']) == 0
        return force, node
    finally:
        h.close()


def test_accel_stamped_sine_matches_internal_excitation(ros_context):
    force, _ = _run_topic(ros_context, 'accel', 'z')
    ref = _reference_mean(40.0)
    assert ref < 39.8                             # the case does loosen
    assert abs(force.mean() - ref) < 0.06, (force.mean(), ref)


def test_imu_sine_on_x_matches_internal_excitation(ros_context):
    force, _ = _run_topic(ros_context, 'imu', 'x')
    assert abs(force.mean() - _reference_mean(40.0)) < 0.06, force.mean()


def test_follows_stamps_holds_when_stale_and_drops_bad_samples(ros_context):
    params = {'excitation': 'topic', 'input_timeout': 0.2, 'real_time_factor': 0.0,
              'publish_rate': 200.0, 'diagnostics_rate': 5.0, 'publish_clock': False}
    h = Harness(ros_context, params)
    try:
        node = h.node
        src = SinePublisher(h.probe, 'accel', 'z', rate=2000.0)
        ahead = []

        def live_long_enough():
            inp = node.input
            if inp.accepted:
                latest = (src.stamp(src.k - 1) - node.start_stamp_ns) * 1e-9 + inp.offset
                ahead.append(node.sim.time - latest)
            return inp.accepted > 600
        # As fast as possible, yet never ahead of the newest input sample.
        assert h.spin_until(live_long_enough, 10.0)
        assert max(ahead) <= 1e-9, max(ahead)
        assert node.input.state == 'live'

        # Bad samples: NaN, a duplicate and an out-of-order stamp are dropped and counted.
        last = src.stamp(src.k - 1)
        src.pub.publish(src.message(last + 10, math.nan))
        src.pub.publish(src.message(last, 1.0))
        src.pub.publish(src.message(last - 1_000_000, 1.0))
        assert h.spin_until(lambda: sum(node.input.drops.values()) >= 3, 3.0), \
            node.input.drops
        assert node.input.drops == {'non-finite': 1, 'out-of-order': 1, 'duplicate': 1,
                                    'out-of-range': 0, 'stamp-jump': 0, 'malformed': 0}

        # Silence: after input_timeout the base is held still and diagnostics warn.
        src.enabled = False
        status = h.wait_status(lambda s: values(s).get('input_state') == 'stale', 5.0)
        assert status is not None and status.level == b'\x01'
        assert 'stale' in status.message
        w_hold = node.input.base_now[0]
        t_stale = node.sim.time
        h.spin_for(0.2)
        assert node.sim.time > t_stale                # time goes on with the base held
        assert node.input.base_now == (w_hold, 0.0)
        v = values(h.last_status())
        assert int(v['input_dropped_duplicate']) == 1

        # Samples return: a new segment, the simulation follows them again.
        src.t0 = h.probe.get_clock().now().nanoseconds
        src.k = 0
        src.enabled = True
        assert h.spin_until(lambda: node.input.live and node.input.state == 'live'
                            and node.input.segments == 2, 5.0)
        status = h.wait_status(lambda s: values(s).get('input_state') == 'live'
                               and 'stale' not in s.message, 5.0)
        assert status is not None
    finally:
        h.close()


def test_switching_excitation_at_runtime(ros_context):
    h = Harness(ros_context, {'publish_rate': 200.0, 'diagnostics_rate': 5.0,
                              'input_timeout': 0.1, 'publish_clock': False})
    try:
        node = h.node
        assert h.spin_until(lambda: len(h.clamp) > 10, 8.0)
        assert node.input is None and h.probe.count_subscribers('/base_accel') == 0
        result = h.set_params(excitation='topic')
        assert result.successful, result.reason
        assert h.spin_until(lambda: h.probe.count_subscribers('/base_accel') == 1, 5.0)
        # No input: after input_timeout the base is held and time goes on.
        status = h.wait_status(lambda s: values(s).get('input_state') == 'stale', 5.0)
        assert status is not None and not node.diverged
        n = len(h.clamp)
        assert h.spin_until(lambda: len(h.clamp) > n + 10, 5.0)
        result = h.set_params(excitation='sine')
        assert result.successful, result.reason
        assert node.input is None
        assert h.spin_until(lambda: h.probe.count_subscribers('/base_accel') == 0, 5.0)
        n = len(h.clamp)
        assert h.spin_until(lambda: len(h.clamp) > n + 20, 5.0)
        assert not node.diverged
        status = h.wait_status(lambda s: 'input_state' not in values(s), 5.0)
        assert status is not None and status.level != b'\x02'
    finally:
        h.close()
