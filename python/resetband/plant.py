"""One plant value: a model, measured data, or a fit that keeps both, built once at each public entry.

Every public function that takes a ``plant`` turns it into a :class:`Plant` once, with :func:`as_plant`, and
passes that value down (``as_plant`` of a :class:`Plant` is the value itself). It answers the two questions the
rest of the package asks of a plant (DESIGN.md, "Semantics added in the third round"):

- frequency-domain code (describing functions, margins, bands, design, plots) asks :meth:`Plant.response` for
  ``P(j omega)`` *as measured*: the interpolated data of measured data (whatever delay they contain), the model's
  ``C (j omega I - A)^-1 B + D`` times ``exp(-j omega tau)`` for a model with a pure delay ``tau`` (a fit);
- simulation and the model-only analyses (``Loop``, ``hbeta``, the sampled loop, observers) ask
  :meth:`Plant.rational` for the rational model (delay excluded: the sampled loop represents the ZOH and its own
  computation delay); measured data without a model is refused there with one message pointing at
  :func:`resetband.fit`.

The forms accepted: a resetband :class:`~resetband.StateSpace` (a :class:`~resetband.ResetSystem` stays one), a
python-control ``StateSpace`` / ``TransferFunction`` (continuous, SISO), measured data
(:class:`~resetband.FrequencyResponse`, python-control ``FrequencyResponseData``) and a
:class:`~resetband.FitResult` (its rational ``system``, its data and its delay).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import invalid
from .errors import InvalidParameterError
from .frd import FrequencyResponse, as_frd, is_frd
from .systems import StateSpace, as_statespace

__all__ = ["MAX_PLANT_ORDER", "Plant", "as_plant", "refuse_data"]

#: Largest plant order (states) a :class:`~resetband.Loop` simulates and :func:`resetband.fit` fits: one limit.
MAX_PLANT_ORDER = 16


def refuse_data(name: str, system: Any) -> InvalidParameterError:
    """The one error of a model-only function given measured data: it points at :func:`resetband.fit`."""
    return invalid(
        name,
        system,
        "is measured frequency-response data; this needs a model: fit one with resetband.fit(frd, order) and "
        "pass the fit (or its .system)",
    )


@dataclass(frozen=True, eq=False)
class Plant:
    """A plant as every function sees it: a rational model, measured data, or both (a fit), with a pure delay.

    Attributes
    ----------
    source
        What the caller passed (kept for results that report their plant).
    name
        The parameter's name in messages.
    model
        The rational model (delay excluded), None for measured data alone.
    data
        The measured data, None for a model alone.
    delay
        The pure delay ``tau`` (s) of the plant as measured: contained in ``data`` (measured data) or multiplied
        onto ``model`` as ``exp(-j omega tau)`` (a fit).
    """

    source: Any
    name: str
    model: StateSpace | None
    data: FrequencyResponse | None
    delay: float = 0.0

    @property
    def is_data(self) -> bool:
        """True for measured data without a model: no poles, zeros or simulation, evaluable only where measured."""
        return self.model is None

    @property
    def omega_range(self) -> tuple[float, float] | None:
        """``(omega_min, omega_max)`` (rad/s) where :meth:`response` is defined; None: any frequency (a model)."""
        return self.data.omega_range if self.model is None and self.data is not None else None

    @property
    def measured_range(self) -> tuple[float, float] | None:
        """The range (rad/s) of the measured data behind the plant (data or a fit's data); None for a model."""
        return None if self.data is None else self.data.omega_range

    def response(self, omega: ArrayLike, name: str = "omega") -> NDArray[np.complex128]:
        """``P(j omega)`` as measured (delay included), the shape of ``omega`` (rad/s).

        Parameters
        ----------
        omega
            Frequencies (rad/s), any shape; within :attr:`omega_range` for measured data.
        name
            The parameter's name in the error message of measured data evaluated outside its range.

        Returns
        -------
        numpy.ndarray
            Complex ``P(j omega)``: the interpolated data, or ``C (j omega I - A)^-1 B + D`` times
            ``exp(-j omega tau)``.
        """
        if self.model is None:
            assert self.data is not None
            return self.data.frequency_response(omega, name)
        g = self.model.frequency_response(omega)
        if self.delay:
            g = g * np.exp(-1j * np.asarray(omega, dtype=float) * self.delay)
        return g

    def rational(self) -> StateSpace:
        """The rational model (delay excluded) for simulation and model-only analyses; measured data alone is
        refused with :func:`refuse_data`'s message.

        Returns
        -------
        StateSpace
        """
        if self.model is None:
            raise refuse_data(self.name, self.source)
        return self.model


def as_plant(system: Any, name: str = "plant") -> Plant:
    """``system`` as a :class:`Plant`, converted once (a :class:`Plant` is returned as it is).

    Parameters
    ----------
    system
        A resetband or python-control model, measured data (:class:`~resetband.FrequencyResponse`,
        python-control ``FrequencyResponseData``), a :class:`~resetband.FitResult` or a :class:`Plant`.
    name
        The parameter's name in messages.

    Returns
    -------
    Plant
    """
    if isinstance(system, Plant):
        return system
    if is_frd(system):
        data = as_frd(system, name)
        return Plant(system, name, None, data, data.delay or 0.0)
    from .fit import FitResult

    if isinstance(system, FitResult):
        delay = float(getattr(system, "delay", 0.0) or 0.0)
        return Plant(system, name, system.system, system.data, delay)
    return Plant(system, name, as_statespace(system, name), None)

