"""The run of the virtual bolt: the simulator advanced in chunks the pacer says are due.
No ROS: :class:`Run` owns the simulator, pacer, base follower, diagnostics window and run
state; :class:`Change` says what an accepted parameter change does."""

import math
import time
from dataclasses import dataclass

import numpy as np

from bolt_vib_ros.core.base_input import BaseInput
from bolt_vib_ros.core.layouts import CYCLE
from bolt_vib_ros.core.parameters import MODEL_PARAMETER_NAMES
from bolt_vib_ros.core.simulate import Simulator
from bolt_vib_ros.ros.settings import change_text
from bolt_vib_ros.sim import diagnostics
from bolt_vib_ros.sim.generated import GeneratedFollower
from bolt_vib_ros.sim.input import InputFollower

#: What a change does to the running node, by effect: the parameters that cause it.
EFFECTS = {
    'model': frozenset(MODEL_PARAMETER_NAMES) | {'dt'},   # new model parameters or step
    'decimation': frozenset({'dt', 'publish_rate'}),      # steps per published sample
    'reanchor': frozenset({'real_time_factor'}),          # the pacing restarts from now
    'timers': frozenset({'diagnostics_rate', 'status_period'}),   # made anew
    'clock': frozenset({'clock_rate', 'publish_clock'}),  # /clock grid from the current time
    'release': frozenset({'release_period'}),             # the main loop's wake-ups
}
#: Appended to the log line when ``initial_motion`` changes without taking effect.
INITIAL_MOTION_NOTE = ' (initial_motion applies from the next ~/reset or preload change)'


@dataclass(frozen=True)
class Change:
    """An accepted change: ``old`` and ``new`` settings, the ``names`` that differ."""

    old: object
    new: object
    names: frozenset

    def does(self, effect):
        """Whether the change has ``effect`` (a key of :data:`EFFECTS`)."""
        return bool(self.names & EFFECTS[effect])

    @property
    def input(self):
        """``'start'`` or ``'stop'`` the base_accel follower, or ``None`` (no switch)."""
        if 'excitation' in self.names:
            return 'start' if self.new.excitation == 'topic' else 'stop'
        return None

    def log_line(self, diverged=False):
        """The log line (``diverged``: the run restarts, so ``initial_motion`` applies now)."""
        waits = 'initial_motion' in self.names and not ('preload' in self.names or diverged)
        note = INITIAL_MOTION_NOTE if waits else ''
        return change_text(self.old, self.new, self.names) + note


def warm(model, dt, highpass):
    """Compile or load the jitted kernels (sine and topic base) before any timer exists."""
    sim = Simulator(model, dt)
    sim.advance(10, 1)
    base = BaseInput(highpass)
    for i in range(6):
        base.push(i * 1e-4, 0.0, 0.0)
    sim.advance(10, 1, base.fill(0.0, dt, 10))


def decimation(publish_rate, dt):
    """Integration steps (``dt`` s) per sample published at ``publish_rate`` Hz, at least 1."""
    return max(1, int(round(1.0 / (publish_rate * dt))))


@dataclass
class Tick:
    """What one tick integrated: simulated times (s), SAMPLE rows (none if it diverged)."""

    t_before: float
    t_after: float
    samples: np.ndarray
    steps: int
    diverged: bool = False


