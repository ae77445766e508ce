"""Loop-shaping filters: linear elements in series with the reset controller (they never reset).

Each constructor returns a :class:`Filter`, a :class:`~resetband.systems.ResetSystem` with ``A_rho = I`` that
also records its kind and parameters (``.kind``, ``.params``); frequencies are in rad/s, or in Hz with ``hz=True``.
The notch and the low-passes have unit DC gain (Schmidt, Heertjes, Steinbuch, *The Design of High Performance
Mechatronics*, 3rd ed., ch. 4):

- ``notch``: ``N(s) = (w_p^2 / w^2) (s^2 + 2 zeta_z w s + w^2) / (s^2 + 2 zeta_p w_p s + w_p^2)``; depth
  ``zeta_z / zeta_p`` at ``w`` when ``w_p = w``; ``w_p != w`` is the skewed notch;
- ``lowpass``: ``w / (s + w)``;
- ``lowpass2``: ``w^2 / (s^2 + 2 zeta w s + w^2)``;
- ``lti_filter``: any stable, proper SISO model, as given.

In a sampled loop each state follows the trapezoidal rule like every controller state; a filter frequency above
the Nyquist frequency ``pi fs`` cannot be realised and is refused where a design has ``fs``
(:func:`check_nyquist`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ._validate import finite, invalid, positive_in
from .systems import ResetSystem, StateSpace, as_statespace

__all__ = ["Filter", "check_nyquist", "lowpass", "lowpass2", "lti_filter", "notch"]

#: Allowed filter frequencies (rad/s), as the elements'.
FREQUENCY_RANGE = (1e-12, 1e12)
#: Allowed damping ratios.
DAMPING_MAX = 1e6


class Filter(ResetSystem):
    """A linear loop-shaping filter: a :class:`~resetband.systems.ResetSystem` with no resetting state, its
    ``kind`` (``"notch"``, ``"lowpass"``, ``"lowpass2"``, ``"lti"``) and ``params`` (rad/s)."""

    kind: str
    params: dict[str, float]

    def __init__(self, system: StateSpace, kind: str, params: dict[str, float]) -> None:
        super().__init__(system.A, system.B, system.C, system.D, np.ones(system.order))
        object.__setattr__(self, "kind", kind)
        object.__setattr__(self, "params", dict(params))

    @property
    def spec(self) -> dict[str, dict[str, float]]:
        """``{kind: params}``, the form a design lists its filters in (and a TOML file gives them)."""
        return {self.kind: dict(self.params)}

    @property
    def top_frequency(self) -> float:
        """The fastest pole or zero (rad/s): what must stay below the Nyquist frequency of a sampled loop."""
        roots = np.concatenate([self.poles(), self.zeros()])
        return float(np.max(np.abs(roots), initial=0.0))

    def __repr__(self) -> str:
        shown = ", ".join(f"{k}={v:.6g}" for k, v in self.params.items())
        return f"Filter({self.kind}: {shown})"


def _frequency(name: str, value: Any, hz: bool) -> float:
    scale = 2 * math.pi if hz else 1.0
    lo, hi = (f / scale for f in FREQUENCY_RANGE)
    return scale * positive_in(name, value, lo, hi, "Hz" if hz else "rad/s")


def _damping(name: str, value: Any, strict: bool) -> float:
    z = finite(name, value)
    if z < 0 or z > DAMPING_MAX or (strict and z == 0):
        floor = "> 0 (zero damping puts the filter's poles on the imaginary axis)" if strict else ">= 0"
        raise invalid(name, value, f"the damping ratio must be {floor} and <= {DAMPING_MAX:g}")
    return z


def _second_order(num: tuple[float, float, float], den: tuple[float, float, float]) -> StateSpace:
    """``(n2 s^2 + n1 s + n0) / (s^2 + d1 s + d0)`` as ``A = [[-d1, -w], [w, 0]], B = [1, 0]``, ``w = sqrt(d0)``
    (the controllable canonical form with its second state scaled by ``w``, so that the entries are of the order
    of ``w`` rather than ``w^2`` and the eigenvectors stay well conditioned), ``C = [n1 - n2 d1, (n0 - n2 d0) / w]``,
    ``D = n2``."""
    n2, n1, n0 = num
    _, d1, d0 = den
    w = math.sqrt(d0)
    return StateSpace([[-d1, -w], [w, 0.0]], [1.0, 0.0], [n1 - n2 * d1, (n0 - n2 * d0) / w], n2)


def notch(
    omega: float, zeta_zero: float, zeta_pole: float, omega_pole: float | None = None, hz: bool = False
) -> Filter:
    """Notch ``N(s) = (w_p^2 / w^2) (s^2 + 2 zeta_zero w s + w^2) / (s^2 + 2 zeta_pole w_p s + w_p^2)``, unit DC
    gain; ``|N(j w)| = zeta_zero / zeta_pole`` for ``w_p = w`` (Schmidt et al., ch. 4).

    Parameters
    ----------
    omega
        Frequency of the zeros ``w``, the notch (rad/s; Hz with ``hz=True``), > 0.
    zeta_zero
        Damping of the zeros (>= 0; 0 is an infinitely deep notch).
    zeta_pole
        Damping of the poles (> 0); ``zeta_zero < zeta_pole`` for a notch.
    omega_pole
        Frequency of the poles ``w_p`` (same unit as ``omega``); None: ``omega``. Different values give the
        skewed notch (gain change ``(w_p / w)^2`` from below to above).
    hz
        Frequencies in Hz instead of rad/s.

    Returns
    -------
    Filter
        Two states, ``kind = "notch"``, ``params = {omega, zeta_zero, zeta_pole, omega_pole}`` (rad/s).

    Examples
    --------
    >>> import resetband as rb
    >>> N = rb.notch(420.0, 0.02, 0.3, hz=True)
    >>> round(abs(complex(N.frequency_response([2 * 3.141592653589793 * 420.0])[0])), 4)
    0.0667
    """
    w = _frequency("omega", omega, hz)
    wp = w if omega_pole is None else _frequency("omega_pole", omega_pole, hz)
    zz, zp = _damping("zeta_zero", zeta_zero, False), _damping("zeta_pole", zeta_pole, True)
    g = wp * wp / (w * w)
    system = _second_order((g, g * 2 * zz * w, wp * wp), (1.0, 2 * zp * wp, wp * wp))
    return Filter(system, "notch", {"omega": w, "zeta_zero": zz, "zeta_pole": zp, "omega_pole": wp})


def lowpass(omega: float, hz: bool = False) -> Filter:
    """First-order low-pass ``w / (s + w)``, unit DC gain.

    Parameters
    ----------
    omega
        Corner frequency ``w`` (rad/s; Hz with ``hz=True``), > 0.
    hz
        Frequency in Hz instead of rad/s.

    Returns
    -------
    Filter
        One state, ``kind = "lowpass"``, ``params = {omega}`` (rad/s).
    """
    w = _frequency("omega", omega, hz)
    return Filter(StateSpace([[-w]], [1.0], [w], 0.0), "lowpass", {"omega": w})


def lowpass2(omega: float, zeta: float = 0.7, hz: bool = False) -> Filter:
    """Second-order low-pass ``w^2 / (s^2 + 2 zeta w s + w^2)``, unit DC gain (``zeta`` 0.5 to 0.7 and ``w`` 5 to
    10 times the crossover in practice).

    Parameters
    ----------
    omega
        Natural frequency ``w`` (rad/s; Hz with ``hz=True``), > 0.
    zeta
        Damping ratio (> 0).
    hz
        Frequency in Hz instead of rad/s.

    Returns
    -------
    Filter
        Two states, ``kind = "lowpass2"``, ``params = {omega, zeta}`` (rad/s).
    """
    w = _frequency("omega", omega, hz)
    z = _damping("zeta", zeta, True)
    return Filter(_second_order((0.0, 0.0, w * w), (1.0, 2 * z * w, w * w)), "lowpass2", {"omega": w, "zeta": z})


def lti_filter(system: Any) -> Filter:
    """Any stable, proper SISO LTI block as a loop-shaping filter (its gain as given, not normalised).

    Parameters
    ----------
    system
        A resetband or python-control model (continuous time); a reset system must have no resetting state.

    Returns
    -------
    Filter
        The same (A, B, C, D), ``kind = "lti"``, ``params = {}``.
    """
    module = type(system).__module__ or ""
    if module.startswith("control") and type(system).__name__ == "TransferFunction":
        num, den = np.trim_zeros(np.ravel(system.num[0][0]), "f"), np.trim_zeros(np.ravel(system.den[0][0]), "f")
        if num.size > den.size:
            degrees = f"deg(num) = {num.size - 1} > deg(den) = {den.size - 1}"
            raise invalid("system", system, f"the filter must be proper: {degrees}")
    s = as_statespace(system, "system")
    if isinstance(s, ResetSystem) and np.any(s.resetting):
        raise invalid("system", s, "a filter never resets: every A_rho entry must be 1")
    poles = s.poles()
    if np.any(poles.real >= 0):
        worst = complex(poles[np.argmax(poles.real)])
        raise invalid("system", s, f"the filter must be stable: pole s = {worst:.6g} rad/s has Re s >= 0")
    return Filter(StateSpace(s.A, s.B, s.C, s.D), "lti", {})


def check_nyquist(filters: Sequence[Filter], fs: float, name: str = "filters") -> None:
    """Raises :class:`~resetband.InvalidParameterError` when a filter's fastest pole or zero lies at or above the
    Nyquist frequency ``pi fs`` (rad/s) of a loop sampled at ``fs`` (Hz).

    Parameters
    ----------
    filters
        The filters.
    fs
        Sampling rate (Hz).
    name
        The parameter named in the message.
    """
    nyquist = math.pi * fs
    for i, f in enumerate(filters):
        if f.top_frequency >= nyquist:
            raise invalid(
                f"{name}[{i}]",
                f,
                f"its pole or zero at {f.top_frequency:.6g} rad/s ({f.top_frequency / 2 / math.pi:.6g} Hz) is not "
                f"below the Nyquist frequency pi fs = {nyquist:.6g} rad/s ({fs / 2:.6g} Hz) of the loop",
            )


def as_filters(filters: Any, name: str = "filters") -> list[Filter]:
    """``filters`` (None, or a sequence of :class:`Filter` or stable proper models) as a list of filters."""
    if filters is None:
        return []
    if isinstance(filters, StateSpace) or not isinstance(filters, Sequence) or isinstance(filters, str):
        raise invalid(name, filters, "must be a list of filters (resetband.notch, lowpass, lowpass2, lti_filter)")
    return [f if isinstance(f, Filter) else lti_filter(f) for f in filters]
