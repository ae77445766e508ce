"""No more points drawn than pixels: long traces are reduced to their min-max envelope before plotting (the data
files keep every sample)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["MAX_DRAWN", "envelope"]

#: Traces longer than this are drawn as the envelope of ``MAX_DRAWN // 2`` bins (a figure is ~1000 px wide).
MAX_DRAWN = 4000


def envelope(
    t: NDArray[np.float64], y: NDArray[np.float64], max_points: int = MAX_DRAWN
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(t, y)`` unchanged if it has at most ``max_points`` samples, else its min-max envelope: the samples are
    cut into ``max_points // 2`` bins of consecutive samples and each bin keeps its smallest and its largest
    sample, in time order, so that every peak of the trace is drawn (a bin with a NaN keeps that NaN: a gap).
    The min-max half of M4 decimation (Jugel et al., "M4: a visualization-oriented time series data
    aggregation", VLDB 2014).

    Parameters
    ----------
    t, y
        Sample times and values (1-D, equal lengths).
    max_points
        Most points returned (>= 2).

    Returns
    -------
    tuple
        The kept times and values.
    """
    n = y.size
    if n <= max_points:
        return t, y
    size = -(-n // (max_points // 2))  # samples per bin; the last bin is padded with its last sample
    bins = -(-n // size)
    padded = np.concatenate([y, np.full(bins * size - n, y[-1])]).reshape(bins, size)
    start = np.arange(bins) * size
    keep = np.unique(np.minimum(np.r_[start + np.argmin(padded, 1), start + np.argmax(padded, 1)], n - 1))
    return t[keep], y[keep]
