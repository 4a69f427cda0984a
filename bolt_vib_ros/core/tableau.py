"""Butcher tableau of the fifth-order Runge-Kutta method used by the integrator.

The fifth-order solution of the 5(4) pair of Dormand and Prince ("A family of embedded
Runge-Kutta formulae", J. Comput. Appl. Math. 6 (1980) 19-26; SciPy's ``RK45``) at a fixed
step, without the embedded weights. The last row of ``A`` is ``B``: the seventh stage is the
next step's first (FSAL), so a step costs six right-hand-side calls.
"""

import numpy as np

#: Number of stages (including the FSAL stage).
N_STAGES = 7

#: Nodes c_i (fraction of the step at which stage i is evaluated).
C = np.array([0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0])

#: Runge-Kutta matrix a_ij, shape (7, 7), strictly lower triangular.
A = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0, 0.0],
    [19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0, 0.0, 0.0],
    [9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0,
     0.0, 0.0],
    [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0, 0.0],
])

#: Fifth-order weights b_i (the seventh weight is zero).
B = np.array([35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0,
              11.0 / 84.0, 0.0])
