"""Resonances of a plant from its frequency response: the peaks of ``|P|`` on a model or on measured data, each
with its frequency and damping from the half-power width.

A peak is a local maximum of ``|P(j omega)|`` at least :data:`MIN_PROMINENCE_DB` above the lower of the minima
beside it (the prominence of ``scipy.signal.find_peaks``, :mod:`resetband._peaks`; noise of a few per cent on
measured data stays far below).
Its damping is ``zeta = (omega_2 - omega_1) / (2 omega_r)`` with ``omega_1 < omega_r < omega_2`` where ``|P|``
falls to ``peak / sqrt(2)`` (interpolated in ``log omega``; Schmidt, Heertjes, Steinbuch, ch. 4); where one side
does not fall that far before the next feature, the other side's half-width is used twice.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._peaks import find_peaks
from .plant import as_plant
from .units import format_frequency

__all__ = ["MIN_PROMINENCE_DB", "Resonance", "find_resonances"]

#: A peak must stand this far (dB) above the minima beside it.
MIN_PROMINENCE_DB = 6.0


@dataclass(frozen=True)
class Resonance:
    """A peak of ``|P|``: its frequency ``omega`` (rad/s), damping ``zeta`` (from the half-power width),
    ``magnitude`` ``|P(j omega)|`` and ``prominence_db`` above the minima beside it."""

    omega: float
    zeta: float
    magnitude: float
    prominence_db: float

    def __str__(self) -> str:
        return f"resonance at {format_frequency(self.omega)}, damping {self.zeta:.3g}"


def _grid(plant: Any, lo: float, hi: float) -> NDArray[np.float64]:
    p = as_plant(plant)
    if p.is_data:
        assert p.data is not None
        w = p.data.omega
        return w[(w >= lo) & (w <= hi)]
    from .margins import frequency_grid

    p = p.rational()
    return frequency_grid(lo, hi, np.concatenate([p.poles(), p.zeros()]))


def _half_width(x: NDArray[np.float64], y: NDArray[np.float64], k: int, level: float, step: int) -> float | None:
    """``|log omega - log omega_k|`` where ``y`` (ln |P|) first falls below ``level`` walking by ``step``."""
    i = k
    while 0 <= i + step < y.size:
        j = i + step
        if y[j] < level:
            t = (y[i] - level) / (y[i] - y[j])
            return abs(x[i] + t * (x[j] - x[i]) - x[k])
        i = j
    return None


def find_resonances(plant: Any, lo: float, hi: float) -> list[Resonance]:
    """The resonances (module docstring) of ``plant`` in ``[lo, hi]`` rad/s, ascending in frequency.

    Parameters
    ----------
    plant
        A model or measured data.
    lo, hi
        The frequency range searched (rad/s); measured data is searched at its points within it.

    Returns
    -------
    list of Resonance
    """
    plant = as_plant(plant)
    w = _grid(plant, lo, hi)
    if w.size < 3:
        return []
    x = np.log(w)
    y = np.log(np.abs(plant.response(w)))
    peaks, prominences = find_peaks(y, MIN_PROMINENCE_DB * math.log(10) / 20)
    out = []
    level = math.log(math.sqrt(2.0))
    for k, prom in zip(peaks, prominences, strict=True):
        left = _half_width(x, y, int(k), y[k] - level, -1)
        right = _half_width(x, y, int(k), y[k] - level, 1)
        if left is None and right is None:
            continue
        lw, rw = (left if left is not None else right), (right if right is not None else left)
        zeta = (math.exp(rw) - math.exp(-lw)) / 2  # (omega_2 - omega_1) / (2 omega_r) with log half-widths
        out.append(Resonance(float(w[k]), float(zeta), float(math.exp(y[k])), float(prom * 20 / math.log(10))))
    return out
