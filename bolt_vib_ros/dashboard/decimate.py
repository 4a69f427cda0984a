"""Min/max decimation of a time series per screen pixel (no ROS, no I/O).

A plot ``width`` pixels wide cannot show more than one vertical stroke per pixel; keeping the
smallest and the largest sample of each pixel column (in time order) draws the same picture as
all samples and never drops an extreme, which thinning by a stride would.
"""

import numpy as np


def minmax(t, y, t0, t1, bins):
    """Decimate samples ``(t, y)`` (``t`` ascending, any unit) in ``[t0, t1]`` to at most two
    in each of ``bins`` equal time bins (the plot's width in pixels): in time order, for every
    non-empty bin the sample with the smallest and the one with the largest ``y`` (one if they
    coincide). A window of at most ``2 * bins`` samples is returned whole."""
    t = np.asarray(t, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    bins = max(int(bins), 1)
    lo, hi = np.searchsorted(t, t0), np.searchsorted(t, t1, 'right')
    t, y = t[lo:hi], y[lo:hi]
    if t.size <= 2 * bins or not t1 > t0:
        return t, y
    # Bins are runs of consecutive samples (t ascending): reduce each run in O(n), no sort.
    which = np.minimum(((t - t0) * (bins / (t1 - t0))).astype(np.int64), bins - 1)
    starts = np.flatnonzero(np.r_[True, which[1:] != which[:-1]])
    run = np.repeat(np.arange(starts.size), np.diff(np.r_[starts, t.size]))
    idx = np.arange(t.size)
    # Smallest value (NaN ignored, first of equal ones; the first sample if all are NaN) and
    # largest (a NaN counts as largest, last of equal ones), as a sort by value would give.
    lo = np.fmin.reduceat(y, starts)[run]
    hi = np.maximum.reduceat(y, starts)[run]
    nan = np.isnan(y)
    first = np.minimum.reduceat(np.where((y == lo) | (nan & np.isnan(lo)), idx, t.size),
                                starts)
    last = np.maximum.reduceat(np.where((y == hi) | (nan & np.isnan(hi)), idx, -1), starts)
    keep = np.unique(np.concatenate((first, last)))
    return t[keep], y[keep]
