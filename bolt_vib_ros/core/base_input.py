"""Drift-free double integrator that turns base acceleration samples into base motion.

The node's ``excitation = topic`` mode receives base acceleration samples ``(t_k, a_k)`` at
irregular times; the model needs ``(w, w', w'')`` at every grid step boundary.
:func:`fill_base` interpolates the samples by cubic Hermite curves (slopes from the
polynomial through five neighbours: two samples of look-ahead) and double-integrates them
through the high-pass ``H(s) = (s / (s + omega_c))^3`` as one third-order state, so no offset
makes the displacement drift. A *segment* of samples starts with the base at rest at the held
displacement and, when the input falls silent, the base is held (docs/node.md).
"""

import math

import numpy as np
from numba import njit

from bolt_vib_ros.core import _cache  # noqa: F401  (caches these kernels with the core's)

#: Result codes of :meth:`BaseInput.push`, and ``DROPPED_MALFORMED``: a message that could not
#: be read at all (counted by the node's input follower under the same scheme).
(ACCEPTED, DROPPED_NONFINITE, DROPPED_OUT_OF_ORDER, DROPPED_DUPLICATE, DROPPED_OUT_OF_RANGE,
 DROPPED_STAMP_JUMP, DROPPED_MALFORMED) = range(7)
DROP_REASONS = {DROPPED_NONFINITE: 'non-finite', DROPPED_OUT_OF_ORDER: 'out-of-order',
                DROPPED_DUPLICATE: 'duplicate', DROPPED_OUT_OF_RANGE: 'out-of-range',
                DROPPED_STAMP_JUMP: 'stamp-jump', DROPPED_MALFORMED: 'malformed'}

#: Largest |acceleration| in m/s^2 of a sample (5 times the table's top ``accel_amplitude``).
MAX_ACCEL = 1.0e5
#: Consecutive samples that agree on a jumped stamp clock (each beyond the jump bound from the
#: open segment, within it of the previous one) that give the segment up (``resync``).
RESYNC_SAMPLES = 8
#: Smallest stamp distance in s from the open segment that counts as a jump (the bound is
#: ``max(max_gap, MIN_JUMP)``, so slow inputs with a short timeout still pass).
MIN_JUMP = 1.0


@njit(cache=True)
def _tangent(ts, acc, n, k):
    """Slope of the acceleration at sample k: the derivative at t_k of the polynomial through
    samples k-2 .. k+2 (those that exist), fourth-order accurate on any spacing."""
    lo = max(0, k - 2)
    hi = min(n - 1, k + 2)
    if hi <= lo:
        return 0.0
    tk = ts[k]
    d = 0.0
    for j in range(lo, hi + 1):
        # L_j'(t_k) of the Lagrange basis polynomial j.
        s = 0.0
        for m in range(lo, hi + 1):
            if m == j:
                continue
            p = 1.0 / (ts[j] - ts[m])
            for q in range(lo, hi + 1):
                if q == j or q == m:
                    continue
                p *= (tk - ts[q]) / (ts[j] - ts[q])
            s += p
        d += acc[j] * s
    return d


@njit(cache=True)
def _hermite(a0, a1, m0, m1, t0, h, t):
    """Cubic Hermite value at t in [t0, t0 + h] (slopes scaled by h)."""
    u = (t - t0) / h
    if u < 0.0:
        u = 0.0
    elif u > 1.0:
        u = 1.0
    u2 = u * u
    u3 = u2 * u
    return ((2.0 * u3 - 3.0 * u2 + 1.0) * a0 + (u3 - 2.0 * u2 + u) * m0
            + (-2.0 * u3 + 3.0 * u2) * a1 + (u3 - u2) * m1)


@njit(cache=True)
def _rhs(f, a, wc):
    """Derivative of the filter state (q, q', q'') for input a."""
    q3 = a - 3.0 * wc * f[2] - 3.0 * wc * wc * f[1] - wc * wc * wc * f[0]
    return f[1], f[2], q3


