"""One explicit first-same-as-last Runge-Kutta step of the bolt model, the tableau as data.

Stage ``i`` is evaluated at ``s + h sum_j A[i, j] K[j]`` and time ``t + C[i] h``; the last
row of ``A`` is ``B``, so the last stage is the new state and its derivative the next step's
first. Arrays: ``s``, ``ys`` (6,) states ``x, y, z, x', y', z'`` (m, m/s); ``K``
(N_STAGES, 6) stage derivatives; ``rot_c, rot_s`` (N_STAGES,) cos and sin of ``omega C h``.
"""

from numba import njit

from bolt_vib_ros.core import tableau
from bolt_vib_ros.core.model import (
    A_REGIME, A_XDD, A_YDD, A_ZDD, P_ACCEL, P_OMEGA, P_W0, bolt_forces)

BASE_SINE = 0    #: base w = w_0 sin(omega t) generated inside the kernel
BASE_TABLE = 1   #: base w, w', w'' given at every grid step boundary, linear in between

_A = tableau.A
_C = tableau.C
N_STAGES = tableau.N_STAGES

#: Return value of :func:`rk_step` when every stage stayed in the start regime.
ALL_STAGES = N_STAGES


@njit(cache=True, inline='always')
def base_at(mode, p, sn, cs, rc, rs, pos, tw, twd, twdd):
    """Base (w, w', w'') in (m, m/s, m/s^2) at one stage.

    Sine base: rotate ``sn, cs`` (sin, cos of omega t at the step start) by ``rc, rs`` (cos,
    sin of omega c h), no trigonometric call per stage. Table base: interpolate linearly at
    ``pos``, the stage time in grid steps from the first entry.
    """
    if mode == BASE_SINE:
        s = sn * rc + cs * rs
        c = cs * rc - sn * rs
        return p[P_W0] * s, p[P_W0] * p[P_OMEGA] * c, -p[P_ACCEL] * s
    j = int(pos)
    if j > tw.shape[0] - 2:
        j = tw.shape[0] - 2
    f = pos - j
    a = 1.0 - f
    return (a * tw[j] + f * tw[j + 1], a * twd[j] + f * twd[j + 1],
            a * twdd[j] + f * twdd[j + 1])


@njit(cache=True, inline='always')
def derivative(p, y, K, i, w, wd, wdd):
    """Set ``K[i]`` to the derivative at state ``y`` (6,) with the base ``w, wd, wdd``;
    returns the :func:`bolt_forces` tuple there (layout ``AUX``)."""
    aux = bolt_forces(p, y[0], y[1], y[2], y[3], y[4], y[5], w, wd, wdd)
    K[i, 0] = y[3]
    K[i, 1] = y[4]
    K[i, 2] = y[5]
    K[i, 3] = aux[A_XDD]
    K[i, 4] = aux[A_YDD]
    K[i, 5] = aux[A_ZDD]
    return aux


@njit(cache=True)
def rk_step(p, s, K, ys, h, mode, sn, cs, rot_c, rot_s, pos0, span, tw, twd, twdd, regime,
            mask):
    """One Runge-Kutta step of size ``h`` (s) from ``s``, ``K[0]`` given.

    ``pos0, span``: step start and length in grid steps (table base). The step stops at the
    first stage whose ``regime & mask`` differs from the start's (``mask = 0``: never).

    :returns: ``(stage, aux, w, wd, wdd)``: ``ALL_STAGES`` if every stage kept the regime,
        then ``ys`` is the new state, ``K[N_STAGES - 1]`` its derivative, ``aux`` the
        :func:`bolt_forces` tuple and ``w, wd, wdd`` the base there; else the first stage
        that changed, with its state ``ys``, ``aux`` and base.
    """
    want = regime & mask
    for i in range(1, N_STAGES):
        for c in range(6):
            acc = 0.0
            for j in range(i):
                acc += _A[i, j] * K[j, c]
            ys[c] = s[c] + h * acc
        w, wd, wdd = base_at(mode, p, sn, cs, rot_c[i], rot_s[i], pos0 + _C[i] * span, tw,
                             twd, twdd)
        aux = derivative(p, ys, K, i, w, wd, wdd)
        if mask != 0 and (aux[A_REGIME] & mask) != want:
            return i, aux, w, wd, wdd
    return ALL_STAGES, aux, w, wd, wdd
