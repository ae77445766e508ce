"""Automatic loop shaping: a CgLp-PID with the notches (and the low-pass) a stage with resonances needs.

:func:`shape_loop` designs the CgLp-PID of :func:`~resetband.design.design_cglp_pid` and, while the loop falls short
of the requirements, adds one filter at a time (Schmidt, Heertjes, Steinbuch, *The Design of High Performance
Mechatronics*, ch. 4):

- requirements: the base linear loop and the describing-function loop (its Nyquist count, a prediction) are
  stable, and so is the sampled loop with ``fs`` on a model; each crosses 0 dB once; and each has
  ``|S|_inf <= 1 / modulus_margin``;
- the frequencies where a requirement fails (the unstable pole or encirclement, every extra crossover, the peak
  of ``|S|``) are matched to the plant's resonances above ``omega_c`` (:func:`~resetband.resonances.find_resonances`,
  within :data:`MATCH_RTOL`): a notch at the resonance, ``zeta_zero`` its damping (the notch's zeros cancel its
  poles) and ``zeta_pole`` so that the loop gain there falls to :data:`NOTCH_TARGET`, within
  [:data:`ZETA_POLE_MIN`, :data:`ZETA_POLE_MAX`];
- a failure above ``omega_c`` at no resonance gets a second-order low-pass ``lowpass2(lowpass_ratio omega_c, 0.7)``
  (once);
- a failure near the crossover (below ``1.5 omega_c``) is not a matter of filters: :class:`~resetband.DesignError`.

The design keeps the DF phase margin at ``omega_c``: each redesign counts the filters' phase in its lead budget.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from ._validate import invalid, positive
from .describing import loop_bls
from .design import CgLpPIDDesign, design_cglp_pid
from .errors import DesignError, InvalidParameterError, UnstableDesignWarning
from .filters import Filter, lowpass2, notch
from .plant import as_plant
from .resonances import Resonance, find_resonances
from .robust_design import design_on_nominal
from .units import format_frequency

__all__ = ["ShapedDesign", "ShapingStep", "shape_loop"]

#: A failure frequency within this relative distance of a resonance is that resonance's.
MATCH_RTOL = 0.25
#: Failures below this multiple of omega_c are the crossover's, not a resonance's.
NEAR_CROSSOVER = 1.5
#: The loop gain a notch brings its resonance down to.
NOTCH_TARGET = 0.3
#: Bounds of a notch's pole damping.
ZETA_POLE_MIN, ZETA_POLE_MAX = 0.1, 0.7


def _summary(d: CgLpPIDDesign) -> dict[str, Any]:
    """The margins of a design: verdicts, crossover counts, modulus margins, the DF phase margin at omega_c and
    the sampled loop's largest pole."""
    bls, df = d.bls_margins, d.df_margins
    assert bls is not None
    assert df is not None
    return {
        "stable": d.stable,
        "df_stable": d.df_stable,
        "sampled_max_abs_pole": None if d.sampled is None else d.sampled.max_abs_pole,
        "bls_crossovers": int(bls.crossovers.size),
        "df_crossovers": int(df.crossovers.size),
        "bls_modulus_margin": bls.modulus_margin,
        "df_modulus_margin": df.modulus_margin,
        "df_phase_margin_at_omega_c": float(d.budget["total"] + 180.0),
    }


@dataclass(frozen=True)
class ShapingStep:
    """One filter :func:`shape_loop` added: the ``filter``, the ``reason`` (the failure and the resonance it
    suppresses, if any), the ``resonance`` (or None for a low-pass) and the margins ``before`` and ``after``
    (dicts: ``stable``, ``df_stable``, ``sampled_max_abs_pole``, crossover counts, modulus margins, DF phase
    margin at ``omega_c``)."""

    filter: Filter
    reason: str
    resonance: Resonance | None
    before: dict[str, Any]
    after: dict[str, Any]

    def __str__(self) -> str:
        b, a = self.before, self.after
        return (
            f"{self.filter!r}: {self.reason}; modulus margin BLS {b['bls_modulus_margin']:.3g} -> "
            f"{a['bls_modulus_margin']:.3g}, DF {b['df_modulus_margin']:.3g} -> {a['df_modulus_margin']:.3g}; "
            f"crossovers BLS {b['bls_crossovers']} -> {a['bls_crossovers']}; stable {b['stable']} -> {a['stable']}"
        )


