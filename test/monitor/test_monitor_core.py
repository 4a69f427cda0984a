"""The monitor's arithmetic without ROS: hand-calculated windows, known slopes, verdicts.

Every expected value is worked out by hand in the test (or is the parameter of a synthetic
series), never taken from the code under test.
"""

import math
import subprocess
import sys

from hypothesis import given, settings, strategies as st
import pytest

from bolt_vib_ros.core.parameters import ParameterError
from bolt_vib_ros.monitor.core import (
    ERROR, OK, RESYNC_SAMPLES, STALE, WARN, MonitorCore, fit_trend)
from bolt_vib_ros.monitor.interface import MONITOR_PARAMETER_TABLE, MonitorSettings

BASE = 1_700_000_000 * 1_000_000_000      # a realistic epoch stamp in ns


def ns(t):
    return BASE + int(round(t * 1e9))


def feed(core, series, arrival=0.0):
    """Push ``[(t, value)]``; return the verdicts of completed windows."""
    out = []
    for t, v in series:
        verdict = core.push(ns(t), v, arrival)
        if verdict is not None:
            out.append(verdict)
    return out


def values(verdict):
    return dict(verdict.values)


def defaults(**changes):
    vals = {s.name: s.default for s in MONITOR_PARAMETER_TABLE}
    vals.update(changes)
    return MonitorSettings.validated(vals)


def test_windows_by_hand():
    core = MonitorCore(defaults(window=1.0, settle_time=0.0))
    # Window [0, 1): 1, 2, 3, 4 at 0, 0.25, 0.5, 0.75 -> mean 2.5, variance
    # ((1.5^2 + 0.5^2) * 2) / 4 = 1.25, mean stamp 0.375 s.
    # Window [1, 2): 10 at 1.0, 20 at 1.5 -> mean 15, spread 5, mean stamp 1.25 s.
    got = feed(core, [(0.0, 1.0), (0.25, 2.0), (0.5, 3.0), (0.75, 4.0),
                      (1.0, 10.0), (1.5, 20.0), (2.0, 0.5)])
    assert len(got) == 2
    w0, w1 = got[0].window, got[1].window
    assert (w0.n, w0.mean, w0.t_mean, w0.start) == (4, 2.5, 0.375, 0.0)
    assert w0.spread == pytest.approx(math.sqrt(1.25), rel=1e-12)
    assert (w1.n, w1.mean, w1.spread, w1.t_mean) == (2, 15.0, 5.0, 1.25)
    # The first window (settle_time 0) is the reference: change of the second 15 - 2.5.
    assert got[1].reference == 2.5
    assert got[1].change == 12.5
    assert got[1].change_pct == pytest.approx(500.0)
    assert values(got[0])['sample_rate_Hz'] == '4'     # 3 intervals over 0.75 s


def test_fit_by_hand():
    # t = 0, 1, 2, 3, F = 0, 1, 1, 2: t_bar 1.5, F_bar 1, Sxx 5, Sxy 3 -> slope 0.6,
    # intercept 0.1, residuals -0.1, 0.3, -0.3, 0.1 -> SSR 0.2, s_b = sqrt(0.2 / 2 / 5).
    tr = fit_trend([0.0, 1.0, 2.0, 3.0], [0.0, 1.0, 1.0, 2.0])
    assert tr.slope == pytest.approx(0.6, rel=1e-12)
    assert tr.intercept == pytest.approx(0.1, rel=1e-12)
    assert tr.stderr == pytest.approx(math.sqrt(0.02), rel=1e-12)
    assert math.isnan(fit_trend([0.0, 1.0], [1.0, 2.0]).stderr)
    assert math.isnan(fit_trend([1.0], [1.0]).slope)


def ramp(a, b, t_end, rate=1000.0, t0=0.0):
    n = int(round((t_end - t0) * rate))
    return [(t0 + i / rate, a + b * (t0 + i / rate)) for i in range(n)]


