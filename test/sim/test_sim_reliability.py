"""sim_node robustness: bad input, parameter fuzzing, divergence by input, concurrency, signals.

Complements test_node_topic_input (NaN / duplicate / out-of-order drops, stale input),
test_node_params (rejected values) and test_node_divergence (sine divergence). The long
load and soak runs are ``bench soak`` (``make soak``); a 10 s version is
``test_soak_quick`` (slow).
"""

import math
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st
from std_srvs.srv import Trigger

from node_harness import PROBE_QOS, Harness, stamp_ns, values

from bolt_vib_ros.core.base_input import MAX_ACCEL, RESYNC_SAMPLES
from bolt_vib_ros.sim.interface import NODE_SPECS, SPECS as PARAMETERS

from conftest import REPO, subprocess_env as _env

ERROR = b'\x02'


class Feed:
    """Hand-driven base_accel publisher: a 750 m/s^2, 500 Hz sine at 4 kHz, or any sample."""

    RATE = 4000.0

    def __init__(self, probe):
        from geometry_msgs.msg import AccelStamped
        from rclpy.qos import QoSProfile
        self.type = AccelStamped
        self.pub = probe.create_publisher(AccelStamped, 'base_accel', QoSProfile(depth=1000))
        self.t0 = probe.get_clock().now().nanoseconds
        self.k = 0
        self.amplitude = 750.0

    def stamp(self, k):
        return self.t0 + int(round(k * 1e9 / self.RATE))

    def send(self, stamp, value):
        from builtin_interfaces.msg import Time
        msg = self.type()
        msg.header.stamp = Time(sec=stamp // 1_000_000_000, nanosec=stamp % 1_000_000_000)
        msg.accel.linear.z = float(value)
        self.pub.publish(msg)

    def good(self, n):
        for _ in range(n):
            t = self.k / self.RATE
            self.send(self.stamp(self.k), -self.amplitude * math.sin(2 * math.pi * 500.0 * t))
            self.k += 1

    @property
    def last(self):
        return self.stamp(self.k - 1)


def _truncated(msg_type):
    """The first 10 bytes of a serialized message: a valid CDR header, then nothing."""
    from rclpy.serialization import serialize_message
    return serialize_message(msg_type())[:10]


def _topic_harness(ros_context, **extra):
    params = {'excitation': 'topic', 'input_timeout': 2.0, 'real_time_factor': 0.0,
              'publish_rate': 200.0, 'diagnostics_rate': 5.0, 'publish_clock': False}
    params.update(extra)
    return Harness(ros_context, params)


def test_bad_input_is_dropped_counted_and_warned(ros_context, capfd):
    h = _topic_harness(ros_context)
    try:
        node = h.node
        feed = Feed(h.probe)
        assert h.spin_until(lambda: h.probe.count_subscribers('/base_accel') == 1, 5.0)
        feed.good(400)
        assert h.spin_until(lambda: node.input.accepted == 400, 5.0), node.input.accepted

        def drops():
            return dict(node.input.drops)

        # Non-finite, absurdly large, duplicate, out of order, far from the segment.
        last = feed.last
        feed.send(last + 1000, math.nan)
        feed.send(last + 2000, math.inf)
        feed.send(last + 3000, -math.inf)
        feed.send(last + 4000, 2.0 * MAX_ACCEL)
        feed.send(last + 5000, -1.01 * MAX_ACCEL)
        feed.send(last, 1.0)                                   # duplicate
        feed.send(last - 1_000_000, 1.0)                       # 1 ms back: out of order
        feed.send(last + 3600 * 1_000_000_000, 1.0)            # an hour ahead
        feed.send(last - 3600 * 1_000_000_000, 1.0)            # an hour back
        feed.pub.publish(_truncated(feed.type))                 # not a message at all
        want = {'non-finite': 3, 'out-of-range': 2, 'duplicate': 1, 'out-of-order': 1,
                'stamp-jump': 2, 'malformed': 1}
        assert h.spin_until(lambda: drops() == want, 5.0), drops()
        assert node.input.accepted == 400

        # The outliers did not stall the input: the stream goes on in the same segment.
        t_before = node.sim.time
        feed.good(400)
        assert h.spin_until(lambda: node.input.accepted == 800, 5.0), node.input.accepted
        assert h.spin_until(lambda: node.sim.time > t_before + 0.09, 5.0)
        assert node.input.segments == 1 and node.input.state == 'live'

        # A burst of 900 samples (0.225 s of input) at once: all taken.
        feed.good(900)
        assert h.spin_until(lambda: node.input.accepted == 1700, 5.0), \
            node.input.accepted

        # The publisher's clock jumps back 100 s (a restart): RESYNC_SAMPLES samples are
        # dropped, then a new segment follows the new clock.
        feed.t0 -= 100 * 1_000_000_000
        feed.good(RESYNC_SAMPLES)
        assert h.spin_until(lambda: drops()['stamp-jump'] == 2 + RESYNC_SAMPLES, 5.0), drops()
        feed.good(200)
        assert h.spin_until(lambda: node.input.segments == 2
                            and node.input.accepted == 1900, 5.0), node.input.accepted
        t_before = node.sim.time
        feed.good(400)
        assert h.spin_until(lambda: node.sim.time > t_before + 0.09, 5.0)
        assert node.input.state == 'live'

        status = h.wait_status(lambda s: int(values(s)['input_accepted']) == 2300, 5.0)
        v = values(status)
        assert (v['input_dropped_non_finite'], v['input_dropped_out_of_range'],
                v['input_dropped_duplicate'], v['input_dropped_out_of_order'],
                v['input_dropped_stamp_jump'], v['input_dropped_malformed'],
                v['internal_errors']) == ('3', '2', '1', '1', str(2 + RESYNC_SAMPLES), '1', '0')
        assert not node.diverged and status.level != ERROR
        assert np.isfinite(node.state).all()
        forces = [m.wrench.force.z for m in h.clamp]
        assert forces and np.isfinite(forces).all()
        stamps = [stamp_ns(m.header.stamp) for m in h.clamp]
        assert np.all(np.diff(stamps) > 0)
    finally:
        h.close()
    err = capfd.readouterr().err
    # Throttled: 17 drops within a few seconds give one warning line with all counts.
    assert err.count('base_accel sample (stamp') == 1, err
    assert 'dropped non-finite base_accel sample' in err
    assert 'base_accel stamps jumped' in err


def test_a_bug_in_the_input_path_surfaces(ros_context, capfd):
    """A bug while taking base_accel is logged once with its traceback and counted
    (``internal_errors``, level ERROR); the node keeps running and following the input."""
    h = _topic_harness(ros_context)
    try:
        node = h.node
        feed = Feed(h.probe)
        feed.good(200)
        assert h.spin_until(lambda: node.input.accepted == 200, 5.0)
        original = node.input.push
        calls = []

        def broken(*args):
            calls.append(args)
            if len(calls) <= 3:
                raise ZeroDivisionError('planted bug')
            return original(*args)
        node.input.push = broken
        feed.good(200)
        assert h.spin_until(lambda: node.input.accepted == 397, 5.0), \
            node.input.accepted
        status = h.wait_status(lambda s: values(s)['internal_errors'] == '3', 5.0)
        assert status is not None and status.level == ERROR, status
        assert 'internal errors' in status.message
        assert sum(node.input.drops.values()) == 0
    finally:
        h.close()
    err = capfd.readouterr().err
    assert err.count('internal error in base_accel intake') == 1, err
    assert 'Traceback' in err and 'ZeroDivisionError: planted bug' in err, err


def test_divergence_by_input_recovers(ros_context):
    from std_srvs.srv import Trigger
    h = _topic_harness(ros_context)
    try:
        node = h.node
        feed = Feed(h.probe)
        reset = h.probe.create_client(Trigger, '/bolt_sim/reset')
        assert h.spin_until(lambda: h.probe.count_subscribers('/base_accel') == 1, 5.0)
        feed.good(400)
        assert h.spin_until(lambda: len(h.clamp) > 5, 5.0)
        # Within the input limit, yet far beyond what the joint survives: 0.9 MAX_ACCEL.
        feed.amplitude = 0.9 * MAX_ACCEL
        feed.good(400)
        status = h.wait_status(lambda s: s.level == ERROR, 5.0)
        assert status is not None and 'diverged' in status.message and node.diverged
        h.spin_for(0.1)
        n = len(h.clamp)
        feed.good(400)                               # ignored while diverged, counted
        h.spin_for(0.3)
        assert len(h.clamp) == n
        assert int(values(h.last_status())['input_discarded']) > 0
        assert np.isfinite(node.state).all()
        assert all(abs(m.wrench.force.z) < 1e4 for m in h.clamp)

        # ~/reset with sane input again: running, finite, not ERROR.
        feed.amplitude = 750.0
        assert h.call(reset, Trigger.Request()).success and not node.diverged
        feed.good(800)
        assert h.spin_until(lambda: len(h.clamp) > n + 20, 5.0)
        assert all(abs(m.wrench.force.z - 20.0) < 15.0 for m in h.clamp[n:])
        assert h.wait_status(lambda s: s.level != ERROR, 5.0) is not None
    finally:
        h.close()


# ---------------------------------------------------------------------- parameters

def _value_strategy(spec):
    wrong = [st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**9, 10**9),
             st.booleans(), st.text(alphabet='ab_ 0Z', max_size=4)]
    if isinstance(spec.default, bool):
        right = [st.booleans()]
    elif isinstance(spec.default, str):
        right = ([st.sampled_from(spec.choices)] if spec.choices
                 else [st.text(alphabet='abc_/09', max_size=8)])
    else:
        lo = spec.low
        hi = spec.high
        right = [st.floats(lo, hi), st.sampled_from([lo, hi, spec.default])]
        if lo > 0:
            right.append(st.floats(math.log10(lo), math.log10(hi)).map(lambda e: 10.0 ** e))
    return st.one_of(*(right * 2 + wrong))


