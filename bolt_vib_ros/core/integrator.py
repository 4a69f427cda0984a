"""Batched fixed-step fifth-order Runge-Kutta integration of the bolt model.

One call of :func:`advance` integrates a whole chunk of steps inside numba and
returns decimated samples and per-cycle statistics; Python is never called
per step. The method is the fifth-order Dormand-Prince formula of
:mod:`bolt_vib_ros.core.tableau` with its first-same-as-last stage, so a step
costs six evaluations of :func:`bolt_vib_ros.core.model.bolt_forces`; the
friction and contact switches are re-evaluated at every stage.

The step is isolated in :func:`_dp_step`; :func:`_dp_step_smooth` is the same
step checked against the model's switch regime, which the hybrid method
(``coarse > 1``, the default) uses for its steps of ``coarse dt`` where the
model is smooth. The adaptive kernel (:mod:`.adaptive`) uses the embedded
error estimate of the same tableau.

Arrays (all float64 unless stated):

* ``state``: shape (``N_STATE``,): ``x, y, z, x', y', z'`` (m, m/s), ``t`` (s),
  start time of the current statistics cycle (s), and the carried values that
  make a run split into chunks bitwise identical to one call (``X_*``); set
  ``state[X_K1_VALID] = 0`` after changing the state or parameters from outside;
* ``counters``: int64, shape (``N_COUNTERS``,): running totals since the last
  reset (steps in contact, stick, slip, separations, transitions), see ``K_*``;
* ``cycle_acc``: shape (``N_CYCLE_ACC``,): accumulators of the open cycle;
* ``samples``: shape (capacity, ``N_SAMPLE``): one row per ``decimation``
  steps, columns ``S_*``;
* ``cycles``: shape (capacity, ``N_CYCLE``): one row per completed
  excitation period, columns ``Y_*``.
"""

import math

import numpy as np
from numba import njit

from bolt_vib_ros.core import tableau
from bolt_vib_ros.core.layouts import COUNTER, CYCLE, SAMPLE
from bolt_vib_ros.core.model import (
    MODE_SLIP, MODE_STICK, P_ACCEL, P_COS_B, P_OMEGA, P_W0, bolt_forces)

# State vector layout.
X_T = 6            #: simulated time in s
X_CYCLE_T0 = 7     #: start time of the open statistics cycle in s
X_SIN = 8          #: sin(omega t) carried from step to step
X_COS = 9          #: cos(omega t)
X_K1 = 10          #: 10..15: derivative at the current state (first-same-as-last stage)
X_K1_VALID = 16    #: 1.0 while X_SIN, X_COS and X_K1 belong to the current state
X_T_ORIGIN = 17    #: time of step index 0 in s (t = origin + index dt, no drift)
X_STEP_INDEX = 18  #: steps since the origin
X_REGIME = 19      #: switch regime of the model at the current state (bolt_forces)
N_STATE = 20

# Sample columns, per-cycle columns and counters: derived from core/layouts.py.
S_T = SAMPLE.t
S_CLAMP = SAMPLE.clamp_force
S_X = SAMPLE.x
S_XD = SAMPLE.x_dot
S_Y = SAMPLE.y
S_Z = SAMPLE.z
S_W = SAMPLE.w
S_THREAD_N = SAMPLE.thread_normal_force
S_HEAD_N = SAMPLE.head_normal_force
S_BASE_N = SAMPLE.base_normal_force
S_THREAD_F = SAMPLE.thread_friction_force
S_HEAD_F = SAMPLE.head_friction_force
S_THREAD_MODE = SAMPLE.thread_mode
S_HEAD_MODE = SAMPLE.head_mode
N_SAMPLE = len(SAMPLE)
SAMPLE_COLUMNS = SAMPLE.names