def test_ramp_slope_and_time_to_alarm():
    # F = 20 - 0.25 t at 1 kHz; reference 20 N, ERROR at -30 % -> alarm threshold 14 N,
    # crossed at t = 6 / 0.25 = 24 s.
    core = MonitorCore(defaults(reference=20.0, window=0.5, horizon=30.0))
    got = feed(core, ramp(20.0, -0.25, 6.001))
    last = got[-1]
    assert last.trend.slope == pytest.approx(-0.25, rel=1e-9)
    assert last.trend.stderr < 1e-9
    t_last = last.window.t_last           # 5.999 s: the window [5.5, 6) closed by t = 6
    assert t_last == pytest.approx(5.999)
    assert last.time_to_alarm == pytest.approx(24.0 - t_last, rel=1e-9)
    v = values(last)
    assert float(v['alarm_threshold_N']) == pytest.approx(14.0)
    assert float(v['time_to_alarm_s']) == pytest.approx(24.0 - 5.999, rel=1e-5)
    # 18.0 s to the alarm is inside the 30 s horizon: WARN for the trend alone
    # (the loss, 0.25 * 5.75 / 20 = 7.2 %, is below warn_loss_pct).
    assert last.level == WARN
    assert 'loosening trend' in last.message
    # With a 10 s horizon it is OK.
    core = MonitorCore(defaults(reference=20.0, window=0.5, horizon=10.0))
    assert feed(core, ramp(20.0, -0.25, 6.001))[-1].level == OK


def test_trend_uses_the_last_windows_only():
    # Flat for 10 s, then falling at 1 N/s: with 4 trend windows of 0.5 s the slope is the
    # new one once 4 windows lie past the knee.
    core = MonitorCore(defaults(reference=20.0, trend_windows=4))
    series = ramp(20.0, 0.0, 10.0) + ramp(30.0, -1.0, 12.001, t0=10.0)
    got = feed(core, series)
    assert got[-1].trend.windows == 4
    assert got[-1].trend.slope == pytest.approx(-1.0, rel=1e-9)


@pytest.mark.parametrize('level_value, level, word', [
    (19.0, OK, 'OK'), (17.0, WARN, 'loosening'), (13.0, ERROR, 'loosened'),
    (25.0, WARN, 'tightened'), (23.0, OK, 'OK')])
def test_levels_from_the_loss(level_value, level, word):
    # Reference from the first settled window (settle_time 0.5 s: the window [0.5, 1) of
    # constant 20 N); then a step to level_value. -5 % OK, -15 % WARN (10 %), -35 % ERROR
    # (30 %), +25 % WARN (tightening 20 %), +15 % OK.
    core = MonitorCore(defaults(horizon=0.0))
    got = feed(core, ramp(20.0, 0.0, 2.0) + ramp(level_value, 0.0, 3.001, t0=2.0))
    assert got[0].reference != got[0].reference             # nan: not yet settled
    assert got[1].reference == 20.0
    assert values(got[-1])['reference_source'] == 'first settled window'
    assert got[-1].level == level
    assert word in got[-1].message
    assert got[-1].change_pct == pytest.approx(100.0 * (level_value - 20.0) / 20.0)


def test_bad_input_counted_and_ignored():
    core = MonitorCore(defaults(window=1.0, settle_time=0.0))
    good = [(0.0, 10.0), (0.5, 12.0)]
    feed(core, good)
    core.push(ns(0.6), math.nan, 0.0)
    core.push(ns(0.7), math.inf, 0.0)
    core.push(ns(0.8), -math.inf, 0.0)
    core.push(ns(0.5), 99.0, 0.0)            # duplicate stamp
    core.push(ns(0.2), 99.0, 0.0)            # backwards
    core.push(0, 99.0, 0.0)                  # unset stamp
    core.push(ns(0.9), 0.0, 0.0, wrong_field=True)
    got = feed(core, [(1.0, 50.0)])
    assert core.rejected == {'non_finite': 3, 'duplicate': 1, 'backwards': 1,
                             'unstamped': 1, 'wrong_field': 1}
    w = got[0].window
    assert (w.n, w.mean, w.rejected) == (2, 11.0, 7)       # only 10 and 12 N
    assert got[0].level == WARN and '7 bad samples' in got[0].message
    assert core.accepted == 3


def test_gap_counted():
    core = MonitorCore(defaults(window=1.0, settle_time=0.0, max_gap=0.1))
    got = feed(core, [(0.0, 5.0), (0.05, 5.0), (0.5, 5.0), (1.0, 5.0)])
    assert got[0].window.gaps == 1
    assert got[0].window.largest_gap == pytest.approx(0.45)
    assert 'gaps' in got[0].message and got[0].level == WARN


