"""Integration methods of the bolt model: which step to try, and whether to keep it.

The jitted :func:`advance` integrates ``n_steps`` grid steps of ``dt`` in place, each step by
:func:`.stepper.rk_step`, booked by :func:`.recorder.record`. ``FIXED``: every step is one
grid step (the tests' reference). ``HYBRID`` (the default): on every multiple of ``coarse``
grid steps, one step of ``coarse dt`` is tried where it fits before the chunk end, the next
sample and the cycle end; it is kept only if every stage stayed in the start's switch regime
and no switching function crossed zero and back (:mod:`.switches`), else the block is
crossed with grid steps. No try crosses a block, so chunks of whole blocks give bitwise the
same run (docs/speed.md). Array layouts: :mod:`.layouts`.
"""

import math

import numpy as np
from numba import njit

from bolt_vib_ros.core.layouts import COUNTER as K, STATE as X
from bolt_vib_ros.core.model import A_REGIME, ALL_BITS, P_COS_B, P_OMEGA
from bolt_vib_ros.core.recorder import T_DECIM, close_tally, open_tally, record
from bolt_vib_ros.core.stepper import (
    ALL_STAGES, BASE_SINE, N_STAGES, base_at, derivative, rk_step)
from bolt_vib_ros.core.switches import crossed_between
from bolt_vib_ros.core.tableau import C as _C

FIXED = 0
HYBRID = 1

STATUS_OK = 0
STATUS_DIVERGED = 1     #: the state became non-finite or unphysical

#: Largest |y - w cos(beta)| or |z - w| in m accepted as physical (else: diverged).
MAX_RELATIVE_DISPLACEMENT = 1.0e-2
#: Largest |x| in m accepted (a circumferential travel of 1 m).
MAX_TWIST_DISPLACEMENT = 1.0
#: Grid steps after which sin and cos of omega t are recomputed instead of rotated.
RESYNC_STEPS = 1024

_K_ACCEPTED, _K_COARSE_OK, _K_COARSE_BAD, _K_COARSE_BETWEEN = (
    K.accepted, K.coarse_accepted, K.coarse_rejected, K.coarse_rejected_between)
_X_T, _X_CYCLE_T0, _X_SIN, _X_COS = X.t, X.cycle_t0, X.sin, X.cos
_X_K1, _X_K1_VALID, _X_T_ORIGIN = X.k1_x, X.k1_valid, X.t_origin
_X_STEP_INDEX, _X_REGIME = X.step_index, X.regime


@njit(cache=True, inline='always')
def _physical(y, w, cb):
    """Whether a new state is finite and the bolt and component are near the base."""
    for c in range(6):
        if not math.isfinite(y[c]):
            return False
    return (abs(y[1] - w * cb) <= MAX_RELATIVE_DISPLACEMENT
            and abs(y[2] - w) <= MAX_RELATIVE_DISPLACEMENT
            and abs(y[0]) <= MAX_TWIST_DISPLACEMENT)