Y_INDEX = CYCLE.cycle
Y_T_END = CYCLE.t_end
Y_MEAN_CLAMP = CYCLE.mean_clamp_force
Y_MIN_CLAMP = CYCLE.min_clamp_force
Y_MAX_CLAMP = CYCLE.max_clamp_force
Y_END_CLAMP = CYCLE.end_clamp_force
Y_MEAN_X = CYCLE.mean_x
Y_MIN_THREAD_N = CYCLE.min_thread_normal_force
Y_MIN_HEAD_N = CYCLE.min_head_normal_force
Y_MIN_BASE_N = CYCLE.min_base_normal_force
Y_CONTACT_THREAD = CYCLE.contact_thread
Y_CONTACT_HEAD = CYCLE.contact_head
Y_CONTACT_BASE = CYCLE.contact_base
Y_STICK_THREAD = CYCLE.stick_thread
Y_SLIP_THREAD = CYCLE.slip_thread
Y_STICK_HEAD = CYCLE.stick_head
Y_SLIP_HEAD = CYCLE.slip_head
N_CYCLE = len(CYCLE)
CYCLE_COLUMNS = CYCLE.names

# Open-cycle accumulators.
A_N = 0
A_SUM_CLAMP = 1
A_MIN_CLAMP = 2
A_MAX_CLAMP = 3
A_SUM_X = 4
A_MIN_THREAD_N = 5
A_MIN_HEAD_N = 6
A_MIN_BASE_N = 7
A_CONTACT_THREAD = 8
A_CONTACT_HEAD = 9
A_CONTACT_BASE = 10
A_STICK_THREAD = 11
A_SLIP_THREAD = 12
A_STICK_HEAD = 13
A_SLIP_HEAD = 14
A_INDEX = 15
N_CYCLE_ACC = 16

# Running counters (int64).
K_DECIM = COUNTER.decim
K_STEPS = COUNTER.steps
K_CONTACT_THREAD = COUNTER.contact_thread
K_CONTACT_HEAD = COUNTER.contact_head
K_CONTACT_BASE = COUNTER.contact_base
K_STICK_THREAD = COUNTER.stick_thread
K_SLIP_THREAD = COUNTER.slip_thread
K_STICK_HEAD = COUNTER.stick_head
K_SLIP_HEAD = COUNTER.slip_head
K_LOWER_FLANK = COUNTER.lower_flank
K_SEPARATIONS_THREAD = COUNTER.separations_thread
K_SEPARATIONS_HEAD = COUNTER.separations_head
K_SEPARATIONS_BASE = COUNTER.separations_base
K_TRANSITIONS_THREAD = COUNTER.transitions_thread
K_TRANSITIONS_HEAD = COUNTER.transitions_head
K_PREV_THREAD = COUNTER.prev_thread
K_PREV_HEAD = COUNTER.prev_head
K_PREV_BASE = COUNTER.prev_base
N_COUNTERS = len(COUNTER)

# Base motion sources.
BASE_SINE = 0    #: w = w_0 sin(omega t) generated inside the kernel
BASE_TABLE = 1   #: w, w', w'' given at every step boundary, linear inside the step

# Kernel status codes.
STATUS_OK = 0
STATUS_DIVERGED = 1

#: Largest |y - w cos(beta)| or |z - w| in m accepted as physical (the bolt or
#: component moved more than 10 mm away from the base: the joint fell apart
#: or the integration diverged).
MAX_RELATIVE_DISPLACEMENT = 1.0e-2
#: Largest |x| in m accepted (a circumferential travel of 1 m).
MAX_TWIST_DISPLACEMENT = 1.0

#: Steps after which sin and cos of omega t are recomputed instead of rotated
#: (keeps the rounding drift of the rotation below 1e-13).
RESYNC_STEPS = 1024

_C = tableau.C
_A = tableau.A
_B = tableau.B
_E = tableau.E


