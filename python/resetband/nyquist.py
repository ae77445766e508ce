"""Stability verdicts of a feedback loop ``L`` in negative unity feedback: from the closed-loop poles of a model, or
by the Nyquist criterion on frequency-response values (measured data, or the describing-function loop).

Nyquist (Franklin, Powell, Emami-Naeini, *Feedback Control of Dynamic Systems*, §6.3): ``Z = N + P_ol`` closed-loop
poles lie in the right half-plane, with ``P_ol`` the open loop's unstable poles and ``N`` the clockwise
encirclements of -1 by ``L`` over the Nyquist contour. With ``theta(omega)`` the continuous (unwrapped) phase of
``1 + L(j omega)`` on ``omega > 0`` and ``k`` poles of ``L`` at ``s = 0`` (indented on the right: ``k`` half-turns
clockwise of infinite radius), the net counter-clockwise turn over the contour is ``2 Delta - k pi`` with
``Delta = theta(inf) - theta(0+)``, so

    ``Z = P_ol - Delta / pi + k / 2``.

On a finite range ``[omega_lo, omega_hi]``: below it ``L`` is taken as its asymptote (phase constant; with ``k > 0``
``1 + L`` turns onto the direction of ``L`` as ``|L| -> inf``, a turn of less than pi), above it ``|L(j omega_hi)|
< 1`` is required (``1 + L`` then stays in the disc of radius 1 about 1 and returns to angle 0 without turning
around the origin); otherwise no verdict is given. The poles at ``s = 0`` of measured data are detected from the
low-frequency slope of ``|P|`` (``-20 k`` dB/decade, as :func:`resetband.fit` does).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._validate import invalid
from .plant import as_plant
from .systems import as_reset_system
from .units import format_frequency

__all__ = ["Verdict", "closed_loop_poles", "count_open_loop", "nyquist_verdict", "pole_verdict"]

#: A pole with ``|s|`` below this (relative to the fastest pole, and absolutely below 1e-9 rad/s) is at s = 0.
_ORIGIN_RTOL = 1e-9
#: The Nyquist count is an integer; further from one than this the count is inconclusive.
_COUNT_TOL = 0.25


@dataclass(frozen=True, eq=False)
class Verdict:
    """A stability verdict: ``stable`` (True, False, or None where no verdict can be given), one line ``text``
    saying why, the frequency ``omega`` (rad/s) of the unstable pole or of the encirclement (None when stable),
    ``method`` (``"poles"`` or ``"nyquist"``) and, for a Nyquist count, ``unstable_poles = Z``."""

    stable: bool | None
    text: str
    method: str
    omega: float | None = None
    unstable_poles: int | None = None
    poles: NDArray[np.complex128] = field(default_factory=lambda: np.zeros(0, complex), repr=False)

    def __bool__(self) -> bool:
        return bool(self.stable)


def closed_loop_poles(plant: Any, controller: Any) -> NDArray[np.complex128]:
    """Eigenvalues of the closed loop ``u = C e``, ``e = -y``, ``y = P u`` (the controller's base linear system):
    with ``u = (C_c x_c - D_c C_p x_p) / (1 + D_c D_p)``, ``x_p' = A_p x_p + B_p u``, ``x_c' = A_c x_c - B_c y``.

    Parameters
    ----------
    plant, controller
        A model and a (reset or linear) controller.
    """
    p = as_plant(plant).rational()
    c = as_reset_system(controller).base
    den = 1.0 + c.D * p.D
    if den == 0:
        raise invalid("controller", c, "the loop is not well posed: 1 + D_c D_p = 0")
    n_p = p.order
    # u = ku @ x with x = [x_p, x_c]; y = C_p x_p + D_p u
    ku = np.concatenate([-c.D * p.C, c.C]) / den
    ky = np.concatenate([p.C, np.zeros(c.order)]) + p.D * ku
    a = np.zeros((n_p + c.order, n_p + c.order))
    a[:n_p, :n_p] = p.A
    a[n_p:, n_p:] = c.A
    a[:n_p, :] += np.outer(p.B, ku)
    a[n_p:, :] -= np.outer(c.B, ky)
    return np.linalg.eigvals(a).astype(np.complex128) if a.size else np.zeros(0, complex)


def pole_verdict(plant: Any, controller: Any, what: str = "BLS loop") -> Verdict:
    """The verdict from the closed-loop poles (:func:`closed_loop_poles`): unstable when one has ``Re s >= 0``.

    Parameters
    ----------
    plant, controller
        A model and a (reset or linear) controller.
    what
        The loop's name in the text.
    """
    poles = closed_loop_poles(plant, controller)
    if poles.size == 0:
        return Verdict(True, f"{what}: stable (no state)", "poles", poles=poles)
    k = int(np.argmax(poles.real))
    worst = complex(poles[k])
    if worst.real < 0:
        return Verdict(
            True, f"{what}: stable, slowest closed-loop pole Re s = {worst.real:.5g} rad/s", "poles", poles=poles
        )
    n = int(np.sum(poles.real >= 0))
    w = abs(worst)
    pair = f"{worst.real:.5g} +- {abs(worst.imag):.5g}j" if worst.imag else f"{worst.real:.5g}"
    return Verdict(
        False,
        f"{what}: UNSTABLE, {n} closed-loop pole(s) with Re s >= 0, s = {pair} rad/s (at {format_frequency(w)})",
        "poles",
        omega=w,
        unstable_poles=n,
        poles=poles,
    )


def _at_origin(poles: NDArray[np.complex128]) -> NDArray[np.bool_]:
    scale = max(1.0, float(np.max(np.abs(poles), initial=0.0)))
    return np.abs(poles) <= _ORIGIN_RTOL * scale


def _slope_integrators(data: Any) -> int:
    """Poles at s = 0 of measured data: the rounded low-frequency slope of ``|P|`` (decades per decade, >= 0)."""
    from .fit import _slope

    return max(0, round(-_slope(data, low=True)))


def count_open_loop(plant: Any, controller: Any, open_loop_unstable: int = 0) -> tuple[int, int]:
    """``(k, P_ol)``: the open loop's poles at ``s = 0`` and in the open right half-plane.

    A model's from its poles; measured data's integrators from its low-frequency slope and its unstable poles as
    given (``open_loop_unstable``); the controller's (base linear system's) from its poles.

    Parameters
    ----------
    plant, controller
        The loop.
    open_loop_unstable
        Unstable poles of measured plant data (a model's are counted from the model).
    """
    c = as_reset_system(controller).base.poles()
    at0 = _at_origin(c)
    k, unstable = int(at0.sum()), int(np.sum((c.real > 0) & ~at0))
    plant = as_plant(plant)
    if plant.is_data:
        return k + _slope_integrators(plant.data), unstable + open_loop_unstable
    p = plant.rational().poles()
    p0 = _at_origin(p)
    return k + int(p0.sum()), unstable + int(np.sum((p.real > 0) & ~p0))


def _wrap(x: NDArray[np.float64] | float) -> Any:
    """Into (-pi, pi]."""
    return np.pi - np.remainder(np.pi - np.asarray(x), 2 * np.pi)


def nyquist_verdict(
    omega: NDArray[np.float64], loop: NDArray[np.complex128], integrators: int, open_loop_unstable: int, what: str
) -> Verdict:
    """The Nyquist count (module docstring) from ``L(j omega)`` on an ascending grid ``omega`` (rad/s) dense enough
    that ``1 + L`` turns by less than pi between neighbours.

    Parameters
    ----------
    omega
        Ascending frequencies (rad/s, > 0).
    loop
        ``L(j omega)``.
    integrators
        Poles of ``L`` at ``s = 0`` (``k``).
    open_loop_unstable
        Poles of ``L`` in the open right half-plane (``P_ol``).
    what
        The loop's name in the text.

    Returns
    -------
    Verdict
        ``stable`` None (no verdict) when ``|L| >= 1`` at the top of the range or the count is not an integer.
    """
    top = float(abs(loop[-1]))
    if top >= 1.0:
        return Verdict(
            None,
            f"{what}: no verdict: |L| = {top:.4g} >= 1 at the top of the range ({format_frequency(float(omega[-1]))});"
            " the Nyquist count needs |L| < 1 beyond the data",
            "nyquist",
        )
    theta = np.unwrap(np.angle(1.0 + loop))
    start = float(theta[0])
    if integrators:
        start += float(_wrap(np.angle(loop[0]) - theta[0]))
    end = float(theta[-1] - _wrap(theta[-1]))
    z_float = open_loop_unstable - (end - start) / math.pi + integrators / 2
    z = round(z_float)
    if z < 0 and abs(z_float - z) <= _COUNT_TOL:
        return Verdict(
            None,
            f"{what}: no verdict: the Nyquist count gives {z} closed-loop unstable poles: the open loop has more "
            f"unstable poles than the {open_loop_unstable} counted (give the plant's as open_loop_unstable)",
            "nyquist",
        )
    if abs(z_float - z) > _COUNT_TOL:
        return Verdict(
            None,
            f"{what}: no verdict: the Nyquist count {z_float:.3g} is not a whole number of poles (1 + L passes "
            "through or close to 0: a pole on the imaginary axis, or a grid too coarse)",
            "nyquist",
        )
    if z == 0:
        text = f"{what}: stable by the Nyquist criterion (no net encirclement of -1)"
        return Verdict(True, text, "nyquist", unstable_poles=0)
    # where L crosses the negative real axis left of -1 clockwise (theta decreasing through an odd multiple of pi);
    # those below the first gain crossover belong to the low-frequency phase of the integrators, balanced by the
    # indentation at s = 0: the ones above it are named first
    m = np.floor((theta - np.pi) / (2 * np.pi))
    cross = np.flatnonzero(m[1:] < m[:-1])
    below = np.flatnonzero(np.abs(loop) < 1.0)
    if below.size and np.any(cross + 1 > below[0]):
        cross = cross[cross + 1 > below[0]]
    w = float(omega[cross[0] + 1]) if cross.size else None
    at = ", ".join(format_frequency(float(omega[i + 1])) for i in cross[:3]) if cross.size else "no finite frequency"
    return Verdict(
        False,
        f"{what}: UNSTABLE by the Nyquist criterion, {z} closed-loop pole(s) in the right half-plane; L encircles -1 "
        f"clockwise crossing the negative real axis left of -1 at {at}",
        "nyquist",
        omega=w,
        unstable_poles=z,
    )

