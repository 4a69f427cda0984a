"""sim_node interface: topics and types, stamps, agreement with the core, services."""

import numpy as np

from node_harness import Harness, stamp_ns, values

from bolt_vib_ros.core import BoltParameters, Simulator
from bolt_vib_ros.core.layouts import COUNTER, SAMPLE


def test_topics_types_and_increasing_stamps(ros_context):
    h = Harness(ros_context, {'publish_rate': 300.0, 'diagnostics_rate': 4.0,
                              'frame_id': 'm6_bolt'})
    try:
        expected = {
            '/clamp_force': 'geometry_msgs/msg/WrenchStamped',
            '/bolt_twist': 'sensor_msgs/msg/JointState',
            '/contact_forces': 'geometry_msgs/msg/Vector3Stamped',
            '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
            '/clock': 'rosgraph_msgs/msg/Clock',
        }

        def all_seen():
            names = dict(h.probe.get_topic_names_and_types())
            return all(expected[t] in names.get(t, []) for t in expected)
        assert h.spin_until(all_seen, 5.0), h.probe.get_topic_names_and_types()
        services = dict(h.probe.get_service_names_and_types())
        assert services.get('/bolt_sim/reset') == ['std_srvs/srv/Trigger']
        assert services.get('/bolt_sim/pause') == ['std_srvs/srv/SetBool']

        assert h.spin_until(lambda: len(h.clamp) >= 100 and len(h.twist) >= 100
                            and len(h.contact) >= 100 and h.diag and len(h.clock) >= 10, 8.0)
        start = h.node.start_stamp_ns
        for stream in (h.clamp, h.twist, h.contact, h.clock):
            stamps = np.array([stamp_ns(m.clock if hasattr(m, 'clock') else m.header.stamp)
                               for m in stream])
            assert np.all(np.diff(stamps) > 0)
            assert stamps[0] >= start
        # Samples every 3333 steps of 1 us (300 Hz), clock every 10 ms.
        clamp_t = np.array([stamp_ns(m.header.stamp) - start for m in h.clamp])
        assert np.all(np.diff(clamp_t) % 3_333_000 == 0)
        clock_t = np.array([stamp_ns(m.clock) - start for m in h.clock])
        assert np.all(np.diff(clock_t) == 10_000_000)
        assert all(m.header.frame_id == 'm6_bolt' for m in h.clamp[:5] + h.contact[:5])
        j = h.twist[0]
        assert list(j.name) == ['bolt_twist'] and len(j.position) == 1 and len(j.velocity) == 1
        # Contact forces: thread, head, base normal forces of the order of the pre-load.
        c = h.contact[0].vector
        assert c.z > 0.0, c     # the base contact never opens at 750 m/s^2
        assert any(m.vector.x != 0.0 for m in h.contact)    # thread (chatters: often 0)
        status = h.diag[-1].status[0]
        assert status.name == '/bolt_sim' and status.hardware_id == 'bolt_vib_ros/m6_bolt'
        assert stamp_ns(h.diag[-1].header.stamp) >= start
    finally:
        h.close()


def test_clamp_force_equals_core(ros_context):
    params = {'preload': 30.0, 'accel_amplitude': 900.0, 'publish_rate': 1000.0,
              'publish_clock': False}
    h = Harness(ros_context, params)
    try:
        assert h.spin_until(lambda: len(h.clamp) >= 300 and len(h.twist) >= 300, 10.0)
        start = h.node.start_stamp_ns
        got = h.clamp[:300]
        idx = np.array([round((stamp_ns(m.header.stamp) - start) / 1e6) for m in got])
        force = np.array([m.wrench.force.z for m in got])
        twist = {round((stamp_ns(m.header.stamp) - start) / 1e6): m.position[0]
                 for m in h.twist[:300]}
    finally:
        h.close()
    sim = Simulator(BoltParameters(preload=30.0, accel_amplitude=900.0), 1.0e-6)
    ref = sim.advance(int(idx.max()) * 1000, 1000).samples
    # Row i of the reference is the sample at (i + 1) ms.
    np.testing.assert_allclose(ref[idx - 1, SAMPLE.t], idx * 1e-3, rtol=0, atol=1e-12)
    np.testing.assert_allclose(force, ref[idx - 1, SAMPLE.clamp_force], rtol=0, atol=1e-9)
    assert np.ptp(force) > 0.01      # a real dynamic signal, not a constant
    ti = np.array(sorted(twist))
    np.testing.assert_allclose([twist[i] for i in ti], ref[ti - 1, SAMPLE.x] / 3.17e-3,
                               rtol=0, atol=1e-9)


