"""Steady-state detection on the per-cycle mean clamp force, as Table 1 reports it.

The steady force is the mid-range of the final window, ``+-`` its half range; the criterion in
full: docs/model.md, "Steady state".
"""

from dataclasses import dataclass

import numpy as np

#: Settling band tolerance in N: ``max(ABS_TOL, REL_TOL |F_ss - P|)`` beyond the half range.
ABS_TOL = 0.02
REL_TOL = 0.01
#: Largest difference in N of the means of the final window's two halves of a settled run.
DRIFT_TOL = 0.02
#: Fewest cycles of the final window (else a tenth of the run).
MIN_WINDOW = 500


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


def detect_steady_state(cycle_clamp, preload, period):
    """The :class:`SteadyState` of the per-cycle mean clamp force ``cycle_clamp`` (N) of a
    run with the pre-load ``preload`` (N) and the excitation period ``period`` (s); the final
    window is the last max(MIN_WINDOW, n / 10) cycles. ValueError if empty or not finite."""
    f = np.asarray(cycle_clamp, dtype=float)
    n = f.size
    if n == 0:
        raise ValueError('no complete cycle to detect a steady state from')
    if not np.all(np.isfinite(f)):
        raise ValueError('the clamp force series is not finite')
    window = int(min(max(MIN_WINDOW, n // 10), n))
    tail = f[n - window:]
    hi, lo = float(tail.max()), float(tail.min())
    steady = 0.5 * (hi + lo)
    plusminus = 0.5 * (hi - lo)
    tol = max(ABS_TOL, REL_TOL * abs(steady - preload))
    outside = np.nonzero(np.abs(f - steady) > plusminus + tol)[0]
    cycles_to_steady = int(outside[-1] + 1) if outside.size else 0
    half = window // 2
    drift = float(tail[half:].mean() - tail[:half].mean()) if half > 0 else 0.0
    settled = cycles_to_steady <= n - window and abs(drift) <= DRIFT_TOL
    return SteadyState(clamp_force=steady, plusminus=plusminus,
                       change_pct=100.0 * (steady - preload) / preload,
                       cycles_to_steady=cycles_to_steady,
                       time_to_steady=cycles_to_steady * period, settled=bool(settled),
                       drift=drift)