def test_restarted_source_resyncs():
    core = MonitorCore(defaults(window=1.0, settle_time=0.0))
    feed(core, ramp(20.0, 0.0, 105.0, rate=100.0, t0=100.0))
    assert core.restarts == 0
    replay = ramp(30.0, 0.0, 3.001, rate=100.0)
    feed(core, replay[:RESYNC_SAMPLES - 1])
    assert core.restarts == 0 and core.rejected['backwards'] == RESYNC_SAMPLES - 1
    got = feed(core, replay[RESYNC_SAMPLES - 1:])
    assert core.restarts == 1
    assert got[-1].window.mean == 30.0 and got[-1].reference == 30.0


def test_stale_and_no_input():
    core = MonitorCore(defaults(stale_timeout=2.0))
    assert core.status(100.0).level == STALE
    feed(core, ramp(20.0, 0.0, 1.001), arrival=100.0)
    assert core.status(101.9).level == OK
    stale = core.status(102.5)
    assert stale.level == STALE and 'no sample for 2.5 s' in stale.message


def test_reset_forgets_reference_and_history():
    core = MonitorCore(defaults(horizon=0.0))
    feed(core, ramp(20.0, 0.0, 2.0))
    assert core.reference == 20.0
    core.reset()
    assert core.reference is None and not core.windows
    got = feed(core, ramp(14.0, 0.0, 12.0, t0=10.0))
    assert got[-1].reference == 14.0 and got[-1].level == OK


def test_settings_validation_reasons():
    with pytest.raises(ParameterError, match='warn_loss_pct .* must be below error_loss_pct'):
        defaults(warn_loss_pct=40.0)
    with pytest.raises(ParameterError, match='window = -1 is outside the allowed range'):
        defaults(window=-1.0)
    with pytest.raises(ParameterError, match="component must be one of"):
        defaults(component='force.w')
    with pytest.raises(ParameterError, match='trend_windows'):
        defaults(trend_windows=2)
    with pytest.raises(ParameterError, match='finite'):
        defaults(reference=math.nan)


@settings(max_examples=60, deadline=None)
@given(a=st.floats(1.0, 1000.0), b=st.floats(-20.0, 20.0), window=st.floats(0.05, 2.0))
def test_linear_series_recovered(a, b, window):
    """Any straight line: window means on the line, slope b, stderr about 0."""
    core = MonitorCore(defaults(window=window, reference=a, horizon=0.0))
    t_end = 6 * window + 1e-3
    got = feed(core, ramp(a, b, t_end, rate=200.0))
    assert len(got) >= 4
    for v in got:
        w = v.window
        assert w.mean == pytest.approx(a + b * w.t_mean, rel=1e-9, abs=1e-9)
    assert got[-1].trend.slope == pytest.approx(b, rel=1e-6, abs=1e-7)
    assert got[-1].trend.stderr <= 1e-6 * (1.0 + abs(b))


def test_core_never_imports_rclpy():
    code = ('import sys, bolt_vib_ros.monitor.core; '
            "sys.exit(1 if 'rclpy' in sys.modules else 0)")
    assert subprocess.run([sys.executable, '-c', code]).returncode == 0


def test_docs_hold_the_parameter_table_and_every_key():
    import os
    repo = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    doc = os.path.join(repo, 'docs', 'monitor.md')
    text = open(doc).read()
    table = ['| name | default | unit | allowed | description |', '|---|---|---|---|---|']
    table += [f'| `{s.name}` | `{s.default!r}` | {s.unit} | {s.range_text()} | '
              f'{s.description} |' for s in MONITOR_PARAMETER_TABLE]
    assert '\n'.join(table) in text
    core = MonitorCore(defaults())
    feed(core, ramp(20.0, 0.0, 1.001))
    for key, _ in core.status(0.0).values:
        assert f'`{key}`' in text, key


def test_only_bad_input_is_a_warning_not_ok():
    # Every sample in the wrong field (the source writes force.x, the monitor reads
    # force.z): nothing accepted, so no window ever completes; the status says so.
    core = MonitorCore(defaults(stale_timeout=2.0))
    for i in range(50):
        core.push(ns(i * 0.01), 0.0, 100.0 + i * 0.01, wrong_field=True)
    st = core.status(100.5)
    assert st.level == WARN and 'no sample accepted since start' in st.message
    assert 'set component' in st.message
    # Good samples, then 3 s of NaN only: WARN (input arrives, none accepted), not STALE.
    core = MonitorCore(defaults(stale_timeout=2.0))
    feed(core, ramp(20.0, 0.0, 1.001), arrival=100.0)
    for i in range(300):
        core.push(ns(1.01 + i * 0.01), math.nan, 100.0 + i * 0.01)
    st = core.status(103.0)
    assert st.level == WARN and 'no sample accepted for 3.0 s' in st.message
    assert core.status(106.0).level == STALE


