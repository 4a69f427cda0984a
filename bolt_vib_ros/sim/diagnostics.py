"""The ``/diagnostics`` status of sim_node: a window of counters and a declarative key list.
No ROS: :func:`report` turns a :class:`Snapshot` into ``(level, message, [(key, text)])``
(levels those of DiagnosticStatus); the keys are the table of docs/node.md."""

import traceback
from dataclasses import dataclass, field

import numpy as np

from bolt_vib_ros.core.base_input import DROP_REASONS
from bolt_vib_ros.core.layouts import COUNTER, SAMPLE

OK, WARN, ERROR = 0, 1, 2
#: Fraction below the target real-time factor that raises WARN.
RTF_TOLERANCE = 0.05
MODE_NAMES = {0: 'open', 1: 'stick', 2: 'slip'}


class Window:
    """What happened since the last report (wall time, steps, samples, flags)."""

    def __init__(self, now, sim_time, counters):
        self.wall, self.sim, self.counters = now, sim_time, counters.copy()
        self.steps = self.samples = 0
        self.kernel_wall = self.chunk_wall_max = 0.0
        # At some time in the window: paused, diverged, waited for base_accel.
        self.paused = self.diverged = self.input_limited = False


class InternalErrors:
    """Errors raised by the node's own code in a callback: counted, the first logged with
    its traceback through ``log(text)`` (call :meth:`record` inside the ``except``)."""

    def __init__(self, log):
        self._log = log
        #: Errors since start (``internal_errors`` in /diagnostics).
        self.count = 0

    def record(self, where):
        """Count the exception being handled; log the first, naming ``where`` it happened."""
        self.count += 1
        if self.count == 1:
            self._log(f'internal error in {where} (counted in /diagnostics internal_errors; '
                      f'further ones not logged):\n' + traceback.format_exc())


@dataclass
class Snapshot:
    """Everything a report reads, as plain values (built by the node under its lock)."""

    now: float                      # wall s
    window: Window
    sim_time: float                 # s
    counters: np.ndarray            # COUNTER layout, totals since reset
    row: object                     # last published sample (SAMPLE layout) or None
    params: object                  # the BoltParameters
    cycles: int
    last_cycle_mean: float          # N
    target_rtf: float
    pacing_resyncs: int
    samples_published: int
    published_until: float          # s, simulated time of the newest published sample
    dt: float
    excitation: str
    paused: bool
    diverged: bool
    internal_errors: int = 0
    input: object = None            # InputFollower, or None without excitation topic
    input_window: dict = field(default_factory=dict)
    input_timeout: float = 0.0
    #: excitation_frequency (Hz), base_accel_rms, base_accel_rms_profile (m/s^2) and
    #: statistics_period (s) as text; a missing one shows 'n/a'.
    excitation_values: dict = field(default_factory=dict)

    def __post_init__(self):
        k, k0 = self.counters, self.window.counters
        self.delta = k - k0 if k[COUNTER.steps] >= k0[COUNTER.steps] else k.copy()
        self.steps = int(self.delta[COUNTER.steps])
        self.wall = max(self.now - self.window.wall, 1e-9)
        self.achieved = (self.sim_time - self.window.sim) / self.wall

    def frac(self, name):
        i = COUNTER.index(name)
        return f'{self.delta[i] / self.steps:.6f}' if self.steps else 'n/a'

    def count(self, name):
        return int(self.delta[COUNTER.index(name)])

    def total(self, *names):
        return int(sum(self.counters[COUNTER.index(n)] for n in names))

    def sample(self, fmt):
        return fmt(self.row) if self.row is not None else 'n/a'


def _mode(row, col):
    return MODE_NAMES.get(int(row[col]), '?')


def _base(row):
    return 'closed' if row[SAMPLE.base_normal_force] > 0 else 'open'


_SEP = ('separations_thread', 'separations_head', 'separations_base')
_TRANS = ('transitions_thread', 'transitions_head')

