"""Integration methods of the bolt model: step-size choice and acceptance around one stepper.

One jitted :func:`advance` integrates a chunk of ``n_steps`` grid steps of ``dt`` in place;
Python is never called per step. Every method takes its steps with
:func:`.stepper.rk_step` and books them with :func:`.recorder.record`; they differ only in
the step they try and whether they keep it:

* ``FIXED``: every step is one grid step ``dt`` (the reference of the tests).
* ``HYBRID`` (the default): on every multiple of ``coarse`` grid steps, one step of
  ``coarse dt`` is tried and kept only if every stage stayed in the start's switch regime
  and no switching function (:func:`.model.switching`) crossed zero and back between the
  start and the end (a cubic Hermite test on its values and rates). After a failed try,
  ``refine`` = ``LOCATE`` (the default) locates the switch in it (the switching functions
  interpolated between the start and the stage that changed regime), tries up to the grid
  step before it and crosses it with at most ``LOCATE_PLAIN`` plain steps, then tries the
  rest of the block; 0 takes plain steps over the whole try; 1 and 2 try its aligned
  halves. No try crosses a block of ``coarse`` grid steps, so chunks of whole blocks give
  bitwise the same run. Switches are always crossed with ``dt``; docs/speed.md.
* ``ADAPTIVE``: Dormand-Prince 5(4) with the embedded error estimate of the same tableau,
  ``h *= clip(0.9 err^-1/5, 0.2, 5)``, ``h <= h_max``; steps are shortened to land exactly
  on sample times, cycle ends and the chunk end. With ``h_event > 0`` a step whose stages
  leave the start's Karnopp band regime is retried to end just before the crossing
  (interpolated linearly on the switching functions) and the band edge is crossed with a
  step of at most ``h_event`` (off by default: docs/speed.md measures it as slower).

Arrays: ``state`` (``len(STATE)``,), ``counters`` float64 (``len(COUNTER)``,),
``cycle_acc`` (``len(ACCUMULATOR)``,), ``samples`` (capacity, ``len(SAMPLE)``), ``cycles``
(capacity, ``len(CYCLE)``); layouts in :mod:`.layouts`.
"""

import math

import numpy as np
from numba import njit

from bolt_vib_ros.core import tableau
from bolt_vib_ros.core.layouts import COUNTER as K, STATE as X
from bolt_vib_ros.core.model import (
    N_SWITCHING, P_COS_B, P_OMEGA, R_BAND, R_BASE, R_HEAD, R_HEAD_ABOVE, R_HEAD_DEAD, R_LOWER,
    R_THREAD_ABOVE, R_THREAD_DEAD, R_UPPER, bolt_forces, switching, switching_rates)
from bolt_vib_ros.core.recorder import record
from bolt_vib_ros.core.stepper import ALL_STAGES, BASE_SINE, N_STAGES, base_at, rk_step

FIXED = 0
HYBRID = 1
ADAPTIVE = 2

# Kernel status codes.
STATUS_OK = 0
STATUS_DIVERGED = 1

#: Largest |y - w cos(beta)| or |z - w| in m accepted as physical (the bolt or component
#: moved more than 10 mm away from the base: the joint fell apart or the integration
#: diverged).
MAX_RELATIVE_DISPLACEMENT = 1.0e-2
#: Largest |x| in m accepted (a circumferential travel of 1 m).
MAX_TWIST_DISPLACEMENT = 1.0
#: Grid steps after which sin and cos of omega t are recomputed instead of rotated.
RESYNC_STEPS = 1024
#: Velocity tolerance per position tolerance of the adaptive method, 1/s.
VELOCITY_SCALE = 1.0e3
#: Every regime bit: the hybrid method's coarse steps keep all of them.
ALL_BITS = 1023
#: Hybrid ``refine`` mode: locate the switch inside a failed try (docs/speed.md).
LOCATE = 3
#: Plain steps at most that cross a located switch before the next try.
LOCATE_PLAIN = 2

#: The regime bits of each switching function of :func:`.model.switching`.
SWITCH_BITS = (R_THREAD_DEAD | R_THREAD_ABOVE, R_THREAD_DEAD | R_THREAD_ABOVE,
               R_HEAD_DEAD | R_HEAD_ABOVE, R_HEAD_DEAD | R_HEAD_ABOVE, R_UPPER, R_LOWER,
               R_HEAD, R_BASE)

