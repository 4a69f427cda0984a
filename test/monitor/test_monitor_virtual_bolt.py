"""Worked example: test your own node against the virtual bolt, in one rclpy executor.

The loosening monitor (``bolt_monitor``) and the virtual bolt (``BoltSimNode`` at
``real_time_factor`` 0, as fast as the machine allows) share one executor with a probe
node that listens the way a user would (sensor-data QoS). No rosbag, no second process::

    sim = BoltSimNode('bolt_sim', context=ctx, parameter_overrides=[
        Parameter('preload', value=20.0), Parameter('accel_amplitude', value=100.0),
        Parameter('real_time_factor', value=0.0)])
    monitor = BoltMonitorNode(context=ctx, parameter_overrides=[...])
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(sim); executor.add_node(monitor); executor.add_node(probe)
    spin_until(executor, lambda: <what you wait for>, timeout)

The expected values come from the model's own stream (the clamp force the probe
records) or from the paper (Table 1), never from the monitor.
"""

import bisect
import math
import time

import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

from conftest import spin_until

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Vector3Stamped, WrenchStamped

#: How a user's dashboard listens: best effort, deep enough for bursts at rtf 0.
SENSOR_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5000,
                        reliability=ReliabilityPolicy.BEST_EFFORT)
STATUS_NAME = '/bolt_monitor: /clamp_force'
LEVELS = {DiagnosticStatus.OK: 'OK', DiagnosticStatus.WARN: 'WARN',
          DiagnosticStatus.ERROR: 'ERROR', DiagnosticStatus.STALE: 'STALE'}


def stamp_s(stamp):
    return stamp.sec + stamp.nanosec * 1e-9


class VirtualBoltBench:
    """BoltSimNode, BoltMonitorNode and a probe in one SingleThreadedExecutor.

    :param ctx: the test's rclpy Context.
    :param sim: ``{name: value}`` overrides of the sim node (real_time_factor 0 added).
    :param monitor: ``{name: value}`` overrides of the monitor.
    :param record: whether the probe records the raw clamp_force stream.
    """

    def __init__(self, ctx, sim, monitor, record=False):
        from bolt_vib_ros.monitor.node import BoltMonitorNode
        from bolt_vib_ros.sim.node import BoltSimNode
        sim = {'real_time_factor': 0.0, **sim}
        self.sim = BoltSimNode('bolt_sim', context=ctx, parameter_overrides=[
            Parameter(k, value=v) for k, v in sim.items()])
        self.monitor = BoltMonitorNode(context=ctx, parameter_overrides=[
            Parameter(k, value=v) for k, v in monitor.items()])
        self.probe = rclpy.create_node('probe', context=ctx)
        self.status = []          # (header stamp s, DiagnosticStatus) of the monitor
        self.summary = []
        self.raw = []
        self.probe.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag,
                                       SENSOR_QOS)
        self.probe.create_subscription(Vector3Stamped, '/bolt_monitor/summary',
                                       self.summary.append, SENSOR_QOS)
        if record:
            self.probe.create_subscription(WrenchStamped, 'clamp_force', self.raw.append,
                                           SENSOR_QOS, raw=True)
        self.executor = SingleThreadedExecutor(context=ctx)
        self.nodes = [self.sim, self.monitor, self.probe]
        for node in self.nodes:
            self.executor.add_node(node)
        #: Stamp (s) of simulated time 0.
        self.t0 = self.sim.start_stamp_ns * 1e-9
        #: The test's own account of what the monitor saw: the monotonic time (s) at which
        #: it took each sample, and (monotonic s, DiagnosticStatus level) of each status it
        #: computed.
        self.intake, self.computed = [], []
        core, push = self.monitor.core, self.monitor.core.push
        status = self.monitor.diagnostics_status

        def taken(*args, **kwargs):
            self.intake.append(time.monotonic())
            return push(*args, **kwargs)

        def computed():
            now = time.monotonic()
            verdict, msg = status()
            self.computed.append((now, msg.level))      # the DiagnosticStatus that goes out
            return verdict, msg

        core.push = taken
        self.monitor.diagnostics_status = computed

    def _on_diag(self, msg):
        for st in msg.status:
            if st.name == STATUS_NAME:
                self.status.append((stamp_s(msg.header.stamp), st))

    def spin_until(self, predicate, timeout):
        return spin_until(self.executor, predicate, timeout)

    def sim_time(self):
        """Simulated time (s) of the newest monitor status."""
        return self.status[-1][0] - self.t0 if self.status else 0.0

    def first(self, level):
        """(simulated time s, status) of the first status at ``level``, or None."""
        for t, st in self.status:
            if st.level == level:
                return t - self.t0, st
        return None

    def levels(self):
        """The sequence of distinct consecutive levels, as names."""
        out = []
        for _, st in self.status:
            name = LEVELS[st.level]
            if not out or out[-1] != name:
                out.append(name)
        return out

    def stale_gaps(self, margin=0.1):
        """Check every status the monitor computed against the gaps in the samples it took
        (a loaded machine may pause the stream: then STALE is right): STALE only after more
        than ``stale_timeout`` without a sample, never after less (within ``margin`` s of
        wall time between the monitor's clock reads and the test's). Returns the gaps (s)
        behind the STALE statuses, for the report."""
        timeout = self.monitor.settings.stale_timeout
        gaps = []
        for now, level in self.computed:
            i = bisect.bisect_right(self.intake, now)
            gap = now - self.intake[i - 1] if i else math.inf
            if level == DiagnosticStatus.STALE:
                assert gap > timeout - margin, (f'STALE after {gap:.3f} s without a sample '
                                                f'(timeout {timeout:g} s)')
                gaps.append(gap)
            else:
                assert gap <= timeout + margin, (f'{LEVELS[level]} after {gap:.3f} s without '
                                                 f'a sample (timeout {timeout:g} s)')
        return gaps

    def last_raw_time(self):
        """Simulated time (s) of the newest recorded clamp_force sample (-inf if none)."""
        if not self.raw:
            return -math.inf
        return stamp_s(deserialize_message(self.raw[-1], WrenchStamped).header.stamp) - self.t0

    def clamp_series(self):
        """(t s of simulated time, F_c N) of the recorded stream, read back independently."""
        rows = [deserialize_message(data, WrenchStamped) for data in self.raw]
        t = np.array([stamp_s(m.header.stamp) for m in rows]) - self.t0
        f = np.array([m.wrench.force.z for m in rows])
        order = np.argsort(t)
        return t[order], f[order]

    def close(self):
        for node in self.nodes:
            self.executor.remove_node(node)
            node.destroy_node()
        self.executor.shutdown()

    def stop_sim(self):
        """Stop the virtual bolt (the monitor and the probe keep spinning)."""
        self.executor.remove_node(self.sim)
        self.sim.destroy_node()
        self.nodes.remove(self.sim)


