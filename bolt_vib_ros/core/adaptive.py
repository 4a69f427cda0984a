"""Adaptive Dormand-Prince 5(4) integration of the bolt model with switch location.

:func:`advance` has the same arguments, outputs and in-place arrays as
:func:`bolt_vib_ros.core.integrator.advance` plus ``rtol, atol, h_max,
h_event`` and a small float array ``astate`` (``N_ASTATE``) that carries the
step size and the step statistics between calls. ``n_steps`` and
``decimation`` keep their meaning in units of the grid step ``dt``: a call
integrates ``n_steps * dt`` seconds, and samples and cycle ends fall on the
same grid times as with the fixed-step kernel (steps are shortened to land
exactly on them, so the sample grid is uniform in time and no dense output
is needed).

Step control:

* local error: the embedded 4th-order estimate, ``max_i |err_i| / (atol_i + rtol
  max(|s_i|, |s_new_i|))`` <= 1, with ``atol_i = atol`` (m) for the positions
  and ``atol * VELOCITY_SCALE`` (m/s) for the velocities; standard controller
  ``h *= clip(0.9 err^-1/5, 0.2, 5)``; ``h <= h_max`` (the stability bound);
* switches: the *regime* (which side of +-v_min each friction velocity is, and
  which of the four contacts are penetrated; :func:`_regime`) is evaluated at
  all seven stage states. A step whose stages do not all share the start
  regime is rejected unless ``h <= h_event``; the retry lands just before the
  estimated switching time (the switching functions are linear in the state,
  so the crossing is interpolated from the start and the first stage that
  changed); a step of at most ``h_event`` then crosses the switch. The Karnopp
  friction force jumps at +-v_min, so this keeps the stages of a full step on
  one side of every discontinuity.

Counters and per-cycle statistics are weighted by time: the "step" counters
(``K_STEPS``, ``K_CONTACT_*``, ``K_STICK_*``, ...) count grid steps ``dt`` of
simulated time (fractions carry over in ``astate``), the cycle means are
trapezoidal time averages, and the event counters (separations,
transitions) count events at accepted step ends.
"""

import math

import numpy as np
from numba import njit

from bolt_vib_ros.core import integrator as ig
from bolt_vib_ros.core.integrator import (
    _A10, _A20, _A21, _A30, _A31, _A32, _A40, _A41, _A42, _A43, _A50, _A51, _A52, _A53,
    _A54, _B0, _B2, _B3, _B4, _B5, _E0, _E2, _E3, _E4, _E5, _E6)
from bolt_vib_ros.core.model import (
    MODE_SLIP, MODE_STICK, P_ACCEL, P_COS_B, P_D_O, P_DELTA_I0, P_FROZEN, P_G, P_INV_K_H,
    P_INV_K_T, P_K_H, P_K_I, P_M_B, P_M_C, P_OMEGA, P_SIN_B, P_TWIST_GAIN, P_V_MIN, P_W0,
    bolt_forces)

#: Velocity tolerance per position tolerance, 1/s (atol_v = atol * VELOCITY_SCALE).
VELOCITY_SCALE = 1.0e3

# astate layout.
AS_H = 0              #: step size to try next (0: choose)
AS_ACCEPTED = 1       #: accepted steps (running total)
AS_REJECTED = 2       #: steps rejected by the error test
AS_EVENT_REJECTED = 3  #: steps rejected because they straddled a switch
AS_REM = 4            #: 4..12: fractional grid-step carries of the time-weighted counters
N_ASTATE = 16

#: Regime bits located as events when ``h_event > 0`` (the friction dead
#: zones; contacts are continuous in force and left to the error control).
EVENT_MASK = 15

_C1, _C2, _C3, _C4 = 0.2, 0.3, 0.8, 8.0 / 9.0
# Counters weighted by time, in the order of the AS_REM carries.
_TIME_COUNTERS = (ig.K_STEPS, ig.K_CONTACT_THREAD, ig.K_CONTACT_HEAD, ig.K_CONTACT_BASE,
                  ig.K_STICK_THREAD, ig.K_SLIP_THREAD, ig.K_STICK_HEAD, ig.K_SLIP_HEAD,
                  ig.K_LOWER_FLANK)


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


