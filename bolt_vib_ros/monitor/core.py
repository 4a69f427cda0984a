"""Loosening monitor logic without ROS: windows, reference, trend, verdict, stream health.

The ``bolt_monitor`` node feeds every clamp-force sample into a :class:`MonitorCore` and
publishes what it returns; without rclpy here, the arithmetic is tested on synthetic series.
Time is the samples' header stamp (integer ns), never their arrival, so a verdict does not
depend on the source's speed; inside, seconds since the first accepted stamp after the last
restart (``origin``). docs/monitor.md: "What it computes", "Verdict", "Bad input".
"""

from collections import deque, namedtuple
from dataclasses import dataclass, replace
import math

from bolt_vib_ros.monitor.interface import HISTORY

#: Levels, equal to diagnostic_msgs/DiagnosticStatus OK, WARN, ERROR, STALE.
OK, WARN, ERROR, STALE = 0, 1, 2, 3
LEVEL_NAMES = {OK: 'OK', WARN: 'WARN', ERROR: 'ERROR', STALE: 'STALE'}
#: Reasons a sample is rejected (keys ``rejected_<reason>`` of the diagnostics).
REJECT_REASONS = ('non_finite', 'backwards', 'duplicate', 'unstamped', 'wrong_field')
#: Consecutive backwards samples, increasing among themselves, that mean a restarted source.
RESYNC_SAMPLES = 20


#: One complete window of accepted samples (times in s since the origin, forces in N).
Window = namedtuple('Window', 'start n mean spread t_mean t_first t_last last_stamp_ns '
                    'largest_gap gaps rejected')
#: Least-squares line ``F = intercept + slope t`` over ``windows`` windows.
Trend = namedtuple('Trend', 'slope stderr intercept windows')


def fit_trend(times, means):
    """Ordinary least-squares :class:`Trend` of ``means`` (N) against ``times`` (s): slope in
    N/s and its standard error (``nan`` for fewer than 3 points or coincident times)."""
    m = len(times)
    if m < 2:
        return Trend(math.nan, math.nan, math.nan, m)
    t_bar = math.fsum(times) / m
    f_bar = math.fsum(means) / m
    sxx = math.fsum((t - t_bar) ** 2 for t in times)
    if sxx <= 0.0:
        return Trend(math.nan, math.nan, math.nan, m)
    slope = math.fsum((t - t_bar) * (f - f_bar) for t, f in zip(times, means)) / sxx
    intercept = f_bar - slope * t_bar
    if m < 3:
        return Trend(slope, math.nan, intercept, m)
    ssr = math.fsum((f - intercept - slope * t) ** 2 for t, f in zip(times, means))
    return Trend(slope, math.sqrt(ssr / (m - 2) / sxx), intercept, m)


@dataclass(frozen=True)
class Verdict:
    """What the monitor says after a window (or when the input is stale): ``level`` one of
    OK to STALE, a one-line ``message``, ``values`` ``[(key, text)]`` with the unit in the
    key, ``stamp_ns`` of the newest accepted sample (0 if none)."""

    level: int
    message: str
    values: tuple
    stamp_ns: int
    window: Window = None
    reference: float = math.nan
    change: float = math.nan
    change_pct: float = math.nan
    trend: Trend = None
    time_to_alarm: float = math.inf


def _fmt(value, spec='.6g'):
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return 'n/a'
    if isinstance(value, float) and math.isinf(value):
        return 'inf' if value > 0 else '-inf'
    return format(value, spec)


def _over(value, threshold, band, held, sign):
    """Whether ``value`` (%) is over ``threshold`` (%) with the dead band ``band`` (%):
    reached at the threshold, and, when the level was raised (``held``), kept until the
    value is back below ``threshold - band``. If so, the end of the message's bracket: where
    the level is left, if only the dead band holds it; else ``None``."""
    if value >= threshold:
        return ')'
    if held and value > threshold - band:
        return f', held until {"above" if sign == "-" else "below"} {sign}{threshold - band:g} %)'
    return None