def kv(status):
    return {v.key: v.value for v in status.values}


def crossing_time(t, f, threshold, bin_s=0.1):
    """First simulated time (s, bin centre) at which the 0.1 s bin mean of F_c < threshold."""
    bins = np.floor(t / bin_s).astype(int)
    for b in np.unique(bins):
        sel = bins == b
        if f[sel].mean() < threshold:
            return (b + 0.5) * bin_s
    return math.nan


def test_loosening_100_ms2_warns_then_errors_and_projects_the_crossing(ros_context):
    """20 N at 100 m/s^2 loosens (to 13 N in 24 s, towards about 9.5 N: README's levels).

    Default thresholds: WARN at -10 % or when the trend reaches the alarm threshold within
    60 s, ERROR at -30 % of the 20 N pre-load (14 N), about 21 s simulated. The projected
    crossing at the first WARN must lie within 25 % of the time that really remained until
    the recorded clamp force crossed 14 N.
    """
    bench = VirtualBoltBench(ros_context, {'preload': 20.0, 'accel_amplitude': 100.0},
                             {'reference': 20.0, 'diagnostics_rate': 5.0}, record=True)
    try:
        assert bench.spin_until(lambda: bench.first(DiagnosticStatus.ERROR) is not None,
                                300.0), f'no ERROR; levels {bench.levels()}'
        # The probe lags behind at rtf 0: slow the bolt down and let it catch up.
        bench.sim.set_parameters([Parameter('real_time_factor', value=1.0)])
        t_stop = bench.sim_time() + 0.3
        bench.spin_until(lambda: bench.last_raw_time() > t_stop, 60)
        check_loosening(bench, 30.0, tolerance=0.25)
    finally:
        bench.close()