#: The allowed ranges, written out here from docs/node.md (not read from the code):
#: name -> (low, high, low excluded).
FLOAT_RANGES = {
    'preload': (0.1, 1000.0, False), 'accel_amplitude': (0.0, 20000.0, False),
    'frequency': (1.0, 10000.0, False), 'v_min': (1e-12, 0.1, False),
    'm_b': (0.0, 100.0, True), 'm_c': (0.0, 100.0, True),
    'k_h': (0.0, 1e11, True), 'k_i': (0.0, 1e11, True), 'k_t': (0.0, 1e11, True),
    'c_h': (0.0, 1e11, False), 'c_i': (0.0, 1e11, False), 'c_t': (0.0, 1e11, False),
    'mu_h': (0.0, 2.0, False), 'mu_t': (0.0, 2.0, False), 'mu_hs': (0.0, 2.0, False),
    'mu_ts': (0.0, 2.0, False), 'r_p': (0.0, 1.0, True), 'beta': (0.0, 0.5, True),
    'd_o': (0.0, 0.01, False), 'g': (0.0, 100.0, False), 'dt': (1e-9, 1e-4, False),
    'real_time_factor': (0.0, 1000.0, False), 'publish_rate': (1.0, 1e5, False),
    'diagnostics_rate': (0.1, 100.0, False), 'clock_rate': (1.0, 1e4, False),
    'input_timeout': (0.001, 3600.0, False), 'input_highpass': (0.01, 1000.0, False),
    'status_period': (0.0, 3600.0, False), 'release_period': (0.0005, 0.01, False),
}
CHOICES = {'deflection_model': ('paper', 'frozen'),
           'thread_slip_coefficient': ('mu_t', 'mu_ts'),
           'initial_motion': ('rest', 'base'), 'excitation': ('sine', 'topic'),
           'input_axis': ('x', 'y', 'z'), 'input_type': ('accel_stamped', 'imu')}