@njit(cache=True)
def _base_at(mode, p, sn, cs, omega, tau, t_local, dt, n_tab, table_w, table_wd, table_wdd):
    """Base (w, w', w'') at ``tau`` seconds after the step start.

    Sine: ``sn, cs`` are sin, cos of omega t at the step start. Table: linear
    interpolation of the grid values, ``t_local`` is the step start relative
    to the chunk start.
    """
    if mode == ig.BASE_SINE:
        ds, dc = _sincos_small(omega * tau)
        s = sn * dc + cs * ds
        c = cs * dc - sn * ds
        return p[P_W0] * s, p[P_W0] * omega * c, -p[P_ACCEL] * s
    u = (t_local + tau) / dt
    n = int(math.floor(u))
    if n < 0:
        n = 0
    if n > n_tab - 2:
        n = n_tab - 2
    f = u - n
    a = 1.0 - f
    return (a * table_w[n] + f * table_w[n + 1], a * table_wd[n] + f * table_wd[n + 1],
            a * table_wdd[n] + f * table_wdd[n + 1])


@njit(cache=True)
def _switching(p, s, w, wd):
    """The switching functions at state ``s``: (thread slip velocity, head slip
    velocity, head penetration, base penetration, thread penetration)."""
    sb = p[P_SIN_B]
    cb = p[P_COS_B]
    x = s[0]
    if p[P_FROZEN] == 0.0:
        delta_i = p[P_DELTA_I0] - (x - w * sb) * p[P_TWIST_GAIN]
    else:
        delta_i = p[P_DELTA_I0]
    delta_h = (p[P_K_I] * delta_i - p[P_M_C] * p[P_G]) * p[P_INV_K_H]
    delta_t = (p[P_K_H] * delta_h - p[P_M_B] * p[P_G]) * p[P_INV_K_T] * cb
    return (s[3] - wd * sb, s[3] * cb - s[4] * sb, s[2] + delta_h - s[1] * cb - x * sb,
            w + delta_i - s[2], s[1] + delta_t - w * cb)


@njit(cache=True)
def _regime(p, s, w, wd, mask):
    """Bit mask of the smooth regime the state is in (see the module docstring)."""
    tv, hv, hp, bp, tp = _switching(p, s, w, wd)
    v = p[P_V_MIN]
    r = 0
    if mask == 0:
        return 0
    if tv > v:
        r |= 1
    elif tv < -v:
        r |= 2
    if hv > v:
        r |= 4
    elif hv < -v:
        r |= 8
    if hp > 0.0:
        r |= 16
    if bp > 0.0:
        r |= 32
    if tp > 0.0:
        r |= 64
    if -tp - p[P_D_O] > 0.0:
        r |= 128
    return r & mask


@njit(cache=True)
def _crossing_fraction(p, s0, w0, wd0, s1, w1, wd1):
    """Fraction in (0, 1] of the way from s0 to s1 where the first switching
    function that differs in regime crosses its threshold (linear interpolation)."""
    g0 = _switching(p, s0, w0, wd0)
    g1 = _switching(p, s1, w1, wd1)
    v = p[P_V_MIN]
    d_o = p[P_D_O]
    best = 1.0
    for k in range(5):
        a = g0[k]
        b = g1[k]
        if k < 2:
            thresholds = (v, -v)
        elif k < 4:
            thresholds = (0.0, 0.0)
        else:
            thresholds = (0.0, -d_o)
        for th in thresholds:
            da = a - th
            db = b - th
            if (da > 0.0) != (db > 0.0) and da != db:
                f = da / (da - db)
                if 0.0 <= f < best:
                    best = f
    return best


@njit(cache=True)
def _lin(s, h, a0, k0, a1, k1, a2, k2, a3, k3, a4, k4, a5, k5):
    return ig._combine(s, h, a0, k0, a1, k1, a2, k2, a3, k3, a4, k4, a5, k5)