class Run:
    """The simulator stepped against the wall clock (``now``: perf_counter s), and its counts."""

    def __init__(self, sim, pacer, now):
        self.sim, self.pacer = sim, pacer
        #: The base_accel :class:`~bolt_vib_ros.sim.input.InputFollower` (``None``: sine).
        self.input = None
        #: The :class:`~bolt_vib_ros.sim.generated.GeneratedFollower` (``None``: sine, topic).
        self.generated = None
        #: The sine's statistics window: ``statistics_period`` s (0: one period).
        self.statistics_request = 0.0
        self.paused = self._input_limited = False
        self._status_mark = self.window = None
        self._restart(now)

    def _restart(self, now):
        self.diverged = False
        #: Statistics cycles completed and the mean clamp force (N) of the latest one.
        self.cycles, self.last_cycle_mean = 0, float('nan')
        #: Last sample of the latest chunk (SAMPLE layout), ``None`` before the first.
        self.last_sample = None
        self.new_window(now)

    def new_window(self, now):
        """Start a new diagnostics window at wall time ``now``; return the old one."""
        old, self.window = self.window, diagnostics.Window(now, self.sim.time,
                                                           self.sim.counters)
        return old

    def start_input(self, settings, logger, now):
        """Follow base_accel from now on, holding the base where it is until a sample."""
        self.input = InputFollower(settings, logger, now, self.base_now()[0])

    @property
    def follower(self):
        """What gives the base motion: the topic or generated follower (``None``: the sine)."""
        return self.input if self.input is not None else self.generated

    def set_excitation(self, settings, profile, w_hold):
        """Follow the generated ``profile`` (``None``: sine or topic): the same mode and rate
        goes on live, anything else is a new follower, the base at rest at ``w_hold`` m."""
        self.statistics_request = settings.statistics_period
        gen = self.generated
        if profile is None:
            self.generated = None
        elif (gen is not None and type(gen.profile) is type(profile)
              and gen.rate == settings.excitation_rate):
            gen.update(settings, profile)
        else:
            self.generated = GeneratedFollower(settings, profile, w_hold)

    def base_now(self):
        """Base displacement (m) and velocity (m/s) now: the follower's, or the sine's."""
        if self.follower is not None:
            return self.follower.base_now
        return tuple(self.sim.base_motion(self.sim.time)[:2])

    def statistics_period(self):
        """The statistics window in s for the next chunk (``None``: the sine's period)."""
        if self.generated is not None:
            return self.generated.period()
        return self.statistics_request or None

    def excitation_values(self):
        """The excitation's diagnostics values (closes the generated window's RMS)."""
        gen = self.generated
        if gen is not None:
            gen.take_window()
            return gen.values()
        if self.input is not None:
            return {}
        p = self.sim.params
        return dict(excitation_frequency=f'{p.frequency:.6g}',
                    base_accel_rms_profile=f'{p.accel_amplitude / math.sqrt(2.0):.6g}',
                    statistics_period=f'{self.statistics_request or p.period:.6g}')

    def snapshot(self, now, **node_values):
        """The diagnostics Snapshot up to ``now`` with the node's values; a new window starts."""
        sim, follower = self.sim, self.input
        return diagnostics.Snapshot(
            now=now, window=self.new_window(now), sim_time=sim.time,
            counters=sim.counters.copy(), row=self.last_sample, params=sim.params,
            cycles=self.cycles, last_cycle_mean=self.last_cycle_mean,
            pacing_resyncs=self.pacer.resyncs, dt=sim.dt, paused=self.paused,
            diverged=self.diverged, input=follower,
            input_window=follower.take_window() if follower else {},
            excitation_values=self.excitation_values(), **node_values)

    def status_line(self, now, target_rtf):
        """The periodic status log line, with the factor achieved since the previous one."""
        sim = self.sim
        last, self._status_mark = self._status_mark, (now, sim.time)
        rtf = None if last is None else (sim.time - last[1]) / max(now - last[0], 1e-9)
        return diagnostics.status_line(self, rtf, target_rtf)

    def apply(self, change, model, dt, before, now):
        """Apply a :class:`Change` (input already switched; ``before``: the base (w, wd) before
        it): a new pre-load re-tightens, another change moves the assembly with the base jump;
        a diverged run restarts (returns True)."""
        if change.does('model'):
            self.sim.set_params(model, dt)
        restarted = self.diverged
        after = self.base_now()
        if restarted:
            self.reset(now, *after)
        elif 'preload' in change.names:
            self.retighten(*after)
        else:
            self.shift((after[0] - before[0], after[1] - before[1]))
        if change.does('reanchor'):
            self.pacer.reanchor(now, self.sim.time)
        if self.input is not None:
            self.input.update(change.new)
        return restarted

    def take_input(self, data, start_ns, now):
        """Offer a raw base_accel message to the follower; move with the jump it returns."""
        if self.input is not None:
            self.shift(self.input.take(data, start_ns, self.sim.time, now,
                                       blocked=self.paused or self.diverged))

    def pause(self, paused, now):
        """Hold (the follower's base still) or resume (re-anchored: no lag caught up)."""
        self.paused = paused
        if not paused:
            self.pacer.reanchor(now, self.sim.time)
        elif self.follower is not None and self.follower.live:
            jump = self.follower.end_segment()
            if self.generated is not None:
                self.shift(jump)

    def shift(self, jump):
        """Translate bolt and component rigidly with a base jump ``(dw m, dv m/s)`` (``None``:
        none): the model depends only on relative motion, so every contact state is kept."""
        if jump is None or not any(jump):
            return
        dw, dv = jump
        sb, cb = math.sin(self.sim.params.beta), math.cos(self.sim.params.beta)
        self.sim.state[0:6] += (dw * sb, dw * cb, dw, dv * sb, dv * cb, dv)

    def retighten(self, w, wd):
        """Back to the pre-load at base ``w`` (m), velocity ``wd`` (m/s) if initial_motion base."""
        self.sim.retighten(w)
        if self.sim.params.initial_motion == 'base':
            self.shift((0.0, wd - self.sim.state[5]))

    def reset(self, now, w, wd):
        """Restart pre-loaded at base ``(w, wd)`` (a generated excitation: from its start)."""
        if self.generated is not None:
            self.generated.restart(0.0)
            w, wd = 0.0, 0.0
        self.sim.reset()
        self.retighten(w, wd)
        self._restart(now)
        self.pacer.reanchor(now, self.sim.time)

    def tick(self, now, rtf, decimation):
        """Advance the chunk due at ``now`` at the factor ``rtf``; ``None`` if nothing ran."""
        sim, win, follower = self.sim, self.window, self.follower
        if self.paused or self.diverged:
            win.paused = True
            self.pacer.reanchor(now, sim.time)
            return None
        due = self.pacer.due(now, sim.time, sim.dt, rtf, sim.step_quantum,
                             waiting_for_input=self._input_limited)
        n_steps, base = due, None
        if n_steps <= 0:
            return None
        if follower is not None:
            n_steps, base, jump = follower.steps(n_steps, sim.time, sim.dt, sim.step_quantum,
                                                 now)
            self.shift(jump)
            self._input_limited = n_steps < due
            win.input_limited |= self._input_limited
            if n_steps <= 0:
                if not follower.live:
                    self.pacer.reanchor(now, sim.time)
                return None
        t_before = sim.time
        k0 = time.perf_counter()
        chunk = sim.advance(n_steps, decimation, base, period=self.statistics_period())
        win.kernel_wall += time.perf_counter() - k0
        win.steps += chunk.steps
        if chunk.cycles.shape[0]:
            self.cycles += chunk.cycles.shape[0]
            self.last_cycle_mean = float(chunk.cycles[-1, CYCLE.mean_clamp_force])
        if chunk.diverged:
            self.diverged = win.diverged = True
            if follower is not None and follower.live:
                follower.end_segment()      # input is ignored until recovery
            return Tick(t_before, sim.time, chunk.samples[:0], chunk.steps, diverged=True)
        if chunk.samples.shape[0]:
            self.last_sample = chunk.samples[-1].copy()
            win.samples += chunk.samples.shape[0]
        return Tick(t_before, sim.time, chunk.samples, chunk.steps)

    def account(self, spent, steps):
        """A tick took ``spent`` wall s for ``steps`` steps (pacing and diagnostics)."""
        self.window.chunk_wall_max = max(self.window.chunk_wall_max, spent)
        self.pacer.account(spent, steps)
