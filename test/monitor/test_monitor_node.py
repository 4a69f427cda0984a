"""bolt_monitor as a node: bad input, parameters, ~/reset, the wire format, the process.

A hand-made publisher feeds WrenchStamped samples with known stamps and values; the expected
counts and means are the ones the test sends.
"""

import math
import signal
import subprocess
import sys
import time

from hypothesis import given, settings, strategies as st
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message

from conftest import REPO, spin_until, subprocess_env as _env

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from rcl_interfaces.srv import DescribeParameters
from std_srvs.srv import Trigger

from bolt_vib_ros.monitor.node import BoltMonitorNode, parse_wrench
from bolt_vib_ros.monitor.interface import MONITOR_PARAMETER_TABLE

BASE_S = 1_700_000_000
RELIABLE = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)


def wrench(t, z, x=0.0, frame='washer'):
    msg = WrenchStamped()
    ns = BASE_S * 1_000_000_000 + int(round(t * 1e9)) if t is not None else 0
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)
    msg.header.frame_id = frame
    msg.wrench.force.z = z
    msg.wrench.force.x = x
    return msg


class Rig:
    """A monitor, a publisher of hand-made samples and a listener in one executor."""

    def __init__(self, ctx, **params):
        self.monitor = BoltMonitorNode(context=ctx, parameter_overrides=[
            Parameter(k, value=v) for k, v in params.items()])
        self.node = rclpy.create_node('feeder', context=ctx)
        topic = params.get('topic', 'clamp_force')
        self.pub = self.node.create_publisher(WrenchStamped, topic, RELIABLE)
        self.diag, self.summary = [], []
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self.diag.append,
                                      RELIABLE)
        self.node.create_subscription(Vector3Stamped, '/bolt_monitor/summary',
                                      self.summary.append, RELIABLE)
        self.executor = SingleThreadedExecutor(context=ctx)
        self.executor.add_node(self.monitor)
        self.executor.add_node(self.node)
        assert self.spin_until(lambda: self.pub.get_subscription_count() > 0, 10.0)

    def spin_until(self, predicate, timeout=10.0):
        return spin_until(self.executor, predicate, timeout)

    def send(self, msgs):
        for m in msgs:
            self.pub.publish(m)

    def status(self):
        """Newest monitor status (DiagnosticStatus, {key: value}) or (None, {})."""
        for msg in reversed(self.diag):
            for s in msg.status:
                if s.name.startswith('/bolt_monitor: '):
                    return s, {v.key: v.value for v in s.values}
        return None, {}

    def wait_for(self, predicate, timeout=10.0):
        def check():
            s, v = self.status()
            return s is not None and predicate(s, v)
        return self.spin_until(check, timeout)

    def call(self, srv_type, name, request, timeout=10.0):
        client = self.node.create_client(srv_type, name)
        assert client.wait_for_service(timeout_sec=timeout)
        future = client.call_async(request)
        assert self.spin_until(future.done, timeout)
        self.node.destroy_client(client)
        return future.result()

    def close(self):
        self.executor.remove_node(self.monitor)
        self.executor.remove_node(self.node)
        self.monitor.destroy_node()
        self.node.destroy_node()
        self.executor.shutdown()


def good(t0, t1, value, rate=100.0):
    return [wrench(t0 + i / rate, value) for i in range(int(round((t1 - t0) * rate)))]