_C = tableau.C
_E = tableau.E
_K_DECIM = K.decim
_K_ACCEPTED = K.accepted
_K_COARSE_OK = K.coarse_accepted
_K_COARSE_BAD = K.coarse_rejected
_K_COARSE_BETWEEN = K.coarse_rejected_between
_K_ERR = K.error_rejected
_K_LOCATED = K.switches_located
_X_T, _X_CYCLE_T0, _X_SIN, _X_COS = X.t, X.cycle_t0, X.sin, X.cos
_X_K1, _X_K1_VALID, _X_T_ORIGIN = X.k1_x, X.k1_valid, X.t_origin
_X_STEP_INDEX, _X_REGIME, _X_H_NEXT = X.step_index, X.regime, X.h_next


@njit(cache=True)
def _sincos_small(a):
    """sin(a), cos(a) by their Taylor series (|a| < 0.1: error < 1e-20); libm otherwise."""
    if abs(a) > 0.1:
        return math.sin(a), math.cos(a)
    a2 = a * a
    s = a * (1.0 - a2 / 6.0 * (1.0 - a2 / 20.0 * (1.0 - a2 / 42.0 * (1.0 - a2 / 72.0))))
    c = 1.0 - a2 / 2.0 * (1.0 - a2 / 12.0 * (1.0 - a2 / 30.0 * (1.0 - a2 / 56.0 * (
        1.0 - a2 / 90.0))))
    return s, c


@njit(cache=True, inline='always')
def _physical(y, w, cb):
    """Whether a new state is finite and the bolt and component are near the base."""
    for c in range(6):
        if not math.isfinite(y[c]):
            return False
    return (abs(y[1] - w * cb) <= MAX_RELATIVE_DISPLACEMENT
            and abs(y[2] - w) <= MAX_RELATIVE_DISPLACEMENT
            and abs(y[0]) <= MAX_TWIST_DISPLACEMENT)


@njit(cache=True, inline='always')
def _hermite_crosses(g0, r0, g1, r1, h):
    """Whether the cubic with values g0, g1 and slopes r0, r1 over a step h has a zero inside
    while g0 and g1 have the same strict sign (a switch that opened and closed in the step)."""
    if g0 == 0.0 or g1 == 0.0 or (g0 > 0.0) != (g1 > 0.0):
        return False
    # p(u) = a u^3 + b u^2 + c u + d on u in [0, 1].
    d0 = r0 * h
    d1 = r1 * h
    a = 2.0 * g0 - 2.0 * g1 + d0 + d1
    b = -3.0 * g0 + 3.0 * g1 - 2.0 * d0 - d1
    c = d0
    # Extrema: 3a u^2 + 2b u + c = 0.
    roots = (-1.0, -1.0)
    if abs(a) < 1e-300:
        if b != 0.0:
            roots = (-c / (2.0 * b), -1.0)
    else:
        disc = b * b - 3.0 * a * c
        if disc >= 0.0:
            q = math.sqrt(disc)
            roots = ((-b + q) / (3.0 * a), (-b - q) / (3.0 * a))
    for u in roots:
        if 0.0 < u < 1.0:
            v = ((a * u + b) * u + c) * u + g0
            if (v > 0.0) != (g0 > 0.0):
                return True
    return False


@njit(cache=True)
def crossed_between(p, s, k0, w0, wd0, wdd0, y, k1, w1, wd1, wdd1, h, hold):
    """Whether a switching function crossed zero and back inside a step from ``s`` to ``y``.

    :param k0, k1: derivatives at the two ends (6,); ``w*, wd*, wdd*`` the base there.
    :param hold: regime bits that matter; switching functions of other bits are skipped
        (``SWITCH_BITS``).
    """
    g0, q0 = switching(p, s[0], s[1], s[2], s[3], s[4], s[5], w0, wd0)
    g1, q1 = switching(p, y[0], y[1], y[2], y[3], y[4], y[5], w1, wd1)
    r0 = switching_rates(p, q0, k0[3], k0[4], wdd0)
    r1 = switching_rates(p, q1, k1[3], k1[4], wdd1)
    for m in range(N_SWITCHING):
        if (SWITCH_BITS[m] & hold) != 0 and _hermite_crosses(g0[m], r0[m], g1[m], r1[m], h):
            return True
    return False


