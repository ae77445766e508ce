"""The paper's two set-ups (Kieft, HosseinNia, Saikumar, "Reset band for mitigation of quantization induced
performance degradation"): the simulated mass system (Table "Settingsmass") and the precision stage of the
experiments (Table "SettingsCgLp")."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

from .elements import cglp_pid
from .loop import Loop
from .quantizer import Mode, Quantizer
from .reset import Law, Schedule
from .systems import ResetSystem, StateSpace, tf

__all__ = ["Example", "mass", "stage"]


@dataclass(frozen=True, eq=False)
class Example:
    """A plant, its CgLp-PID controller, the sampling rate, the encoder and the reference amplitude."""

    name: str
    plant: StateSpace
    controller: ResetSystem
    fs: float
    quantizer: Quantizer
    amplitude: float
    omega_c: float
    description: str

    def loop(self, quantized: bool = True, reset: Law | Schedule | None = None, **kwargs: Any) -> Loop:
        """The closed loop of this set-up (with the encoder unless ``quantized=False``).

        Parameters
        ----------
        quantized
            Whether the sensor quantizes (False: an ideal sensor).
        reset
            The reset law or schedule (default :class:`~resetband.ZeroCrossing`).
        **kwargs
            Further arguments of :class:`~resetband.Loop` (``noise_std``, ``seed``, ``disturbance``, ...).

        Returns
        -------
        Loop
        """
        q = self.quantizer if quantized else None
        return Loop(self.plant, self.controller, self.fs, quantizer=q, reset=reset, **kwargs)

    def with_quantizer(self, quantizer: Quantizer) -> Example:
        """The same set-up with another encoder.

        Parameters
        ----------
        quantizer
            The new encoder.

        Returns
        -------
        Example
        """
        return replace(self, quantizer=quantizer)


def mass(mode: Mode = "round") -> Example:
    """The paper's simulated mass system: ``P = 1 / (m s^2)`` with m = 1 kg, the CgLp-PID of Table
    "Settingsmass" (K = 6.0954e5, wi = 94, wd = 530, wt = 1680, wra = 160, wr = 172, wf = 9420 rad/s,
    gamma = 0.5), fs = 10 kHz, an encoder of range 5 mm at 9 bits (q = 9.77 um) and a 5 mm reference.

    Parameters
    ----------
    mode
        The encoder's quantization mode (``"round"``; the paper's simulations truncate: ``"floor"``).

    Returns
    -------
    Example

    Examples
    --------
    >>> import resetband as rb
    >>> ex = rb.examples.mass()
    >>> ex.fs, ex.quantizer.q
    (10000.0, 9.765625e-06)
    """
    return Example(
        name="mass",
        plant=tf([1.0], [1.0, 0.0, 0.0]),
        controller=cglp_pid(K=6.0954e5, wi=94.0, wd=530.0, wt=1.68e3, wra=160.0, wr=172.0, wf=9.42e3, gamma=0.5),
        fs=10e3,
        quantizer=Quantizer.from_range(5e-3, 9, mode),
        amplitude=5e-3,
        omega_c=942.0,
        description="mass 1 kg, CgLp-PID at 150 Hz, 5 mm / 2**9 encoder",
    )


def stage(q: float = 10e-9, mode: Mode = "round") -> Example:
    """The paper's precision positioning stage: ``P = 3.038e4 / (s^2 + 0.7413 s + 243.3)``, the CgLp-PID of
    Table "SettingsCgLp" (K = 16.41, wi = 94.25, wd = 529.2, wt = 1679, wra = 697.6, wr = 812.1, wf = 9420 rad/s,
    gamma = 0), fs = 10 kHz, a laser encoder of resolution ``q`` (10 nm; the paper also uses 80 nm) and a
    30 um reference.

    Parameters
    ----------
    q
        Encoder resolution (m).
    mode
        The encoder's quantization mode.

    Returns
    -------
    Example
    """
    return Example(
        name="stage",
        plant=tf([3.038e4], [1.0, 0.7413, 243.3]),
        controller=cglp_pid(K=16.41, wi=94.25, wd=529.2, wt=1679.0, wra=697.6, wr=812.1, wf=9420.0, gamma=0.0),
        fs=10e3,
        quantizer=Quantizer(q, mode),
        amplitude=30e-6,
        omega_c=942.5,
        description=f"precision stage, CgLp-PID at 150 Hz, {q * 1e9:g} nm encoder",
    )
