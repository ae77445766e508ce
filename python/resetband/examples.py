"""The paper's two set-ups (Kieft, HosseinNia, Saikumar, "Reset band for mitigation of quantization induced
performance degradation"): the simulated mass system (Table "Settingsmass") and the precision stage of the
experiments (Table "SettingsCgLp"); and a flexible stage with resonances above the crossover (:func:`flexible`)."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from .elements import cglp_pid
from .filters import notch
from .loop import Loop
from .quantizer import Mode, Quantizer
from .reset import Law, Schedule
from .systems import ResetSystem, StateSpace, series, tf

__all__ = ["Example", "flexible", "mass", "stage"]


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
    delay: int = 0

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
        kwargs.setdefault("delay", self.delay)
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


#: The flexible stage: mass (kg), collocated antiresonance and resonance, non-collocated mode (Hz), damping.
FLEXIBLE = {"m": 2.0, "f_anti": 300.0, "f_res": 420.0, "f_mode": 1100.0, "zeta": 0.01}


def flexible_plant() -> StateSpace:
    """``P = (1/(m s^2)) (s^2/w_a^2 + 2 z s/w_a + 1) / (s^2/w_r^2 + 2 z s/w_r + 1) w_n^2 / (s^2 + 2 z w_n s +
    w_n^2)`` with the values of :data:`FLEXIBLE` (a 2 kg stage, antiresonance 300 Hz, resonance 420 Hz, a
    non-collocated mode at 1.1 kHz, damping 0.01)."""
    m, z = FLEXIBLE["m"], FLEXIBLE["zeta"]
    wa, wr, wn = (2 * np.pi * FLEXIBLE[k] for k in ("f_anti", "f_res", "f_mode"))
    num = np.polymul([1 / wa**2, 2 * z / wa, 1.0], [wn**2])
    den = np.polymul(np.polymul([m, 0.0, 0.0], [1 / wr**2, 2 * z / wr, 1.0]), [1.0, 2 * z * wn, wn**2])
    return tf(num, den)


def flexible(q: float = 10e-9, mode: Mode = "round") -> Example:
    """A flexible precision stage (not from the paper): a 2 kg moving mass with a collocated
    antiresonance/resonance pair (300/420 Hz) and a non-collocated mode at 1.1 kHz, all with damping 0.01
    (:func:`flexible_plant`), sampled at 10 kHz with one sample of computation delay (the drive's 1.5 samples
    with the hold). Its controller is the CgLp-PID at 100 Hz (DF phase margin 60 deg, gamma = 0.5) with the two
    notches :func:`resetband.shape_loop` chose on the measured FRF ``examples/flexible_frf.csv``, rounded; without
    the notches the loop is unstable at the 420 Hz resonance.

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
    pid = cglp_pid(K=1.8245e5, wi=62.83, wd=137.27, wt=2876.0, wra=128.86, wr=137.03, wf=6283.2, gamma=0.5)
    controller = series(pid, notch(2642.8, 0.00995, 0.2556), notch(6916.5, 0.0101, 0.1))
    return Example(
        name="flexible",
        plant=flexible_plant(),
        controller=controller,
        fs=10e3,
        quantizer=Quantizer(q, mode),
        amplitude=30e-6,
        omega_c=2 * np.pi * 100.0,
        description=f"flexible stage (resonances 420 Hz, 1.1 kHz), notched CgLp-PID at 100 Hz, {q * 1e9:g} nm encoder",
        delay=1,
    )