@njit(cache=True, inline='always')
def _accel(ts, acc, n, k, seg, t):
    """Acceleration at t, with k moved on to t's interval: ``(k, seg, value)``. ``seg`` caches
    the Hermite data of interval ``seg[0]``: (index, t_k, length, a_k, a_k+1, scaled slopes)."""
    while k + 3 < n and t > ts[k + 1]:
        k += 1
    if k != seg[0]:
        h = ts[k + 1] - ts[k]
        seg = (k, ts[k], h, acc[k], acc[k + 1], _tangent(ts, acc, n, k) * h,
               _tangent(ts, acc, n, k + 1) * h)
    return k, seg, _hermite(seg[3], seg[4], seg[5], seg[6], seg[1], seg[2], t)


@njit(cache=True)
def fill_base(ts, acc, n, k, fstate, wc, t0, dt, n_steps, i_start, w_hold,
              out_w, out_wd, out_wdd):
    """Base motion at the step boundaries t0 + i dt, i = 0 .. n_steps.

    Boundaries before ``i_start`` get the held base ``(w_hold, 0, 0)``; from ``i_start`` the
    filter starts from ``fstate`` and follows the samples (the caller guarantees ``ts[k] <=
    t0 + i_start dt`` and ``t0 + n_steps dt <= ts[n - 3]``, :meth:`BaseInput.horizon`).

    :returns: the interval index at the end (to resume from).
    """
    for i in range(min(i_start, n_steps + 1)):
        out_w[i] = w_hold
        out_wd[i] = 0.0
        out_wdd[i] = 0.0
    if i_start > n_steps:
        return k
    f0 = fstate[0]
    f1 = fstate[1]
    f2 = fstate[2]
    wc2 = wc * wc
    wc3 = wc2 * wc
    h = dt
    seg = (-1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    k, seg, a = _accel(ts, acc, n, k, seg, t0 + i_start * dt)
    for i in range(i_start, n_steps + 1):
        if i > i_start:
            # One classical Runge-Kutta step from boundary i - 1 to i.
            k, seg, a_mid = _accel(ts, acc, n, k, seg, t0 + (i - 0.5) * dt)
            k, seg, a_end = _accel(ts, acc, n, k, seg, t0 + i * dt)
            s = (f0, f1, f2)
            k1 = _rhs(s, a, wc)
            k2 = _rhs((f0 + 0.5 * h * k1[0], f1 + 0.5 * h * k1[1], f2 + 0.5 * h * k1[2]),
                      a_mid, wc)
            k3 = _rhs((f0 + 0.5 * h * k2[0], f1 + 0.5 * h * k2[1], f2 + 0.5 * h * k2[2]),
                      a_mid, wc)
            k4 = _rhs((f0 + h * k3[0], f1 + h * k3[1], f2 + h * k3[2]), a_end, wc)
            f0 += h / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
            f1 += h / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
            f2 += h / 6.0 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
            a = a_end
        out_w[i] = f1
        out_wd[i] = f2
        out_wdd[i] = a - 3.0 * wc * f2 - 3.0 * wc2 * f1 - wc3 * f0
    fstate[0] = f0
    fstate[1] = f1
    fstate[2] = f2
    return k


class BaseInput:
    """Buffer of base acceleration samples and the drift-free integrator.

    Times are simulated seconds (header stamp minus the node's start stamp, plus ``offset``).

    :param highpass: corner frequency f_c in Hz.
    :param max_gap: largest lead in s of a segment's first sample over the simulated time
        that keeps the stamp mapping; one further ahead, or in the past, is re-anchored to now.
    """

    def __init__(self, highpass=5.0, max_gap=0.5):
        self.wc = 2.0 * math.pi * float(highpass)
        self.max_gap = float(max_gap)
        self._ts = np.zeros(4096)
        self._acc = np.zeros(4096)
        self._n = 0             # valid samples in the buffer
        self._k = 0             # current interval index
        self.fstate = np.zeros(3)   # filter state (q, q', q''): q in m s, w = q', w' = q''
        self.live = False       # a segment is open
        self.started = False    # the open segment has reached the simulated time
        self.w_hold = 0.0
        self.offset = 0.0       # s added to stamps (re-anchoring)
        self.last_stamp = None  # raw stamp (s) of the last accepted sample
        self.accepted = 0
        self.segments = 0
        self.segment_t0 = None  # simulated time of the first sample of the last segment
        self.resync = False     # the publisher's stamps jumped: end the segment
        self._jump_last = None  # last stamp-jump sample (raw s) and how many agree
        self._jump_count = 0

    def set_highpass(self, highpass):
        """Change the corner frequency in Hz (the state is kept)."""
        self.wc = 2.0 * math.pi * float(highpass)

    @property
    def buffered(self):
        """Samples waiting in the buffer (not yet passed by the simulation)."""
        return max(0, self._n - self._k - 2)

    @property
    def w(self):
        """Current base displacement in m."""
        return float(self.fstate[1]) if self.live and self.started else self.w_hold

    @property
    def wd(self):
        """Current base velocity in m/s."""
        return float(self.fstate[2]) if self.live and self.started else 0.0

    def push(self, stamp, accel, sim_time):
        """Offer one sample: ``stamp`` s from the node's start stamp, ``accel`` m/s^2 along the
        bolt axis, at the simulated time ``sim_time`` s; returns ``ACCEPTED`` or ``DROPPED_*``.
        """
        if not (math.isfinite(stamp) and math.isfinite(accel)):
            return DROPPED_NONFINITE
        if abs(accel) > MAX_ACCEL:
            return DROPPED_OUT_OF_RANGE
        if self.live and self.last_stamp is not None:
            jump = max(self.max_gap, MIN_JUMP)
            if abs(stamp - self.last_stamp) > jump:
                # Far from the open segment: an outlier, or the publisher's clock jumped
                # (restarted, a bag looped). Enough consistent ones end the segment.
                if self._jump_last is not None and 0.0 < stamp - self._jump_last <= jump:
                    self._jump_count += 1
                else:
                    self._jump_count = 1
                self._jump_last = stamp
                if self._jump_count >= RESYNC_SAMPLES:
                    self.resync = True
                return DROPPED_STAMP_JUMP
            if stamp == self.last_stamp:
                return DROPPED_DUPLICATE
            if stamp < self.last_stamp:
                return DROPPED_OUT_OF_ORDER
        self._jump_last = None
        self._jump_count = 0
        if not self.live:
            # A new segment: keep the stamp mapping unless the sample lies in the simulated
            # past or too far ahead of it.
            t = stamp + self.offset
            if t < sim_time or t > sim_time + self.max_gap:
                self.offset = sim_time - stamp
            self.live = True
            self.started = False
            self.segments += 1
            self.segment_t0 = stamp + self.offset
            self._n = 0
            self._k = 0
        self._reserve(1)
        self._ts[self._n] = stamp + self.offset
        self._acc[self._n] = accel
        self._n += 1
        self.last_stamp = stamp
        self.accepted += 1
        return ACCEPTED

    def push_many(self, stamps, accels, sim_time):
        """Offer samples in order (float64 arrays; a generator's), as :meth:`push` one by
        one would, but at array speed when they all pass its checks (finite, in range,
        increasing within the jump bound); otherwise one by one.

        :returns: ``ACCEPTED``, or the first ``DROPPED_*`` code (the rest still offered).
        """
        stamps = np.asarray(stamps, dtype=np.float64)
        accels = np.asarray(accels, dtype=np.float64)
        if stamps.size == 0:
            return ACCEPTED
        first = self.push(float(stamps[0]), float(accels[0]), sim_time)
        rest_t, rest_a = stamps[1:], accels[1:]
        steps = np.diff(stamps)        # NaN and inf fail both tests
        if (first != ACCEPTED or not np.all(np.abs(rest_a) <= MAX_ACCEL)
                or not np.all((steps > 0.0) & (steps <= max(self.max_gap, MIN_JUMP)))):
            code = first
            for t, a in zip(rest_t, rest_a):
                c = self.push(float(t), float(a), sim_time)
                code = c if code == ACCEPTED else code
            return code
        m = rest_t.size
        self._reserve(m)
        self._ts[self._n:self._n + m] = rest_t + self.offset
        self._acc[self._n:self._n + m] = rest_a
        self._n += m
        if m:
            self.last_stamp = float(rest_t[-1])
        self.accepted += m
        return ACCEPTED

    def _compact(self):
        """Drop samples the integration no longer needs (keeps k - 2 for the slope)."""
        keep_from = max(0, self._k - 2)
        if keep_from > 0:
            m = self._n - keep_from
            self._ts[:m] = self._ts[keep_from:self._n]
            self._acc[:m] = self._acc[keep_from:self._n]
            self._n = m
            self._k -= keep_from

    def _reserve(self, m):
        """Room for ``m`` more samples: compact when full, then double the buffer as needed."""
        if self._n + m > self._ts.size:
            self._compact()
        while self._n + m > self._ts.size:
            self._ts = np.concatenate([self._ts, np.zeros(self._ts.size)])
            self._acc = np.concatenate([self._acc, np.zeros(self._acc.size)])

    def horizon(self):
        """Latest simulated time in s the samples cover (``None``: nothing to follow)."""
        if not self.live or self._n < 4:
            return None
        return float(self._ts[self._n - 3])

    def segment_start(self):
        """Simulated time in s of the first sample of the open segment (or ``None``)."""
        if not self.live or self._n == 0 or self.started:
            return None
        return float(self._ts[0])

    def end_segment(self):
        """Input went silent: hold the base where it is; return how many buffered samples
        were discarded."""
        discarded = self.buffered if self.started else self._n
        self.w_hold = self.w
        self.resync = False
        self._jump_last = None
        self._jump_count = 0
        self.live = False
        self.started = False
        self._n = 0
        self._k = 0
        return discarded

    def hold(self, n_steps):
        """Held base for ``n_steps`` steps: arrays of ``n_steps + 1`` values."""
        return np.full(n_steps + 1, self.w_hold), np.zeros(n_steps + 1), np.zeros(n_steps + 1)

    def fill(self, t0, dt, n_steps):
        """Base motion (w, w', w'') at the boundaries t0 + i dt, i = 0..n_steps, held before a
        new segment starts; the caller limits ``t0 + n_steps dt`` to :meth:`horizon`."""
        out_w, out_wd, out_wdd = (np.empty(n_steps + 1) for _ in range(3))
        i_start = 0
        if not self.started:
            t_first = float(self._ts[0])
            i_start = max(0, int(math.ceil((t_first - t0) / dt - 1e-9)))
            if i_start <= n_steps:
                # At rest at w_hold: w = q' = w_hold, w' = q'' = 0 and w'' = a - 3 wc q''
                # - 3 wc^2 q' - wc^3 q equal to the input a, so q = -3 w_hold / wc.
                self.fstate[:] = (-3.0 * self.w_hold / self.wc, self.w_hold, 0.0)
                self.started = True
            self._k = 0
        # Not started: i_start > n_steps, and fill_base holds the base at every boundary.
        self._k = fill_base(self._ts, self._acc, self._n, self._k, self.fstate, self.wc, t0, dt,
                            n_steps, i_start, self.w_hold, out_w, out_wd, out_wdd)
        if self._k > 2048:
            self._compact()
        return out_w, out_wd, out_wdd