def check_loosening(bench, loss_pct, tolerance):
    threshold = 20.0 * (1.0 - loss_pct / 100.0)
    levels = bench.levels()
    first_warn = bench.first(DiagnosticStatus.WARN)
    first_error = bench.first(DiagnosticStatus.ERROR)
    assert first_warn is not None and first_warn[0] < first_error[0], levels
    stale = bench.stale_gaps()
    t, f = bench.clamp_series()
    real = crossing_time(t, f, threshold)
    t_warn, st = first_warn
    tta = float(kv(st)['time_to_alarm_s'])
    projected = t_warn + tta
    remaining = real - t_warn
    print(f'\n  levels {levels}; first WARN at {t_warn:.2f} s simulated: "{st.message}"'
          f'\n  projected crossing of {threshold:g} N at {projected:.2f} s, recorded at '
          f'{real:.2f} s (error {projected - real:+.2f} s = '
          f'{100 * (projected - real) / remaining:+.1f} % of the {remaining:.2f} s left)'
          f'\n  first ERROR at {first_error[0]:.2f} s simulated: "{first_error[1].message}"'
          f'\n  STALE after the stream paused (load) for {stale} s')
    assert math.isfinite(real) and remaining > 0
    assert abs(projected - real) <= tolerance * remaining
    # ERROR is raised by the first window (0.5 s) whose mean is below the threshold: it
    # ends after the real crossing and at most about one window plus one bin later.
    assert real - 0.1 <= first_error[0] <= real + 1.1
    assert float(kv(first_error[1])['change_percent']) <= -loss_pct


def test_loosening_45n_750_ms2_never_errors(ros_context):
    """45 N at 750 m/s^2 settles at 42.135 N, -6.4 % (paper, Table 1): never ERROR.

    STALE only where the stream the monitor took really paused for longer than its timeout
    (a loaded machine can pause it: issue 19), never otherwise (:meth:`stale_gaps`)."""
    bench = VirtualBoltBench(ros_context, {'preload': 45.0},
                             {'reference': 45.0, 'diagnostics_rate': 5.0})
    try:
        assert bench.spin_until(lambda: bench.sim_time() > 5.0, 120.0), bench.levels()
        levels = bench.levels()
        last = kv(next(st for _, st in reversed(bench.status)
                       if st.level != DiagnosticStatus.STALE))
        stale = bench.stale_gaps()
        print(f'\n  levels {levels}; at {bench.sim_time():.2f} s: '
              f"{last['mean_clamp_force_N']} N, {last['change_percent']} %; "
              f'STALE after the stream paused for {stale} s')
        assert 'ERROR' not in levels
        assert float(last['change_percent']) == pytest.approx(-6.4, abs=0.5)
        assert float(last['mean_clamp_force_N']) == pytest.approx(42.135, abs=0.1)
    finally:
        bench.close()


def test_tightening_20n_750_ms2_is_reported(ros_context):
    """20 N at 750 m/s^2 tightens to 25.009 N, +25.1 % (paper, Table 1): a WARN."""
    bench = VirtualBoltBench(ros_context, {'preload': 20.0},
                             {'reference': 20.0, 'diagnostics_rate': 5.0})
    try:
        assert bench.spin_until(lambda: bench.sim_time() > 4.5, 120.0), bench.levels()
        tightened = [(t, st) for t, st in bench.status if 'tightened' in st.message]
        assert tightened, bench.levels()
        t, st = tightened[0]
        last = kv(bench.status[-1][1])
        print(f'\n  levels {bench.levels()}; tightening reported at '
              f'{t - bench.t0:.2f} s simulated: "{st.message}"; at {bench.sim_time():.2f} s: '
              f"{last['change_percent']} %")
        assert st.level == DiagnosticStatus.WARN
        assert 'ERROR' not in bench.levels()
        assert float(last['change_percent']) == pytest.approx(25.1, abs=1.5)
    finally:
        bench.close()


def test_stopped_bolt_goes_stale(ros_context):
    """The sim node is stopped: STALE within stale_timeout (plus one diagnostics period)."""
    timeout, rate = 0.5, 10.0
    bench = VirtualBoltBench(ros_context, {'preload': 45.0},
                             {'stale_timeout': timeout, 'diagnostics_rate': rate})
    try:
        assert bench.spin_until(lambda: bench.sim_time() > 1.0, 60.0)
        assert bench.status[-1][1].level != DiagnosticStatus.STALE
        bench.stop_sim()
        stopped = time.monotonic()
        n = len(bench.status)
        assert bench.spin_until(
            lambda: any(st.level == DiagnosticStatus.STALE for _, st in bench.status[n:]),
            timeout + 5.0)
        elapsed = time.monotonic() - stopped
        st = next(st for _, st in bench.status[n:] if st.level == DiagnosticStatus.STALE)
        print(f'\n  STALE {elapsed:.2f} s after the sim node stopped: "{st.message}"')
        assert elapsed <= timeout + 1.0 / rate + 0.5
        assert st.hardware_id == '/clamp_force' and st.name == STATUS_NAME
        assert 'no sample' in st.message
        bench.stale_gaps()
    finally:
        bench.close()
