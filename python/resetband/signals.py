"""Reference and disturbance signals: sines, sums of sines, and arbitrary sampled arrays."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import finite, finite_array, invalid, positive

__all__ = ["MultiSine", "Sampled", "Signal", "Sine", "as_signal"]


@dataclass(frozen=True)
class Sine:
    """``amplitude * sin(omega t + phase)`` (m, rad/s, rad)."""

    amplitude: float
    omega: float
    phase: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "amplitude", finite("amplitude", self.amplitude))
        object.__setattr__(self, "omega", positive("omega", self.omega))
        object.__setattr__(self, "phase", finite("phase", self.phase))

    @classmethod
    def from_hz(cls, amplitude: float, freq_hz: float, phase: float = 0.0) -> Sine:
        """``amplitude * sin(2 pi freq_hz t + phase)``: the sine at ``freq_hz`` (Hz), ``omega = 2 pi freq_hz``.

        Parameters
        ----------
        amplitude
            Amplitude (m for a reference, N for a disturbance).
        freq_hz
            Frequency (Hz, > 0).
        phase
            Phase (rad).

        Returns
        -------
        Sine
        """
        return cls(amplitude, 2 * np.pi * positive("freq_hz", freq_hz), phase)

    @property
    def freq_hz(self) -> float:
        """The frequency ``omega / (2 pi)`` (Hz)."""
        return self.omega / (2 * np.pi)

    @property
    def components(self) -> tuple[Sine, ...]:
        """``(self,)``: a sine is a one-component multi-sine."""
        return (self,)

    @property
    def period(self) -> float:
        """The period ``2 pi / omega`` (s)."""
        return 2 * np.pi / self.omega

    def __call__(self, t: ArrayLike) -> NDArray[np.float64]:
        return self.amplitude * np.sin(self.omega * np.asarray(t, dtype=float) + self.phase)


@dataclass(frozen=True)
class MultiSine:
    """A sum of sines, e.g. the paper's double sine ``MultiSine([Sine(5e-3, 2*pi*5), Sine(5e-3/3, 2*pi*25)])``."""

    components: tuple[Sine, ...]

    def __init__(self, components: Sequence[Sine | tuple[float, ...]]) -> None:
        comps = tuple(c if isinstance(c, Sine) else Sine(*c) for c in components)
        if not comps:
            raise invalid("components", components, "a MultiSine needs at least one sine")
        object.__setattr__(self, "components", comps)

    @property
    def period(self) -> float:
        """The period of the slowest component (s)."""
        return max(c.period for c in self.components)

    def __call__(self, t: ArrayLike) -> NDArray[np.float64]:
        return sum((c(t) for c in self.components), start=np.zeros(np.shape(t)))


@dataclass(frozen=True, eq=False)
class Sampled:
    """Arbitrary samples, one per controller sample (``values[k]`` at ``t_k = k / fs``)."""

    values: NDArray[np.float64]

    def __init__(self, values: ArrayLike) -> None:
        object.__setattr__(self, "values", finite_array("reference samples", values, 1))


Signal = Sine | MultiSine | Sampled


def as_signal(signal: Signal | ArrayLike | None, name: str) -> Signal | None:
    """A signal description; arrays become :class:`Sampled`."""
    if signal is None or isinstance(signal, Sine | MultiSine | Sampled):
        return signal
    if isinstance(signal, np.ndarray | list | tuple):
        return Sampled(signal)
    raise invalid(name, signal, "must be a Sine, a MultiSine, an array of samples or None")


def wire(signal: Signal | None, n_steps: int, name: str) -> object:
    """The core's description of ``signal`` for a run of ``n_steps`` samples."""
    if signal is None:
        return None
    if isinstance(signal, Sampled):
        if signal.values.size < n_steps:
            raise invalid(
                name, f"{signal.values.size} samples", f"a sampled signal needs one sample per step: {n_steps}"
            )
        return ("samples", signal.values)
    return ("sines", np.array([[c.amplitude, c.omega, c.phase] for c in signal.components], dtype=np.float64))


def peak(signal: Signal | None) -> float:
    """An upper bound of ``|signal(t)|``."""
    if signal is None:
        return 0.0
    if isinstance(signal, Sampled):
        return float(np.max(np.abs(signal.values)))
    return float(sum(abs(c.amplitude) for c in signal.components))
