"""sim_node parameters: descriptors from its table, live changes, rejected values."""

import math

import numpy as np
import pytest

from node_harness import Harness, stamp_ns

from bolt_vib_ros.sim.interface import NODE_SPECS
from bolt_vib_ros.core.layouts import COUNTER


def test_descriptors_show_unit_range_and_description(ros_context):
    from rcl_interfaces.msg import ParameterType
    from rcl_interfaces.srv import DescribeParameters
    h = Harness(ros_context, subscribe=False)
    try:
        client = h.probe.create_client(DescribeParameters, '/bolt_sim/describe_parameters')
        names = [s.name for s in NODE_SPECS]
        res = h.call(client, DescribeParameters.Request(names=names))
        by_name = {d.name: d for d in res.descriptors}
        assert set(by_name) == set(names)
        kinds = {bool: ParameterType.PARAMETER_BOOL, str: ParameterType.PARAMETER_STRING,
                 float: ParameterType.PARAMETER_DOUBLE, int: ParameterType.PARAMETER_INTEGER}
        for spec in NODE_SPECS:
            d = by_name[spec.name]
            assert d.type == kinds[type(spec.default)], spec.name
            assert spec.description in d.description
            if spec.unit:
                assert f'[{spec.unit}]' in d.description
            assert spec.range_text() in d.additional_constraints
            assert d.read_only == (not spec.runtime)
            if isinstance(spec.default, float):
                (r,) = d.floating_point_range
                assert (r.from_value, r.to_value) == (spec.low, spec.high)
        assert by_name['input_type'].read_only
        assert '[N]' in by_name['preload'].description
    finally:
        h.close()


def test_live_changes_take_effect(ros_context):
    # 700 Hz: samples at many phases of the 500 Hz excitation.
    h = Harness(ros_context, {'publish_rate': 700.0, 'publish_clock': False})
    try:
        start = h.node.start_stamp_ns

        def since(t_ns, stream=None):
            if stream is None:
                return [m.wrench.force.z for m in h.clamp if stamp_ns(m.header.stamp) > t_ns]
            return [m.vector.z for m in h.contact if stamp_ns(m.header.stamp) > t_ns]
        assert h.spin_until(lambda: len(h.contact) > 100, 30.0)
        swing = np.ptp([m.vector.z for m in h.contact[-50:]])
        assert swing > 10.0                   # 750 m/s^2 shakes the base contact force

        # A = 0: the vibration rings down within a few ms, the base force settles.
        result = h.set_params(accel_amplitude=0.0)
        assert result.successful, result.reason
        assert h.node.sim.params.accel_amplitude == 0.0
        t_change = start + round(h.node.sim.time * 1e9)
        assert h.spin_until(lambda: len(since(t_change + 50_000_000, 'c')) >= 30, 30.0)
        late = since(t_change + 50_000_000, 'c')[:30]
        assert np.ptp(late) < 0.02 * swing

        # Pre-load 40 N (an integer, as `ros2 param set` sends it): re-tightened to 40 N.
        result = h.set_params(preload=40)
        assert result.successful, result.reason
        assert h.node.get_parameter('preload').value == 40.0
        t_change = start + round(h.node.sim.time * 1e9)
        assert h.spin_until(lambda: len(since(t_change)) >= 20, 30.0)
        assert all(abs(f - 40.0) < 0.01 for f in since(t_change)[:20])

        # A new step and publish rate apply at once.
        result = h.set_params(dt=2.0e-6, publish_rate=250.0)
        assert result.successful, result.reason
        assert h.node.sim.dt == 2.0e-6 and h.node.decimation == 2000
        t_change = start + round(h.node.sim.time * 1e9)
        assert h.spin_until(lambda: len(since(t_change)) >= 20, 30.0)
        stamps = sorted(stamp_ns(m.header.stamp) for m in h.clamp if stamp_ns(m.header.stamp)
                        > t_change)
        # 4 ms apart; a starved probe loses some (a reliable KEEP_LAST history overrun; under
        # a load of 4 on 2 cores the 19 gaps were 8-36 ms), so the grid is the gaps' greatest
        # common divisor: 4 ms, not 2 (500 Hz) or 8 (125 Hz).
        gaps = np.diff(stamps[:20])
        assert np.gcd.reduce(gaps) == 4_000_000, gaps
    finally:
        h.close()


