"""sim_node's generated excitation modes through an rclpy executor (issue 18): each mode runs
and publishes, /diagnostics shows it and a base-acceleration RMS near the profile's (worked
out here by hand from the breakpoints and the closed forms), a bad profile is refused naming
the parameter, ~/reset gives the same sequence again."""

import math

import pytest

from conftest import subprocess_env
from node_harness import Harness, stamp_ns, values

#: Two breakpoints of a slope and a flat top, in m2/s3 (log-log straight lines).
PSD = '50:0.2, 100:1.0, 1000:1.0'


def psd_rms_by_hand():
    """RMS of PSD: a power law G = 0.2 (f / 50)^b from 50 to 100 Hz with b = log2(5), then
    1.0 from 100 to 1000 Hz; integral of G1 (f/f1)^b is G1 f1 ((f2/f1)^(b+1) - 1) / (b+1)."""
    b = math.log(1.0 / 0.2) / math.log(100.0 / 50.0)
    slope = 0.2 * 50.0 * (2.0 ** (b + 1.0) - 1.0) / (b + 1.0)
    return math.sqrt(slope + 1.0 * 900.0)


FAST = {'real_time_factor': 0.0, 'publish_clock': False, 'diagnostics_rate': 2.0,
        'status_period': 0.0}


def _status(h, mode):
    """A diagnostics status of ``mode`` whose window measured an RMS."""
    return h.wait_status(lambda st: values(st).get('excitation') == mode
                         and values(st).get('base_accel_rms', 'n/a') != 'n/a'
                         and float(values(st)['statistics_period']) > 0, 30.0)


@pytest.mark.parametrize('mode, params, expected', [
    ('random', {'psd': PSD, 'random_clip': 0.0}, psd_rms_by_hand()),
    # A constant-amplitude sweep: A / sqrt 2 at every frequency.
    ('sweep', {'sweep_start': 100.0, 'sweep_stop': 400.0, 'sweep_rate': 60.0,
               'accel_amplitude': 100.0, 'sweep_back': True}, 100.0 / math.sqrt(2.0)),
    # Root sum of squares: the random part and the tone A / sqrt 2.
    ('sine_on_random', {'psd': PSD, 'random_clip': 0.0, 'accel_amplitude': 50.0,
                        'frequency': 300.0}, math.hypot(psd_rms_by_hand(), 50.0 / math.sqrt(2))),
    # Repeated half-sines: mean square A^2 (T / 2) / period.
    ('shock', {'shock_peak': 1000.0, 'shock_duration': 0.004, 'shock_period': 0.04},
     1000.0 * math.sqrt(0.004 / 2.0 / 0.04)),
])
def test_mode_runs_publishes_and_reports_its_rms(ros_context, mode, params, expected):
    h = Harness(ros_context, dict(FAST, excitation=mode, **params))
    try:
        assert h.spin_until(lambda: len(h.clamp) > 200, 30.0)
        st = _status(h, mode)
        assert st is not None
        kv = values(st)
        assert float(kv['base_accel_rms_profile']) == pytest.approx(expected, rel=1e-3)
        # One diagnostics window of simulated time (a fraction of a second or more).
        assert float(kv['base_accel_rms']) == pytest.approx(expected, rel=0.12)
        forces = [m.wrench.force.z for m in h.clamp[-200:]]
        assert all(math.isfinite(f) for f in forces)
        assert max(forces) - min(forces) > 0.0      # the base moves the joint
        if mode == 'sweep':
            assert 100.0 <= float(kv['excitation_frequency']) <= 400.0
        assert kv['diverged'] == 'False'
    finally:
        h.close()


def test_bad_profile_refused_naming_the_parameter(ros_context):
    h = Harness(ros_context, dict(FAST, excitation='random', psd=PSD), subscribe=False)
    try:
        result = h.set_params(psd='100:1.0, 50:1.0')
        assert not result.successful
        assert result.reason.startswith('psd')
        assert 'increase' in result.reason
        result = h.set_params(psd='50:1.0, 9000:1.0')      # above 0.4 x 20 kHz
        assert not result.successful and 'psd' in result.reason
        result = h.set_params(shock_duration=1e-4, excitation='shock')   # 2 samples
        assert not result.successful and 'shock_duration' in result.reason
        # Clipping at 20 sigma of this PSD's RMS (a flat 5000 m2/s3 over 3950 Hz, 4444 m/s^2)
        # would let the base reach 8.9e4... and 2.5e4 (m/s^2)^2/Hz passes 1e5.
        result = h.set_params(psd='50:25000, 4000:25000', random_clip=20.0)
        assert not result.successful and result.reason.startswith('psd')
        assert h.node.settings.psd == PSD
    finally:
        h.close()


def test_bad_profile_at_start_exits_2():
    import subprocess
    import sys
    proc = subprocess.run(
        [sys.executable, '-m', 'bolt_vib_ros.sim.node', '--ros-args', '-p',
         'excitation:=random', '-p', 'psd:=100:1.0, 50:1.0'],
        env=subprocess_env(), capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert 'psd' in proc.stderr + proc.stdout
    assert 'Traceback' not in proc.stderr


def test_reset_restarts_the_same_sequence(ros_context):
    from std_srvs.srv import Trigger
    # About 960 m/s^2 RMS: the clamp force swings by newtons.
    h = Harness(ros_context, dict(FAST, excitation='random', psd='50:200, 100:1000, 1000:1000',
                                  random_seed=7))
    try:
        start = h.node.start_stamp_ns
        assert h.spin_until(lambda: len(h.clamp) > 400, 30.0)
        first = [(stamp_ns(m.header.stamp) - start, m.wrench.force.z) for m in h.clamp[:300]]
        client = h.probe.create_client(Trigger, '/bolt_sim/reset')
        msg = h.call(client, Trigger.Request()).message
        t_reset = round(float(msg.rsplit('t = ', 1)[1].split()[0]) * 1e9)
        assert h.spin_until(lambda: sum(stamp_ns(m.header.stamp) - start > t_reset
                                        for m in h.clamp) > 300, 30.0)
        after = [(stamp_ns(m.header.stamp) - start - t_reset, m.wrench.force.z)
                 for m in h.clamp if stamp_ns(m.header.stamp) - start > t_reset][:300]
        # Samples at the same time from the start of the sequence have the same clamp
        # force (a reliable probe at rtf 0 may miss some: compare those both streams hold).
        before = {round(t, -3): f for t, f in first}
        common = [(before[round(t, -3)], f) for t, f in after if round(t, -3) in before]
        assert len(common) >= 20
        # Same to the integration error: the hybrid stepper groups steps by where the
        # ticks end (wall time at rtf 0), so the two runs are not bit for bit equal.
        # Another realisation would differ by about sqrt(2) x the spread of the samples.
        import numpy as np
        a, b = np.array(common).T
        assert np.std(a) > 0.05
        assert np.sqrt(np.mean((a - b) ** 2)) < 0.05 * np.std(a)
    finally:
        h.close()