BOOLS = {'lower_flank_friction', 'publish_clock'}
TEXT = {'frame_id'}
READ_ONLY = {'input_type'}


def _stable_dt_bound(v):
    """The step bound of docs/model.md, computed here from the pre-loaded deflections
    (eqs 7-9: delta_i = P / k_i, k_h delta_h = P - m_c g, k_t delta_t = (k_h delta_h - m_b g)
    cos beta): 1.6 / (omega + c delta / m), the larger of bolt and component."""
    d_i = v['preload'] / v['k_i']
    d_h = (v['preload'] - v['m_c'] * v['g']) / v['k_h']
    d_t = (v['k_h'] * d_h - v['m_b'] * v['g']) / v['k_t'] * math.cos(v['beta'])
    bolt = math.sqrt((v['k_t'] + v['k_h']) / v['m_b']) + (
        v['c_t'] * abs(d_t) + v['c_h'] * abs(d_h)) / v['m_b']
    comp = math.sqrt((v['k_h'] + v['k_i']) / v['m_c']) + (
        v['c_h'] * abs(d_h) + v['c_i'] * abs(d_i)) / v['m_c']
    return 1.6 / max(bolt, comp)


def _expected(current, change):
    """Whether the node should accept ``change``, from the ranges and limits above."""
    v = dict(current)
    for name, value in change.items():
        if name in READ_ONLY:
            return False
        if name in FLOAT_RANGES:
            if isinstance(value, str) and value.isdigit():
                value = float(value)            # plain-number text is a number
            if type(value) is int:
                value = float(value)
            if type(value) is not float or not math.isfinite(value):
                return False
            low, high, low_open = FLOAT_RANGES[name]
            if value > high or value < low or (low_open and value == low):
                return False
        elif name in CHOICES:
            if value not in CHOICES[name] or type(value) is not str:
                return False
        elif name in BOOLS:
            if type(value) is not bool:
                return False
        elif name in TEXT:
            if type(value) is not str:
                return False
        v[name] = value
    # Physical limits: a compressed joint under its own weight, a stable step, and at
    # least 20 steps per excitation period.
    if v['preload'] <= (v['m_b'] + v['m_c']) * v['g']:
        return False
    if v['dt'] > 1.0 / (20.0 * v['frequency']):
        return False
    return v['dt'] <= _stable_dt_bound(v)


