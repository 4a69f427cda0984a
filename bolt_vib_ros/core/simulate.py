"""Python API of the model core: a resumable :class:`Simulator` and :func:`simulate`.

Example (no ROS needed)::

    from bolt_vib_ros.core import BoltParameters, simulate
    result = simulate(BoltParameters(preload=45.0), cycles=3000)
    print(result.steady.clamp_force, result.steady.change_pct)

Initial condition (not stated in the paper, docs/model.md): the assembly at rest in its
pre-loaded equilibrium, x = y = z = 0, when the base starts to move at t = 0.
"""

from dataclasses import dataclass
import math
import time

import numpy as np

from bolt_vib_ros.core import methods
from bolt_vib_ros.core.layouts import ACCUMULATOR, COUNTER, CYCLE, SAMPLE, STATE
from bolt_vib_ros.core.model import A_CLAMP, bolt_forces
from bolt_vib_ros.core.parameters import BoltParameters, ParameterError, PARAMETERS
from bolt_vib_ros.core.recorder import reset_accumulators
from bolt_vib_ros.core.stepper import BASE_SINE, BASE_TABLE
from bolt_vib_ros.core.steady import detect_steady_state

#: Default integration step in s (the parameter table's ``dt``; docs/model.md).
DEFAULT_DT = PARAMETERS['dt'].default

#: Integration methods (:mod:`.methods`, docs/speed.md): ``'hybrid'`` (the default: the grid
#: step, ``coarse`` at once while no switch is crossed) and ``'fixed'`` (the tests' reference).
METHODS = ('fixed', 'hybrid')
_METHOD_CODES = {'fixed': methods.FIXED, 'hybrid': methods.HYBRID}
DEFAULT_METHOD = 'hybrid'
#: Grid steps merged by the hybrid method where the model is smooth (at most: the stability
#: bound caps it, :attr:`Simulator.step_quantum`); why 8, docs/speed.md.
DEFAULT_COARSE = 8


@dataclass
class Chunk:
    """Output of one :meth:`Simulator.advance` call: the ``SAMPLE`` rows, the rows of the
    completed cycles (``CYCLE``), the steps taken and whether it stopped on a non-finite or
    unphysical state."""

    samples: np.ndarray
    cycles: np.ndarray
    steps: int
    diverged: bool