@njit(cache=True)
def _base(mode, p, sn, cs, rot_c, rot_s, i, n, span, table_w, table_wd, table_wdd):
    """Base displacement, velocity and acceleration at stage node i of a step.

    For the sine, ``sn, cs`` are sin and cos of omega t at the step start and
    ``rot_c[i], rot_s[i]`` cos and sin of omega c_i h, so that no trigonometric
    function is evaluated per stage. For the table, the step starts at table
    entry n and spans ``span`` entries; the stage at n + c_i span is
    interpolated linearly between its two neighbouring entries.
    """
    if mode == BASE_SINE:
        s = sn * rot_c[i] + cs * rot_s[i]
        c = cs * rot_c[i] - sn * rot_s[i]
        return p[P_W0] * s, p[P_W0] * p[P_OMEGA] * c, -p[P_ACCEL] * s
    pos = _C[i] * span
    j = int(pos)
    if j >= span:
        j = span - 1
    frac = pos - j
    a = 1.0 - frac
    k = n + j
    return (a * table_w[k] + frac * table_w[k + 1],
            a * table_wd[k] + frac * table_wd[k + 1],
            a * table_wdd[k] + frac * table_wdd[k + 1])


# Tableau entries as scalars, so that the unrolled step below folds them into
# constants; the values come from the arrays of bolt_vib_ros.core.tableau.
_A10 = float(_A[1, 0])
_A20, _A21 = float(_A[2, 0]), float(_A[2, 1])
_A30, _A31, _A32 = float(_A[3, 0]), float(_A[3, 1]), float(_A[3, 2])
_A40, _A41, _A42, _A43 = (float(v) for v in _A[4, :4])
_A50, _A51, _A52, _A53, _A54 = (float(v) for v in _A[5, :5])
_B0, _B1, _B2, _B3, _B4, _B5 = (float(v) for v in _B[:6])
_E0, _E1, _E2, _E3, _E4, _E5, _E6 = (float(v) for v in _E)


@njit(cache=True)
def _derivative(p, s, w, wd, wdd):
    """Return (ds/dt as a 6-tuple, auxiliary forces) at state tuple ``s``."""
    r = bolt_forces(p, s[0], s[1], s[2], s[3], s[4], s[5], w, wd, wdd)
    return (s[3], s[4], s[5], r[0], r[1], r[2]), r


@njit(cache=True)
def _combine(s, h, a0, k0, a1, k1, a2, k2, a3, k3, a4, k4, a5, k5):
    """Return s + h (a0 k0 + ... + a5 k5) for 6-tuples."""
    return (s[0] + h * (a0 * k0[0] + a1 * k1[0] + a2 * k2[0] + a3 * k3[0] + a4 * k4[0]
                        + a5 * k5[0]),
            s[1] + h * (a0 * k0[1] + a1 * k1[1] + a2 * k2[1] + a3 * k3[1] + a4 * k4[1]
                        + a5 * k5[1]),
            s[2] + h * (a0 * k0[2] + a1 * k1[2] + a2 * k2[2] + a3 * k3[2] + a4 * k4[2]
                        + a5 * k5[2]),
            s[3] + h * (a0 * k0[3] + a1 * k1[3] + a2 * k2[3] + a3 * k3[3] + a4 * k4[3]
                        + a5 * k5[3]),
            s[4] + h * (a0 * k0[4] + a1 * k1[4] + a2 * k2[4] + a3 * k3[4] + a4 * k4[4]
                        + a5 * k5[4]),
            s[5] + h * (a0 * k0[5] + a1 * k1[5] + a2 * k2[5] + a3 * k3[5] + a4 * k4[5]
                        + a5 * k5[5]))