@njit(cache=True)
def _step(p, s, k1, r0, h, mode, sn, cs, omega, t_local, dt, n_tab, tw, twd, twdd,
          rtol, atol, atol_v, mask):
    """One trial Dormand-Prince step.

    :returns: (new state, derivative at it, aux at it, scaled error norm, w at the
        end, c of the first stage whose regime differs from ``r0`` (2.0: none),
        that stage state and its base w, w', and the end regime).
    """
    z = k1
    changed_c = 2.0
    cs_state = s
    cs_w = 0.0
    cs_wd = 0.0

    w, wd, wdd = _base_at(mode, p, sn, cs, omega, _C1 * h, t_local, dt, n_tab, tw, twd, twdd)
    st = _lin(s, h, _A10, k1, 0.0, z, 0.0, z, 0.0, z, 0.0, z, 0.0, z)
    if _regime(p, st, w, wd, mask) != r0:
        changed_c = _C1
        cs_state = st
        cs_w = w
        cs_wd = wd
    k2 = ig._derivative(p, st, w, wd, wdd)[0]

    w, wd, wdd = _base_at(mode, p, sn, cs, omega, _C2 * h, t_local, dt, n_tab, tw, twd, twdd)
    st = _lin(s, h, _A20, k1, _A21, k2, 0.0, z, 0.0, z, 0.0, z, 0.0, z)
    if changed_c > 1.5 and _regime(p, st, w, wd, mask) != r0:
        changed_c = _C2
        cs_state = st
        cs_w = w
        cs_wd = wd
    k3 = ig._derivative(p, st, w, wd, wdd)[0]

    w, wd, wdd = _base_at(mode, p, sn, cs, omega, _C3 * h, t_local, dt, n_tab, tw, twd, twdd)
    st = _lin(s, h, _A30, k1, _A31, k2, _A32, k3, 0.0, z, 0.0, z, 0.0, z)
    if changed_c > 1.5 and _regime(p, st, w, wd, mask) != r0:
        changed_c = _C3
        cs_state = st
        cs_w = w
        cs_wd = wd
    k4 = ig._derivative(p, st, w, wd, wdd)[0]

    w, wd, wdd = _base_at(mode, p, sn, cs, omega, _C4 * h, t_local, dt, n_tab, tw, twd, twdd)
    st = _lin(s, h, _A40, k1, _A41, k2, _A42, k3, _A43, k4, 0.0, z, 0.0, z)
    if changed_c > 1.5 and _regime(p, st, w, wd, mask) != r0:
        changed_c = _C4
        cs_state = st
        cs_w = w
        cs_wd = wd
    k5 = ig._derivative(p, st, w, wd, wdd)[0]

    w, wd, wdd = _base_at(mode, p, sn, cs, omega, h, t_local, dt, n_tab, tw, twd, twdd)
    st = _lin(s, h, _A50, k1, _A51, k2, _A52, k3, _A53, k4, _A54, k5, 0.0, z)
    if changed_c > 1.5 and _regime(p, st, w, wd, mask) != r0:
        changed_c = 1.0
        cs_state = st
        cs_w = w
        cs_wd = wd
    k6 = ig._derivative(p, st, w, wd, wdd)[0]

    new = _lin(s, h, _B0, k1, 0.0, z, _B2, k3, _B3, k4, _B4, k5, _B5, k6)
    r1 = _regime(p, new, w, wd, mask)
    if changed_c > 1.5 and r1 != r0:
        changed_c = 1.0
        cs_state = new
        cs_w = w
        cs_wd = wd
    k7, aux = ig._derivative(p, new, w, wd, wdd)
    err = 0.0
    for c in range(6):
        e = abs(h * (_E0 * k1[c] + _E2 * k3[c] + _E3 * k4[c] + _E4 * k5[c] + _E5 * k6[c]
                     + _E6 * k7[c]))
        sc = abs(s[c])
        if abs(new[c]) > sc:
            sc = abs(new[c])
        tol = (atol if c < 3 else atol_v) + rtol * sc
        e = e / tol
        if e > err:
            err = e
    return new, k7, aux, err, w, changed_c, cs_state, cs_w, cs_wd, r1


