"""Validation at the public boundary: every failure names the parameter, its value and what is allowed."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InvalidParameterError

__all__ = ["finite", "finite_array", "in_range", "invalid", "omega_range", "positive", "positive_in"]


def _show(value: Any) -> str:
    try:
        text = repr(value)
    except ValueError:  # an integer beyond Python's 4300-digit str limit
        return f"<an integer of {value.bit_length()} bits>" if isinstance(value, int) else f"<{type(value).__name__}>"
    text = " ".join(text.split())  # one line (numpy prints long arrays over several)
    return text if len(text) <= 80 else text[:77] + "..."


def invalid(name: str, value: Any, allowed: str) -> InvalidParameterError:
    """The error for parameter ``name`` with ``value``, stating what is ``allowed``."""
    return InvalidParameterError(f"invalid {name} = {_show(value)}: {allowed}")


def _real(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise invalid(name, value, "must be a real number")
    try:
        return float(value)
    except OverflowError:  # an integer beyond the float range
        raise invalid(name, value, "must be a finite number") from None


def finite(name: str, value: Any) -> float:
    """``value`` as a float, which must be finite."""
    v = _real(name, value)
    if not math.isfinite(v):
        raise invalid(name, value, "must be a finite number")
    return v


def positive(name: str, value: Any) -> float:
    """``value`` as a float, which must be finite and > 0."""
    v = finite(name, value)
    if v <= 0:
        raise invalid(name, value, "must be a finite number > 0")
    return v


def in_range(name: str, value: Any, lo: float, hi: float) -> float:
    """``value`` as a float in the closed interval [lo, hi]."""
    v = finite(name, value)
    if not lo <= v <= hi:
        raise invalid(name, value, f"must be in [{lo:g}, {hi:g}]")
    return v


def positive_in(name: str, value: Any, lo: float, hi: float, unit: str = "") -> float:
    """``value`` as a float in ``[lo, hi]`` with ``0 < lo``: the range that keeps the products of a formula
    finite (``unit`` is appended to the message)."""
    v = finite(name, value)
    if not lo <= v <= hi:
        raise invalid(name, value, f"must be a number in [{lo:g}, {hi:g}]{f' {unit}' if unit else ''}")
    return v


#: The frequencies a frequency range may span (rad/s): beyond them ``hi / lo`` or a plant's response overflows.
OMEGA_LIMITS = (1e-9, 1e12)


def omega_range(name: str, value: Any) -> tuple[float, float]:
    """``value`` as ``(low, high)`` rad/s with ``OMEGA_LIMITS[0] <= low < high <= OMEGA_LIMITS[1]``."""
    lo_limit, hi_limit = OMEGA_LIMITS
    allowed = f"must be (low, high) in rad/s with {lo_limit:g} <= low < high <= {hi_limit:g}"
    try:
        lo, hi = (finite(name, v) for v in value)
    except (TypeError, ValueError):
        raise invalid(name, value, allowed) from None
    if not lo_limit <= lo < hi <= hi_limit:
        raise invalid(name, value, allowed)
    return lo, hi


def finite_array(
    name: str, value: ArrayLike, ndim: int | None = None, *, allow_empty: bool = False
) -> NDArray[np.float64]:
    """``value`` as a C-contiguous float64 array of ``ndim`` dimensions with finite entries."""
    try:
        raw = np.asarray(value)
        if np.iscomplexobj(raw):
            raise invalid(name, value, "must be an array of real numbers (got complex values)")
        if raw.dtype == np.bool_:  # the rule of the scalars (finite): a boolean is not a number
            raise invalid(name, value, "must be an array of real numbers (got booleans)")
        arr = np.array(raw, dtype=np.float64, copy=True)
    except OverflowError:  # an integer beyond the float range
        raise invalid(name, value, "all entries must be finite (no NaN or inf)") from None
    except (TypeError, ValueError) as exc:  # ragged nesting, strings, objects
        if isinstance(exc, InvalidParameterError):
            raise
        raise invalid(name, value, "must be an array of real numbers (equal-length rows)") from None
    if ndim is not None:
        if ndim == 2 and arr.ndim == 0:
            arr = arr.reshape(1, 1)
        elif ndim == 1 and arr.ndim == 0:
            arr = arr.reshape(1)
        if arr.ndim != ndim:
            raise invalid(name, value, f"must be a {ndim}-D array, got {arr.ndim}-D")
    if arr.size == 0 and not allow_empty:
        raise invalid(name, value, "must not be empty")
    if not np.all(np.isfinite(arr)):
        raise invalid(name, value, "all entries must be finite (no NaN or inf)")
    return np.ascontiguousarray(arr)