@njit(cache=True)
def _dp_step(p, s, k1, h, mode, sn, cs, rot_c, rot_s, n, span, table_w, table_wd,
             table_wdd):
    """One Dormand-Prince step of size h from state tuple ``s``.

    :param k1: derivative at the step start (FSAL from the previous step).
    :param sn, cs, rot_c, rot_s, n, span: base motion, see :func:`_base`.
    :returns: (new state, its derivative (the next ``k1``), auxiliary forces at
        the new state, base displacement w at the new state).

    :func:`_dp_step_smooth` is the same step that also checks the regime at
    every stage; the two are kept apart because this one is the hot path of
    the plain steps, where the checks would cost a third of the time.
    """
    z = k1
    w, wd, wdd = _base(mode, p, sn, cs, rot_c, rot_s, 1, n, span, table_w, table_wd,
                       table_wdd)
    k2 = _derivative(p, _combine(s, h, _A10, k1, 0.0, z, 0.0, z, 0.0, z, 0.0, z, 0.0, z),
                     w, wd, wdd)[0]
    w, wd, wdd = _base(mode, p, sn, cs, rot_c, rot_s, 2, n, span, table_w, table_wd,
                       table_wdd)
    k3 = _derivative(p, _combine(s, h, _A20, k1, _A21, k2, 0.0, z, 0.0, z, 0.0, z, 0.0, z),
                     w, wd, wdd)[0]
    w, wd, wdd = _base(mode, p, sn, cs, rot_c, rot_s, 3, n, span, table_w, table_wd,
                       table_wdd)
    k4 = _derivative(p, _combine(s, h, _A30, k1, _A31, k2, _A32, k3, 0.0, z, 0.0, z, 0.0, z),
                     w, wd, wdd)[0]
    w, wd, wdd = _base(mode, p, sn, cs, rot_c, rot_s, 4, n, span, table_w, table_wd,
                       table_wdd)
    k5 = _derivative(p, _combine(s, h, _A40, k1, _A41, k2, _A42, k3, _A43, k4, 0.0, z,
                                 0.0, z), w, wd, wdd)[0]
    w, wd, wdd = _base(mode, p, sn, cs, rot_c, rot_s, 5, n, span, table_w, table_wd,
                       table_wdd)
    k6 = _derivative(p, _combine(s, h, _A50, k1, _A51, k2, _A52, k3, _A53, k4, _A54, k5,
                                 0.0, z), w, wd, wdd)[0]
    new = _combine(s, h, _B0, k1, _B1, k2, _B2, k3, _B3, k4, _B4, k5, _B5, k6)
    w, wd, wdd = _base(mode, p, sn, cs, rot_c, rot_s, 6, n, span, table_w, table_wd,
                       table_wdd)
    k7, aux = _derivative(p, new, w, wd, wdd)
    return new, k7, aux, w


@njit(cache=True)
def _dp_step_smooth(p, s, k1, h, mode, sn, cs, rot_c, rot_s, n, span, table_w, table_wd,
                    table_wdd, regime):
    """One Dormand-Prince step that stops as soon as a stage leaves ``regime``.

    :param k1: derivative at the step start (FSAL from the previous step).
    :param sn, cs, rot_c, rot_s, n, span: base motion, see :func:`_base`.
    :param regime: switch regime of the model at the step start (``bolt_forces``).
    :returns: (new state, its derivative, auxiliary forces at the new state,
        base displacement w at the new state, whether every stage and the new
        state are in ``regime``, i.e. the step crossed no switch; if not, the
        other values are meaningless).
    """
    z = k1
    w, wd, wdd = _base(mode, p, sn, cs, rot_c, rot_s, 1, n, span, table_w, table_wd,
                       table_wdd)
    k2, r = _derivative(p, _combine(s, h, _A10, k1, 0.0, z, 0.0, z, 0.0, z, 0.0, z, 0.0, z),
                        w, wd, wdd)
    same = r[12] == regime
    if not same:
        return s, k1, r, w, False
    w, wd, wdd = _base(mode, p, sn, cs, rot_c, rot_s, 2, n, span, table_w, table_wd,
                       table_wdd)
    k3, r = _derivative(p, _combine(s, h, _A20, k1, _A21, k2, 0.0, z, 0.0, z, 0.0, z, 0.0, z),
                        w, wd, wdd)
    same = same and r[12] == regime
    if not same:
        return s, k1, r, w, False
    w, wd, wdd = _base(mode, p, sn, cs, rot_c, rot_s, 3, n, span, table_w, table_wd,
                       table_wdd)
    k4, r = _derivative(p, _combine(s, h, _A30, k1, _A31, k2, _A32, k3, 0.0, z, 0.0, z,
                                    0.0, z), w, wd, wdd)
    same = same and r[12] == regime
    if not same:
        return s, k1, r, w, False
    w, wd, wdd = _base(mode, p, sn, cs, rot_c, rot_s, 4, n, span, table_w, table_wd,
                       table_wdd)
    k5, r = _derivative(p, _combine(s, h, _A40, k1, _A41, k2, _A42, k3, _A43, k4, 0.0, z,
                                    0.0, z), w, wd, wdd)
    same = same and r[12] == regime
    if not same:
        return s, k1, r, w, False
    w, wd, wdd = _base(mode, p, sn, cs, rot_c, rot_s, 5, n, span, table_w, table_wd,
                       table_wdd)
    k6, r = _derivative(p, _combine(s, h, _A50, k1, _A51, k2, _A52, k3, _A53, k4, _A54, k5,
                                    0.0, z), w, wd, wdd)
    same = same and r[12] == regime
    if not same:
        return s, k1, r, w, False
    new = _combine(s, h, _B0, k1, _B1, k2, _B2, k3, _B3, k4, _B4, k5, _B5, k6)
    w, wd, wdd = _base(mode, p, sn, cs, rot_c, rot_s, 6, n, span, table_w, table_wd,
                       table_wdd)
    k7, aux = _derivative(p, new, w, wd, wdd)
    same = same and aux[12] == regime
    return new, k7, aux, w, same


