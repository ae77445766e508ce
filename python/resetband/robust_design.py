"""Designs over a plant set: :func:`resetband.design_cglp_pid` and :func:`resetband.shape_loop` on the set's nominal
member, judged on every member.

The design holds ``omega_c`` and the DF phase margin on the nominal member (the user's or the set's median,
:class:`~resetband.PlantSet`) and reports the margins and verdicts of the base linear and the describing-function
loop on every member (:class:`SetDesign`; an unstable member warns :class:`~resetband.errors.UnstableDesignWarning`
naming it). :func:`resetband.shape_loop` on a set also widens each notch to cover its resonance's spread over the
set (a resonance moving over the stroke, ``w_lo`` to ``w_hi`` over the members): the nominal notch ``N`` (depth
``D = zeta_zero / zeta_pole`` at its centre) becomes ``k`` copies centred at ``k`` frequencies spaced geometrically
from ``w_lo`` to ``w_hi``, with ``k`` the smallest (up to :data:`MAX_SPREAD_NOTCHES`) for which
``max |prod_i N_i(j omega)| <= D`` over ``[w_lo, w_hi]``: every member's resonance is then attenuated at least as
deeply as the nominal notch attenuates the nominal resonance. A single notch as deep over a +-10 % spread of a
resonance damped 0.01 would need a pole damping above 2 and some 60 deg of phase at a crossover a quarter of the
resonance frequency; the copies keep the nominal's width. The CgLp-PID is then redesigned with the widened
notches (their phase at ``omega_c`` counted in its lead budget) and judged on every member.
"""

from __future__ import annotations

import functools
import inspect
import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np

from .errors import UnstableDesignWarning
from .plantset import PlantSet
from .robust import SetMargins

if TYPE_CHECKING:
    from .design import CgLpPIDDesign
    from .filters import Filter

__all__ = ["MAX_SPREAD_NOTCHES", "SetDesign", "WidenedNotch", "design_on_nominal", "widen_notch"]

F = TypeVar("F", bound=Callable[..., Any])

#: The most copies of one notch that cover its resonance's spread.
MAX_SPREAD_NOTCHES = 5
#: Frequencies on which the copies' depth over the spread is checked.
SPREAD_POINTS = 400
#: A member's resonance within this relative distance of a notch is the one the notch suppresses.
SPREAD_RTOL = 0.25


@dataclass(frozen=True)
class WidenedNotch:
    """A notch of the nominal design (``nominal``) and the notches covering its resonance's spread ``(w_lo, w_hi)``
    (rad/s) over the set (``widened``)."""

    nominal: Filter
    widened: tuple[Filter, ...]
    spread: tuple[float, float]


@dataclass(frozen=True, eq=False)
class SetDesign:
    """A design on the nominal member of a plant set with its margins on every member.

    Attributes
    ----------
    design
        The :class:`~resetband.design.CgLpPIDDesign` (or :class:`~resetband.loopshape.ShapedDesign`) on the
        nominal member; its attributes are the set design's (``d.params``, ``d.budget``, ...).
    plants
        The :class:`~resetband.PlantSet`.
    bls_margins, df_margins
        :class:`~resetband.robust.SetMargins` of the base linear and the describing-function loop on every member.
    widened
        The notches :func:`resetband.shape_loop` widened to cover the set (:class:`WidenedNotch`).
    """

    design: CgLpPIDDesign
    plants: PlantSet
    bls_margins: SetMargins
    df_margins: SetMargins
    widened: tuple[WidenedNotch, ...] = ()

    @property
    def controller(self) -> Any:
        """The designed controller (filters included)."""
        return self.design.controller

    @property
    def stable(self) -> bool | None:
        """True if the BLS and the DF loop are stable on every member, False if one is not, None otherwise."""
        verdicts = (self.bls_margins.stable, self.df_margins.stable)
        return False if False in verdicts else True if all(verdicts) else None

    @property
    def unstable(self) -> list[Any]:
        """The labels of the members on which the BLS or the DF loop is unstable."""
        bad = set(self.bls_margins.unstable) | set(self.df_margins.unstable)
        return [lab for lab in self.plants.labels if lab in bad]

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__"):
            raise AttributeError(name)
        return getattr(self.design, name)

    def __str__(self) -> str:
        lines = [f"Design on the nominal member {self.plants.nominal_label!r} of {len(self.plants)} plants:"]
        lines.append(str(self.design))
        lines += [f"  widened {w.nominal!r} -> {w.widened!r} (spread {w.spread[0]:.5g}..{w.spread[1]:.5g} rad/s)"
                  for w in self.widened]  # fmt: skip
        lines.append(f"  BLS over the set: {self.bls_margins.verdict}")
        lines.append(f"  DF over the set: {self.df_margins.verdict}")
        lines.append(
            f"  worst DF phase margin {self.df_margins.phase_margin:.2f} deg on {self.df_margins.phase_margin_plant!r},"
            f" worst modulus margin {self.df_margins.modulus_margin:.3g} on {self.df_margins.modulus_margin_plant!r}"
        )
        return "\n".join(lines)