@njit(cache=True, nogil=True)
def advance(state, p, dt, n_steps, period, decimation, base_mode, table_w, table_wd,
            table_wdd, counters, cycle_acc, samples, cycles, method, coarse):
    """Integrate ``n_steps`` grid steps of ``dt`` (s) in place.

    ``p``: ``BoltParameters.to_array()``; ``period``: a statistics cycle in s; a sample row
    every ``decimation`` grid steps (0: none); ``base_mode``: ``BASE_SINE`` or ``BASE_TABLE``
    (``table_*``: base at the ``n_steps + 1`` grid boundaries, m, m/s, m/s^2); ``method``:
    ``FIXED`` or ``HYBRID`` with blocks of ``coarse`` grid steps (a power of two).

    :returns: ``(grid steps done, sample rows, cycle rows, status)``. On ``STATUS_DIVERGED``
        the state is left at the last finite, physical step.
    """
    s = state[:6].copy()
    y = np.empty(6)
    K = np.empty((N_STAGES, 6))
    last = N_STAGES - 1
    t = state[_X_T]
    omega = p[P_OMEGA]
    cb = p[P_COS_B]
    size = coarse if method == HYBRID else 1
    # Rotations by omega C[i] k dt for the steps of k grid steps.
    rot_c = np.empty((size + 1, N_STAGES))
    rot_s = np.empty((size + 1, N_STAGES))
    for k in range(1, size + 1):
        for i in range(N_STAGES):
            rot_c[k, i] = math.cos(omega * _C[i] * dt * k)
            rot_s[k, i] = math.sin(omega * _C[i] * dt * k)
    if state[_X_K1_VALID] == 0.0 or base_mode != BASE_SINE:
        if state[_X_K1_VALID] == 0.0:
            state[_X_T_ORIGIN] = t
            state[_X_STEP_INDEX] = 0.0
        sn = math.sin(omega * t)
        cs = math.cos(omega * t)
        w, wd, wdd = base_at(base_mode, p, sn, cs, 1.0, 0.0, 0.0, table_w, table_wd,
                             table_wdd)
        regime = derivative(p, s, K, 0, w, wd, wdd)[A_REGIME]
    else:
        sn = state[_X_SIN]
        cs = state[_X_COS]
        K[0] = state[_X_K1:_X_K1 + 6]
        regime = int(state[_X_REGIME])
    origin = state[_X_T_ORIGIN]
    index = int(state[_X_STEP_INDEX])
    index0 = index
    end = index + n_steps
    n_samples = 0
    n_cycles = 0
    status = STATUS_OK
    plain_until = 0     # after a failed try: grid steps up to this index
    # Whole counts in locals, added to ``counters`` at the end (bitwise the same).
    accepted = coarse_ok = coarse_bad = coarse_between = 0
    tally = open_tally(counters, cycle_acc)

    while index < end:
        n = index - index0
        # Try a block if it starts here and ends by the chunk end, the next sample and the
        # cycle end.
        k = 1
        if (index >= plain_until and size > 1 and index % size == 0 and index + size <= end
                and (decimation == 0 or tally[T_DECIM] + size <= decimation)
                and origin + (index + size) * dt <= state[_X_CYCLE_T0] + period + 0.5 * dt):
            k = size
        if k > 1:
            stage, aux, w, wd, wdd = rk_step(p, s, K, y, dt * k, base_mode, sn, cs,
                                             rot_c[k], rot_s[k], float(n), float(k),
                                             table_w, table_wd, table_wdd, regime, ALL_BITS)
            ok = stage == ALL_STAGES and _physical(y, w, cb)
            if ok:
                w0, wd0, wdd0 = base_at(base_mode, p, sn, cs, 1.0, 0.0, float(n), table_w,
                                        table_wd, table_wdd)
                if crossed_between(p, s, K[0], w0, wd0, wdd0, y, K[last], w, wd, wdd,
                                   dt * k):
                    coarse_between += 1
                    ok = False
            elif stage != ALL_STAGES:
                coarse_bad += 1
            if not ok:
                plain_until = index + k
                continue
            coarse_ok += 1
        else:
            stage, aux, w, wd, wdd = rk_step(p, s, K, y, dt, base_mode, sn, cs, rot_c[1],
                                             rot_s[1], float(n), 1.0, table_w, table_wd,
                                             table_wdd, regime, 0)
            if not _physical(y, w, cb):
                status = STATUS_DIVERGED
                break
        for c in range(6):
            s[c] = y[c]
            K[0, c] = K[last, c]
        regime = aux[A_REGIME]
        index += k
        t = origin + index * dt
        if index // RESYNC_STEPS != (index - k) // RESYNC_STEPS:
            sn = math.sin(omega * t)
            cs = math.cos(omega * t)
        else:
            sn, cs = (sn * rot_c[k, last] + cs * rot_s[k, last],
                      cs * rot_c[k, last] - sn * rot_s[k, last])
        accepted += 1
        n_samples, n_cycles, tally = record(state, counters, cycle_acc, samples, cycles,
                                            n_samples, n_cycles, tally, aux, s, w, t, dt,
                                            period, decimation, k)

    close_tally(counters, cycle_acc, tally)
    counters[_K_ACCEPTED] += accepted
    counters[_K_COARSE_OK] += coarse_ok
    counters[_K_COARSE_BAD] += coarse_bad
    counters[_K_COARSE_BETWEEN] += coarse_between
    state[:6] = s
    state[_X_K1:_X_K1 + 6] = K[0]
    state[_X_T] = t
    state[_X_SIN] = sn
    state[_X_COS] = cs
    state[_X_STEP_INDEX] = index
    state[_X_REGIME] = regime
    state[_X_K1_VALID] = 1.0
    return index - index0, n_samples, n_cycles, status