@njit(cache=True)
def reset_accumulators(cycle_acc):
    """Open a new statistics cycle."""
    index = cycle_acc[A_INDEX]
    cycle_acc[:] = 0.0
    cycle_acc[A_INDEX] = index
    cycle_acc[A_MIN_CLAMP] = np.inf
    cycle_acc[A_MAX_CLAMP] = -np.inf
    cycle_acc[A_MIN_THREAD_N] = np.inf
    cycle_acc[A_MIN_HEAD_N] = np.inf
    cycle_acc[A_MIN_BASE_N] = np.inf


@njit(cache=True)
def _next_phase(sn, cs, rot_c, rot_s, index, size, phase):
    """sin and cos of omega t after a step of ``size`` grid steps ending at ``index``.

    Rotated by the step's angle (``rot_c, rot_s`` = cos, sin of omega h), and
    recomputed from ``phase`` = omega t whenever the step crosses a multiple of
    ``RESYNC_STEPS``, so that rounding never accumulates.
    """
    if index // RESYNC_STEPS != (index - size) // RESYNC_STEPS:
        return math.sin(phase), math.cos(phase)
    return sn * rot_c + cs * rot_s, cs * rot_c - sn * rot_s


@njit(cache=True)
def _physical(new, w, cb):
    """Whether a new state is finite and the bolt and component are near the base."""
    for c in range(6):
        if not math.isfinite(new[c]):
            return False
    return (abs(new[1] - w * cb) <= MAX_RELATIVE_DISPLACEMENT
            and abs(new[2] - w) <= MAX_RELATIVE_DISPLACEMENT
            and abs(new[0]) <= MAX_TWIST_DISPLACEMENT)