@njit(cache=True)
def crossing_fraction(p, s, w0, wd0, y, w1, wd1, hold):
    """Fraction in (0, 1] of the way from ``s`` to ``y`` where the first switching function
    of the ``hold`` bits that changes sign crosses zero (linear interpolation; 1.0 if none
    does)."""
    g0, _ = switching(p, s[0], s[1], s[2], s[3], s[4], s[5], w0, wd0)
    g1, _ = switching(p, y[0], y[1], y[2], y[3], y[4], y[5], w1, wd1)
    best = 1.0
    for m in range(N_SWITCHING):
        if (SWITCH_BITS[m] & hold) == 0:
            continue
        a = g0[m]
        b = g1[m]
        if (a > 0.0) != (b > 0.0) and a != b:
            f = a / (a - b)
            if 0.0 <= f < best:
                best = f
    return best


@njit(cache=True, nogil=True)
def advance(state, p, dt, n_steps, period, decimation, base_mode, table_w, table_wd,
            table_wdd, counters, cycle_acc, samples, cycles, method, coarse, refine, rtol,
            atol, h_max, h_event, hold):
    """Integrate ``n_steps`` grid steps of ``dt`` (s) in place.

    :param p: packed parameters (``BoltParameters.to_array()``, layout ``PARAMETER``).
    :param period: length of a statistics cycle in s.
    :param decimation: a sample row every ``decimation`` grid steps (0: none).
    :param base_mode: ``BASE_SINE`` or ``BASE_TABLE`` (``table_*``: base at the
        ``n_steps + 1`` grid boundaries, m, m/s, m/s^2).
    :param method: ``FIXED``, ``HYBRID`` or ``ADAPTIVE``.
    :param coarse: hybrid: grid steps per block, the longest try (a power of two unless
        ``refine`` is ``LOCATE``; 1: the fixed step).
    :param refine: hybrid, after a failed coarse try: 0 plain steps over the whole try; 1 try
        its two halves (recursively down to one grid step); 2 the same, but go straight to
        the largest aligned try that ends before the stage that changed regime; ``LOCATE``
        try up to the grid step before the located switch, then plain steps across it.
    :param hold: hybrid: the regime bits (``model.R_*``) a coarse step must keep.
    :param rtol, atol, h_max, h_event: adaptive: tolerances (atol in m for positions,
        ``atol * VELOCITY_SCALE`` m/s for velocities), largest step (s), and the longest step
        allowed to cross a Karnopp band edge (0: no location).
    :returns: ``(grid steps done, sample rows, cycle rows, status)``. On ``STATUS_DIVERGED``
        the state is left at the last finite, physical step.
    """
    s = np.empty(6)
    y = np.empty(6)
    K = np.empty((N_STAGES, 6))
    last = N_STAGES - 1
    for c in range(6):
        s[c] = state[c]
    t = state[_X_T]
    t_start = t
    omega = p[P_OMEGA]
    cb = p[P_COS_B]
    size = coarse if method == HYBRID else 1
    # Rotations by omega C[i] h for the steps of 2^level grid steps.
    top = 0
    while (1 << (top + 1)) <= size:
        top += 1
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
        aux = bolt_forces(p, s[0], s[1], s[2], s[3], s[4], s[5], w, wd, wdd)
        K[0, 0] = s[3]
        K[0, 1] = s[4]
        K[0, 2] = s[5]
        K[0, 3] = aux[0]
        K[0, 4] = aux[1]
        K[0, 5] = aux[2]
        regime = aux[12]
    else:
        sn = state[_X_SIN]
        cs = state[_X_COS]
        for c in range(6):
            K[0, c] = state[_X_K1 + c]
        regime = int(state[_X_REGIME])
    origin = state[_X_T_ORIGIN]
    index = int(state[_X_STEP_INDEX])
    index0 = index
    end = index + n_steps
    n_samples = 0
    n_cycles = 0
    status = STATUS_OK
    # Hybrid: after a failed try of 2^L steps at index i, tries up to 2^(L-1) (refine) or
    # plain steps (no refine) until i + 2^L; a stack of such caps.
    cap_level = np.zeros(top + 2, dtype=np.int64)
    cap_until = np.zeros(top + 2, dtype=np.int64)
    depth = 0
    # Hybrid with LOCATE: the end of the next try (a located switch), plain steps to take.
    locate = method == HYBRID and refine == LOCATE
    cap_end = 0
    plain_left = 0
    loc_block = -1
    # Adaptive.
    h = state[_X_H_NEXT]
    if h <= 0.0 or h > h_max:
        h = min(h_max, 10.0 * dt)
    atol_v = atol * VELOCITY_SCALE
    mask_event = R_BAND if h_event > 0.0 else 0
    just_rejected = False
    rc = np.empty(N_STAGES)
    rs = np.empty(N_STAGES)

    while index < end:
        if method != ADAPTIVE:
            # Fixed and hybrid: steps on the grid, coarse where it fits the grid, the
            # chunk, the next sample and the cycle end.
            n = index - index0
            if locate:
                # Tries end on the block (multiple of `size`), the chunk end, the next
                # sample, the cycle end and a located switch; nothing carries over a block.
                if index // size != loc_block:
                    cap_end = 0
                    plain_left = 0
                k = (index // size + 1) * size - index
                if index + k > end:
                    k = end - index
                if decimation > 0:
                    kd = int(decimation - counters[_K_DECIM] + 0.5)
                    if kd < k:
                        k = kd
                kc = int(math.floor((state[_X_CYCLE_T0] + period + 0.5 * dt - origin) / dt)
                         ) - index
                if kc < k:
                    k = kc
                if cap_end > index and cap_end - index < k:
                    k = cap_end - index
                if plain_left > 0 or k < 1:
                    k = 1
            else:
                while depth > 0 and index >= cap_until[depth - 1]:
                    depth -= 1
                level = top if depth == 0 else cap_level[depth - 1]
                # The largest try of 2^level steps aligned to its size that fits the chunk,
                # the next sample and the cycle end (without refine: the full size or none).
                while level > 0:
                    k = 1 << level
                    if (index % k == 0 and index + k <= end
                            and (decimation == 0 or counters[_K_DECIM] + k <= decimation)
                            and origin + (index + k) * dt
                            <= state[_X_CYCLE_T0] + period + 0.5 * dt):
                        break
                    level = level - 1 if refine else 0
                k = 1 << level
            if k > 1:
                stage, aux, w, wd, wdd = rk_step(p, s, K, y, dt * k, base_mode, sn, cs,
                                                 rot_c[k], rot_s[k], float(n), float(k),
                                                 table_w, table_wd, table_wdd, regime, hold)
                ok = stage == ALL_STAGES and _physical(y, w, cb)
                if ok:
                    w0, wd0, wdd0 = base_at(base_mode, p, sn, cs, 1.0, 0.0, float(n), table_w,
                                            table_wd, table_wdd)
                    if crossed_between(p, s, K[0], w0, wd0, wdd0, y, K[last], w, wd, wdd,
                                       dt * k, hold):
                        counters[_K_COARSE_BETWEEN] += 1.0
                        ok = False
                elif stage != ALL_STAGES:
                    counters[_K_COARSE_BAD] += 1.0
                if not ok and locate:
                    # Where inside the try did the switch happen? Try up to the grid step
                    # before it next, then cross it with plain steps.
                    before = 0
                    if stage != ALL_STAGES:
                        w0, wd0, _ = base_at(base_mode, p, sn, cs, 1.0, 0.0, float(n),
                                             table_w, table_wd, table_wdd)
                        f = crossing_fraction(p, s, w0, wd0, y, w, wd, hold) * _C[stage]
                        if f < _C[stage - 1]:
                            f = _C[stage - 1]
                        before = int(f * k)
                        if before > k - 1:
                            before = k - 1
                    loc_block = index // size
                    if before >= 2:
                        cap_end = index + before
                    else:
                        cap_end = 0
                        plain_left = before + LOCATE_PLAIN
                    continue
                if not ok:
                    cap_level[depth] = level - 1 if refine else 0
                    cap_until[depth] = index + k
                    depth += 1
                    if refine == 2 and stage < ALL_STAGES and level > 1:
                        # The stages before `stage` kept the regime: the switch lies after
                        # C[stage - 1] of the try; the first half fails too unless that is
                        # past its middle, so go straight to the largest aligned try that
                        # ends before it.
                        smooth = _C[stage - 1] * k
                        sub = level - 1
                        while sub > 0 and (1 << sub) > smooth:
                            sub -= 1
                        if sub < level - 1:
                            cap_level[depth] = sub
                            cap_until[depth] = index + (k >> 1)
                            depth += 1
                    continue
                counters[_K_COARSE_OK] += 1.0
                if locate and cap_end == index + k:
                    # Landed just before a located switch: cross it with plain steps.
                    counters[_K_LOCATED] += 1.0
                    cap_end = 0
                    plain_left = LOCATE_PLAIN
                    loc_block = (index + k - 1) // size
            else:
                stage, aux, w, wd, wdd = rk_step(p, s, K, y, dt, base_mode, sn, cs, rot_c[1],
                                                 rot_s[1], float(n), 1.0, table_w, table_wd,
                                                 table_wdd, regime, 0)
                if not _physical(y, w, cb):
                    status = STATUS_DIVERGED
                    break
                if plain_left > 0:
                    plain_left -= 1
                    if (aux[12] & hold) != (regime & hold):
                        plain_left = 0   # the switch is crossed: try again
            for c in range(6):
                s[c] = y[c]
                K[0, c] = K[last, c]
            regime = aux[12]
            index += k
            t = origin + index * dt
            if index // RESYNC_STEPS != (index - k) // RESYNC_STEPS:
                sn = math.sin(omega * t)
                cs = math.cos(omega * t)
            else:
                sn, cs = (sn * rot_c[k, last] + cs * rot_s[k, last],
                          cs * rot_c[k, last] - sn * rot_s[k, last])
            counters[_K_ACCEPTED] += 1.0
            n_samples, n_cycles = record(state, counters, cycle_acc, samples, cycles,
                                         n_samples, n_cycles, aux, s, w, t, dt, period,
                                         decimation, float(k))
            continue

        # Adaptive: the next grid index a step must land on (sample, cycle end, chunk end).
        stop = end
        if decimation > 0:
            ks = index + int(round(decimation - counters[_K_DECIM]))
            if ks < stop:
                stop = ks
        kc = int(math.ceil((state[_X_CYCLE_T0] + period - 0.5 * dt - origin) / dt - 1e-9))
        if kc <= index:
            kc = index + 1
        if kc < stop:
            stop = kc
        t_stop = origin + stop * dt
        while True:
            rest = t_stop - t
            landing = False
            hh = h
            if hh >= rest * (1.0 - 1e-12):
                hh = rest
                landing = True
            for i in range(N_STAGES):
                rs[i], rc[i] = _sincos_small(omega * _C[i] * hh)
            stage, aux, w, wd, wdd = rk_step(p, s, K, y, hh, base_mode, sn, cs, rc, rs,
                                             (t - t_start) / dt, hh / dt, table_w, table_wd,
                                             table_wdd, regime,
                                             mask_event if hh > h_event else 0)
            if stage != ALL_STAGES:
                # A band edge inside: land just before it, then cross with a short step.
                counters[_K_LOCATED] += 1.0
                w0, wd0, _ = base_at(base_mode, p, sn, cs, 1.0, 0.0, (t - t_start) / dt,
                                     table_w, table_wd, table_wdd)
                f = crossing_fraction(p, s, w0, wd0, y, w, wd, ALL_BITS)
                t_cross = f * _C[stage] * hh
                h = t_cross - 0.5 * h_event if t_cross > h_event else h_event
                continue
            err = 0.0
            for c in range(6):
                e = 0.0
                for j in range(N_STAGES):
                    e += _E[j] * K[j, c]
                e = abs(hh * e)
                sc = max(abs(s[c]), abs(y[c]))
                e /= (atol if c < 3 else atol_v) + rtol * sc
                if not e <= err:
                    err = e
            if not err <= 1.0:
                if not math.isfinite(err):
                    err = 1e10
                counters[_K_ERR] += 1.0
                just_rejected = True
                h = hh * max(0.2, 0.9 * err ** -0.2)
                if h < 1e-13:
                    status = STATUS_DIVERGED
                    break
                continue
            if not _physical(y, w, cb):
                status = STATUS_DIVERGED
                break
            for c in range(6):
                s[c] = y[c]
                K[0, c] = K[last, c]
            regime = aux[12]
            t = t_stop if landing else t + hh
            fac = 5.0 if err < 1.6e-4 else min(5.0, 0.9 * err ** -0.2)
            if just_rejected and fac > 1.0:
                fac = 1.0
            just_rejected = False
            if not landing or hh * fac > h:
                h = min(h_max, hh * fac)
            sn, cs = sn * rc[last] + cs * rs[last], cs * rc[last] - sn * rs[last]
            counters[_K_ACCEPTED] += 1.0
            n_samples, n_cycles = record(state, counters, cycle_acc, samples, cycles,
                                         n_samples, n_cycles, aux, s, w, t, dt, period,
                                         decimation, hh / dt)
            if landing:
                break
        if status != STATUS_OK:
            break
        index = stop
        sn = math.sin(omega * t)
        cs = math.cos(omega * t)

    for c in range(6):
        state[c] = s[c]
        state[_X_K1 + c] = K[0, c]
    state[_X_T] = t
    state[_X_SIN] = sn
    state[_X_COS] = cs
    state[_X_STEP_INDEX] = index
    state[_X_REGIME] = regime
    state[_X_H_NEXT] = h
    state[_X_K1_VALID] = 1.0
    return index - index0, n_samples, n_cycles, status