@dataclass(frozen=True, eq=False)
class ShapedDesign(CgLpPIDDesign):
    """A :class:`~resetband.design.CgLpPIDDesign` chosen by :func:`shape_loop`, with ``steps`` (one
    :class:`ShapingStep` per filter added, in order), ``unshaped`` (the design without filters) and the
    requirement ``modulus_margin``."""

    steps: tuple[ShapingStep, ...] = ()
    unshaped: CgLpPIDDesign | None = field(default=None, repr=False)
    modulus_margin: float = 0.5

    def __str__(self) -> str:
        lines = [super().__str__(), f"  loop shaping: {len(self.steps)} filter(s) added"]
        lines += [f"    {s}" for s in self.steps]
        return "\n".join(lines)


def _failures(d: CgLpPIDDesign, mm: float) -> list[tuple[str, float | None]]:
    """Each failed requirement as ``(text, frequency in rad/s or None)``."""
    bls, df = d.bls_margins, d.df_margins
    assert bls is not None
    assert df is not None
    out: list[tuple[str, float | None]] = []
    for m in (bls, df):
        if m.stable is not True:
            out.append((m.verdict, m.stability.omega if m.stability is not None else None))
        if m.crossovers.size != 1:
            k = int(np.argmin(np.abs(np.log(m.crossovers / d.omega_c)))) if m.crossovers.size else -1
            shown = ", ".join(format_frequency(w) for w in m.crossovers)
            text = f"the {m.label} crosses 0 dB {m.crossovers.size} times ({shown})"
            out += [(text, float(w)) for i, w in enumerate(m.crossovers) if i != k] or [(text, None)]
        if m.modulus_margin < mm:
            text = (
                f"the {m.label}'s modulus margin {m.modulus_margin:.3g} < {mm:g} (|S| peak at "
                f"{format_frequency(m.peak_sensitivity_omega)})"
            )
            out.append((text, m.peak_sensitivity_omega))
    if d.sampled is not None and not d.sampled.stable:
        out.append((str(d.sampled), d.sampled.natural_frequency))
    return out


def _notch_for(plant: Any, controller: Any, r: Resonance) -> Filter:
    """The notch at ``r``: zeros of its damping, poles damped so that the loop gain there falls to NOTCH_TARGET."""
    gain = float(abs(loop_bls(plant, controller, [r.omega])[0]))
    zz = max(r.zeta, 1e-4)
    zp = float(np.clip(zz * gain / NOTCH_TARGET, ZETA_POLE_MIN, ZETA_POLE_MAX))
    return notch(r.omega, zz, max(zp, 2 * zz))


def _design(plant: Any, filters: list[Filter], **kwargs: Any) -> CgLpPIDDesign:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UnstableDesignWarning)
        try:
            return design_cglp_pid(plant, filters=filters, **kwargs)
        except InvalidParameterError as exc:
            shown = "; ".join(repr(f) for f in filters)
            raise DesignError(f"with the filters {shown} the CgLp-PID cannot be designed: {exc}") from exc