def test_expected_oracle_hand_picked_cases():
    """The oracle of the fuzzing test on cases with known answers."""
    d = {n: PARAMETERS[n].default for n in FLOAT_RANGES}
    d.update({n: c[0] for n, c in CHOICES.items()})
    d.update({'lower_flank_friction': True, 'publish_clock': True, 'frame_id': 'bolt',
              'initial_motion': 'rest', 'input_axis': 'z'})
    assert _expected(d, {'preload': 40.0})
    assert _expected(d, {'preload': 40})                      # integer for a float
    assert not _expected(d, {'preload': 0.5})                 # below (m_b + m_c) g = 0.575 N
    assert _expected(d, {'preload': 0.6})
    assert not _expected(d, {'dt': 5e-5})                     # stability bound 1.97e-5 s
    assert _expected(d, {'dt': 1.9e-5})
    assert not _expected(d, {'dt': 1.9e-5, 'frequency': 3000.0})  # period / 20 = 1.67e-5 s
    assert not _expected(d, {'m_b': 0.0}) and not _expected(d, {'beta': 0.0})
    assert _expected(d, {'c_t': 0.0}) and not _expected(d, {'c_t': -1.0})
    assert not _expected(d, {'preload': math.nan}) and not _expected(d, {'preload': True})
    assert not _expected(d, {'input_type': 'imu'})            # read-only
    assert not _expected(d, {'excitation': 'noise'}) and _expected(d, {'excitation': 'topic'})
    assert _expected(d, {'real_time_factor': '0'}) and not _expected(d, {'real_time_factor': 'a'})