#: ``(key, text(snapshot))`` of every report, in order.
KEYS = (
    ('simulated_time', lambda s: f'{s.sim_time:.6f}'),
    ('cycles', lambda s: s.cycles),
    ('clamp_force', lambda s: s.sample(lambda r: f'{r[SAMPLE.clamp_force]:.6f}')),
    ('twist', lambda s: s.sample(lambda r: f'{r[SAMPLE.x] / s.params.r_p:.6e}')),
    ('cycle_mean_clamp_force', lambda s: f'{s.last_cycle_mean:.6f}'),
    ('thread_mode', lambda s: s.sample(lambda r: _mode(r, SAMPLE.thread_mode))),
    ('head_mode', lambda s: s.sample(lambda r: _mode(r, SAMPLE.head_mode))),
    ('base_contact', lambda s: s.sample(_base)),
    *((f'contact_fraction_{i}', lambda s, i=i: s.frac(f'contact_{i}'))
      for i in ('thread', 'head', 'base')),
    *((f'{kind}_fraction_{at}', lambda s, n=f'{kind}_{at}': s.frac(n))
      for at in ('thread', 'head') for kind in ('stick', 'slip')),
    ('lower_flank_fraction', lambda s: s.frac('lower_flank')),
    *((n, lambda s, n=n: s.count(n)) for n in _SEP + _TRANS),
    ('separations_total', lambda s: s.total(*_SEP)),
    ('transitions_total', lambda s: s.total(*_TRANS)),
    ('real_time_factor', lambda s: f'{s.achieved:.4f}'),
    ('real_time_factor_target', lambda s: f'{s.target_rtf:g}'),
    ('steps_per_second', lambda s: f'{s.window.steps / s.wall:.1f}'),
    ('kernel_load', lambda s: f'{s.window.kernel_wall / s.wall:.4f}'),
    ('chunk_wall_max', lambda s: f'{s.window.chunk_wall_max:.4f}'),
    ('pacing_resyncs', lambda s: s.pacing_resyncs),
    ('publish_rate', lambda s: f'{s.window.samples / s.wall:.1f}'),
    ('samples_published', lambda s: s.samples_published),
    ('published_until', lambda s: f'{s.published_until:.6f}'),
    ('dt', lambda s: f'{s.dt:g}'),
    *((n, lambda s, n=n: f'{getattr(s.params, n):g}')
      for n in ('preload', 'accel_amplitude', 'frequency')),
    *((n, lambda s, n=n: getattr(s, n))
      for n in ('excitation', 'paused', 'diverged', 'internal_errors')),
    *((n, lambda s, n=n: s.excitation_values.get(n, 'n/a')) for n in (
        'excitation_frequency', 'base_accel_rms', 'base_accel_rms_profile',
        'statistics_period')),
)
#: Keys added with ``excitation: topic``.
INPUT_KEYS = (
    ('input_state', lambda s: s.input.state),
    ('input_rate', lambda s: f'{s.input_window.get("samples", 0) / s.wall:.1f}'),
    ('input_accepted', lambda s: s.input.accepted),
    ('input_buffered', lambda s: s.input.buffered),
    ('input_age', lambda s: f'{s.now - s.input.last_rx:.3f}'),
    ('input_offset', lambda s: f'{s.input.offset:.6f}'),
    ('input_segments', lambda s: s.input.segments),
    *(('input_dropped_' + r.replace('-', '_'), lambda s, r=r: s.input.drops[r])
      for r in DROP_REASONS.values()),
    ('input_discarded', lambda s: s.input.discarded + s.input.ignored),
    ('input_backlog_resets', lambda s: s.input.backlog_resets),
)