@design_on_nominal(widen=True)
def shape_loop(
    plant: Any,
    omega_c: float,
    pm: float,
    gamma: float = 0.0,
    fs: float | None = None,
    delay: int = 0,
    modulus_margin: float = 0.5,
    max_notches: int = 4,
    *,
    lowpass_ratio: float = 8.0,
    open_loop_unstable: int = 0,
    **design: Any,
) -> ShapedDesign:
    """A CgLp-PID with the loop-shaping filters a plant with resonances needs (module docstring): stable, one
    gain crossover, ``|S|_inf <= 1 / modulus_margin`` on the BLS and the DF loop, the DF phase margin ``pm`` at
    ``omega_c``.

    Parameters
    ----------
    plant
        A model or measured data.
    omega_c, pm, gamma
        Target crossover (rad/s), DF phase margin (deg) and reset ratio, as :func:`design_cglp_pid`.
    fs
        Sampling rate (Hz): filters stay below its Nyquist frequency, and on a model the sampled loop must be
        stable too.
    delay
        Computation delay (samples) of the sampled loop.
    modulus_margin
        The smallest distance of the Nyquist curve to -1 allowed, in (0, 1).
    max_notches
        The most notches to add (>= 0).
    lowpass_ratio
        Natural frequency of the low-pass added where the roll-off is too weak, over ``omega_c`` (> 1).
    open_loop_unstable
        Unstable poles of measured plant data (the Nyquist verdicts).
    **design
        Further arguments of :func:`design_cglp_pid` (``cglp_phase``, ``wi_ratio``, ``wf_ratio``).

    Returns
    -------
    ShapedDesign
        The design with its filters, ``steps`` (each filter, why it was added, the margins before and after) and
        ``unshaped``.

    Raises
    ------
    DesignError
        Naming the requirement that still fails when ``max_notches`` notches and a low-pass do not meet it, or
        when it fails at the crossover itself (raise ``pm`` or lower ``omega_c``).
    """
    wc = positive("omega_c", omega_c)
    plant = as_plant(plant)
    mm = positive("modulus_margin", modulus_margin)
    if mm >= 1:
        raise invalid("modulus_margin", modulus_margin, "must be in (0, 1): |S| >= 1 somewhere in any loop")
    if isinstance(max_notches, bool) or not isinstance(max_notches, int) or max_notches < 0:
        raise invalid("max_notches", max_notches, "must be a whole number >= 0")
    if positive("lowpass_ratio", lowpass_ratio) <= 1:
        raise invalid("lowpass_ratio", lowpass_ratio, "the low-pass must sit above the crossover (> 1)")
    kwargs = dict(design, omega_c=wc, pm=pm, gamma=gamma, fs=fs, delay=delay, open_loop_unstable=open_loop_unstable)
    filters: list[Filter] = []
    d = unshaped = _design(plant, filters, **kwargs)
    measured = plant.omega_range
    top = measured[1] if measured is not None else wc * 1e3
    if fs is not None:
        top = min(top, 0.9 * math.pi * fs)
    resonances = find_resonances(plant, wc * 1.2, top) if top > wc * 1.2 else []
    steps: list[ShapingStep] = []
    used: set[float] = set()
    notches = 0
    has_lowpass = False
    while failures := _failures(d, mm):
        above = [(t, w) for t, w in failures if w is not None and w > NEAR_CROSSOVER * wc]
        if not above:
            raise DesignError(
                "shape_loop: " + "; ".join(t for t, _ in failures) + f": the failure is at the crossover "
                f"{format_frequency(wc)}, where filters do not help: raise pm or lower omega_c"
            )
        text, w_fail = above[0]
        match = [r for r in resonances if r.omega not in used and abs(w_fail / r.omega - 1) < MATCH_RTOL]
        if match and notches < max_notches:
            r = min(match, key=lambda r: abs(math.log(w_fail / r.omega)))
            new = _notch_for(plant, d.controller, r)
            used.add(r.omega)
            notches += 1
            reason = f"{text}: notch at the plant's {r}"
        elif not has_lowpass:
            r = None
            new = lowpass2(lowpass_ratio * wc, 0.7)
            has_lowpass = True
            reason = f"{text}: no resonance there, the roll-off is too weak"
        else:
            raise DesignError(
                f"shape_loop: {notches} notch(es) (max_notches = {max_notches}) and a low-pass are not enough: "
                + "; ".join(t for t, _ in failures)
            )
        filters.append(new)
        before = _summary(d)
        d = _design(plant, filters, **kwargs)
        steps.append(ShapingStep(new, reason, r, before, _summary(d)))
    values = {f.name: getattr(d, f.name) for f in fields(CgLpPIDDesign)}
    return ShapedDesign(**values, steps=tuple(steps), unshaped=unshaped, modulus_margin=mm)
