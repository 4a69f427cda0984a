"""The default method (hybrid) against the fixed step, as ensembles (issue 19, item 8b).

On the tightening rows the steady clamp force is chaotic: the trajectory switches about
100 times per cycle and a stick capture falls on one grid step or the next, so a pre-load
perturbed by 1e-9 (relative, a change of about 1e-8 N in the steady force) moves the fixed
step's own steady state by several hundredths of a newton (``python -m bolt_vib_ros.bench
--ensemble``, docs/speed.md, "How reproducible is the reference itself?"). One run against
one run is then a draw of that lottery. These tests perturb the pre-load as the bench does
(``P (1 + eps)``, ``eps`` from ``bench.kernel.ENSEMBLE_EPS``) and compare the two methods'
ensemble means with a tolerance derived from the ensembles' spread:

    |mean_default - mean_fixed| <= FLOOR + K * sqrt(s_fixed^2 / n + s_default^2 / n)

with ``s`` the sample standard deviations of ``n`` members: K = 4 standard errors of the
difference of means (a wrong verdict about once in a thousand re-draws, e.g. after a change
of rounding), FLOOR = 0.01 N the systematic difference allowed to the default. The
derived tolerance must itself stay below 0.1 N (the step study's convergence criterion):
an ensemble too scattered to decide fails instead of passing vacuously.

On the loosening rows the steady state is deterministic enough for one run: a second
member perturbed by 1e-9 must land within DETERMINISTIC of the first, which the test
checks, and then the tolerance is FLOOR (the standard error is negligible).
"""

import functools
import math

import numpy as np
import pytest

from bolt_vib_ros.bench.kernel import ENSEMBLE_EPS
from bolt_vib_ros.core import BoltParameters, simulate

K = 4.0
FLOOR = 0.01            # N
MAX_TOLERANCE = 0.1     # N
DETERMINISTIC = 0.005   # N, half the floor


@functools.lru_cache(maxsize=None)
def ensemble(preload, level, method, cycles, members):
    """Steady clamp forces (N) of ``members`` runs of one row (pre-load N, level m/s^2)
    with the pre-load multiplied by ``1 + eps`` as ``bench --ensemble`` does, each run with
    the study's early stop within ``cycles``.

    Whether a chaotic run meets the settling criterion by a given cycle is itself a draw
    (its final window wanders by a few hundredths of a newton), so a run that has not is
    counted with the same statistic (the mid-range of its final window) and the ensemble's
    spread takes it in; at most a quarter of the members may be such runs.
    """
    forces, settled = [], 0
    for eps in ENSEMBLE_EPS[:members]:
        params = BoltParameters(preload=preload * (1.0 + eps), accel_amplitude=level)
        result = simulate(params, cycles=cycles, method=method, stop_when_settled=True)
        assert not result.diverged and result.steady is not None, (
            f'{method} at {preload} N, {level} m/s^2, eps {eps:g}: no steady state')
        forces.append(result.steady.clamp_force)
        settled += bool(result.steady.settled)
    assert settled >= 0.75 * members, (
        f'{method} at {preload} N, {level} m/s^2: {members - settled} of {members} runs '
        f'not settled in {cycles} cycles')
    return np.array(forces)


def tolerance(fixed, default):
    """FLOOR + K standard errors of the difference of the two ensembles' means (N)."""
    se = math.sqrt(fixed.var(ddof=1) / fixed.size + default.var(ddof=1) / default.size)
    return FLOOR + K * se


def assert_means_agree(fixed, default):
    tol = tolerance(fixed, default)
    assert tol < MAX_TOLERANCE, f'ensembles too scattered to compare: tolerance {tol:.3f} N'
    diff = default.mean() - fixed.mean()
    assert abs(diff) <= tol, (
        f'default {default.mean():.4f} N against fixed {fixed.mean():.4f} N: '
        f'{diff:+.4f} N beyond {tol:.4f} N (spreads {fixed.std(ddof=1):.4f}, '
        f'{default.std(ddof=1):.4f} N)')


def _tightening(preload, level, cycles, members):
    fixed = ensemble(preload, level, 'fixed', cycles, members)
    default = ensemble(preload, level, 'hybrid', cycles, members)
    # The row really tightens by several N (the effect the comparison is about).
    assert fixed.mean() - preload > 4.0
    assert_means_agree(fixed, default)


def _loosening(preload, level, cycles, change):
    fixed = ensemble(preload, level, 'fixed', cycles, 2)
    default = ensemble(preload, level, 'hybrid', cycles, 2)
    assert fixed.mean() - preload < -change
    # One run is deterministic enough: a perturbation of 1e-9 moves it by less than
    # DETERMINISTIC, for either method.
    assert np.ptp(fixed) < DETERMINISTIC and np.ptp(default) < DETERMINISTIC
    assert_means_agree(fixed, default)


def test_ensembles_agree_on_the_17_n_tightening_row():
    """17 N, 750 m/s^2 (Table 1: tightens to 23.49 N) is chaotic: 8 members per method,
    means compared within the ensembles' standard error (module docstring)."""
    _tightening(17.0, 750.0, 8000, 8)


def test_one_run_agrees_on_the_45_n_loosening_row():
    """45 N, 750 m/s^2 (Table 1: loosens to 42.14 N) along a deterministic path: one run per
    method (and a second to show it is deterministic), within FLOOR."""
    _loosening(45.0, 750.0, 4000, 2.0)


@pytest.mark.slow
def test_ensembles_agree_on_the_20_n_tightening_row():
    """20 N, 750 m/s^2 (Table 1: tightens to 25.01 N, chaotic): 8 members per method."""
    _tightening(20.0, 750.0, 8000, 8)


@pytest.mark.slow
@pytest.mark.parametrize('preload, level, cycles, change', [
    (55.0, 750.0, 12000, 5.0), (75.0, 750.0, 24000, 15.0), (100.0, 750.0, 36000, 25.0),
    (20.0, 250.0, 12000, 2.0)])
def test_one_run_agrees_on_the_long_loosening_rows(preload, level, cycles, change):
    """The long loosening rows (55-100 N at 750 m/s^2, 20 N at 250 m/s^2): deterministic
    enough for one run per method (checked with a second), within FLOOR."""
    _loosening(preload, level, cycles, change)
