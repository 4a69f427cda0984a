"""The per-step bookkeeping of every integration method: counters, cycle statistics, samples.

:func:`record` books one accepted step that ends at time ``t`` and stands for ``weight`` grid
steps of ``dt`` (1 for a plain step, the coarse factor for a hybrid coarse step): running
counters (``layouts.COUNTER``), the open cycle's accumulators (``layouts.ACCUMULATOR``, means
weighted by time with the value at the step end), one ``layouts.CYCLE`` row when ``t``
reaches the cycle end, and one ``layouts.SAMPLE`` row when ``decimation`` grid steps have
passed since the last one. The methods make every step end exactly on sample and cycle
times, so rows fall on the grid ``t_origin + k dt``.

Per step, only locals change: a *tally* tuple (:func:`open_tally`) carries the weighted sums,
the extrema, the steps since the last sample and the run of steps with one contact
*signature* (thread and head mode, base contact, lower flank). The arrays are written when
the signature changes, at a cycle end and at the chunk end (:func:`close_tally`). The step
counts, added a run at a time, are whole numbers below 2**53 and the weighted sums are added
step by step, so every array is bitwise what writing each step would give (docs/speed.md).
"""

import numpy as np
from numba import njit

from bolt_vib_ros.core.layouts import ACCUMULATOR as A, COUNTER as K, CYCLE as Y, SAMPLE as S
from bolt_vib_ros.core.layouts import STATE as X
from bolt_vib_ros.core.model import (
    A_BASE_N, A_CLAMP, A_HEAD_F, A_HEAD_MODE, A_HEAD_N, A_LOWER, A_THREAD_F, A_THREAD_MODE,
    A_THREAD_N, MODE_OPEN, MODE_SLIP, MODE_STICK)

# The kernels cannot read Layout attributes: module constants, from the layouts.
_K_DECIM, _K_STEPS = K.decim, K.steps
_K_CONTACT = (K.contact_thread, K.contact_head, K.contact_base)
_K_SEP = (K.separations_thread, K.separations_head, K.separations_base)
_K_PREV = (K.prev_thread, K.prev_head, K.prev_base)
_K_STICK_T, _K_SLIP_T, _K_STICK_H, _K_SLIP_H = (K.stick_thread, K.slip_thread, K.stick_head,
                                                K.slip_head)
_K_LOWER = K.lower_flank
_K_TRANS_T, _K_TRANS_H = K.transitions_thread, K.transitions_head
_A_N, _A_SUM_CLAMP, _A_MIN_CLAMP, _A_MAX_CLAMP, _A_SUM_X = (A.n, A.sum_clamp, A.min_clamp,
                                                             A.max_clamp, A.sum_x)
_A_MIN_N = (A.min_thread_n, A.min_head_n, A.min_base_n)
_A_CONTACT = (A.contact_thread, A.contact_head, A.contact_base)
_A_STICK_T, _A_SLIP_T, _A_STICK_H, _A_SLIP_H = (A.stick_thread, A.slip_thread, A.stick_head,
                                                A.slip_head)
_A_INDEX = A.cycle_index
_X_CYCLE_T0 = X.cycle_t0


@njit(cache=True)
def reset_accumulators(cycle_acc):
    """Open a new statistics cycle (keeps its index)."""
    index = cycle_acc[_A_INDEX]
    cycle_acc[:] = 0.0
    cycle_acc[_A_INDEX] = index
    cycle_acc[_A_MIN_CLAMP] = np.inf
    cycle_acc[_A_MAX_CLAMP] = -np.inf
    for c in range(3):
        cycle_acc[_A_MIN_N[c]] = np.inf


@njit(cache=True, inline='always')
def _mode_change(mode, prev):
    return ((mode == MODE_STICK and prev == MODE_SLIP)
            or (mode == MODE_SLIP and prev == MODE_STICK))


# The tally (a tuple of locals, see the module docstring): its fields, by position.
T_SIGNATURE, T_RUN, T_DECIM = 0, 1, 2
T_SUM_CLAMP, T_SUM_X, T_MIN_CLAMP, T_MAX_CLAMP = 3, 4, 5, 6
T_MIN_N = (7, 8, 9)


@njit(cache=True, inline='always')
def _lower(value, least):
    """``value`` if below ``least``, else ``least`` (ties keep ``least``, its sign of zero too)."""
    return value if value < least else least


@njit(cache=True, inline='always')
def _signature(thread_mode, head_mode, base_touching, lower):
    """One int for what the step counters count: modes (``MODE_*``, 0-2), base contact and
    lower flank (0 or 1)."""
    return int(thread_mode) + 3 * int(head_mode) + 9 * int(base_touching) + 18 * int(lower)