def test_invalid_values_are_rejected_and_state_unchanged(ros_context):
    h = Harness(ros_context, {'publish_rate': 200.0, 'publish_clock': False})
    try:
        assert h.spin_until(lambda: len(h.clamp) > 20, 30.0)
        sim = h.node.sim
        params_before = sim.params
        dt_before = sim.dt
        cases = [
            ({'preload': 'forty'}, 'type'),
            ({'preload': True}, 'type'),
            ({'preload': math.nan}, 'range'),
            ({'preload': -1.0}, 'range'),
            ({'preload': 5000.0}, 'range'),
            ({'k_t': 0.0}, 'outside'),                 # low end excluded
            ({'preload': 0.3}, 'weight'),              # below (m_b + m_c) g
            ({'dt': 5.0e-5}, 'stability'),             # unstable for these stiffnesses
            ({'dt': 1.0e-5, 'frequency': 6000.0}, '1/20'),
            ({'excitation': 'noise'}, 'excitation'),
            ({'input_type': 'imu'}, 'read-only'),
            ({'release_period': 0.02}, 'range'),
            ({'release_period': 0.0}, 'range'),
            ({'accel_amplitude': 1000.0, 'dt': 5.0e-5}, 'stability'),   # atomic: none applied
        ]
        for change, word in cases:
            steps_before = int(sim.counters[COUNTER.steps])
            t_before = sim.time
            result = h.set_params(**change)
            assert not result.successful, change
            assert word.lower() in result.reason.lower(), (change, result.reason)
            assert sim is h.node.sim and sim.params is params_before and sim.dt == dt_before
            for name in change:
                assert h.node.get_parameter(name).value == getattr(h.node.settings, name)
            assert h.node.get_parameter('accel_amplitude').value == 750.0
            assert h.node.get_parameter('preload').value == 20.0
            # Not reset: time and counters only move forward.
            h.spin_for(0.03)
            assert sim.time >= t_before and int(sim.counters[COUNTER.steps]) >= steps_before
        assert not h.node.diverged
    finally:
        h.close()


def test_initial_motion_applies_from_the_next_reset(ros_context, capfd):
    """initial_motion is the initial condition: changing it while running leaves the
    running state alone (docs/node.md); the next ~/reset starts the assembly moving with
    the sine base (velocity w_0 omega cos(omega t) along the bolt axis: state[5])."""
    from std_srvs.srv import SetBool, Trigger
    h = Harness(ros_context, {'publish_rate': 100.0, 'publish_clock': False})
    try:
        node = h.node
        assert h.spin_until(lambda: node.sim.time > 0.01, 30.0)
        pause = h.probe.create_client(SetBool, '/bolt_sim/pause')
        assert h.call(pause, SetBool.Request(data=True)).success    # hold the state still
        before = node.state
        assert h.set_params(initial_motion='base').successful
        assert np.array_equal(node.state[:6], before[:6])     # x, y, z and velocities
        reset = h.probe.create_client(Trigger, '/bolt_sim/reset')
        assert h.call(reset, Trigger.Request()).success
        t = node.sim.time
        w0, omega = 750.0 / (2 * math.pi * 500.0) ** 2, 2 * math.pi * 500.0
        assert abs(w0 * omega * math.cos(omega * t)) > 1e-4      # a phase with motion
        assert node.state[5] == pytest.approx(w0 * omega * math.cos(omega * t), abs=1e-12)
    finally:
        h.close()
    assert 'initial_motion applies from the next ~/reset' in capfd.readouterr().err


def test_release_period_reaches_the_release_thread(ros_context):
    """``release_period`` at start-up and changed while running is the release thread's
    shortest sleep between wake-ups (its effect on the stream: test_node_parts)."""
    h = Harness(ros_context, {'release_period': 0.005}, subscribe=False)
    try:
        releaser = h.node.loop
        assert releaser.granularity == 0.005
        result = h.set_params(release_period=0.001)
        assert result.successful, result.reason
        assert releaser.granularity == 0.001
        assert h.node.get_parameter('release_period').value == 0.001
    finally:
        h.close()


def test_raising_the_frequency_while_running_keeps_the_node_publishing(ros_context):
    """1 Hz for 0.2 s of a 1 s statistics cycle, then 500 Hz: the node goes on publishing
    finite clamp forces and counting 2 ms cycles (before, the cycle start lagged and the
    kernel wrote past its cycle rows: the process aborted)."""
    h = Harness(ros_context, {'publish_clock': False, 'status_period': 0.0})
    try:
        assert h.set_params(frequency=1.0).successful
        t_change = h.node.sim.time
        assert h.spin_until(lambda: h.node.sim.time > t_change + 0.2, 30.0)
        assert h.set_params(frequency=500.0).successful
        with h.node._lock:              # no tick between the two reads (the main loop ticks)
            cycles, t_fast = h.node.run.cycles, h.node.sim.time
        assert h.spin_until(lambda: h.node.sim.time > t_fast + 0.2, 30.0)
        # One cycle of 2 ms per 2 ms of simulated time, the 1 Hz cycle closed by the first
        # step at 500 Hz counted or not (a tick may run before the read): within one. The
        # two counters are read together; a tick between two unlocked reads (its chunk is
        # larger on a loaded machine) is what made 96 of 0.207 s (issue 19), and how the
        # chunks are cut changes no cycle (test_core_chunking.py).
        with h.node._lock:
            counted, elapsed = h.node.run.cycles - cycles, h.node.sim.time - t_fast
        assert abs(counted - elapsed / 2e-3) <= 1, (counted, elapsed)
        assert not h.node.diverged
        assert np.isfinite([m.wrench.force.z for m in h.clamp[-100:]]).all()
    finally:
        h.close()
