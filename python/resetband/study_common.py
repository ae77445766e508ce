"""What the study's sections share: the examples' reference frequencies and frequency grids, and the lengths and
tuning options of a full or a quick study."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .examples import Example

TWO_PI = 2 * math.pi


def reference_cases(ex: Example) -> dict[str, float]:
    """The paper's reference frequencies (rad/s) of the example: 6.4 Hz and 50 rad/s (mass), 7.9 Hz (stage)."""
    return {"6.4 Hz": TWO_PI * 6.4, "50 rad/s": 50.0} if ex.name == "mass" else {"7.9 Hz": TWO_PI * 7.9}


def omega_grid(ex: Example, quick: bool) -> np.ndarray:
    """The frequency grid (rad/s) of the example's sweeps: 8 points (quick) or 40, log-spaced."""
    lo, hi = (10.0, 3000.0) if ex.name == "mass" else (TWO_PI * 1.0, TWO_PI * 300.0)
    return np.geomspace(lo, hi, 8 if quick else 40)


def switch_duration(quick: bool) -> float:
    """Length (s) of the stage's band-switch runs."""
    return 4.5 if quick else 6.0


def tune_options(quick: bool) -> dict[str, Any]:
    """tune_law's options in the study (the quick run: short windows, coarse grids, the cold start only)."""
    if quick:
        return {"periods": 6, "n_grid": 4, "n_refine": 2, "rtol": 0.2, "max_iter": 2, "starts": ("cold",)}
    return {"periods": 20, "n_grid": 13, "n_refine": 4, "rtol": 0.02, "max_iter": 8}