@njit(cache=True)
def advance(state, p, dt, n_steps, period, decimation, base_mode, table_w, table_wd,
            table_wdd, counters, cycle_acc, samples, cycles, rtol, atol, h_max, h_event,
            astate):
    """Integrate ``n_steps * dt`` seconds adaptively in place.

    Arguments and return value as :func:`bolt_vib_ros.core.integrator.advance`
    (``steps`` counts grid steps of ``dt``), plus:

    :param rtol, atol: error tolerances (atol in m for positions; velocities use
        ``atol * VELOCITY_SCALE`` m/s).
    :param h_max: largest step in s (the stability bound).
    :param h_event: longest step allowed to straddle a switch, s.
    :param astate: float64 (N_ASTATE,), carried step size and statistics.
    """
    s = (state[0], state[1], state[2], state[3], state[4], state[5])
    omega = p[P_OMEGA]
    cb = p[P_COS_B]
    atol_v = atol * VELOCITY_SCALE
    t_start = state[ig.X_T]
    if state[ig.X_K1_VALID] == 0.0:
        state[ig.X_T_ORIGIN] = t_start
        state[ig.X_STEP_INDEX] = 0.0
    origin = state[ig.X_T_ORIGIN]
    index = int(state[ig.X_STEP_INDEX])
    index0 = index
    end_index = index + n_steps
    n_tab = table_w.shape[0]
    t = t_start
    sn = math.sin(omega * t)
    cs = math.cos(omega * t)
    w, wd, wdd = _base_at(base_mode, p, sn, cs, omega, 0.0, 0.0, dt, n_tab, table_w,
                          table_wd, table_wdd)
    k1, aux = ig._derivative(p, s, w, wd, wdd)
    prev_clamp = aux[3]
    prev_x = s[0]
    mask = EVENT_MASK if h_event > 0.0 else 0
    r0 = _regime(p, s, w, wd, mask)
    h = astate[AS_H]
    if h <= 0.0 or h > h_max:
        h = min(h_max, 10.0 * dt) if dt < h_max else h_max
    inv_dt = 1.0 / dt
    rem = np.empty(9)
    for k in range(9):
        rem[k] = astate[AS_REM + k]
    n_samples = 0
    n_cycles = 0
    STATUS_OK = ig.STATUS_OK
    status = STATUS_OK
    accepted = 0
    rejected = 0
    ev_rejected = 0
    just_rejected = False
    while index < end_index and status == STATUS_OK:
        stop = end_index
        if decimation > 0:
            ks = index + decimation - counters[ig.K_DECIM]
            if ks < stop:
                stop = ks
        kc = int(math.ceil((state[ig.X_CYCLE_T0] + period - 0.5 * dt - origin) * inv_dt
                           - 1e-9))
        if kc <= index:
            kc = index + 1
        if kc < stop:
            stop = kc
        t_stop = origin + stop * dt
        # Adaptive steps from t to t_stop.
        while True:
            rest = t_stop - t
            landing = False
            hh = h
            if hh >= rest * (1.0 - 1e-12):
                hh = rest
                landing = True
            new, k7, aux, err, w, cc, cst, cw, cwd, r1 = _step(
                p, s, k1, r0, hh, base_mode, sn, cs, omega, t - t_start, dt, n_tab, table_w,
                table_wd, table_wdd, rtol, atol, atol_v, mask)
            finite = True
            for c in range(6):
                if not math.isfinite(new[c]):
                    finite = False
            if not finite or err > 1.0:
                if not finite:
                    err = 1e10
                rejected += 1
                just_rejected = True
                fac = 0.9 * err ** -0.2
                if fac < 0.2:
                    fac = 0.2
                h = hh * fac
                if h < 1e-13:
                    status = ig.STATUS_DIVERGED
                    break
                continue
            if cc < 1.5 and hh > h_event:
                # Switch inside the step: land just before it, then cross with a short step.
                ev_rejected += 1
                wst, wdst, _ = _base_at(base_mode, p, sn, cs, omega, 0.0, t - t_start, dt,
                                        n_tab, table_w, table_wd, table_wdd)
                f = _crossing_fraction(p, s, wst, wdst, cst, cw, cwd)
                t_cross = f * cc * hh
                if t_cross > h_event:
                    h = t_cross - 0.5 * h_event
                else:
                    h = h_event
                continue
            if (abs(new[1] - w * cb) > ig.MAX_RELATIVE_DISPLACEMENT
                    or abs(new[2] - w) > ig.MAX_RELATIVE_DISPLACEMENT
                    or abs(new[0]) > ig.MAX_TWIST_DISPLACEMENT):
                status = ig.STATUS_DIVERGED
                break
            # Accept.
            accepted += 1
            s = new
            k1 = k7
            r0 = r1
            if landing:
                t = t_stop
            else:
                t = t + hh
            # Next step size (not grown from a shortened landing or event step).
            fac = 5.0 if err < 1.6e-4 else 0.9 * err ** -0.2
            if fac > 5.0:
                fac = 5.0
            if just_rejected and fac > 1.0:
                fac = 1.0
            just_rejected = False
            hn = hh * fac
            if not landing or hn > h:
                h = hn
            if h > h_max:
                h = h_max
            ds, dc = _sincos_small(omega * hh)
            sn, cs = sn * dc + cs * ds, cs * dc - sn * ds

            clamp = aux[3]
            thread_n = aux[4]
            head_n = aux[5]
            base_n = aux[6]
            thread_mode = aux[9]
            head_mode = aux[10]
            u = hh * inv_dt
            # Time-weighted counters (in grid steps), event counters.
            rem[0] += u
            if thread_mode != 0:
                rem[1] += u
            elif counters[ig.K_PREV_THREAD] != 0:
                counters[ig.K_SEPARATIONS_THREAD] += 1
            if head_mode != 0:
                rem[2] += u
            elif counters[ig.K_PREV_HEAD] != 0:
                counters[ig.K_SEPARATIONS_HEAD] += 1
            base_contact = 1 if base_n > 0.0 else 0
            if base_contact:
                rem[3] += u
            elif counters[ig.K_PREV_BASE] != 0:
                counters[ig.K_SEPARATIONS_BASE] += 1
            if thread_mode == MODE_STICK:
                rem[4] += u
            elif thread_mode == MODE_SLIP:
                rem[5] += u
            if head_mode == MODE_STICK:
                rem[6] += u
            elif head_mode == MODE_SLIP:
                rem[7] += u
            if aux[11] > 0.0:
                rem[8] += u
            pt = counters[ig.K_PREV_THREAD]
            if ((thread_mode == MODE_STICK and pt == MODE_SLIP)
                    or (thread_mode == MODE_SLIP and pt == MODE_STICK)):
                counters[ig.K_TRANSITIONS_THREAD] += 1
            ph = counters[ig.K_PREV_HEAD]
            if ((head_mode == MODE_STICK and ph == MODE_SLIP)
                    or (head_mode == MODE_SLIP and ph == MODE_STICK)):
                counters[ig.K_TRANSITIONS_HEAD] += 1
            counters[ig.K_PREV_THREAD] = int(thread_mode)
            counters[ig.K_PREV_HEAD] = int(head_mode)
            counters[ig.K_PREV_BASE] = base_contact

            # Open-cycle statistics (time weighted, trapezoidal means).
            cycle_acc[ig.A_N] += u
            cycle_acc[ig.A_SUM_CLAMP] += 0.5 * u * (clamp + prev_clamp)
            cycle_acc[ig.A_SUM_X] += 0.5 * u * (s[0] + prev_x)
            prev_clamp = clamp
            prev_x = s[0]
            if clamp < cycle_acc[ig.A_MIN_CLAMP]:
                cycle_acc[ig.A_MIN_CLAMP] = clamp
            if clamp > cycle_acc[ig.A_MAX_CLAMP]:
                cycle_acc[ig.A_MAX_CLAMP] = clamp
            if abs(thread_n) < cycle_acc[ig.A_MIN_THREAD_N]:
                cycle_acc[ig.A_MIN_THREAD_N] = abs(thread_n)
            if head_n < cycle_acc[ig.A_MIN_HEAD_N]:
                cycle_acc[ig.A_MIN_HEAD_N] = head_n
            if base_n < cycle_acc[ig.A_MIN_BASE_N]:
                cycle_acc[ig.A_MIN_BASE_N] = base_n
            if thread_mode != 0:
                cycle_acc[ig.A_CONTACT_THREAD] += u
            if head_mode != 0:
                cycle_acc[ig.A_CONTACT_HEAD] += u
            if base_contact:
                cycle_acc[ig.A_CONTACT_BASE] += u
            if thread_mode == MODE_STICK:
                cycle_acc[ig.A_STICK_THREAD] += u
            elif thread_mode == MODE_SLIP:
                cycle_acc[ig.A_SLIP_THREAD] += u
            if head_mode == MODE_STICK:
                cycle_acc[ig.A_STICK_HEAD] += u
            elif head_mode == MODE_SLIP:
                cycle_acc[ig.A_SLIP_HEAD] += u
            if landing:
                break
        if status != STATUS_OK:
            break
        # Landed on grid index `stop`.
        if decimation > 0:
            counters[ig.K_DECIM] += stop - index
        index = stop
        sn = math.sin(omega * t)
        cs = math.cos(omega * t)
        if t >= state[ig.X_CYCLE_T0] + period - 0.5 * dt:
            nn = cycle_acc[ig.A_N]
            row = cycles[n_cycles]
            row[ig.Y_INDEX] = cycle_acc[ig.A_INDEX]
            row[ig.Y_T_END] = t
            row[ig.Y_MEAN_CLAMP] = cycle_acc[ig.A_SUM_CLAMP] / nn
            row[ig.Y_MIN_CLAMP] = cycle_acc[ig.A_MIN_CLAMP]
            row[ig.Y_MAX_CLAMP] = cycle_acc[ig.A_MAX_CLAMP]
            row[ig.Y_END_CLAMP] = prev_clamp
            row[ig.Y_MEAN_X] = cycle_acc[ig.A_SUM_X] / nn
            row[ig.Y_MIN_THREAD_N] = cycle_acc[ig.A_MIN_THREAD_N]
            row[ig.Y_MIN_HEAD_N] = cycle_acc[ig.A_MIN_HEAD_N]
            row[ig.Y_MIN_BASE_N] = cycle_acc[ig.A_MIN_BASE_N]
            row[ig.Y_CONTACT_THREAD] = cycle_acc[ig.A_CONTACT_THREAD] / nn
            row[ig.Y_CONTACT_HEAD] = cycle_acc[ig.A_CONTACT_HEAD] / nn
            row[ig.Y_CONTACT_BASE] = cycle_acc[ig.A_CONTACT_BASE] / nn
            row[ig.Y_STICK_THREAD] = cycle_acc[ig.A_STICK_THREAD] / nn
            row[ig.Y_SLIP_THREAD] = cycle_acc[ig.A_SLIP_THREAD] / nn
            row[ig.Y_STICK_HEAD] = cycle_acc[ig.A_STICK_HEAD] / nn
            row[ig.Y_SLIP_HEAD] = cycle_acc[ig.A_SLIP_HEAD] / nn
            n_cycles += 1
            cycle_acc[ig.A_INDEX] += 1.0
            ig.reset_accumulators(cycle_acc)
            state[ig.X_CYCLE_T0] += period
        if decimation > 0 and counters[ig.K_DECIM] >= decimation:
            counters[ig.K_DECIM] = 0
            row = samples[n_samples]
            row[ig.S_T] = t
            row[ig.S_CLAMP] = aux[3]
            row[ig.S_X] = s[0]
            row[ig.S_XD] = s[3]
            row[ig.S_Y] = s[1]
            row[ig.S_Z] = s[2]
            row[ig.S_W] = w
            row[ig.S_THREAD_N] = aux[4]
            row[ig.S_HEAD_N] = aux[5]
            row[ig.S_BASE_N] = aux[6]
            row[ig.S_THREAD_F] = aux[7]
            row[ig.S_HEAD_F] = aux[8]
            row[ig.S_THREAD_MODE] = aux[9]
            row[ig.S_HEAD_MODE] = aux[10]
            n_samples += 1
    # Commit whole grid steps of the time-weighted counters.
    for k in range(9):
        whole = math.floor(rem[k] + 1e-9)
        if whole > 0:
            counters[_TIME_COUNTERS[k]] += int(whole)
            rem[k] -= whole
        astate[AS_REM + k] = rem[k]
    astate[AS_H] = h
    astate[AS_ACCEPTED] += accepted
    astate[AS_REJECTED] += rejected
    astate[AS_EVENT_REJECTED] += ev_rejected
    for c in range(6):
        state[c] = s[c]
        state[ig.X_K1 + c] = k1[c]
    state[ig.X_T] = t
    state[ig.X_SIN] = math.sin(omega * t)
    state[ig.X_COS] = math.cos(omega * t)
    state[ig.X_STEP_INDEX] = index
    state[ig.X_K1_VALID] = 1.0
    return index - index0, n_samples, n_cycles, status