class MonitorCore:
    """Windowed clamp-force statistics and the verdict of the :class:`MonitorSettings`
    ``settings`` (see the module docstring)."""

    def __init__(self, settings):
        self.settings = settings
        self.rejected = {reason: 0 for reason in REJECT_REASONS}
        self.accepted = 0
        self.restarts = 0
        self.gaps = 0
        self.last_arrival = None
        self.last_accepted_arrival = None
        self.windows = deque(maxlen=HISTORY)
        self.reset()

    # ------------------------------------------------------------------ state

    def reset(self):
        """Forget the reference, the windows and the stamp history (counters are kept)."""
        self.origin_ns = None
        self.last_stamp_ns = None
        self.windows.clear()
        self._parameter_reference()
        self.verdict = None
        self._open = None
        self._backwards_run = []
        #: What the thresholds raised at the last verdict (for the dead band): the loss
        #: level (OK, WARN or ERROR) and whether the gain was over tighten_warn_pct.
        self._held = (OK, False)

    def configure(self, settings):
        """Apply new settings; the history is kept unless topic, component or window change."""
        old = self.settings
        self.settings = settings
        if (settings.topic, settings.component, settings.window) != (
                old.topic, old.component, old.window):
            self.reset()
            return True
        if settings.reference != old.reference:
            self._parameter_reference()
            self._settled_reference(self.windows)
        if self.windows:
            self.verdict = self._judge()
        return False

    def _parameter_reference(self):
        given = self.settings.reference > 0
        self.reference = self.settings.reference if given else None
        self.reference_source = 'parameter' if given else 'pending'

    def _settled_reference(self, windows):
        """Without a reference: the mean of the first of ``windows`` past settle_time."""
        for w in windows:
            if self.reference is None and w.start >= self.settings.settle_time - 1e-12:
                self.reference, self.reference_source = w.mean, 'first settled window'

    # ------------------------------------------------------------------ input

    def push(self, stamp_ns, value, arrival, wrong_field=False):
        """Take one sample: header stamp in integer ns, clamp force in N, arrival in s of the
        caller's monotonic clock (for STALE only), ``wrong_field`` if the value is in another
        field (docs/monitor.md, "Bad input"). A :class:`Verdict` if the sample completed a
        window, else ``None`` (a rejection is counted in :attr:`rejected`)."""
        self.last_arrival = arrival
        if wrong_field:
            return self._reject('wrong_field')
        if not math.isfinite(value):
            return self._reject('non_finite')
        if stamp_ns <= 0:
            return self._reject('unstamped')
        last = self.last_stamp_ns
        if last is not None and stamp_ns <= last:
            if stamp_ns == last:
                self._backwards_run = []
                return self._reject('duplicate')
            self._reject('backwards')
            run = self._backwards_run
            if run and stamp_ns <= run[-1][0]:
                run.clear()
            run.append((stamp_ns, value))
            if len(run) < RESYNC_SAMPLES:
                return None
            self.restarts += 1
            self.reset()
            self.last_accepted_arrival = arrival
            verdict = None
            for s, v in run:
                verdict = self._accept(s, v) or verdict
            return verdict
        self._backwards_run = []
        self.last_accepted_arrival = arrival
        return self._accept(stamp_ns, value)

    def _reject(self, reason):
        self.rejected[reason] += 1
        if self._open is not None:
            self._open['rejected'] += 1
        return None

    def _accept(self, stamp_ns, value):
        self.accepted += 1
        if self.origin_ns is None:
            self.origin_ns = stamp_ns
        t = (stamp_ns - self.origin_ns) * 1e-9
        gap = 0.0 if self.last_stamp_ns is None else (stamp_ns - self.last_stamp_ns) * 1e-9
        self.last_stamp_ns = stamp_ns
        index = math.floor(t / self.settings.window + 1e-9)
        verdict = None
        w = self._open
        if w is not None and index != w['index']:
            verdict = self._close()
            w = None
        if w is None:
            w = self._open = {'index': index, 'n': 0, 'shift': value, 'sum': 0.0,
                              'sumsq': 0.0, 'sum_t': 0.0, 'gap': 0.0, 'gaps': 0,
                              'rejected': 0, 't_first': t, 't_last': t, 'stamp': stamp_ns}
        d = value - w['shift']
        w['n'] += 1
        w['sum'] += d
        w['sumsq'] += d * d
        w['sum_t'] += t
        w['t_last'] = t
        w['stamp'] = stamp_ns
        w['gap'] = max(w['gap'], gap)
        if gap > self.settings.max_gap:
            w['gaps'] += 1
            self.gaps += 1
        return verdict

    def _close(self):
        o, self._open = self._open, None
        n = o['n']
        mean_d = o['sum'] / n
        var = max(o['sumsq'] / n - mean_d * mean_d, 0.0)
        w = Window(start=o['index'] * self.settings.window, n=n, mean=o['shift'] + mean_d,
                   spread=math.sqrt(var), t_mean=o['sum_t'] / n, t_first=o['t_first'],
                   t_last=o['t_last'], last_stamp_ns=o['stamp'], largest_gap=o['gap'],
                   gaps=o['gaps'], rejected=o['rejected'])
        self.windows.append(w)
        self._settled_reference([w])
        self.verdict = self._judge()
        return self.verdict

    # ------------------------------------------------------------------ verdict

    def _judge(self):
        s = self.settings
        w = self.windows[-1]
        ref = self.reference
        recent = list(self.windows)[-s.trend_windows:]
        trend = fit_trend([r.t_mean for r in recent], [r.mean for r in recent])
        change = change_pct = alarm = time_to_alarm = tta_err = math.nan
        level = OK
        problems = []
        held_loss, held_tight = self._held
        self._held = (OK, False)
        if ref is not None:
            change = w.mean - ref
            change_pct = 100.0 * change / ref
            alarm = ref * (1.0 - s.error_loss_pct / 100.0)
            time_to_alarm, tta_err = self._time_to_alarm(w, trend, alarm)
            against = f'{w.mean:.3f} N, {change_pct:+.1f} % against {ref:.3f} N'
            for raised, word, value, threshold, held, sign in (
                    (ERROR, 'loosened', -change_pct, s.error_loss_pct, held_loss >= ERROR, '-'),
                    (WARN, 'loosening', -change_pct, s.warn_loss_pct, held_loss >= WARN, '-'),
                    (WARN, 'tightened', change_pct, s.tighten_warn_pct, held_tight, '+')):
                end = _over(value, threshold, s.hysteresis, held, sign)
                if end is not None:
                    level = raised
                    self._held = (raised, sign == '+')
                    problems.append(f'{word}: {against} ({LEVEL_NAMES[raised]} at '
                                    f'{sign}{threshold:g} %{end}')
                    break
            significant = (math.isfinite(trend.stderr)
                           and trend.slope + s.trend_sigma * trend.stderr < 0.0)
            if (level < ERROR and significant and s.horizon > 0
                    and 0.0 < time_to_alarm < s.horizon):
                level = WARN
                problems.append(f'loosening trend {trend.slope:+.4g} N/s: alarm threshold '
                                f'{alarm:.3f} N in {time_to_alarm:.1f} s (horizon '
                                f'{s.horizon:g} s)')
        bad = []
        if w.rejected:
            bad.append(f'{w.rejected} bad samples')
        if w.gaps:
            bad.append(f'{w.gaps} gaps over {s.max_gap:g} s (largest {w.largest_gap:.3f} s)')
        if bad:
            level = max(level, WARN)
            problems.append('input: ' + ', '.join(bad))
        if problems:
            message = '; '.join(problems)
        elif ref is None:
            message = (f'collecting: {w.mean:.3f} N, reference after {s.settle_time:g} s of '
                       'stamp time')
        else:
            message = (f'OK: {w.mean:.3f} N, {change_pct:+.1f} % against {ref:.3f} N, trend '
                       f'{_fmt(trend.slope, "+.3g")} N/s')
        span = w.t_last - w.t_first
        rate = (w.n - 1) / span if w.n > 1 and span > 0 else math.nan
        values = (
            ('mean_clamp_force_N', _fmt(w.mean)),
            ('spread_N', _fmt(w.spread)),
            ('reference_N', _fmt(ref)),
            ('reference_source', self.reference_source),
            ('change_N', _fmt(change)),
            ('change_percent', _fmt(change_pct, '.4g')),
            ('trend_N_per_s', _fmt(trend.slope)),
            ('trend_uncertainty_N_per_s', _fmt(trend.stderr)),
            ('trend_windows', str(trend.windows)),
            ('alarm_threshold_N', _fmt(alarm)),
            ('time_to_alarm_s', _fmt(time_to_alarm)),
            ('time_to_alarm_uncertainty_s', _fmt(tta_err)),
            ('window_s', _fmt(s.window)),
            ('window_start_s', _fmt(w.start)),
            ('window_samples', str(w.n)),
            ('sample_rate_Hz', _fmt(rate)),
            ('largest_gap_s', _fmt(w.largest_gap)),
        )
        return Verdict(level=level, message=message, values=values,
                       stamp_ns=w.last_stamp_ns, window=w, reference=math.nan if ref is None
                       else ref, change=change, change_pct=change_pct, trend=trend,
                       time_to_alarm=time_to_alarm)

    def _time_to_alarm(self, w, trend, alarm):
        """Seconds after the window's last sample until the trend line reaches ``alarm``."""
        if w.mean <= alarm:
            return 0.0, 0.0
        b = trend.slope
        if not math.isfinite(b) or b >= 0.0:
            return math.inf, math.nan
        t_cross = (alarm - trend.intercept) / b
        return max(t_cross - w.t_last, 0.0), abs(t_cross - w.t_mean) * trend.stderr / abs(b)

    def counter_values(self):
        """Totals since start: gaps, accepted and rejected samples by reason, restarts."""
        return ((('gaps', str(self.gaps)), ('samples_accepted', str(self.accepted)))
                + tuple((f'rejected_{r}', str(c)) for r, c in self.rejected.items())
                + (('restarts', str(self.restarts)),))

    def status(self, now):
        """The current :class:`Verdict`, or a STALE one, at ``now`` s of the caller's
        monotonic clock (that of ``push(arrival=...)``)."""
        s = self.settings
        if self.last_arrival is None:
            return Verdict(STALE, f'no input yet on {s.topic}', self.counter_values(), 0)
        age = now - self.last_arrival
        head = (('input_age_s', _fmt(age, '.3f')),)
        bad = sum(self.rejected.values())
        good = self.last_accepted_arrival
        if age > s.stale_timeout:
            level, message = STALE, (f'stale: no sample for {age:.1f} s (timeout '
                                     f'{s.stale_timeout:g} s)')
        elif bad and (good is None or now - good > s.stale_timeout):
            since = 'since start' if good is None else f'for {now - good:.1f} s'
            counts = ', '.join(f'{n} {r}' for r, n in self.rejected.items() if n)
            hint = ('; the clamp force is in another field: set component'
                    if self.rejected['wrong_field'] else '')
            level, message = WARN, (f'input arrives but no sample accepted {since} (rejected '
                                    f'so far: {counts}){hint}')
        elif self.verdict is None:
            level, message = OK, (f'collecting: first window not complete ({self.accepted} '
                                  f'samples, {bad} rejected)')
        else:
            v = self.verdict
            return replace(v, values=head + v.values + self.counter_values())
        return Verdict(level, message, head + self.counter_values(), self.last_stamp_ns or 0)
