"""Steady-state detection on the per-cycle mean clamp force, as Table 1 reports it.

The steady force is the mid-range of the final window, ``+-`` its half range; the criterion in
full: docs/model.md, "Steady state".
"""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SteadyState:
    """Steady state of a run, in the terms of Table 1: the steady clamp force F_ss and
    ``plusminus`` (N), ``change_pct`` = 100 (F_ss - P) / P, the cycle (and time in s) after
    which the force stays in the settling band, whether it ``settled``
    (:func:`detect_steady_state`) and the ``drift`` in N between the final window's halves."""

    clamp_force: float
    plusminus: float
    change_pct: float
    cycles_to_steady: int
    time_to_steady: float
    settled: bool
    drift: float


def detect_steady_state(cycle_clamp, preload, period, window=None, abs_tol=0.02,
                        rel_tol=0.01, drift_tol=0.02):
    """Detect the steady state of a per-cycle clamp force series.

    The run settled from the first cycle after which every value stays within ``+-(plusminus
    + tol)`` of F_ss, and counts as settled if that was before the window and the means of
    the window's halves agree.

    :param cycle_clamp: per-cycle mean clamp force in N, shape (n_cycles,).
    :param preload: initial pre-load P in N.
    :param period: excitation period in s.
    :param window: final window length in cycles (``None``: max(500, n / 10)).
    :param abs_tol, rel_tol: ``tol = max(abs_tol, rel_tol |F_ss - P|)`` in N.
    :param drift_tol: largest difference in N of the means of the window's two halves.
    :returns: :class:`SteadyState`.
    :raises ValueError: if the series is empty or not finite.
    """
    f = np.asarray(cycle_clamp, dtype=float)
    n = f.size
    if n == 0:
        raise ValueError('no complete cycle to detect a steady state from')
    if not np.all(np.isfinite(f)):
        raise ValueError('the clamp force series is not finite')
    if window is None:
        window = max(500, n // 10)
    window = int(min(max(window, 2), n))
    tail = f[n - window:]
    hi = float(tail.max())
    lo = float(tail.min())
    steady = 0.5 * (hi + lo)
    plusminus = 0.5 * (hi - lo)
    tol = max(abs_tol, rel_tol * abs(steady - preload))
    outside = np.nonzero(np.abs(f - steady) > plusminus + tol)[0]
    cycles_to_steady = int(outside[-1] + 1) if outside.size else 0
    half = window // 2
    drift = float(tail[half:].mean() - tail[:half].mean()) if half > 0 else 0.0
    settled = cycles_to_steady <= n - window and abs(drift) <= drift_tol
    return SteadyState(
        clamp_force=steady,
        plusminus=plusminus,
        change_pct=100.0 * (steady - preload) / preload,
        cycles_to_steady=cycles_to_steady,
        time_to_steady=cycles_to_steady * period,
        settled=bool(settled),
        drift=drift,
    )
