"""SI values: formatting for reports and plots, the plausibility check that catches unit slips, and user text
made safe for a markdown report."""

from __future__ import annotations

import html
import math
import re
import warnings
from typing import Any

import numpy as np

from .errors import ResetbandWarning

__all__ = [
    "UnitsWarning",
    "check_units",
    "db",
    "format_frequency",
    "format_length",
    "length_unit",
    "markdown_text",
    "widest_band",
]


class UnitsWarning(ResetbandWarning):
    """A length does not fit the reference amplitude: most likely a unit slip (mm or um given as m)."""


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


def check_units(
    amplitude: Any, q: Any = None, noise_std: Any = None, delta: Any = None, stacklevel: int = 3
) -> None:
    """Warns :class:`UnitsWarning` (once, naming every slip) when the quantizer step ``q`` or the noise standard
    deviation ``noise_std`` exceeds a quarter of the reference amplitude, or a reset band ``delta`` exceeds the
    amplitude. Arguments broadcast elementwise (one scenario per element); None or NaN values and amplitudes of 0
    are not checked. ``delta`` may also be a reset law or :class:`~resetband.reset.Schedule`: its bands are
    checked."""
    a = np.asarray(amplitude, dtype=float)
    if hasattr(delta, "segments") or hasattr(delta, "delta"):
        delta = widest_band(delta)
    slips = []
    for name, value, fraction in (("quantizer step q", q, 0.25), ("noise_std", noise_std, 0.25),
                                  ("reset band delta", delta, 1.0)):  # fmt: skip
        if value is None:
            continue
        v, amp = np.broadcast_arrays(np.asarray(value, dtype=float), a)
        with np.errstate(invalid="ignore"):
            bad = np.flatnonzero((amp > 0) & (v > fraction * amp))
        if bad.size:
            i = bad[0]
            share = "a quarter of " if fraction < 1 else ""
            slips.append(
                f"{name} = {format_length(float(v.flat[i]))} exceeds {share}the reference amplitude "
                f"{format_length(float(amp.flat[i]))}" + (f" ({bad.size} scenarios)" if v.size > 1 else "")
            )
    if slips:
        warnings.warn(
            "; ".join(slips) + ": lengths are in m (SI); e.g. a 5 mm / 2**9 encoder is Quantizer.from_range(5e-3, 9)",
            UnitsWarning,
            stacklevel=stacklevel,
        )



def widest_band(law: Any) -> float:
    """The widest reset band half-width ``delta`` (m) of a law, a :class:`~resetband.reset.Schedule` of laws or a
    number; NaN if it has none (zero crossing, no reset)."""
    if isinstance(law, int | float | np.integer | np.floating):
        return float(law)
    laws = [x for _, x in law.segments] if hasattr(law, "segments") else [law]
    bands = [float(x.delta) for x in laws if isinstance(getattr(x, "delta", None), int | float)]
    return max(bands) if bands else math.nan
def markdown_text(text: str) -> str:
    """User text (a config's ``name``, ``description``) safe in one markdown line: control characters and line
    breaks become spaces, HTML is escaped, and the brackets and backticks of links, images and code are
    backslash-escaped."""
    flat = "".join(" " if (ord(c) < 32 or 127 <= ord(c) < 160 or c in "\u2028\u2029") else c for c in text)
    return re.sub(r"([\\`\[\]])", r"\\\1", html.escape(flat, quote=False))