def test_zero_amplitude_diagnostics_all_closed_and_stick(ros_context):
    h = Harness(ros_context, {'accel_amplitude': 0.0, 'diagnostics_rate': 5.0,
                              'publish_rate': 100.0})
    try:
        status = h.wait_status(lambda s: values(s)['contact_fraction_base'] != 'n/a'
                               and float(values(s)['simulated_time']) > 0.3, 8.0)
        assert status is not None
        v = values(status)
        for key in ('contact_fraction_thread', 'contact_fraction_head',
                    'contact_fraction_base', 'stick_fraction_thread', 'stick_fraction_head'):
            assert float(v[key]) == 1.0, (key, v[key])
        for key in ('slip_fraction_thread', 'slip_fraction_head', 'lower_flank_fraction'):
            assert float(v[key]) == 0.0, (key, v[key])
        for key in ('separations_thread', 'separations_head', 'separations_base',
                    'transitions_thread', 'transitions_head', 'separations_total'):
            assert int(v[key]) == 0
        assert abs(float(v['clamp_force']) - 20.0) < 1e-6
        assert abs(float(v['twist'])) < 1e-9
        assert v['thread_mode'] == 'stick' and v['head_mode'] == 'stick'
        assert v['base_contact'] == 'closed' and v['diverged'] == 'False'
        assert int(v['cycles']) > 100
        for key in ('real_time_factor', 'steps_per_second', 'kernel_load'):
            assert float(v[key]) > 0
        assert 'separates' not in status.message and status.level != b'\x02'
    finally:
        h.close()


def test_default_level_warns_about_separation(ros_context):
    """At the paper's 750 m/s^2 and 20 N the thread and head chatter: WARN."""
    h = Harness(ros_context, {'diagnostics_rate': 4.0, 'publish_rate': 100.0})
    try:
        status = h.wait_status(lambda s: values(s)['contact_fraction_thread'] != 'n/a'
                               and float(values(s)['simulated_time']) > 0.2, 8.0)
        v = values(status)
        assert status.level == b'\x01' and 'joint separates' in status.message
        assert float(v['contact_fraction_thread']) < 1.0
        assert int(v['separations_thread']) > 0
        assert float(v['contact_fraction_base']) == 1.0
        assert int(v['transitions_thread']) > 0
        fractions = [float(v[k]) for k in ('stick_fraction_thread', 'slip_fraction_thread')]
        assert abs(sum(fractions) - float(v['contact_fraction_thread'])) < 2e-6   # 6 decimals
    finally:
        h.close()


def test_reset_and_pause_services(ros_context):
    from std_srvs.srv import SetBool, Trigger
    h = Harness(ros_context, {'publish_rate': 200.0, 'accel_amplitude': 1500.0})
    try:
        reset = h.probe.create_client(Trigger, '/bolt_sim/reset')
        pause = h.probe.create_client(SetBool, '/bolt_sim/pause')
        # 1500 m/s^2 at 20 N twists the bolt by -0.02 rad within 0.3 s.
        assert h.spin_until(lambda: h.twist and abs(h.twist[-1].position[0]) > 0.015, 10.0)
        res = h.call(reset, Trigger.Request())
        t_reset = h.node.start_stamp_ns + round(h.node.sim.time * 1e9)
        assert res.success and 'pre-loaded' in res.message

        def after():
            return [m for m in h.twist if stamp_ns(m.header.stamp) > t_reset]
        assert h.spin_until(lambda: len(after()) > 3, 5.0)
        first = after()[0]
        # Back at the pre-load: the twist is only the rigid w sin(beta) / r_p (< 2e-3 rad).
        assert abs(first.position[0]) < 5e-3
        assert int(h.node.sim.counters[COUNTER.steps]) < 200_000

        res = h.call(pause, SetBool.Request(data=True))
        assert res.success and h.node.paused
        h.spin_for(0.1)
        n_paused = len(h.twist)
        t_paused = h.node.sim.time
        h.spin_for(0.4)
        assert len(h.twist) == n_paused and h.node.sim.time == t_paused
        res = h.call(pause, SetBool.Request(data=False))
        assert res.success and not h.node.paused
        assert h.spin_until(lambda: len(h.twist) > n_paused + 5, 5.0)
        stamps = [stamp_ns(m.header.stamp) for m in h.twist]
        assert all(b > a for a, b in zip(stamps, stamps[1:]))
    finally:
        h.close()