class Simulator:
    """Resumable integration of one bolt assembly with ``params`` at the step ``dt`` s
    (checked against the stability bound) from ``t0`` s, by ``method`` (:data:`METHODS`;
    ``coarse``: :attr:`step_quantum`). ``state``, ``counters`` and ``cycle_acc`` are the
    kernel's in-place arrays (layouts ``STATE``, ``COUNTER``, ``ACCUMULATOR``)."""

    def __init__(self, params=None, dt=DEFAULT_DT, t0=0.0, method=None,
                 coarse=DEFAULT_COARSE):
        self.method = DEFAULT_METHOD if method is None else method
        if self.method not in METHODS:
            raise ParameterError(f'method must be one of {METHODS}, not {method!r}')
        if int(coarse) < 1:
            raise ParameterError(f'coarse must be a positive integer, not {coarse!r}')
        self.coarse = int(coarse)
        self.state = np.zeros(len(STATE))
        self.counters = np.zeros(len(COUNTER))
        self.cycle_acc = np.zeros(len(ACCUMULATOR))
        self._empty = np.zeros(1)
        self.set_params(BoltParameters() if params is None else params, dt)
        self.reset(t0)

    @property
    def step_quantum(self):
        """The hybrid method's coarse factor: ``coarse`` rounded down to a power of two and to
        the stability bound ``max_stable_dt() / dt``. No coarse step crosses the end of an
        :meth:`advance` call, so chunks of a multiple of it are bitwise one long call."""
        if self.method != 'hybrid':
            return 1
        limit = max(1, min(self.coarse, int(self.params.max_stable_dt() / self.dt)))
        return 1 << (limit.bit_length() - 1)

    @property
    def time(self):
        """Simulated time in s."""
        return float(self.state[STATE.t])

    def clamp_force(self):
        """Clamp force F_c in N at the current state (base still at its current phase)."""
        w, wd, wdd = self.base_motion(self.time)
        s = self.state
        return bolt_forces(self._p, s[0], s[1], s[2], s[3], s[4], s[5], w, wd, wdd)[A_CLAMP]

    def base_motion(self, t):
        """Sine base motion (w, w', w'') at time t in s (m, m/s, m/s^2)."""
        p = self.params
        phase = p.omega * t
        return (p.w0 * math.sin(phase), p.w0 * p.omega * math.cos(phase),
                -p.accel_amplitude * math.sin(phase))

    def reset(self, t0=None):
        """Restart from the pre-loaded state at rest at ``t0`` s (``None``: now), counters
        and statistics cleared."""
        t = self.time if t0 is None else float(t0)
        self.state[:] = 0.0
        self.state[STATE.t] = t
        self.state[STATE.cycle_t0] = t
        self.retighten(self.base_motion(t)[0])
        self.counters[:] = 0
        self.counters[[COUNTER.prev_thread, COUNTER.prev_head, COUNTER.prev_base]] = 1
        self.cycle_acc[:] = 0.0
        reset_accumulators(self.cycle_acc)

    def retighten(self, w=0.0):
        """Put the joint back to its pre-loaded state (F_c = P) without changing time: x =
        w sin(beta), y = w cos(beta), z = w for a base at ``w`` (m), at rest (``initial_motion
        = 'rest'``) or with the sine base's velocity now (``'base'``)."""
        p = self.params
        sb, cb = math.sin(p.beta), math.cos(p.beta)
        v = self.base_motion(self.time)[1] if p.initial_motion == 'base' else 0.0
        self.state[0:6] = (w * sb, w * cb, w, v * sb, v * cb, v)
        self.state[STATE.k1_valid] = 0.0
        self.diverged = False

    def set_params(self, params, dt=None):
        """Swap in new parameters (and step) without resetting the state."""
        if not isinstance(params, BoltParameters):
            raise ParameterError('params must be a BoltParameters instance')
        new_dt = params.check_dt(self.dt if dt is None else dt)
        self.params = params
        self.dt = new_dt
        self._p = params.to_array()
        self.state[STATE.k1_valid] = 0.0

    def advance(self, n_steps, decimation=0, base=None, period=None):
        """Integrate ``n_steps`` steps of ``dt`` in one jitted call, a sample row every
        ``decimation`` steps (0: none), into a :class:`Chunk`. ``base``: ``None`` for the
        sine, or three arrays (w m, w' m/s, w'' m/s^2) at the ``n_steps + 1`` boundaries;
        ``period``: statistics cycle in s (``None``: ``1 / frequency``)."""
        n_steps = int(n_steps)
        if n_steps < 0:
            raise ValueError('n_steps must be >= 0')
        if self.diverged:
            return Chunk(np.zeros((0, len(SAMPLE))), np.zeros((0, len(CYCLE))), 0, True)
        decimation = int(decimation)
        n_sample_cap = n_steps // decimation + 1 if decimation > 0 else 1
        period = self.params.period if period is None else float(period)
        if not period > 0.0:
            raise ValueError(f'period must be > 0 s, got {period!r}')
        n_cycle_cap = int(n_steps * self.dt / period) + 2
        samples = np.empty((n_sample_cap, len(SAMPLE)))
        cycles = np.empty((n_cycle_cap, len(CYCLE)))
        if base is None:
            mode = BASE_SINE
            bw = bwd = bwdd = self._empty
        else:
            mode = BASE_TABLE
            bw, bwd, bwdd = (np.ascontiguousarray(a, dtype=np.float64) for a in base)
            if not (bw.size == bwd.size == bwdd.size == n_steps + 1):
                raise ValueError('base arrays must have n_steps + 1 entries')
        steps, ns, nc, status = methods.advance(
            self.state, self._p, self.dt, n_steps, period, decimation, mode, bw, bwd, bwdd,
            self.counters, self.cycle_acc, samples, cycles, _METHOD_CODES[self.method],
            self.step_quantum)
        self.diverged = status == methods.STATUS_DIVERGED
        return Chunk(samples[:ns], cycles[:nc], int(steps), self.diverged)


@dataclass
class SimulationResult:
    """Result of :func:`simulate`: rows of ``CYCLE`` and ``SAMPLE``, the
    :class:`~bolt_vib_ros.core.steady.SteadyState` (``None`` if diverged), the wall time and
    the statistics window in s."""

    params: BoltParameters
    dt: float
    cycles: np.ndarray
    samples: np.ndarray
    steady: object
    diverged: bool
    wall_time: float
    window: float = None

    @property
    def cycle_clamp_force(self):
        """Per-cycle mean clamp force in N, shape (n_cycles,)."""
        return self.cycles[:, CYCLE.mean_clamp_force]


