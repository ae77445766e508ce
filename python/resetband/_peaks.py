"""Peaks of a sampled curve and their prominences, as ``scipy.signal.find_peaks(y, prominence=p)`` defines them
(its documentation's definitions, tested against it), without importing ``scipy.signal`` (0.8-0.9 s).

- A peak is a run of equal samples, neither the first nor the last, higher than the samples on both sides of it;
  a run longer than one sample gives its middle index (rounded down).
- Its prominence is its height above the higher of its two bases. A base is the lowest sample between the peak
  and the first sample on that side higher than the peak (or the end of the curve). A sample as high as the peak
  does not end the search.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["find_peaks"]


def find_peaks(y: NDArray[np.float64], prominence: float) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
    """The peaks of ``y`` (indices, ascending) with a prominence of at least ``prominence``, and their
    prominences."""
    y = np.asarray(y, dtype=float)
    n = y.size
    if n < 3:
        return np.zeros(0, np.intp), np.zeros(0)
    starts = np.flatnonzero(np.concatenate([[True], y[1:] != y[:-1]]))  # runs of equal samples
    ends = np.append(starts[1:], n) - 1
    values = y[starts]
    inner = (starts >= 1) & (ends <= n - 2)
    higher = np.zeros(starts.size, bool)
    higher[1:-1] = (values[1:-1] > values[:-2]) & (values[1:-1] > values[2:])
    peaks = ((starts + ends) // 2)[inner & higher]
    prominences = np.array([_prominence(y, int(k)) for k in peaks], dtype=float)
    keep = prominences >= prominence
    return peaks[keep], prominences[keep]


def _prominence(y: NDArray[np.float64], k: int) -> float:
    """``y[k]`` above the higher of its two bases (see the module)."""
    top = y[k]
    stop_left = np.flatnonzero(~(y[:k] <= top))
    stop_right = np.flatnonzero(~(y[k + 1 :] <= top))
    lo = int(stop_left[-1]) + 1 if stop_left.size else 0
    hi = k + 1 + int(stop_right[0]) if stop_right.size else y.size
    return float(top - max(y[lo : k + 1].min(), y[k:hi].min()))