def test_parameter_fuzzing_through_set_parameters(ros_context):
    """Random names and values, 1-3 at once: rejected with a reason and nothing changed,
    or accepted, stable (dt within max_stable_dt) and finite; defaults restored after. The
    excitation rows (the shaker's modes) have their own checks (test_sim_excitation.py,
    test_core_excitation.py); the oracle here knows the model, run and node rows."""
    h = Harness(ros_context, {'publish_rate': 100.0, 'publish_clock': False,
                              'status_period': 0.0}, subscribe=False)
    names = [s.name for s in NODE_SPECS if s.group != 'excitation']
    outcomes = {'accepted': 0, 'rejected': 0}

    @settings(max_examples=100, deadline=None, derandomize=True,
              suppress_health_check=list(HealthCheck))
    @given(st.data())
    def check(data):
        node = h.node
        chosen = data.draw(st.lists(st.sampled_from(names), min_size=1, max_size=3,
                                    unique=True))
        change = {n: data.draw(_value_strategy(PARAMETERS[n]), label=n) for n in chosen}
        expect = _expected(node.settings.as_dict(), change)
        before = node.settings.as_dict()
        sim_params, sim_dt = node.sim.params, node.sim.dt
        result = h.set_params(**change)
        assert result.successful == expect, (change, result.reason)
        if not result.successful:
            outcomes['rejected'] += 1
            assert result.reason
            assert node.settings.as_dict() == before
            assert node.sim.params is sim_params and node.sim.dt == sim_dt
            for n in change:
                assert node.get_parameter(n).value == before[n]
        else:
            outcomes['accepted'] += 1
            assert node.sim.dt <= node.sim.params.max_stable_dt()
            for n, v in change.items():
                meant = float(v) if n in FLOAT_RANGES and not isinstance(v, float) else v
                got = getattr(node.settings, n)
                assert got == meant and type(got) is type(meant)
        h.spin_for(0.03)
        assert np.isfinite(node.state).all()
        if result.successful:
            restore = {n: before[n] for n in change}
            back = h.set_params(**restore)
            assert back.successful, (restore, back.reason)
            if node.diverged:
                assert h.call(h.probe.create_client(Trigger, '/bolt_sim/reset'),
                              Trigger.Request()).success
    try:
        assert h.spin_until(lambda: h.node.sim.time > 0.01, 8.0)
        check()
        print(f'parameter fuzzing: {outcomes}')
        assert outcomes['accepted'] >= 5 and outcomes['rejected'] >= 5, outcomes
        assert not h.node.diverged
    finally:
        h.close()


# ---------------------------------------------------------------------- concurrency