def test_bad_samples_counted_no_crash(ros_context):
    rig = Rig(ros_context, window=1.0, settle_time=0.0, diagnostics_rate=20.0, horizon=0.0)
    try:
        rig.send(good(0.0, 1.0, 20.0))
        bad = [wrench(1.10, math.nan), wrench(1.11, math.inf), wrench(1.12, -math.inf),
               wrench(0.50, 20.0),                    # backwards
               wrench(0.99, 20.0),                    # duplicate of the newest stamp
               wrench(None, 20.0),                    # stamp never set
               wrench(1.20, 0.0, x=20.0)]             # force in the wrong field
        rig.send(bad)
        # The bad samples arrive while the window [0, 1) is open: its verdict reports them.
        # Then 70 good samples at 12 N in [1.3, 2.0) and one at 2.0 s that closes [1, 2):
        # a mean of 12 N, -40 % (ERROR), and a stamp gap of 0.31 s (> max_gap 0.1 s).
        rig.send(good(1.3, 2.0, 12.0) + [wrench(2.0, 20.0)])
        assert rig.wait_for(lambda s, v: v.get('window_start_s') == '1'), rig.status()
        s, v = rig.status()
        print(f'\n  {s.message}\n  ' + ', '.join(f'{k} {v[k]}' for k in v if 'rejected' in k))
        assert v['rejected_non_finite'] == '3'
        assert v['rejected_backwards'] == '1'
        assert v['rejected_duplicate'] == '1'
        assert v['rejected_unstamped'] == '1'
        assert v['rejected_wrong_field'] == '1'
        assert v['samples_accepted'] == str(100 + 70 + 1)
        assert float(v['mean_clamp_force_N']) == 12.0 and v['window_samples'] == '70'
        assert s.level == DiagnosticStatus.ERROR and 'loosened' in s.message
        assert 'gaps over 0.1 s (largest 0.310 s)' in s.message
        first = [st for m in rig.diag for st in m.status if st.name.startswith('/bolt_monitor: ')
                 and '7 bad samples' in st.message]
        assert first and first[0].level == DiagnosticStatus.WARN
        # Still alive: a clean window afterwards.
        rig.send(good(2.01, 3.0, 20.0) + [wrench(3.0, 20.0)])
        assert rig.wait_for(lambda s, v: v.get('window_start_s') == '2')
        assert rig.status()[0].level == DiagnosticStatus.OK, rig.status()[0].message
    finally:
        rig.close()


def test_summary_is_stamped_with_the_input(ros_context):
    rig = Rig(ros_context, window=0.5, reference=20.0)
    try:
        rig.send(good(0.0, 2.0, 19.0) + [wrench(2.0, 19.0)])
        assert rig.spin_until(lambda: len(rig.summary) >= 4)
        s = rig.summary[3]
        # Window [1.5, 2): last sample at 1.99 s; mean 19 N, change -5 %, flat trend.
        assert (s.header.stamp.sec, s.header.stamp.nanosec) == (BASE_S + 1, 990_000_000)
        assert s.header.frame_id == 'washer'
        assert (s.vector.x, s.vector.z) == (19.0, pytest.approx(-5.0))
        assert s.vector.y == pytest.approx(0.0, abs=1e-9)
    finally:
        rig.close()


def test_reset_forgets_reference(ros_context):
    rig = Rig(ros_context, window=0.5, settle_time=0.0, diagnostics_rate=20.0)
    try:
        rig.send(good(0.0, 1.0, 20.0) + [wrench(1.0, 20.0)])
        assert rig.wait_for(lambda s, v: v.get('reference_N') == '20')
        res = rig.call(Trigger, '/bolt_monitor/reset', Trigger.Request())
        assert res.success and 'forgotten' in res.message
        # A joint now at 10 N: after the reset it is the new reference, so OK, not ERROR.
        rig.send(good(5.0, 6.0, 10.0) + [wrench(6.0, 10.0)])
        assert rig.wait_for(lambda s, v: v.get('reference_N') == '10')
        assert rig.status()[0].level == DiagnosticStatus.OK
    finally:
        rig.close()


def test_parameters_declared_and_validated(ros_context):
    rig = Rig(ros_context)
    mon = rig.monitor
    try:
        req = DescribeParameters.Request(names=[s.name for s in MONITOR_PARAMETER_TABLE])
        res = rig.call(DescribeParameters, '/bolt_monitor/describe_parameters', req)
        by_name = {d.name: d for d in res.descriptors}
        assert set(by_name) == {s.name for s in MONITOR_PARAMETER_TABLE}
        assert '[s]' in by_name['window'].description
        assert by_name['window'].floating_point_range[0].from_value == 0.001
        assert "'force.z'" in by_name['component'].additional_constraints
        before = mon.settings
        for name, value, reason in [
                ('warn_loss_pct', 40.0, 'must be below error_loss_pct'),
                ('hysteresis', 10.0, 'must be below warn_loss_pct'),
                ('component', 'force.w', 'component must be one of'),
                ('window', -1.0, 'window'),
                ('trend_windows', 2, 'outside the allowed range')]:
            result = mon.set_parameters([Parameter(name, value=value)])[0]
            assert not result.successful and reason in result.reason, (name, result.reason)
        assert mon.settings == before
        # Integers are taken for floating-point parameters; a good change is applied.
        assert mon.set_parameters([Parameter('error_loss_pct', value=40)])[0].successful
        assert mon.settings.error_loss_pct == 40.0
        # A new topic resubscribes and renames the status.
        assert mon.set_parameters([Parameter('topic', value='other_bolt')])[0].successful
        assert mon.watched_topic == '/other_bolt'
        assert mon.diagnostics_status()[1].name == '/bolt_monitor: /other_bolt'
        assert mon.diagnostics_status()[1].hardware_id == '/other_bolt'
    finally:
        rig.close()


