"""The Runge-Kutta tableau: order conditions and convergence on problems with exact answers."""

import numpy as np
import pytest

from bolt_vib_ros.core import tableau
from bolt_vib_ros.core.reference import rk_solve

A = tableau.A
C = A.sum(axis=1)


def order_conditions(b, a, c):
    """(value, expected) pairs of the 17 rooted-tree conditions up to order 5."""
    ac = a @ c
    ac2 = a @ c ** 2
    aac = a @ ac
    return {
        1: [(b.sum(), 1.0)],
        2: [(b @ c, 1 / 2)],
        3: [(b @ c ** 2, 1 / 3), (b @ ac, 1 / 6)],
        4: [(b @ c ** 3, 1 / 4), (b @ (c * ac), 1 / 8), (b @ ac2, 1 / 12), (b @ aac, 1 / 24)],
        5: [(b @ c ** 4, 1 / 5), (b @ (c ** 2 * ac), 1 / 10), (b @ (c * ac2), 1 / 15),
            (b @ (c * aac), 1 / 30), (b @ ac ** 2, 1 / 20), (b @ (a @ c ** 3), 1 / 20),
            (b @ (a @ (c * ac)), 1 / 40), (b @ (a @ ac2), 1 / 60), (b @ (a @ aac), 1 / 120)],
    }


def test_nodes_are_row_sums():
    np.testing.assert_allclose(tableau.C, C, atol=1e-15)


def test_fsal_last_row_is_b():
    np.testing.assert_array_equal(tableau.A[-1], tableau.B)


@pytest.mark.parametrize('order', [1, 2, 3, 4, 5])
def test_fifth_order_conditions(order):
    for value, expected in order_conditions(tableau.B, A, C)[order]:
        assert value == pytest.approx(expected, abs=1e-14)


def observed_order(f, y0, exact, t_end, steps):
    errors = []
    for n in steps:
        y = rk_solve(f, 0.0, y0, t_end / n, n)
        errors.append(np.max(np.abs(y - exact)))
    errors = np.array(errors)
    return np.log2(errors[:-1] / errors[1:]), errors


def test_fifth_order_convergence_harmonic_oscillator():
    def f(t, y):
        return np.array([y[1], -y[0]])
    t_end = 10.0
    orders, errors = observed_order(f, [1.0, 0.0], np.array([np.cos(t_end), -np.sin(t_end)]),
                                    t_end, [25, 50, 100, 200])
    assert errors[-1] < 1e-8
    np.testing.assert_allclose(orders, 5.0, atol=0.25)


def test_fifth_order_convergence_nonlinear_time_dependent():
    # y' = -2 t y^2, y(0) = 1: y = 1 / (1 + t^2).
    def f(t, y):
        return -2.0 * t * y ** 2
    t_end = 3.0
    orders, _ = observed_order(f, np.array([1.0]), 1.0 / (1.0 + t_end ** 2), t_end,
                               [40, 80, 160, 320])
    np.testing.assert_allclose(orders[-2:], 5.0, atol=0.3)