def assess(s):
    """Level and one-line message of a snapshot."""
    win, problems = s.window, []
    diverged = s.diverged or win.diverged
    if diverged:
        problems.append('integration diverged: publishing stopped, call ~/reset')
    separations = sum(s.count(n) for n in _SEP)
    open_steps = s.steps and min(s.delta[COUNTER.index(f'contact_{i}')]
                                 for i in ('thread', 'head', 'base')) < s.steps
    if separations or open_steps:
        problems.append(f"joint separates (contact: thread {s.frac('contact_thread')}, head "
                        f"{s.frac('contact_head')}, base {s.frac('contact_base')})")
    if s.input is not None and (s.input.state == 'stale' or s.input_window.get('stale')):
        problems.append(f'base_accel stale (> {s.input_timeout:g} s silent): base held still')
    if (s.target_rtf > 0 and not (win.paused or win.input_limited or s.paused)
            and s.achieved < (1.0 - RTF_TOLERANCE) * s.target_rtf):
        problems.append(f'behind real time: real_time_factor {s.achieved:.3f} of '
                        f'{s.target_rtf:g}')
    if s.internal_errors:
        problems.append(f'{s.internal_errors} internal errors (see the log)')
    if s.paused:
        problems.append('paused')
    level = (ERROR if diverged or s.internal_errors
             else WARN if len(problems) > (1 if s.paused else 0) else OK)
    return level, '; '.join(problems) if problems else 'OK'


def report(s):
    """``(level, message, [(key, text)])`` of a snapshot."""
    level, message = assess(s)
    keys = KEYS + (INPUT_KEYS if s.input is not None else ())
    return level, message, [(key, str(text(s))) for key, text in keys]


def start_line(v, dt, decimation):
    """The log line at start-up (``v``: the node's settings)."""
    rtf = v.real_time_factor
    return ('bolt_sim started: excitation ' + v.excitation
            + (f" ({v.accel_amplitude:g} m/s^2 at {v.frequency:g} Hz)"
               if v.excitation == 'sine' else
               f" (base_accel {v.input_type} axis {v.input_axis}, high-pass "
               f"{v.input_highpass:g} Hz)" if v.excitation == 'topic' else
               f' (generated at {v.excitation_rate:g} Hz, high-pass {v.input_highpass:g} Hz)')
            + f", preload {v.preload:g} N, dt {dt:g} s, real_time_factor "
            + (f'{rtf:g}' if rtf > 0 else '0 (as fast as possible)')
            + f', publishing at {1.0 / (decimation * dt):g} Hz of simulated time'
            + f", diagnostics at {v.diagnostics_rate:g} Hz, /clock "
            + (f"at {v.clock_rate:g} Hz" if v.publish_clock else 'off'))


def status_line(run, rtf, target):
    """The periodic status log line of a :class:`~bolt_vib_ros.sim.run.Run` (``rtf``: achieved
    since the previous line, or None)."""
    row = run.last_sample
    state = 'no samples yet' if row is None else (
        f'F_c {row[SAMPLE.clamp_force]:.3f} N, twist {row[SAMPLE.x] / run.sim.params.r_p:+.3e} '
        f'rad, thread {_mode(row, SAMPLE.thread_mode)}, head {_mode(row, SAMPLE.head_mode)}, '
        f'base {_base(row)}')
    flags = ''.join([' PAUSED' if run.paused else '', ' DIVERGED' if run.diverged else '',
                     f' input {run.input.state}' if run.input is not None else ''])
    rtf_text = 'n/a' if rtf is None else f'{rtf:.2f}'
    return f't {run.sim.time:.3f} s: {state}; RTF {rtf_text} (target {target:g}){flags}'


def divergence_line(t_before, t_after, p, dt):
    """The error log line when the integration diverged (``p``: the BoltParameters)."""
    return (f'integration diverged between t = {t_before:.6f} s and t = {t_after:.6f} s '
            f'(preload {p.preload:g} N, accel_amplitude {p.accel_amplitude:g} m/s^2, dt '
            f'{dt:g} s): publishing stopped; call ~/reset or change a parameter to recover')