@njit(cache=True, inline='always')
def _record(state, counters, cycle_acc, samples, cycles, n_samples, n_cycles, aux, s, w, t,
            dt, period, decimation, weight):
    """Book one step that ends at time t and stands for ``weight`` grid steps.

    Updates the running counters and the open cycle (closing it when t reaches
    its end), and writes a sample row when the decimation counter is due.
    :returns: (n_samples, n_cycles) after the step.
    """
    clamp = aux[3]
    thread_n = aux[4]
    head_n = aux[5]
    base_n = aux[6]
    thread_mode = aux[9]
    head_mode = aux[10]

    # Running counters.
    counters[K_STEPS] += weight
    if thread_mode != 0:
        counters[K_CONTACT_THREAD] += weight
    elif counters[K_PREV_THREAD] != 0:
        counters[K_SEPARATIONS_THREAD] += 1
    if head_mode != 0:
        counters[K_CONTACT_HEAD] += weight
    elif counters[K_PREV_HEAD] != 0:
        counters[K_SEPARATIONS_HEAD] += 1
    base_contact = 1 if base_n > 0.0 else 0
    if base_contact:
        counters[K_CONTACT_BASE] += weight
    elif counters[K_PREV_BASE] != 0:
        counters[K_SEPARATIONS_BASE] += 1
    if thread_mode == MODE_STICK:
        counters[K_STICK_THREAD] += weight
    elif thread_mode == MODE_SLIP:
        counters[K_SLIP_THREAD] += weight
    if head_mode == MODE_STICK:
        counters[K_STICK_HEAD] += weight
    elif head_mode == MODE_SLIP:
        counters[K_SLIP_HEAD] += weight
    if aux[11] > 0.0:
        counters[K_LOWER_FLANK] += weight
    if ((thread_mode == MODE_STICK and counters[K_PREV_THREAD] == MODE_SLIP)
            or (thread_mode == MODE_SLIP and counters[K_PREV_THREAD] == MODE_STICK)):
        counters[K_TRANSITIONS_THREAD] += 1
    if ((head_mode == MODE_STICK and counters[K_PREV_HEAD] == MODE_SLIP)
            or (head_mode == MODE_SLIP and counters[K_PREV_HEAD] == MODE_STICK)):
        counters[K_TRANSITIONS_HEAD] += 1
    counters[K_PREV_THREAD] = int(thread_mode)
    counters[K_PREV_HEAD] = int(head_mode)
    counters[K_PREV_BASE] = base_contact

    # Open-cycle statistics.
    u = float(weight)
    cycle_acc[A_N] += u
    cycle_acc[A_SUM_CLAMP] += u * clamp
    cycle_acc[A_SUM_X] += u * s[0]
    if clamp < cycle_acc[A_MIN_CLAMP]:
        cycle_acc[A_MIN_CLAMP] = clamp
    if clamp > cycle_acc[A_MAX_CLAMP]:
        cycle_acc[A_MAX_CLAMP] = clamp
    if abs(thread_n) < cycle_acc[A_MIN_THREAD_N]:
        cycle_acc[A_MIN_THREAD_N] = abs(thread_n)
    if head_n < cycle_acc[A_MIN_HEAD_N]:
        cycle_acc[A_MIN_HEAD_N] = head_n
    if base_n < cycle_acc[A_MIN_BASE_N]:
        cycle_acc[A_MIN_BASE_N] = base_n
    if thread_mode != 0:
        cycle_acc[A_CONTACT_THREAD] += u
    if head_mode != 0:
        cycle_acc[A_CONTACT_HEAD] += u
    if base_contact:
        cycle_acc[A_CONTACT_BASE] += u
    if thread_mode == MODE_STICK:
        cycle_acc[A_STICK_THREAD] += u
    elif thread_mode == MODE_SLIP:
        cycle_acc[A_SLIP_THREAD] += u
    if head_mode == MODE_STICK:
        cycle_acc[A_STICK_HEAD] += u
    elif head_mode == MODE_SLIP:
        cycle_acc[A_SLIP_HEAD] += u
    if t >= state[X_CYCLE_T0] + period - 0.5 * dt:
        nn = cycle_acc[A_N]
        row = cycles[n_cycles]
        row[Y_INDEX] = cycle_acc[A_INDEX]
        row[Y_T_END] = t
        row[Y_MEAN_CLAMP] = cycle_acc[A_SUM_CLAMP] / nn
        row[Y_MIN_CLAMP] = cycle_acc[A_MIN_CLAMP]
        row[Y_MAX_CLAMP] = cycle_acc[A_MAX_CLAMP]
        row[Y_END_CLAMP] = clamp
        row[Y_MEAN_X] = cycle_acc[A_SUM_X] / nn
        row[Y_MIN_THREAD_N] = cycle_acc[A_MIN_THREAD_N]
        row[Y_MIN_HEAD_N] = cycle_acc[A_MIN_HEAD_N]
        row[Y_MIN_BASE_N] = cycle_acc[A_MIN_BASE_N]
        row[Y_CONTACT_THREAD] = cycle_acc[A_CONTACT_THREAD] / nn
        row[Y_CONTACT_HEAD] = cycle_acc[A_CONTACT_HEAD] / nn
        row[Y_CONTACT_BASE] = cycle_acc[A_CONTACT_BASE] / nn
        row[Y_STICK_THREAD] = cycle_acc[A_STICK_THREAD] / nn
        row[Y_SLIP_THREAD] = cycle_acc[A_SLIP_THREAD] / nn
        row[Y_STICK_HEAD] = cycle_acc[A_STICK_HEAD] / nn
        row[Y_SLIP_HEAD] = cycle_acc[A_SLIP_HEAD] / nn
        n_cycles += 1
        cycle_acc[A_INDEX] += 1.0
        reset_accumulators(cycle_acc)
        state[X_CYCLE_T0] += period

    # Decimated samples.
    if decimation > 0:
        counters[K_DECIM] += weight
        if counters[K_DECIM] >= decimation:
            counters[K_DECIM] = 0
            row = samples[n_samples]
            row[S_T] = t
            row[S_CLAMP] = clamp
            row[S_X] = s[0]
            row[S_XD] = s[3]
            row[S_Y] = s[1]
            row[S_Z] = s[2]
            row[S_W] = w
            row[S_THREAD_N] = thread_n
            row[S_HEAD_N] = head_n
            row[S_BASE_N] = base_n
            row[S_THREAD_F] = aux[7]
            row[S_HEAD_F] = aux[8]
            row[S_THREAD_MODE] = thread_mode
            row[S_HEAD_MODE] = head_mode
            n_samples += 1
    return n_samples, n_cycles


