"""The per-step bookkeeping of every integration method: counters, cycle statistics, samples.

:func:`record` books one accepted step ending at ``t`` that stands for ``weight`` grid steps:
the counters (``layouts.COUNTER``), the open cycle's accumulators (``ACCUMULATOR``, weighted by
time with the value at the step end), a ``CYCLE`` row at the cycle end and a ``SAMPLE`` row
every ``decimation`` grid steps. Per step only a *tally* of locals changes (sums, extrema,
sample phase, and the run of steps of one contact *signature*); the arrays are written when
the signature changes, at a cycle end and at the chunk end, bitwise what writing each step
would give (docs/speed.md).
"""

import numpy as np
from numba import njit

from bolt_vib_ros.core.layouts import ACCUMULATOR as A, COUNTER as K, CYCLE as Y, SAMPLE as S
from bolt_vib_ros.core.layouts import COUNTED, STATE as X
from bolt_vib_ros.core.model import (
    A_BASE_N, A_CLAMP, A_HEAD_F, A_HEAD_MODE, A_HEAD_N, A_LOWER, A_THREAD_F, A_THREAD_MODE,
    A_THREAD_N, MODE_OPEN, MODE_SLIP, MODE_STICK)

# The kernels cannot read Layout attributes: module constants, from the layouts.
_K_DECIM, _K_STEPS, _K_LOWER = K.decim, K.steps, K.lower_flank
_K_SEP = (K.separations_thread, K.separations_head, K.separations_base)
_K_PREV = (K.prev_thread, K.prev_head, K.prev_base)
_K_TRANS = (K.transitions_thread, K.transitions_head)
_A_N, _A_SUM_CLAMP, _A_MIN_CLAMP, _A_MAX_CLAMP, _A_SUM_X = (A.n, A.sum_clamp, A.min_clamp,
                                                             A.max_clamp, A.sum_x)
_A_MIN_N = (A.min_thread_n, A.min_head_n, A.min_base_n)
_A_INDEX = A.cycle_index
_X_CYCLE_T0 = X.cycle_t0
_COUNTED = tuple(name for name, _ in COUNTED)      # counters, accumulators, cycle fractions
_K_COUNTED = tuple(K.index(n) for n in _COUNTED)
_A_COUNTED = tuple(A.index(n) for n in _COUNTED)
#: Cycle row columns: (column, accumulator) copied, and divided by the steps booked.
_Y_COPY = tuple((Y.index(y), A.index(a)) for y, a in (
    ('cycle', 'cycle_index'), ('min_clamp_force', 'min_clamp'), ('max_clamp_force', 'max_clamp'),
    ('min_thread_normal_force', 'min_thread_n'), ('min_head_normal_force', 'min_head_n'),
    ('min_base_normal_force', 'min_base_n')))
_Y_MEAN = ((Y.mean_clamp_force, A.sum_clamp), (Y.mean_x, A.sum_x)) + tuple(
    (Y.index(n), A.index(n)) for n in _COUNTED)
_Y_T_END, _Y_END_CLAMP = Y.t_end, Y.end_clamp_force
#: Sample row columns, in the order :func:`record` lists their values.
_S_COLUMNS = tuple(S.index(n) for n in (
    't', 'clamp_force', 'x', 'x_dot', 'y', 'z', 'w', 'thread_normal_force', 'head_normal_force',
    'base_normal_force', 'thread_friction_force', 'head_friction_force', 'thread_mode',
    'head_mode'))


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
    counted = (thread_mode != MODE_OPEN, head_mode != MODE_OPEN, (signature // 9) % 2 == 1,
               thread_mode == MODE_STICK, thread_mode == MODE_SLIP, head_mode == MODE_STICK,
               head_mode == MODE_SLIP)     # in the order of _COUNTED
    for c in range(len(_COUNTED)):
        if counted[c]:
            counters[_K_COUNTED[c]] += u
            cycle_acc[_A_COUNTED[c]] += u
    if signature >= 18:
        counters[_K_LOWER] += u


@njit(cache=True, inline='always')
def _book_change(counters, thread_mode, head_mode, base_touching):
    """Count the contacts opening and the stick <-> slip changes against the previous step's
    modes (``counters`` ``prev_*``), then make this step the previous one."""
    now = (float(thread_mode), float(head_mode), 1.0 if base_touching else 0.0)
    for c in range(3):
        prev = counters[_K_PREV[c]]
        if now[c] == 0.0 and prev != 0.0:
            counters[_K_SEP[c]] += 1.0
        # Modes are 0 open, 1 stick, 2 slip: two different ones, neither open, are a change.
        if c < 2 and now[c] != prev and now[c] != MODE_OPEN and prev != MODE_OPEN:
            counters[_K_TRANS[c]] += 1.0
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
    """Book one step ending at ``t`` (s) that stands for ``weight`` (int) grid steps, with
    the ``bolt_forces`` tuple ``aux``, state ``s`` and base ``w`` there; returns
    ``(n_samples, n_cycles, tally)`` after it."""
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
        row = cycles[n_cycles]
        row[_Y_T_END] = t
        row[_Y_END_CLAMP] = clamp
        for y, a in _Y_COPY:
            row[y] = cycle_acc[a]
        for y, a in _Y_MEAN:
            row[y] = cycle_acc[a] / cycle_acc[_A_N]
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
        values = (t, clamp, s[0], s[3], s[1], s[2], w, aux[A_THREAD_N], aux[A_HEAD_N],
                  aux[A_BASE_N], aux[A_THREAD_F], aux[A_HEAD_F], float(thread_mode),
                  float(head_mode))
        for c in range(len(_S_COLUMNS)):
            samples[n_samples, _S_COLUMNS[c]] = values[c]
        n_samples += 1
    return n_samples, n_cycles, tally

