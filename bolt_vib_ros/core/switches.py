"""The model's switching functions, and the test that a step crossed none of them.

A switching function changes sign where the model's right-hand side switches form (a Karnopp
band edge, a contact opening). The hybrid method keeps a coarse step only if no switching
function crossed zero and back inside it (:func:`crossed_between`).
"""

import math

from numba import njit

from bolt_vib_ros.core.model import P_COS_B, P_D_O, P_SIN_B, P_V_MIN, kinematics

#: Number of switching functions returned by :func:`switching`.
N_SWITCHING = 8


@njit(cache=True)
def switching(p, x, y, z, xd, yd, zd, w, wd):
    """The model's switching functions at one state, and the velocity part of their rates.

    The Karnopp band edges ``v_t -+ v_min``, ``v_h -+ v_min`` (m/s) and the contact
    penetrations (upper flank, lower flank ``-thread_pen - d_o``, head, base; m). The friction
    limits and the ``k + c rate < 0`` clip have no closed form; the stage regime covers them.

    :returns: ``(g, rate)``, two ``N_SWITCHING``-tuples; ``rate`` is 0 for the band edges
        (an acceleration, :func:`switching_rates`).
    """
    ki = kinematics(p, x, y, z, xd, yd, zd, w, wd)
    v = p[P_V_MIN]
    g = (ki[7] - v, ki[7] + v, ki[8] - v, ki[8] + v,
         ki[1], -ki[1] - p[P_D_O], ki[3], ki[5])
    rate = (0.0, 0.0, 0.0, 0.0, ki[2], -ki[2], ki[4], ki[6])
    return g, rate


@njit(cache=True, inline='always')
def switching_rates(p, rate, xdd, ydd, wdd):
    """The ``N_SWITCHING`` rates: ``rate`` of :func:`switching` with the band edges' from the
    accelerations ``xdd, ydd`` (bolt) and ``wdd`` (base), m/s^2."""
    sb = p[P_SIN_B]
    cb = p[P_COS_B]
    at = xdd - wdd * sb
    ah = xdd * cb - ydd * sb
    return (at, at, ah, ah, rate[4], rate[5], rate[6], rate[7])


@njit(cache=True, inline='always')
def hermite_crosses(g0, r0, g1, r1, h):
    """Whether the cubic with values g0, g1 and slopes r0, r1 over a step h has a zero inside
    while g0 and g1 have the same strict sign (a switch that opened and closed in the step)."""
    if g0 == 0.0 or g1 == 0.0 or (g0 > 0.0) != (g1 > 0.0):
        return False
    # p(u) = a u^3 + b u^2 + c u + g0 on u in [0, 1]; its extrema: 3a u^2 + 2b u + c = 0.
    d0 = r0 * h
    d1 = r1 * h
    a = 2.0 * g0 - 2.0 * g1 + d0 + d1
    b = -3.0 * g0 + 3.0 * g1 - 2.0 * d0 - d1
    c = d0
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
def crossed_between(p, s, k0, w0, wd0, wdd0, y, k1, w1, wd1, wdd1, h):
    """Whether a switching function crossed zero and back inside a step of ``h`` s from ``s``
    to ``y`` (6,); ``k0, k1`` are the derivatives there (6,), ``w*, wd*, wdd*`` the base."""
    g0, q0 = switching(p, s[0], s[1], s[2], s[3], s[4], s[5], w0, wd0)
    g1, q1 = switching(p, y[0], y[1], y[2], y[3], y[4], y[5], w1, wd1)
    r0 = switching_rates(p, q0, k0[3], k0[4], wdd0)
    r1 = switching_rates(p, q1, k1[3], k1[4], wdd1)
    for m in range(N_SWITCHING):
        if hermite_crosses(g0[m], r0[m], g1[m], r1[m], h):
            return True
    return False