@njit(cache=True)
def advance(state, p, dt, n_steps, period, decimation, base_mode, table_w, table_wd,
            table_wdd, counters, cycle_acc, samples, cycles, coarse=1):
    """Integrate ``n_steps`` steps of size ``dt`` in place.

    :param state: float64 (N_STATE,), updated in place.
    :param p: packed parameters (``BoltParameters.to_array()``).
    :param dt: step in s.
    :param n_steps: number of steps.
    :param period: length of a statistics cycle in s (the excitation period).
    :param decimation: a sample row every ``decimation`` steps (0: no samples).
    :param base_mode: ``BASE_SINE`` or ``BASE_TABLE``.
    :param table_w, table_wd, table_wdd: base motion at the ``n_steps + 1`` step
        boundaries (m, m/s, m/s^2), used with ``BASE_TABLE``.
    :param counters: int64 (N_COUNTERS,), running totals, updated.
    :param cycle_acc: (N_CYCLE_ACC,), open-cycle accumulators, updated.
    :param samples: (capacity >= n_steps // decimation + 1, N_SAMPLE) output.
    :param cycles: (capacity >= n_steps * dt / period + 2, N_CYCLE) output.
    :param coarse: 1 for the plain fixed step. With ``coarse > 1`` (rounded down
        to a power of two) the kernel first tries one step of ``coarse dt`` on
        its own grid and keeps it if no stage crossed a switch of the model
        (``regime`` unchanged); otherwise it discards it and takes the
        ``coarse`` plain steps of ``dt`` (docs/speed.md).
    :returns: (steps done, sample rows written, cycle rows written, status),
        counting in steps of ``dt``. On ``STATUS_DIVERGED`` the state is left at
        the last finite, physical step.
    """
    s = (state[0], state[1], state[2], state[3], state[4], state[5])
    t0 = state[X_T]
    omega = p[P_OMEGA]
    # Steps dt and (hybrid) dt * 2^top; rotations by omega c_i h for each level.
    top = 0
    if coarse > 1:
        while (1 << (top + 1)) <= coarse:
            top += 1
    rot_c = np.empty((top + 1, 7))
    rot_s = np.empty((top + 1, 7))
    for level in range(top + 1):
        for i in range(7):
            rot_c[level, i] = math.cos(omega * _C[i] * dt * (1 << level))
            rot_s[level, i] = math.sin(omega * _C[i] * dt * (1 << level))
    if state[X_K1_VALID] == 0.0 or base_mode != BASE_SINE:
        if state[X_K1_VALID] == 0.0:
            state[X_T_ORIGIN] = t0
            state[X_STEP_INDEX] = 0.0
        sn = math.sin(omega * t0)
        cs = math.cos(omega * t0)
        w, wd, wdd = _base(base_mode, p, sn, cs, rot_c[0], rot_s[0], 0, 0, 1, table_w,
                           table_wd, table_wdd)
        k1, aux0 = _derivative(p, s, w, wd, wdd)
        regime = aux0[12]
    else:
        sn = state[X_SIN]
        cs = state[X_COS]
        k1 = (state[X_K1], state[X_K1 + 1], state[X_K1 + 2], state[X_K1 + 3],
              state[X_K1 + 4], state[X_K1 + 5])
        regime = int(state[X_REGIME])
    origin = state[X_T_ORIGIN]
    index = int(state[X_STEP_INDEX])
    n_samples = 0
    n_cycles = 0
    status = STATUS_OK
    cb = p[P_COS_B]
    size_coarse = 1 << top
    n = 0
    t = t0
    while n < n_steps:
        # A coarse step where it fits the grid, the chunk, the next sample and
        # the cycle end; it is kept only if no stage crossed a switch.
        trials = 1
        if (top > 0 and index % size_coarse == 0 and n + size_coarse <= n_steps
                and (decimation == 0 or counters[K_DECIM] + size_coarse <= decimation)
                and origin + (index + size_coarse) * dt
                <= state[X_CYCLE_T0] + period + 0.5 * dt):
            new, k7, aux, w, same = _dp_step_smooth(p, s, k1, dt * size_coarse, base_mode,
                                                    sn, cs, rot_c[top], rot_s[top], n,
                                                    size_coarse, table_w, table_wd,
                                                    table_wdd, regime)
            if same and _physical(new, w, cb):
                s = new
                k1 = k7
                n += size_coarse
                index += size_coarse
                t = origin + index * dt
                sn, cs = _next_phase(sn, cs, rot_c[top, 6], rot_s[top, 6], index, size_coarse,
                                     omega * t)
                n_samples, n_cycles = _record(state, counters, cycle_acc, samples, cycles,
                                              n_samples, n_cycles, aux, s, w, t, dt, period,
                                              decimation, size_coarse)
                continue
            trials = size_coarse      # a switch inside: take the plain steps instead
        diverged = False
        for _ in range(trials):
            new, k7, aux, w = _dp_step(p, s, k1, dt, base_mode, sn, cs, rot_c[0], rot_s[0], n,
                                       1, table_w, table_wd, table_wdd)
            if not _physical(new, w, cb):
                diverged = True
                break
            s = new
            k1 = k7
            regime = aux[12]
            n += 1
            index += 1
            t = origin + index * dt
            sn, cs = _next_phase(sn, cs, rot_c[0, 6], rot_s[0, 6], index, 1, omega * t)
            n_samples, n_cycles = _record(state, counters, cycle_acc, samples, cycles,
                                          n_samples, n_cycles, aux, s, w, t, dt, period,
                                          decimation, 1)
        if diverged:
            status = STATUS_DIVERGED
            break
    for c in range(6):
        state[c] = s[c]
        state[X_K1 + c] = k1[c]
    state[X_T] = t
    state[X_SIN] = sn
    state[X_COS] = cs
    state[X_STEP_INDEX] = index
    state[X_REGIME] = regime
    state[X_K1_VALID] = 1.0
    return n, n_samples, n_cycles, status