def steps(means, window=0.5, rate=100.0):
    """Samples at ``rate`` Hz, constant ``means[k]`` N over window ``k``, and one sample of
    the next window so that the last one completes too."""
    per = int(round(window * rate))
    out = [(k * window + i / rate, m) for k, m in enumerate(means) for i in range(per)]
    return out + [(len(means) * window, means[-1])]


def level_runs(verdicts):
    """Distinct consecutive levels of the verdicts."""
    out = []
    for v in verdicts:
        if not out or out[-1] != v.level:
            out.append(v.level)
    return out


def test_oscillation_at_the_warn_threshold_is_one_warn():
    """Window means alternating 89.8 / 90.2 N against 100 N: a loss of 10.2 / 9.8 % around
    the WARN threshold of 10 %. With the default dead band of 1 % of the reference, WARN is
    raised once and held while the loss stays above 10 - 1 = 9 %: at 90.9 N (9.1 %) it holds,
    at 91.1 N (8.9 %) the level returns to OK, and 95 N (5 %) stays OK."""
    core = MonitorCore(defaults(reference=100.0, settle_time=0.0, horizon=0.0))
    oscillating = [89.8, 90.2] * 10
    got = feed(core, steps(oscillating + [90.9, 90.9, 91.1, 95.0, 95.0]))
    assert len(got) == 25
    assert [round(v.change_pct, 6) for v in got[:2]] == [-10.2, -9.8]
    assert level_runs(got[:20]) == [WARN], [v.level for v in got[:20]]
    assert all('loosening' in v.message for v in got[:22])
    assert got[0].message.endswith('(WARN at -10 %)')
    assert got[1].message.endswith('(WARN at -10 %, held until above -9 %)')
    assert [v.level for v in got[20:]] == [WARN, WARN, OK, OK, OK]
    assert got[22].message.startswith('OK:')


def test_without_the_dead_band_the_level_flips_each_window():
    """hysteresis 0: the same oscillation flips WARN / OK every window (the old behaviour)."""
    core = MonitorCore(defaults(reference=100.0, settle_time=0.0, horizon=0.0, hysteresis=0.0))
    got = feed(core, steps([89.8, 90.2] * 5))
    assert [v.level for v in got] == [WARN, OK] * 5


def test_the_dead_band_does_not_lower_the_threshold_itself():
    """Coming from OK, a loss of 9.5 % (90.5 N against 100 N) inside the dead band stays OK;
    10.1 % (89.9 N) is the WARN."""
    core = MonitorCore(defaults(reference=100.0, settle_time=0.0, horizon=0.0))
    got = feed(core, steps([95.0, 90.5, 90.5, 89.9]))
    assert [v.level for v in got] == [OK, OK, OK, WARN]


@pytest.mark.parametrize('around, held, then, after', [
    # ERROR at 30 % loss: 69.8 / 70.2 N (30.2 / 29.8 %) hold ERROR; 70.9 N (29.1 %) still
    # ERROR; 71.1 N (28.9 %) leaves it, for WARN (loss above 10 %).
    ((69.8, 70.2), ERROR, (70.9, 71.1), (ERROR, WARN)),
    # Tightening WARN at +20 %: 120.2 / 119.8 N hold WARN; 119.1 N (+19.1 %) holds,
    # 118.9 N (+18.9 %) is OK.
    ((120.2, 119.8), WARN, (119.1, 118.9), (WARN, OK)),
])
def test_every_threshold_has_the_dead_band(around, held, then, after):
    core = MonitorCore(defaults(reference=100.0, settle_time=0.0, horizon=0.0))
    got = feed(core, steps(list(around) * 5 + list(then)))
    assert [v.level for v in got[:10]] == [held] * 10
    assert tuple(v.level for v in got[10:]) == after


def test_dead_band_validation():
    with pytest.raises(ParameterError, match='hysteresis .* must be below warn_loss_pct'):
        defaults(hysteresis=10.0)
    with pytest.raises(ParameterError, match='hysteresis .* must be below tighten_warn_pct'):
        defaults(hysteresis=5.0, tighten_warn_pct=5.0)
    with pytest.raises(ParameterError, match='hysteresis = -1 is outside the allowed range'):
        defaults(hysteresis=-1.0)
