"""One-parameter families of reset laws ``p -> law``: the search space of :func:`resetband.search.tune_law`.

The registry (``family=`` a name; law, parameter ``p``, default bounds):

- ``"band"``: ``ResetBand(p)``, delta (m), :func:`~resetband.search.tune_delta`'s bracket;
- ``"hysteresis"``: ``HysteresisBand(p, HYSTERESIS_RATIO p)``, delta_on (m), as ``"band"``;
- ``"tau"``: ``TimeRegularized(ZeroCrossing(), p)``, tau (s), ``(0, T / 2)``;
- ``"lowpass"``: ``Shaped(ZeroCrossing(), p / (s + p))``, cutoff (rad/s), ``(w_min, min(100 w_max, pi fs / 2))``
  on a log grid;
- ``"adaptive"``: ``AdaptiveBand(p, window=T, delta_min=q)``, kappa, ``(0.05, 2)``.

``T`` is the period of the slowest reference, ``w_min``/``w_max`` the slowest and fastest reference frequencies
(rad/s), ``q`` the loop's quantization step (0 for an ideal sensor), and ``tune_delta``'s bracket is
``(0.5 min, 2.5 max)`` of (Lemma 2, the linear loop's peak ``|r - y_q|``). The hysteresis band re-arms at twice
its firing band (``delta_off = 2 delta_on``), so quantization chatter of up to ``delta_on`` around the band edge
cannot re-arm it. The low-pass trigger filters the measured error before a zero-crossing decision (the shaped reset
of Zhang and HosseinNia, arXiv 2503.15020): a lower cutoff smooths more chatter and delays the resets more, so its
resets fall as ``p`` falls (``increasing=False``). The adaptive band follows ``kappa`` times the error peak over the
last slowest period, never narrower than one encoder step. Any other one-parameter family is a callable
``p -> law`` (wrapped in :class:`Family` with its ``bounds``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from ._validate import invalid
from .reset import AdaptiveBand, HysteresisBand, Law, ResetBand, Shaped, TimeRegularized, ZeroCrossing, _check_law
from .systems import tf

__all__ = ["FAMILIES", "HYSTERESIS_RATIO", "Family", "family"]

#: Names of the registered families.
FAMILIES = ("band", "hysteresis", "tau", "lowpass", "adaptive")
#: ``delta_off / delta_on`` of the registered hysteresis family.
HYSTERESIS_RATIO = 2.0


@dataclass(frozen=True)
class Family:
    """A one-parameter family of reset laws: ``make(p)`` is the law at parameter ``p``.

    ``parameter`` names ``p`` with its unit (axis labels), ``increasing`` says whether the steady-state resets fall
    as ``p`` grows (a band widening) or as it falls (a low-pass cutoff), ``scale`` spaces the search grids
    (``"linear"`` or ``"log"``) and ``default_bounds`` is the search bracket when ``tune_law`` gets none (None:
    bounds are required)."""

    name: str
    make: Callable[[float], Law]
    parameter: str = "p"
    increasing: bool = True
    scale: str = "linear"
    default_bounds: tuple[float, float] | None = None

    def __call__(self, p: float) -> Law:
        law = self.make(float(p))
        _check_law(f"family({p:g})", law)
        return law


def family(
    spec: str | Callable[[float], Law] | Family,
    *,
    band_bracket: tuple[float, float],
    periods: Sequence[float],
    omegas: Sequence[float],
    fs: float,
    q: float,
) -> Family:
    """The :class:`Family` of a registry name (module docs), a callable ``p -> law`` or a :class:`Family`.

    Parameters
    ----------
    spec
        A name of :data:`FAMILIES`, a callable ``p -> law`` or a :class:`Family`.
    band_bracket
        ``tune_delta``'s default bracket ``(lo, hi)`` (m) for the band families.
    periods, omegas
        The references' (slowest) periods (s) and every reference frequency (rad/s).
    fs
        The loop's sampling rate (Hz).
    q
        The loop's quantization step (m; 0 for an ideal sensor).

    Returns
    -------
    Family
    """
    if isinstance(spec, Family):
        return spec
    if callable(spec) and not isinstance(spec, str):
        name = getattr(spec, "__name__", "custom")
        return Family("custom" if name == "<lambda>" else name, spec)
    slowest = max(periods)
    if spec == "band":
        return Family("band", ResetBand, "delta (m)", default_bounds=band_bracket)
    if spec == "hysteresis":
        return Family(
            "hysteresis",
            lambda p: HysteresisBand(p, HYSTERESIS_RATIO * p),
            "delta_on (m)",
            default_bounds=band_bracket,
        )
    if spec == "tau":
        return Family("tau", lambda p: TimeRegularized(ZeroCrossing(), p), "tau (s)", default_bounds=(0.0, slowest / 2))
    if spec == "lowpass":
        hi = min(100 * max(omegas), math.pi * fs / 2)
        return Family(
            "lowpass",
            lambda p: Shaped(ZeroCrossing(), tf([p], [1.0, p])),
            "cutoff (rad/s)",
            increasing=False,
            scale="log",
            default_bounds=(min(omegas), hi),
        )
    if spec == "adaptive":
        return Family("adaptive", lambda p: AdaptiveBand(p, slowest, q), "kappa", default_bounds=(0.05, 2.0))
    raise invalid("family", spec, f"must be a callable p -> law, a Family or one of {FAMILIES}")
