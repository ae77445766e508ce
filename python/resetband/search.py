"""Simulation-based reset-band searches: the smallest verified reset-free band, any one-parameter law, S_sigma
against ``delta`` and the linear frequency range.

:func:`tune_delta` finds the smallest ``delta`` that really keeps the steady state free of resets, by batched
simulation over start conditions and noise seeds (:mod:`resetband.search_band`); :func:`tune_law` tunes any
one-parameter law the same way or for the smallest worst S_sigma (:mod:`resetband.search_law`);
:func:`delta_sensitivity` / :func:`linear_range` reproduce the paper's ``S_sigma`` versus ``delta`` and the linear
frequency range (:mod:`resetband.scans`). Their shared machinery (start conditions, timing, the batched
simulation and the threshold search) is :mod:`resetband.search_setup`; the closed-form rules they are compared
with are in :mod:`resetband.bands`. This module gathers the public names.
"""

from __future__ import annotations

from .scans import DeltaSensitivityResult, LinearRangeResult, delta_sensitivity, linear_range
from .search_band import TuneResult, tune_delta
from .search_law import NEAR_DB, OBJECTIVES, TuneLawResult, tune_law
from .search_setup import MAX_BOUNDS_FACTOR, STARTS, TUNE_LIMITS, TuningWarning

__all__ = [
    "MAX_BOUNDS_FACTOR",
    "NEAR_DB",
    "OBJECTIVES",
    "STARTS",
    "TUNE_LIMITS",
    "DeltaSensitivityResult",
    "LinearRangeResult",
    "TuneLawResult",
    "TuneResult",
    "TuningWarning",
    "delta_sensitivity",
    "linear_range",
    "tune_delta",
    "tune_law",
]
