"""Anti-windup: what the reset controller's integrating states do while the actuator is at its limit.

``Loop(..., u_limit=U, anti_windup=None | "clamp" | Clamp(states) | BackCalculation(gain, states))``. The
controller compares its own output ``u_k`` with the limit ``[lo, hi]`` (the clip commutes with the loop's delay
line: this is the excess the plant sees ``delay`` samples later). At sample ``k``, after the trapezoidal flow or
the jump of the reset law (``x_k``, ``u_k = C x_k + D e_k``, see :mod:`resetband.loop`), for each named state ``i``
(its contribution to ``u`` is ``C_i x_i``):

- **clamp** (conditional integration; Åström & Hägglund, *Advanced PID Control*, 2006, §3.5; Åström & Murray,
  *Feedback Systems*, §11.3): where ``u_k > hi`` and ``C_i (x_k,i - x_k-1,i) > 0``, or ``u_k < lo`` and
  ``C_i (x_k,i - x_k-1,i) < 0`` (the state's update drives ``u`` further into the limit), the state keeps its
  previous value and ``u_k`` loses that contribution: ``x_k,i = x_k-1,i``, ``u_k -= C_i (x_k,i - x_k-1,i)``
  (decided on the ``u_k`` before any correction; corrections summed in state order). The other states keep their
  update: for an integrator that no other state reads (the PI at the end of the CgLp-PID chain) this is exactly
  the trapezoidal rule with ``dx_i/dt = 0``.
- **back-calculation** (Åström & Hägglund §3.5): the state's contribution to ``u`` is driven by
  ``gain (sat(u) - u)``, ``gain = 1 / T_t`` (1/s), explicit in the previous sample's excess so that there is no
  algebraic loop: ``x_k,i += (gain / (fs C_i)) w_k-1`` and ``u_k += C_i (gain / (fs C_i)) w_k-1`` with
  ``w_k = clip(u_k, lo, hi) - u_k`` of the final ``u_k`` (``w = 0`` before the first sample). Åström & Hägglund's
  rule for the tracking time, ``T_t = sqrt(T_i T_d)``, is :meth:`BackCalculation.from_pid`.

Which states: by default the integrating ones, :func:`integrating_states` — for each eigenvalue of the
controller's ``A`` with ``|lambda| <= 1e-3 rho(A)`` (``rho`` the spectral radius; an integrator's 0, a leaky
integrator far below the other corners) the state of largest participation ``|v_i w_i|`` (right and left
eigenvectors, Pérez-Arriaga, Verghese & Schweppe 1982), kept if it contributes to ``u`` (``C_i != 0``) and does
not reset (a reset state's windup is limited by its reset) — or the list given by ``states=``. Resets act as they
do without anti-windup. Anti-windup acts only while the actuator is at its limit: without ``u_limit`` the run is
the plain loop's, and at ``anti_windup=None`` the kernel is bit-identical to a loop without it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._validate import invalid, positive
from .systems import ResetSystem

__all__ = ["AntiWindup", "BackCalculation", "Clamp", "as_anti_windup", "integrating_states"]

#: An eigenvalue with ``|lambda| <= INTEGRATING * rho(A)`` is an integrator's.
INTEGRATING = 1e-3


def _states(states: Sequence[int] | None) -> tuple[int, ...] | None:
    if states is None:
        return None
    if isinstance(states, str) or not isinstance(states, Sequence | np.ndarray):
        raise invalid("states", states, "must be a sequence of controller state indices or None")
    out = []
    for s in states:
        if isinstance(s, bool) or not isinstance(s, int | np.integer) or s < 0:
            raise invalid("states", list(states), "state indices must be integers >= 0")
        out.append(int(s))
    if not out or len(set(out)) != len(out):
        raise invalid("states", list(states), "needs at least one state, each listed once")
    return tuple(sorted(out))


@dataclass(frozen=True)
class Clamp:
    """Conditional integration: while ``u`` is beyond the limit, a named state whose update drives ``u`` further
    into it keeps its previous value (module documentation; Åström & Hägglund 2006, §3.5).

    Parameters
    ----------
    states
        Controller state indices (None: :func:`integrating_states`).
    """

    states: tuple[int, ...] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "states", _states(self.states))

    kind = "clamp"


@dataclass(frozen=True)
class BackCalculation:
    """Back-calculation: each named state's contribution to ``u`` is driven by ``gain (sat(u) - u)``, from the
    previous sample's excess (module documentation; Åström & Hägglund 2006, §3.5).

    Parameters
    ----------
    gain
        ``1 / T_t`` (1/s, the tracking time ``T_t``), at most ``fs``.
    states
        Controller state indices (None: :func:`integrating_states`).
    """

    gain: float
    states: tuple[int, ...] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "gain", positive("gain", self.gain))
        object.__setattr__(self, "states", _states(self.states))

    kind = "back_calculation"

    @classmethod
    def from_pid(cls, ti: float, td: float, states: Sequence[int] | None = None) -> BackCalculation:
        """Åström & Hägglund's tracking time ``T_t = sqrt(T_i T_d)``: ``gain = 1 / sqrt(T_i T_d)``.

        Parameters
        ----------
        ti, td
            Integral and derivative times (s); for :func:`~resetband.cglp_pid` ``1 / wi`` and ``1 / wd``.
        states
            As for :class:`BackCalculation`.

        Returns
        -------
        BackCalculation
        """
        return cls(1.0 / math.sqrt(positive("ti", ti) * positive("td", td)), states)


AntiWindup = Clamp | BackCalculation


def as_anti_windup(value: Any) -> Clamp | BackCalculation | None:
    """``None``, ``"clamp"`` (:class:`Clamp` on the integrating states), a :class:`Clamp` or a
    :class:`BackCalculation`.

    Parameters
    ----------
    value
        The ``anti_windup`` argument of :class:`~resetband.Loop`.

    Returns
    -------
    Clamp or BackCalculation or None
    """
    if value is None or isinstance(value, Clamp | BackCalculation):
        return value
    if value == "clamp":
        return Clamp()
    raise invalid("anti_windup", value, "must be None, 'clamp', a Clamp(states) or a BackCalculation(gain, states)")


def integrating_states(controller: ResetSystem) -> tuple[int, ...]:
    """The states anti-windup acts on by default: for each eigenvalue of ``A`` with
    ``|lambda| <= 1e-3 rho(A)``, the state of largest participation ``|v_i w_i|`` (right eigenvector ``v``, left
    ``w``, ``w^T v = 1``), if it contributes to ``u`` (``C_i != 0``) and does not reset.

    Parameters
    ----------
    controller
        The reset controller.

    Returns
    -------
    tuple of int
        Increasing state indices (empty when the controller has none).
    """
    a = np.asarray(controller.A, dtype=float)
    if a.size == 0:
        return ()
    lam, v = np.linalg.eig(a)
    rho = float(np.max(np.abs(lam)))
    if np.linalg.cond(v) > 1e8:  # a defective A (e.g. a double integrator): participation is not defined
        found = {i for i in range(a.shape[0]) if abs(a[i, i]) <= INTEGRATING * rho}
    else:
        w = np.linalg.inv(v).T  # left eigenvectors, columns, w_j^T v_j = 1
        found = {int(np.argmax(np.abs(v[:, j] * w[:, j]))) for j in np.flatnonzero(np.abs(lam) <= INTEGRATING * rho)}
    c = np.asarray(controller.C, dtype=float).reshape(-1)
    return tuple(sorted(i for i in found if c[i] != 0 and not controller.resetting[i]))


def resolve(aw: Clamp | BackCalculation, controller: ResetSystem) -> tuple[int, ...]:
    """The states ``aw`` acts on in ``controller``: its own (checked: in range, ``C_i != 0``, not resetting) or
    :func:`integrating_states`; refuses a controller without any."""
    c = np.asarray(controller.C, dtype=float).reshape(-1)
    if aw.states is None:
        states = integrating_states(controller)
        if not states:
            raise invalid(
                "anti_windup",
                aw,
                "the controller has no integrating state that contributes to u and does not reset: give states=",
            )
        return states
    for i in aw.states:
        if i >= controller.order:
            raise invalid("anti_windup states", list(aw.states), f"indices must be below the order {controller.order}")
        if c[i] == 0:
            raise invalid("anti_windup states", i, f"state {i} does not contribute to u (C[{i}] = 0)")
        if controller.resetting[i]:
            raise invalid("anti_windup states", i, f"state {i} resets (A_rho = {controller.A_rho[i]:g})")
    return aw.states


def check_gain(aw: Clamp | BackCalculation, fs: float) -> None:
    """Refuses a back-calculation gain above ``fs`` (a tracking time shorter than one sample)."""
    if isinstance(aw, BackCalculation) and not aw.gain <= fs:
        raise invalid("gain", aw.gain, f"must be at most fs = {fs:g} 1/s (a tracking time of at least one sample)")


def wire(aw: Clamp | BackCalculation | None, controller: ResetSystem) -> tuple[str, list[int], float] | None:
    """The core's ``(law, states, gain)`` of ``aw`` on ``controller`` (None: no anti-windup)."""
    if aw is None:
        return None
    gain = aw.gain if isinstance(aw, BackCalculation) else 0.0
    return (aw.kind, list(resolve(aw, controller)), gain)
