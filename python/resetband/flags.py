"""Flags of runs whose numbers do not mean what they seem: a run that diverged (left its divergence bound, see
:func:`resetband.loop.divergence_bounds`) or whose actuator sat at its limit over most of the metric window
(``saturation > saturation_flag``, default :data:`SATURATION_FLAG`). A flagged run keeps its numbers; every table
marks it (``"diverged"``, ``"saturated 96 %"``), every plot draws it as a marked point outside the curve, and no
search or comparison picks it."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import finite, invalid

__all__ = ["SATURATION_FLAG", "flag_text", "flagged", "run_flags"]

#: Default share of the metric window at the actuator limit above which a run is flagged "saturated".
SATURATION_FLAG = 0.5


def saturation_threshold(value: float | None) -> float:
    """``value`` (None: :data:`SATURATION_FLAG`) checked to be in [0, 1]."""
    if value is None:
        return SATURATION_FLAG
    v = finite("saturation_flag", value)
    if not 0.0 <= v <= 1.0:
        raise invalid("saturation_flag", value, "must be a share of the window in [0, 1]")
    return v


def flag_text(diverged: bool, saturation: float, saturation_flag: float | None = None) -> str:
    """``"diverged"``, ``"saturated N %"`` (``saturation`` the share of the window at the actuator limit, above
    ``saturation_flag``) or ``""`` for one run.

    Parameters
    ----------
    diverged
        Whether the run left its divergence bound.
    saturation
        Share of the metric window's samples at the actuator limit, in [0, 1].
    saturation_flag
        The share above which the run is flagged (default :data:`SATURATION_FLAG`).
    """
    if diverged:
        return "diverged"
    if math.isfinite(saturation) and saturation > saturation_threshold(saturation_flag):
        return f"saturated {100 * saturation:.0f} %"
    return ""


def run_flags(diverged: ArrayLike, saturation: ArrayLike, saturation_flag: float | None = None) -> NDArray[Any]:
    """:func:`flag_text` of every run, an array of strings shaped like ``diverged``.

    Parameters
    ----------
    diverged
        Per run: whether it diverged.
    saturation
        Per run: share of the window at the actuator limit (the same shape; empty: no saturation known).
    saturation_flag
        The share above which a run is flagged (default :data:`SATURATION_FLAG`).
    """
    div = np.asarray(diverged, dtype=bool)
    sat = np.asarray(saturation, dtype=float)
    if sat.shape != div.shape:
        sat = np.zeros(div.shape)
    threshold = saturation_threshold(saturation_flag)
    out = np.array([flag_text(d, s, threshold) for d, s in zip(div.reshape(-1), sat.reshape(-1), strict=True)], object)
    return out.reshape(div.shape)


def flagged(diverged: ArrayLike, saturation: ArrayLike, saturation_flag: float | None = None) -> NDArray[np.bool_]:
    """Per run: diverged, or more than ``saturation_flag`` of the window at the actuator limit.

    Parameters
    ----------
    diverged
        Per run: whether it diverged.
    saturation
        Per run: share of the window at the actuator limit (the same shape; empty: no saturation known).
    saturation_flag
        The share above which a run is flagged (default :data:`SATURATION_FLAG`).
    """
    div = np.asarray(diverged, dtype=bool)
    sat = np.asarray(saturation, dtype=float)
    if sat.shape != div.shape:
        return div.copy()
    return div | (sat > saturation_threshold(saturation_flag))


def divergence_text(on_u: bool, value: float, time: float) -> str:
    """When and what left its bound in a diverged run: ``"diverged at t = 0.01 s: |u| = 1.2e+06 left its bound"``."""
    return f"diverged at t = {time:.4g} s: |{'u' if on_u else 'y'}| = {abs(value):.3g} left its bound"


def with_flag(text: str, flag: str) -> str:
    """``text`` with its run's flag beside it: ``"+103.7 dB (saturated 96 %)"``."""
    return f"{text} ({flag})" if flag else text


def flag_columns(curves: Sequence[Any]) -> dict[str, NDArray[Any]]:
    """``{"<label> flag": flags}`` of the S_sigma curves (:class:`~resetband.loop.SSigmaResult`) with a flagged
    run, for a table beside their numbers."""
    return {f"{c.label} flag": c.flags for c in curves if c.flagged.any()}


def flag_note(curves: Sequence[Any]) -> str:
    """One sentence naming the flagged runs of the S_sigma curves (``""`` if none): the report's text beside a
    figure that draws them as markers apart from the curves."""
    parts = []
    for c in curves:
        bad = np.flatnonzero(c.flagged)
        if bad.size:
            shown = ", ".join(f"{c.flags[i]} at {c.omega[i]:.4g} rad/s" for i in bad[:4])
            more = f" and {bad.size - 4} more" if bad.size > 4 else ""
            parts.append(f"{c.label or 'a curve'}: {shown}{more}")
    if not parts:
        return ""
    return (
        "Flagged runs (drawn as markers apart from the curves; their S_sigma measures divergence or the actuator "
        f"limit, not the controller): {'; '.join(parts)}."
    )