def test_reset_and_parameters_during_ticks_multithreaded(ros_context):
    """The node under a MultiThreadedExecutor, hammered from a client node (services,
    parameter service) and directly from a thread (set_parameters, reset) while streaming."""
    import rclpy
    from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from std_srvs.srv import Trigger
    from geometry_msgs.msg import WrenchStamped
    from rcl_interfaces.srv import SetParametersAtomically

    from bolt_vib_ros.sim.node import BoltSimNode
    node = BoltSimNode('bolt_sim', context=ros_context, parameter_overrides=[
        Parameter('publish_rate', value=1000.0), Parameter('diagnostics_rate', value=20.0)])
    probe = rclpy.create_node('probe', context=ros_context)
    got = []
    probe.create_subscription(WrenchStamped, 'clamp_force', got.append, PROBE_QOS)
    reset = probe.create_client(Trigger, '/bolt_sim/reset')
    setp = probe.create_client(SetParametersAtomically, '/bolt_sim/set_parameters_atomically')
    node_exec = MultiThreadedExecutor(num_threads=4, context=ros_context)
    node_exec.add_node(node)
    probe_exec = SingleThreadedExecutor(context=ros_context)
    probe_exec.add_node(probe)
    stop = threading.Event()
    errors = []

    def spin(executor):
        try:
            while not stop.is_set():
                executor.spin_once(timeout_sec=0.05)
        except Exception as exc:          # pragma: no cover - the failure being tested
            errors.append(exc)
    threads = [threading.Thread(target=spin, args=(e,)) for e in (node_exec, probe_exec)]
    for t in threads:
        t.start()
    calls = {'direct_set': 0, 'direct_reset': 0, 'service_reset': 0, 'service_set': 0}
    try:
        deadline = time.monotonic() + 10.0
        while len(got) < 20 and time.monotonic() < deadline:
            time.sleep(0.02)
        assert len(got) >= 20
        assert reset.wait_for_service(timeout_sec=5.0) and setp.wait_for_service(5.0)
        changes = [{'preload': 30.0, 'dt': 2.0e-6}, {'accel_amplitude': 500.0},
                   {'preload': 20.0, 'dt': 1.0e-6, 'publish_rate': 500.0},
                   {'accel_amplitude': 750.0, 'publish_rate': 1000.0}]

        def direct():
            i = 0
            while not stop.is_set():
                change = changes[i % len(changes)]
                res = node.set_parameters_atomically(
                    [Parameter(k, value=v) for k, v in change.items()])
                if not res.successful:
                    errors.append(res.reason)
                calls['direct_set'] += 1
                if i % 3 == 0:
                    node.reset()
                    calls['direct_reset'] += 1
                i += 1
                time.sleep(0.002)
        hammer = threading.Thread(target=direct)
        hammer.start()
        end = time.monotonic() + 3.0
        i = 0
        while time.monotonic() < end:
            fut = reset.call_async(Trigger.Request())
            req = SetParametersAtomically.Request()
            req.parameters = [Parameter(k, value=v).to_parameter_msg()
                              for k, v in changes[(i + 1) % len(changes)].items()]
            fut2 = setp.call_async(req)
            t_wait = time.monotonic() + 5.0
            while not (fut.done() and fut2.done()) and time.monotonic() < t_wait:
                time.sleep(0.002)
            assert fut.done() and fut.result().success
            assert fut2.done() and fut2.result().result.successful, fut2.result().result.reason
            calls['service_reset'] += 1
            calls['service_set'] += 1
            i += 1
        stop.set()
        hammer.join(timeout=5.0)
    finally:
        stop.set()
        for t in threads:
            t.join(timeout=5.0)
        node_exec.shutdown()
        probe_exec.shutdown()
        node.destroy_node()
        probe.destroy_node()
    print(f'hammering for 3 s: {calls}, {len(got)} clamp_force samples')
    assert not errors, errors
    # Quiet: about 300 direct sets in 3 s; under a load of 4 on 2 cores 96 (the hammer's
    # thread starved too). Enough for the point: calls landed all through the streaming.
    assert calls['service_reset'] > 20 and calls['direct_set'] > 50, calls
    assert np.isfinite(node.state).all() and not node.diverged
    stamps = [stamp_ns(m.header.stamp) for m in got]
    forces = np.array([m.wrench.force.z for m in got])
    # It kept streaming through the hammering: 736-921 samples in quiet runs, 313-494 with
    # load 6 on 2 cores (about 1,300 resets in 3 s; each restarts the run); a node that
    # stopped publishing after the first resets would give the 20 of the start.
    assert len(stamps) > 200
    assert np.all(np.diff(stamps) > 0)                 # strictly increasing, never repeated
    assert np.isfinite(forces).all() and np.all(np.abs(forces) < 1e3)


