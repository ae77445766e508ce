"""Plant observers for the observer-based reset trigger (:class:`~resetband.ObserverTrigger`).

A discrete observer in predictor form at the loop's rate, on the exactly (ZOH) discretized plant model:
``x_hat[k+1] = A_d x_hat[k] + B_d u[k] + L (y_q[k] - C x_hat[k])``, ``y_hat[k] = C x_hat[k]``; its error decays as
``(A_d - L C)^k``. The quantizer is modelled as white measurement noise of variance ``q^2 / 12`` (the usual, and
approximate, model of an encoder) plus the loop's Gaussian noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from ._lazy import scipy
from ._memo import Memo, value_key
from ._validate import finite_array, invalid, positive
from .plant import as_plant
from .systems import StateSpace

if TYPE_CHECKING:
    from .loop import Loop

__all__ = ["Observer", "kalman_observer", "observer"]

#: The ZOH discretization and the Kalman gain of each distinct model, rate and noise levels: every wire of an
#: :class:`~resetband.ObserverTrigger` (one per simulated loop) resolves its observer again.
_DISCRETE = Memo()
_GAINS = Memo()


def _zoh(model: StateSpace, fs: float) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    d = model.zoh(1.0 / fs)
    for x in (d.A, d.B, d.C):
        x.flags.writeable = False  # shared by every caller of Observer.discrete
    return d.A, d.B, d.C


#: Largest order of an observer's model (the core's limit, the plant's: ``MAX_OBSERVER_ORDER`` of
#: ``rb-core/trigger.rs``).
MAX_OBSERVER_ORDER: int = _core.MAX_OBSERVER_ORDER


@dataclass(frozen=True, eq=False)
class Observer:
    """A plant observer: the continuous ``model`` (discretized by ZOH at ``fs``) with a fixed gain ``L`` or a
    steady-state Kalman gain from ``process_std`` and ``measurement_std`` (None: from the loop's encoder and noise,
    resolved when the loop runs)."""

    model: StateSpace
    fs: float
    gain: NDArray[np.float64] | None = None
    process_std: float | None = None
    measurement_std: float | None = None

    def resolve(self, loop: Loop) -> tuple[StateSpace, NDArray[np.float64]]:
        """``(model, L)`` for ``loop``, with ``A_d - L C`` checked stable.

        Parameters
        ----------
        loop
            The loop the observer runs in: its ``fs`` must be the observer's; a Kalman gain without
            ``measurement_std`` takes the measurement noise from its encoder and noise (:meth:`measurement_variance`).

        Returns
        -------
        tuple
            The continuous model and the gain ``L`` (length n).
        """
        if loop.fs != self.fs:
            raise invalid("observer", f"fs = {self.fs:g} Hz", f"must be built at the loop's fs = {loop.fs:g} Hz")
        gain = self.gain if self.gain is not None else self.kalman_gain(self.measurement_variance(loop))
        poles = self.error_poles(gain)
        if np.max(np.abs(poles)) >= 1:
            raise invalid(
                "observer gain",
                gain.tolist(),
                f"A_d - L C has a pole at |z| = {np.max(np.abs(poles)):.6g} >= 1: the estimate would diverge",
            )
        return self.model, gain

    def measurement_variance(self, loop: Loop) -> float:
        """``measurement_std^2``, by default ``q^2 / 12 + noise_std^2`` of ``loop``.

        Parameters
        ----------
        loop
            The loop whose encoder step ``q`` (m) and Gaussian ``noise_std`` (m) give the default.

        Returns
        -------
        float
            The measurement noise variance (m^2).
        """
        if self.measurement_std is not None:
            return self.measurement_std * self.measurement_std
        q = 0.0 if loop.quantizer is None else loop.quantizer.q
        var = q**2 / 12 + loop.noise_std**2
        if var == 0:
            raise invalid("measurement_std", None, "the loop has neither an encoder nor noise: give measurement_std")
        return var

    def discrete(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """``(A_d, B_d, C)`` of the model at fs (the core's exact ZOH)."""
        m = self.model
        return _DISCRETE.get(value_key(m.A, m.B, m.C, m.D, self.fs), lambda: _zoh(m, self.fs))

    def kalman_gain(self, measurement_variance: float) -> NDArray[np.float64]:
        """The predictor-form steady-state Kalman gain ``L = A_d P C^T / (C P C^T + R)``, ``P`` from the discrete
        Riccati equation with process noise ``Q = process_std^2 B_d B_d^T`` (a force noise at the plant input)
        and ``R`` = ``measurement_variance``.

        Parameters
        ----------
        measurement_variance
            ``R``, the variance of the measurement noise (m^2).

        Returns
        -------
        numpy.ndarray
            ``L``, one entry per state of the model.
        """
        if self.process_std is None:
            raise invalid("process_std", None, "a Kalman observer needs the process noise level")
        m, std = self.model, self.process_std
        key = value_key(m.A, m.B, m.C, m.D, self.fs, std, measurement_variance)
        return _GAINS.get(key, lambda: self._solve_kalman_gain(std, measurement_variance)).copy()

    def _solve_kalman_gain(self, process_std: float, measurement_variance: float) -> NDArray[np.float64]:
        a, b, c = self.discrete()
        # Solved for P / R with Q / R and unit R (the same P, scaled): encoder-sized R (1e-18 m^2) next to a small
        # force noise would otherwise leave the solver's matrix pencil ill-conditioned.
        if not (math.isfinite(measurement_variance) and measurement_variance > 0):
            raise invalid(
                "measurement_std",
                math.sqrt(measurement_variance) if measurement_variance >= 0 else measurement_variance,
                "its square (the noise variance) must be a finite number > 0: give a std in [1e-150, 1e150] m",
            )
        ratio = process_std / math.sqrt(measurement_variance)
        if not 1e-150 <= ratio <= 1e150:
            raise invalid(
                "process_std",
                process_std,
                f"process_std / measurement_std = {ratio:g} must lie in [1e-150, 1e150] (its square scales the "
                "Riccati equation)",
            )
        q = (ratio * ratio) * np.outer(b, b)
        try:
            p = measurement_variance * scipy.linalg.solve_discrete_are(a.T, c[:, None], q, np.ones((1, 1)))
        except (ValueError, np.linalg.LinAlgError) as exc:
            raise invalid(
                "process_std", process_std, f"the Riccati equation has no stabilizing solution ({exc})"
            ) from exc
        return (a @ p @ c) / (c @ p @ c + measurement_variance)

    def error_poles(self, gain: ArrayLike) -> NDArray[np.complex128]:
        """Eigenvalues of ``A_d - L C``.

        Parameters
        ----------
        gain
            The observer gain ``L`` (length n).

        Returns
        -------
        numpy.ndarray
            The observer's error poles (z-plane; stable when every ``|z| < 1``).
        """
        a, _, c = self.discrete()
        return np.linalg.eigvals(a - np.outer(np.asarray(gain, dtype=float), c))


def _model(plant: Any, fs: float) -> tuple[StateSpace, float]:
    model = as_plant(plant).rational()
    if model.D != 0 or model.order == 0:
        raise invalid("plant", model, "the observer's model must be strictly proper with at least one state")
    if model.order > MAX_OBSERVER_ORDER:
        raise invalid("plant", f"order {model.order}", f"the observer model's order must be <= {MAX_OBSERVER_ORDER}")
    return model, positive("fs", fs)


def observer(plant: Any, fs: float, L: ArrayLike) -> Observer:
    """An observer of ``plant`` at ``fs`` (Hz) with the gain ``L`` (length n): ``x_hat[k+1] = A_d x_hat[k] +
    B_d u[k] + L (y_q[k] - C x_hat[k])``; ``A_d - L C`` must be stable (checked when the loop runs).

    Parameters
    ----------
    plant
        The plant model (strictly proper, order 1 to :data:`MAX_OBSERVER_ORDER`), discretized by ZOH at ``fs``.
    fs
        Sampling rate (Hz): the loop's.
    L
        The observer gain, one entry per state of ``plant``'s state-space realization.

    Returns
    -------
    Observer
        For :class:`~resetband.ObserverTrigger`.
    """
    model, fs = _model(plant, fs)
    gain = finite_array("L", L, 1)
    if gain.size != model.order:
        raise invalid("L", gain.tolist(), f"needs one entry per state of the model ({model.order})")
    obs = Observer(model, fs, gain=gain)
    poles = obs.error_poles(gain)
    if np.max(np.abs(poles)) >= 1:
        raise invalid("L", gain.tolist(), f"A_d - L C has a pole at |z| = {np.max(np.abs(poles)):.6g} >= 1 (unstable)")
    return obs


def kalman_observer(plant: Any, fs: float, process_std: float, measurement_std: float | None = None) -> Observer:
    """The steady-state Kalman observer of ``plant`` at ``fs`` (Hz): process noise ``process_std`` (a force at the
    plant input, in the plant's input units), measurement noise ``measurement_std`` (m; None: ``sqrt(q^2/12 +
    noise_std^2)`` of the loop it runs in). ``L`` from ``scipy.linalg.solve_discrete_are``.

    Parameters
    ----------
    plant
        The plant model (strictly proper, order 1 to :data:`MAX_OBSERVER_ORDER`), discretized by ZOH at ``fs``.
    fs
        Sampling rate (Hz): the loop's.
    process_std
        Standard deviation of a white force noise at the plant input (> 0, in the plant's input units): larger
        trusts the measurement more.
    measurement_std
        Standard deviation of the measurement noise (m, > 0); None: ``sqrt(q^2 / 12 + noise_std^2)`` of the loop.

    Returns
    -------
    Observer
        For :class:`~resetband.ObserverTrigger`; its gain is resolved when the loop runs (:meth:`Observer.resolve`).
    """
    model, fs = _model(plant, fs)
    std = None if measurement_std is None else positive("measurement_std", measurement_std)
    obs = Observer(model, fs, process_std=positive("process_std", process_std), measurement_std=std)
    if std is not None:
        obs.kalman_gain(std * std)  # fail now, not when the loop runs
    return obs


