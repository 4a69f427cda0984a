"""Plain-Python reference integrator: the same tableau, one Python call per stage.

The slow, obviously-correct counterpart of the jitted kernel of :mod:`.methods`: tests
compare the two on the bolt model and check the convergence order on problems with an exact
answer; the benchmark times it.
"""

import math

import numpy as np

from bolt_vib_ros.core import tableau
from bolt_vib_ros.core.model import A_XDD, A_YDD, A_ZDD, bolt_forces


def rk_step(f, t, y, h, a=tableau.A, b=tableau.B, c=tableau.C):
    """Advance ``y' = f(t, y)`` by one explicit Runge-Kutta step.

    :param f: callable ``f(t, y) -> ndarray`` of the same shape as ``y``.
    :param a, b, c: Butcher tableau (default: the fifth-order Dormand-Prince weights).
    :returns: the new ``y``.
    """
    y = np.asarray(y, dtype=float)
    stages = len(b)
    k = np.zeros((stages,) + y.shape)
    for i in range(stages):
        if i > 0 and b[i] == 0.0 and i == stages - 1:
            break
        yi = y + h * np.tensordot(a[i, :i], k[:i], axes=1) if i else y
        k[i] = f(t + c[i] * h, yi)
    return y + h * np.tensordot(b, k, axes=1)


def rk_solve(f, t0, y0, h, n_steps, **tableau_kw):
    """Fixed-step solution; returns the state after ``n_steps`` steps of ``h``."""
    y = np.asarray(y0, dtype=float)
    t = t0
    for i in range(n_steps):
        y = rk_step(f, t, y, h, **tableau_kw)
        t = t0 + (i + 1) * h
    return y


def bolt_rhs(params, jitted=False):
    """Right-hand side ``f(t, s)`` of the bolt model with the sine base.

    :param params: :class:`~bolt_vib_ros.core.parameters.BoltParameters`.
    :param jitted: call the compiled ``bolt_forces`` (for SciPy comparisons), not its source.
    :returns: callable on the state ``s = (x, y, z, x', y', z')``.
    """
    p = params.to_array()
    forces = bolt_forces if jitted else bolt_forces.py_func
    w0, omega, accel = params.w0, params.omega, params.accel_amplitude

    def f(t, s):
        sn = math.sin(omega * t)
        cs = math.cos(omega * t)
        r = forces(p, s[0], s[1], s[2], s[3], s[4], s[5], w0 * sn, w0 * omega * cs,
                   -accel * sn)
        return np.array([s[3], s[4], s[5], r[A_XDD], r[A_YDD], r[A_ZDD]])

    return f
