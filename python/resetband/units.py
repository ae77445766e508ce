"""Formatting of SI values and user text for reports and plots."""

from __future__ import annotations

import html
import math
import re

__all__ = ["db", "format_length", "length_unit", "markdown_text"]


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


def length_unit(x: float) -> tuple[float, str]:
    """``(scale, name)`` of the length unit for plotting values around ``x`` (m)."""
    for scale, unit in ((1.0, "m"), (1e-3, "mm"), (1e-6, "um")):
        if abs(x) >= scale:
            return scale, unit
    return 1e-9, "nm"


def db(x: float) -> float:
    """``20 log10 x``; NaN for ``x <= 0`` or non-finite ``x``."""
    return 20 * math.log10(x) if x > 0 and math.isfinite(x) else math.nan


def markdown_text(text: str) -> str:
    """User text (a config's ``name``, ``description``) safe in one markdown line: control characters and line
    breaks become spaces, HTML is escaped, and the brackets and backticks of links, images and code are
    backslash-escaped."""
    flat = "".join(" " if (ord(c) < 32 or 127 <= ord(c) < 160 or c in "\u2028\u2029") else c for c in text)
    return re.sub(r"([\\`\[\]])", r"\\\1", html.escape(flat, quote=False))
