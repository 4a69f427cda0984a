"""Plain-Python reference integrator: the same tableau, one Python call per stage.

The slow, obviously-correct counterpart of the jitted kernel of :mod:`.methods`: tests
compare the two and check the convergence order; the benchmark times it.
"""

import math

import numpy as np

from bolt_vib_ros.core.model import A_XDD, A_YDD, A_ZDD, bolt_forces
from bolt_vib_ros.core.tableau import A, B, C, N_STAGES


def rk_step(f, t, y, h):
    """Advance ``y' = f(t, y)`` (``f`` returns an array shaped as ``y``) by one step of the
    tableau's method; returns the new ``y``."""
    y = np.asarray(y, dtype=float)
    k = np.zeros((N_STAGES,) + y.shape)
    for i in range(N_STAGES - 1):       # the last (FSAL) stage has weight 0
        yi = y + h * np.tensordot(A[i, :i], k[:i], axes=1) if i else y
        k[i] = f(t + C[i] * h, yi)
    return y + h * np.tensordot(B, k, axes=1)


def rk_solve(f, t0, y0, h, n_steps):
    """Fixed-step solution; returns the state after ``n_steps`` steps of ``h``."""
    y = np.asarray(y0, dtype=float)
    for i in range(n_steps):
        y = rk_step(f, t0 + i * h, y, h)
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
