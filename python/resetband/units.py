"""Formatting of SI values for reports and plots."""

from __future__ import annotations

import math

__all__ = ["db", "format_frequency", "format_length", "length_unit"]


def format_length(x: float, digits: int = 4) -> str:
    """A length in m with an engineering prefix (``'14.54 um'``)."""
    if not math.isfinite(x):
        return str(x)
    if x == 0:
        return "0"
    for scale, unit in ((1.0, "m"), (1e-3, "mm"), (1e-6, "um"), (1e-9, "nm")):
        if abs(x) >= scale:
            return f"{x / scale:.{digits}g} {unit}"
    return f"{x / 1e-12:.{digits}g} pm"


def format_frequency(omega: float, digits: int = 4) -> str:
    """An angular frequency (rad/s) in both units, ``'942.5 rad/s (150 Hz)'``."""
    if not math.isfinite(omega):
        return f"{omega} rad/s"
    return f"{omega:.{digits}g} rad/s ({omega / (2 * math.pi):.{digits}g} Hz)"


def length_unit(x: float) -> tuple[float, str]:
    """``(scale, name)`` of the length unit for plotting values around ``x`` (m)."""
    for scale, unit in ((1.0, "m"), (1e-3, "mm"), (1e-6, "um")):
        if abs(x) >= scale:
            return scale, unit
    return 1e-9, "nm"


def db(x: float) -> float:
    """``20 log10 x``; NaN for ``x <= 0`` or non-finite ``x``."""
    return 20 * math.log10(x) if x > 0 and math.isfinite(x) else math.nan