# ---------------------------------------------------------------------- signals


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_signal_while_streaming_topic_input(ros_context, tmp_path, sig):
    """Streaming 1 kHz out and 4 kHz in; the signal lands in the middle of the work."""
    from rclpy.executors import SingleThreadedExecutor
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from conftest import spin_until
    probe = rclpy.create_node('probe', context=ros_context)
    got = []
    probe.create_subscription(WrenchStamped, 'clamp_force', got.append, PROBE_QOS)
    feed = Feed(probe)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(probe)

    def pump():
        due = int((probe.get_clock().now().nanoseconds - feed.t0) * 1e-9 * Feed.RATE)
        feed.good(max(0, due - feed.k))
    probe.create_timer(0.005, pump)
    err = tmp_path / 'stderr.txt'
    try:
        for delay in (0.3, 0.77):
            got.clear()
            with open(err, 'w') as fh:
                proc = subprocess.Popen(
                    [sys.executable, '-m', 'bolt_vib_ros.sim.node', '--ros-args', '-p',
                     'excitation:=topic', '-p', 'publish_rate:=1000.0', '-p',
                     'diagnostics_rate:=10.0'],
                    cwd=REPO, env=_env(), stdout=subprocess.DEVNULL, stderr=fh)
            try:
                # Count only this process's samples: the previous one's may still be queued
                # at the probe, and a signal before the handlers are installed kills the node.
                assert spin_until(executor, lambda: 'bolt_sim started' in err.read_text()
                                  or proc.poll() is not None, 60.0), err.read_text()
                got.clear()
                assert spin_until(executor, lambda: len(got) >= 200 or proc.poll() is not None,
                                  60.0), err.read_text()
                spin_until(executor, lambda: False, delay)
                proc.send_signal(sig)
                t0 = time.monotonic()
                code = proc.wait(timeout=2.0)
                took = time.monotonic() - t0
            finally:
                if proc.poll() is None:
                    proc.kill()
                    proc.wait()
            text = err.read_text()
            print(f'{sig!r} after {delay} s of streaming: exit {code} in {took:.2f} s')
            assert code == 0, text
            assert 'Traceback' not in text, text
            assert took < 2.0
    finally:
        executor.shutdown()
        probe.destroy_node()


@pytest.mark.parametrize('override', ['preload:=-1.0', 'dt:=5.0e-5', 'excitation:=noise',
                                      'preload:=.nan'])
def test_invalid_parameters_at_start_exit_2(tmp_path, override):
    proc = subprocess.run([sys.executable, '-m', 'bolt_vib_ros.sim.node', '--ros-args', '-p',
                           override], cwd=REPO, env=_env(), capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 2, proc.stderr
    assert 'invalid parameters' in proc.stderr and 'Traceback' not in proc.stderr, proc.stderr


# ---------------------------------------------------------------------- load (slow)

@pytest.mark.slow
def test_soak_quick():
    """10 s of 10 kHz input and 1 kHz output, measured from another process.

    Only what does not depend on the machine's load is asserted (no sample lost
    or duplicated, clean exit); the real-time factor is a benchmark figure of
    ``make soak``, not a test.
    """
    proc = subprocess.run([sys.executable, '-m', 'bolt_vib_ros.bench', 'soak', '--quick'],
                          cwd=REPO, env=_env(), capture_output=True, text=True, timeout=120)
    out = proc.stdout + proc.stderr
    assert 'PASS  no lost/duplicated samples' in out, out
    assert 'PASS  node exit on SIGINT' in out, out


def test_input_backlog_is_bounded(ros_context):
    """Input faster than the simulation (rtf 0.2 against 1x input) never buffers unboundedly."""
    from bolt_vib_ros.sim.input import MAX_INPUT_BACKLOG
    h = _topic_harness(ros_context, real_time_factor=0.2)
    try:
        node = h.node
        feed = Feed(h.probe)
        assert h.spin_until(lambda: h.probe.count_subscribers('/base_accel') == 1, 5.0)
        most = 0.0
        start = time.monotonic()
        sent = 0
        while time.monotonic() - start < 3.0:
            # Keep the feed at about 1x real time: 40 samples every 10 ms.
            due = int((time.monotonic() - start) * Feed.RATE)
            if due > sent:
                feed.good(due - sent)
                sent = due
            h.executor.spin_once(timeout_sec=0.005)
            most = max(most, node.input.buffered / Feed.RATE)
        assert node.input.backlog_resets >= 1
        assert most <= MAX_INPUT_BACKLOG + 0.1
        status = h.wait_status(lambda s: 'input_backlog_resets' in values(s), 3.0)
        assert status is not None and int(values(status)['input_backlog_resets']) >= 1
        assert all(math.isfinite(v) for v in node.state)
    finally:
        h.close()