#: Cycles per jitted call (the progress granularity); with a generated base at most
#: MAX_TABLE_STEPS steps (three arrays of 8 MB).
CHUNK_CYCLES = 500
MAX_TABLE_STEPS = 1_000_000
#: Cycles :func:`simulate` runs at least before ``stop_when_settled`` may stop it.
MIN_CYCLES = 2000
#: Corner f_c in Hz of a generated base's drift-free integrator (the node's ``input_highpass``).
GENERATED_HIGHPASS = 5.0


def excitation_of(params, excitation):
    """``(profile, rate Hz, window s)`` of ``excitation`` (``{name: value}`` of the table's
    'excitation' rows, the rest their defaults; amplitude and frequency from ``params``);
    profile ``None`` for the analytic sine. :class:`ParameterError` names the parameter."""
    from bolt_vib_ros.core.excitation import profile_from_settings, statistics_period
    values = {n: s.default for n, s in PARAMETERS.items() if s.group == 'excitation'}
    values.update(excitation or {}, accel_amplitude=params.accel_amplitude,
                  frequency=params.frequency)
    requested = values['statistics_period']
    if values['excitation'] == 'sine':      # analytic: no generator rate to resolve it
        return None, 0.0, statistics_period(None, requested) if requested > 0 else params.period
    if values['excitation'] == 'topic':
        raise ParameterError("excitation 'topic' follows base_accel messages: the ROS node's "
                             'only; give one of sine, sweep, random, sine_on_random, shock')
    profile = profile_from_settings(values)
    return profile, float(values['excitation_rate']), statistics_period(profile, requested)


def simulate(params=None, cycles=1000, dt=DEFAULT_DT, sample_rate=0.0, progress=None,
             stop_when_settled=False, method=None, coarse=DEFAULT_COARSE, excitation=None):
    """Integrate ``params`` (default the paper's) from the pre-loaded state for ``cycles``
    excitation periods (statistics windows of a generated ``excitation``,
    :func:`excitation_of`) into a :class:`SimulationResult`, samples at ``sample_rate`` Hz
    (0: none), ``progress(done, total)`` after each chunk. ``stop_when_settled`` stops once
    settled (after :data:`MIN_CYCLES`) and held for a quarter of the cycles it took, at least
    1,000; ``method``, ``coarse``: :class:`Simulator`'s."""
    params = params if params is not None else BoltParameters()
    sim = Simulator(params, dt, method=method, coarse=coarse)
    profile, rate, window = excitation_of(params, excitation)
    period = None if window == params.period else window
    steps_per_cycle = window / sim.dt
    base = None
    chunk_cycles = CHUNK_CYCLES
    if profile is not None:
        from bolt_vib_ros.core.excitation import generator
        from bolt_vib_ros.core.generated_base import GeneratedBase
        base = GeneratedBase(generator(profile, rate), GENERATED_HIGHPASS)
        chunk_cycles = max(1, min(CHUNK_CYCLES, int(MAX_TABLE_STEPS / steps_per_cycle)))
    decimation = max(1, int(round(1.0 / (sample_rate * sim.dt)))) if sample_rate > 0 else 0
    started = time.perf_counter()
    cycle_rows = [np.zeros((0, len(CYCLE)))]
    sample_rows = [np.zeros((0, len(SAMPLE)))]
    done = 0
    total = int(cycles)
    while done < total:
        n = min(chunk_cycles, total - done)
        target_steps = int(round((done + n) * steps_per_cycle)) - int(
            round(done * steps_per_cycle))
        table = None if base is None else base.fill(sim.time, sim.dt, target_steps)
        chunk = sim.advance(target_steps, decimation, table, period=period)
        cycle_rows.append(chunk.cycles)
        sample_rows.append(chunk.samples)
        done += n
        if progress is not None:
            progress(done, total)
        if chunk.diverged:
            break
        if stop_when_settled and done >= MIN_CYCLES:
            series = np.concatenate(cycle_rows)[:, CYCLE.mean_clamp_force]
            st = detect_steady_state(series, params.preload, window)
            held = series.size - st.cycles_to_steady
            if st.settled and held >= max(0.25 * st.cycles_to_steady, 1000):
                break
    all_cycles = np.concatenate(cycle_rows)
    steady = None
    if all_cycles.shape[0] and not sim.diverged:
        steady = detect_steady_state(all_cycles[:, CYCLE.mean_clamp_force], params.preload,
                                     window)
    return SimulationResult(params, sim.dt, all_cycles, np.concatenate(sample_rows), steady,
                            sim.diverged, time.perf_counter() - started, window)