def test_other_component_and_topic(ros_context):
    rig = Rig(ros_context, topic='washer', component='force.x', window=0.5,
              diagnostics_rate=20.0)
    try:
        rig.send([wrench(i / 100, 0.0, x=30.0) for i in range(101)])
        assert rig.wait_for(lambda s, v: v.get('window_samples') == '50')
        s, v = rig.status()
        assert s.hardware_id == '/washer' and float(v['mean_clamp_force_N']) == 30.0
    finally:
        rig.close()


# A ROS string is UTF-8 without NUL: no NUL and no lone surrogate (category Cs, which rclpy
# cannot serialize: a draw of '\ud800' failed a suite run).
@settings(max_examples=40, deadline=None)
@given(frame=st.text(st.characters(min_codepoint=1, exclude_categories=('Cs',)), max_size=20),
       z=st.floats(allow_nan=False),
       sec=st.integers(0, 2**31 - 1),
       nanosec=st.integers(0, 999_999_999))
def test_parse_wrench_matches_rclpy(frame, z, sec, nanosec):
    msg = WrenchStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    msg.header.frame_id = frame
    msg.wrench.force.z = z
    msg.wrench.torque.y = -1.5
    stamp, got_frame, values = parse_wrench(serialize_message(msg))
    assert stamp == sec * 1_000_000_000 + nanosec
    assert got_frame == frame
    assert values == (0.0, 0.0, z, 0.0, -1.5, 0.0)


def test_process_bad_parameters_exit_2():
    proc = subprocess.run(
        [sys.executable, '-m', 'bolt_vib_ros.monitor.node', '--ros-args', '-p',
         'warn_loss_pct:=50.0'], cwd=REPO, env=_env(), capture_output=True, text=True,
        timeout=60)
    assert proc.returncode == 2, proc.stderr
    assert 'warn_loss_pct (50 %) must be below error_loss_pct (30 %)' in proc.stderr
    assert 'Traceback' not in proc.stderr


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_process_exits_0_on_signal(tmp_path, sig):
    err = tmp_path / 'stderr.txt'
    with open(err, 'w') as fh:
        proc = subprocess.Popen([sys.executable, '-m', 'bolt_vib_ros.monitor.node', '--ros-args',
                                 '-p', 'window:=1'], cwd=REPO, env=_env(),
                                stdout=subprocess.DEVNULL, stderr=fh)
    try:
        deadline = time.monotonic() + 60
        while 'bolt_monitor started' not in err.read_text() and time.monotonic() < deadline:
            assert proc.poll() is None, err.read_text()
            time.sleep(0.05)
        time.sleep(0.3)
        proc.send_signal(sig)
        if sig == signal.SIGINT:
            time.sleep(0.05)
            proc.send_signal(sig)                  # a repeated Ctrl-C
        code = proc.wait(timeout=5)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    text = err.read_text()
    assert code == 0, text
    assert 'Traceback' not in text, text


def test_process_help_prints_usage_and_starts_nothing():
    proc = subprocess.run([sys.executable, '-m', 'bolt_vib_ros.monitor.node', '--help'], cwd=REPO,
                          env=_env(), capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert 'bolt_monitor started' not in proc.stderr
    for spec in MONITOR_PARAMETER_TABLE:
        assert f'  {spec.name} = {spec.default!r}: ' in proc.stdout, spec.name
    for word in ('/diagnostics', '~/summary', '~/reset', 'docs/monitor.md'):
        assert word in proc.stdout, word


def test_numbers_as_text_are_taken_for_float_parameters(ros_context):
    rig = Rig(ros_context, window='0.25')
    mon = rig.monitor
    try:
        assert mon.settings.window == 0.25
        assert mon.set_parameters([Parameter('horizon', value='1e2')])[0].successful
        assert mon.settings.horizon == 100.0
        result = mon.set_parameters([Parameter('horizon', value='soon')])[0]
        assert not result.successful and 'type' in result.reason     # rclpy's type check
        assert mon.settings.horizon == 100.0
    finally:
        rig.close()