@njit(cache=True, inline='always')
def _book_run(counters, cycle_acc, signature, run):
    """Add ``run`` grid steps of one ``signature`` to the step counters and the open cycle."""
    if run == 0:
        return
    u = float(run)
    thread_mode = signature % 3
    head_mode = (signature // 3) % 3
    counters[_K_STEPS] += u
    cycle_acc[_A_N] += u
    touching = (thread_mode != MODE_OPEN, head_mode != MODE_OPEN, (signature // 9) % 2 == 1)
    for c in range(3):
        if touching[c]:
            counters[_K_CONTACT[c]] += u
            cycle_acc[_A_CONTACT[c]] += u
    if thread_mode == MODE_STICK:
        counters[_K_STICK_T] += u
        cycle_acc[_A_STICK_T] += u
    elif thread_mode == MODE_SLIP:
        counters[_K_SLIP_T] += u
        cycle_acc[_A_SLIP_T] += u
    if head_mode == MODE_STICK:
        counters[_K_STICK_H] += u
        cycle_acc[_A_STICK_H] += u
    elif head_mode == MODE_SLIP:
        counters[_K_SLIP_H] += u
        cycle_acc[_A_SLIP_H] += u
    if signature >= 18:
        counters[_K_LOWER] += u


@njit(cache=True, inline='always')
def _book_change(counters, thread_mode, head_mode, base_touching):
    """Count the contacts opening and the stick <-> slip changes against the previous step's
    modes (``counters`` ``prev_*``), then make this step the previous one."""
    now = (float(thread_mode), float(head_mode), 1.0 if base_touching else 0.0)
    for c in range(3):
        if now[c] == 0.0 and counters[_K_PREV[c]] != 0.0:
            counters[_K_SEP[c]] += 1.0
    if _mode_change(thread_mode, counters[_K_PREV[0]]):
        counters[_K_TRANS_T] += 1.0
    if _mode_change(head_mode, counters[_K_PREV[1]]):
        counters[_K_TRANS_H] += 1.0
    for c in range(3):
        counters[_K_PREV[c]] = now[c]


@njit(cache=True, inline='always')
def _open_cycle(signature, decim):
    """A tally at the start of a cycle (no step booked yet)."""
    return (signature, 0, decim, 0.0, 0.0, np.inf, -np.inf, np.inf, np.inf, np.inf)


@njit(cache=True, inline='always')
def _store_cycle(cycle_acc, tally):
    """Write the tally's weighted sums and extrema to the open cycle's accumulators."""
    cycle_acc[_A_SUM_CLAMP] = tally[T_SUM_CLAMP]
    cycle_acc[_A_SUM_X] = tally[T_SUM_X]
    cycle_acc[_A_MIN_CLAMP] = tally[T_MIN_CLAMP]
    cycle_acc[_A_MAX_CLAMP] = tally[T_MAX_CLAMP]
    cycle_acc[_A_MIN_N[0]] = tally[T_MIN_N[0]]     # a tuple of mixed types: no loop
    cycle_acc[_A_MIN_N[1]] = tally[T_MIN_N[1]]
    cycle_acc[_A_MIN_N[2]] = tally[T_MIN_N[2]]


@njit(cache=True, inline='always')
def open_tally(counters, cycle_acc):
    """The recorder's locals at a chunk start, read from ``counters`` and ``cycle_acc``."""
    signature = _signature(counters[_K_PREV[0]], counters[_K_PREV[1]], counters[_K_PREV[2]],
                           0.0)
    return (signature, 0, int(counters[_K_DECIM]), cycle_acc[_A_SUM_CLAMP],
            cycle_acc[_A_SUM_X], cycle_acc[_A_MIN_CLAMP], cycle_acc[_A_MAX_CLAMP],
            cycle_acc[_A_MIN_N[0]], cycle_acc[_A_MIN_N[1]], cycle_acc[_A_MIN_N[2]])


@njit(cache=True, inline='always')
def close_tally(counters, cycle_acc, tally):
    """Write the tally back at a chunk end (the open run, the sums, the sample phase)."""
    _book_run(counters, cycle_acc, tally[T_SIGNATURE], tally[T_RUN])
    _store_cycle(cycle_acc, tally)
    counters[_K_DECIM] = float(tally[T_DECIM])


@njit(cache=True, inline='always')
def record(state, counters, cycle_acc, samples, cycles, n_samples, n_cycles, tally, aux, s, w,
           t, dt, period, decimation, weight):
    """Book one step ending at ``t`` (s) that stands for ``weight`` (int) grid steps.

    :param tally: the recorder's locals (:func:`open_tally`, :func:`close_tally`).
    :param aux: the ``bolt_forces`` tuple at the step end; ``s`` its state, ``w`` the base.
    :returns: ``(n_samples, n_cycles, tally)`` after the step.
    """
    clamp = aux[A_CLAMP]
    thread_mode = aux[A_THREAD_MODE]
    head_mode = aux[A_HEAD_MODE]
    base_touching = aux[A_BASE_N] > 0.0
    signature = _signature(thread_mode, head_mode, base_touching, aux[A_LOWER] > 0.0)
    run = tally[T_RUN] + weight
    if signature != tally[T_SIGNATURE]:
        _book_run(counters, cycle_acc, tally[T_SIGNATURE], tally[T_RUN])
        _book_change(counters, thread_mode, head_mode, base_touching)
        run = weight
    u = float(weight)
    normal = (abs(aux[A_THREAD_N]), aux[A_HEAD_N], aux[A_BASE_N])
    decim = tally[T_DECIM]
    if decimation > 0:
        decim += weight
    sample = decimation > 0 and decim >= decimation and n_samples < samples.shape[0]
    if sample:
        decim = 0
    tally = (signature, run, decim, tally[T_SUM_CLAMP] + u * clamp,
             tally[T_SUM_X] + u * s[0], _lower(clamp, tally[T_MIN_CLAMP]),
             clamp if clamp > tally[T_MAX_CLAMP] else tally[T_MAX_CLAMP],
             _lower(normal[0], tally[T_MIN_N[0]]),
             _lower(normal[1], tally[T_MIN_N[1]]), _lower(normal[2], tally[T_MIN_N[2]]))

    if t >= state[_X_CYCLE_T0] + period - 0.5 * dt and n_cycles < cycles.shape[0]:
        _book_run(counters, cycle_acc, signature, run)
        _store_cycle(cycle_acc, tally)
        nn = cycle_acc[_A_N]
        row = cycles[n_cycles]
        row[Y_INDEX] = cycle_acc[_A_INDEX]
        row[Y_T_END] = t
        row[Y_MEAN_CLAMP] = cycle_acc[_A_SUM_CLAMP] / nn
        row[Y_MIN_CLAMP] = cycle_acc[_A_MIN_CLAMP]
        row[Y_MAX_CLAMP] = cycle_acc[_A_MAX_CLAMP]
        row[Y_END_CLAMP] = clamp
        row[Y_MEAN_X] = cycle_acc[_A_SUM_X] / nn
        for c in range(3):
            row[Y_MIN_N[c]] = cycle_acc[_A_MIN_N[c]]
            row[Y_CONTACT[c]] = cycle_acc[_A_CONTACT[c]] / nn
        row[Y_STICK_T] = cycle_acc[_A_STICK_T] / nn
        row[Y_SLIP_T] = cycle_acc[_A_SLIP_T] / nn
        row[Y_STICK_H] = cycle_acc[_A_STICK_H] / nn
        row[Y_SLIP_H] = cycle_acc[_A_SLIP_H] / nn
        n_cycles += 1
        cycle_acc[_A_INDEX] += 1.0
        reset_accumulators(cycle_acc)
        state[_X_CYCLE_T0] += period
        if t >= state[_X_CYCLE_T0] + period - 0.5 * dt:
            # More than a period behind (the period was shortened while a cycle ran): start
            # the next cycle now, not one cycle per step until caught up, which would overrun
            # the caller's n_steps dt / period + 2 rows.
            state[_X_CYCLE_T0] = t
        tally = _open_cycle(signature, decim)

    if sample:
        row = samples[n_samples]
        row[S_T] = t
        row[S_CLAMP] = clamp
        row[S_X] = s[0]
        row[S_XD] = s[3]
        row[S_Y] = s[1]
        row[S_Z] = s[2]
        row[S_W] = w
        row[S_THREAD_N] = aux[A_THREAD_N]
        row[S_HEAD_N] = aux[A_HEAD_N]
        row[S_BASE_N] = aux[A_BASE_N]
        row[S_THREAD_F] = aux[A_THREAD_F]
        row[S_HEAD_F] = aux[A_HEAD_F]
        row[S_THREAD_MODE] = thread_mode
        row[S_HEAD_MODE] = head_mode
        n_samples += 1
    return n_samples, n_cycles, tally


Y_INDEX, Y_T_END, Y_MEAN_CLAMP, Y_MIN_CLAMP, Y_MAX_CLAMP, Y_END_CLAMP, Y_MEAN_X = (
    Y.cycle, Y.t_end, Y.mean_clamp_force, Y.min_clamp_force, Y.max_clamp_force,
    Y.end_clamp_force, Y.mean_x)
Y_MIN_N = (Y.min_thread_normal_force, Y.min_head_normal_force, Y.min_base_normal_force)
Y_CONTACT = (Y.contact_thread, Y.contact_head, Y.contact_base)
Y_STICK_T, Y_SLIP_T, Y_STICK_H, Y_SLIP_H = (Y.stick_thread, Y.slip_thread, Y.stick_head,
                                            Y.slip_head)
S_T, S_CLAMP, S_X, S_XD, S_Y, S_Z, S_W = (S.t, S.clamp_force, S.x, S.x_dot, S.y, S.z, S.w)
S_THREAD_N, S_HEAD_N, S_BASE_N = (S.thread_normal_force, S.head_normal_force,
                                  S.base_normal_force)
S_THREAD_F, S_HEAD_F, S_THREAD_MODE, S_HEAD_MODE = (S.thread_friction_force,
                                                    S.head_friction_force, S.thread_mode,
                                                    S.head_mode)