def widen_notch(nominal: Filter, spread: tuple[float, float]) -> list[Filter]:
    """The notches covering ``spread = (w_lo, w_hi)`` (rad/s) at least as deeply as ``nominal`` at its centre
    (module docstring): ``[nominal]`` for a spread within 0.1 % of one frequency.

    Parameters
    ----------
    nominal
        A notch of :func:`resetband.notch` (``omega_pole = omega``).
    spread
        The resonance's lowest and highest frequency over the set (rad/s).

    Returns
    -------
    list of Filter
    """
    from .filters import notch

    lo, hi = spread
    if hi <= lo * 1.001:
        return [nominal]
    zz, zp = nominal.params["zeta_zero"], nominal.params["zeta_pole"]
    grid = np.geomspace(lo, hi, SPREAD_POINTS)
    for k in range(2, MAX_SPREAD_NOTCHES + 1):
        notches = [notch(float(w), zz, zp) for w in np.geomspace(lo, hi, k)]
        depth = np.max(np.abs(np.prod([n.frequency_response(grid) for n in notches], axis=0)))
        if depth <= zz / zp:
            break
    return notches


def _spread(plants: PlantSet, omega: float) -> tuple[float, float]:
    """The lowest and highest frequency over the members of the resonance nearest ``omega`` (within
    :data:`SPREAD_RTOL`; a member without one there does not count)."""
    from .resonances import find_resonances

    found = []
    for p in plants:
        near = [r.omega for r in find_resonances(p, omega / (1 + SPREAD_RTOL), omega * (1 + SPREAD_RTOL))]
        if near:
            found.append(min(near, key=lambda w: abs(math.log(w / omega))))
    return (min(found), max(found)) if found else (omega, omega)


def _widened(plants: PlantSet, design: CgLpPIDDesign, redesign: Callable[[list[Any]], Any]) -> tuple[Any, tuple]:
    """The design redesigned with every notch widened to its resonance's spread, and the widened notches."""
    filters, changed = [], []
    for f in design.filters:
        if f.kind == "notch" and f.params.get("omega_pole", f.params["omega"]) == f.params["omega"]:
            spread = _spread(plants, f.params["omega"])
            wide = widen_notch(f, spread)
            if wide != [f]:
                changed.append(WidenedNotch(f, tuple(wide), spread))
            filters += wide
        else:
            filters.append(f)
    if not changed:
        return design, ()
    return redesign(filters), tuple(changed)


def design_on_nominal(widen: bool = False) -> Callable[[F], F]:
    """Makes a design function ``fn(plant, ...)`` accept a :class:`~resetband.PlantSet`: it then designs on the
    nominal member (``widen``: with every notch widened to its resonance's spread, redesigned by
    :func:`resetband.design_cglp_pid` with the same targets) and returns a :class:`SetDesign` with the margins on
    every member.

    Parameters
    ----------
    widen
        Widen the notches of the nominal design to the set (:func:`resetband.shape_loop`).

    Returns
    -------
    callable
        The decorator.
    """

    def decorate(fn: F) -> F:
        signature = inspect.signature(fn)

        @functools.wraps(fn)
        def wrapper(plant: Any, *args: Any, **kwargs: Any) -> Any:
            if not isinstance(plant, PlantSet):
                return fn(plant, *args, **kwargs)
            from .design import design_cglp_pid
            from .margins import margins

            bound = signature.bind(plant.nominal, *args, **kwargs)
            bound.apply_defaults()
            values = bound.arguments
            design = fn(plant.nominal, *args, **kwargs)
            widened: tuple[WidenedNotch, ...] = ()
            if widen:
                keys = ("omega_c", "pm", "gamma", "fs", "delay", "open_loop_unstable")
                targets = {k: values[k] for k in keys if k in values} | dict(values.get("design", {}))

                def redesign(filters: list[Any]) -> Any:
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore", UnstableDesignWarning)  # judged on the set below
                        return design_cglp_pid(plant.nominal, filters=filters, **targets)

                design, widened = _widened(plant, design, redesign)
            unstable_poles = values.get("open_loop_unstable", 0)
            out = SetDesign(
                design,
                plant,
                margins(plant, design.controller, "bls", open_loop_unstable=unstable_poles),
                margins(plant, design.controller, "df", open_loop_unstable=unstable_poles),
                widened,
            )
            if out.stable is False:
                warnings.warn(
                    f"the design on the nominal member {plant.nominal_label!r} is unstable on {len(out.unstable)} of "
                    f"{len(plant)} plants {out.unstable}: {out.bls_margins.verdict}; {out.df_margins.verdict}",
                    UnstableDesignWarning,
                    stacklevel=2,
                )
            return out

        return wrapper  # type: ignore[return-value]

    return decorate
