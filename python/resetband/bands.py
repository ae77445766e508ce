"""Closed-form reset bands: the paper's rules for ``delta`` (section "Tuning guidelines").

- Lemma 2, eq. (bdelta_S): no reset for ``omega < omega_s`` if ``delta = |S_BLS(j omega_s)| |r| + q/2``; by
  Remark 1 the same rule holds for rounding and truncation (the controller only sees ``y_q``, and its integral
  action removes the constant ``q/2`` offset of truncation from the measured error).
- Noise and disturbances: add the largest noise amplitude (given, or a multiple of its rms) and the error that
  the disturbances cause, ``|P S_BLS(j omega_d)| |d|``; multiply by a safety factor ``k >= 1``
  (``delta_robust = k delta``).
- Multiple sinusoids: inside the band the loop is linear, so superposition holds and the error peak is bounded by
  ``sum_i |S_BLS(j omega_i)| |R_i|`` over the Fourier components of the reference.

The simulation-verified band and the S_sigma searches are in :mod:`resetband.search`.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import finite, finite_array, invalid, positive
from .describing import process_sensitivity_bls, sensitivity_bls
from .errors import ResetbandWarning, UnstableLoopError
from .margins import gain_crossovers, margins
from .plant import as_plant
from .robust import SetRule, over_plants
from .sampled import require_stable_bls
from .signals import MultiSine, Sampled, Signal, Sine, as_signal
from .systems import as_reset_system
from .units import format_frequency as _frequency
from .units import format_length as _length

if TYPE_CHECKING:
    from .loop import Loop

__all__ = [
    "LIMIT_CYCLE_RATIO",
    "NEAR_BANDWIDTH_FACTOR",
    "DeltaRule",
    "LimitCycleWarning",
    "NoResetWarning",
    "check_loop",
    "delta_lemma2",
    "delta_multisine",
    "fourier_components",
]

#: Warn when ``delta / E`` is below this ratio (``E``: the error amplitude the rule covers) ...
LIMIT_CYCLE_RATIO = 1.25
#: ... at a frequency ``omega >= NEAR_BANDWIDTH_FACTOR * omega_c`` (``omega_c``: crossover of ``L_BLS``).
NEAR_BANDWIDTH_FACTOR = 1 / 3
#: The reference's mean is treated as a sine at this tiny frequency (rad/s) to evaluate ``|S_BLS(0)|``.
_DC_OMEGA = 1e-9


class LimitCycleWarning(ResetbandWarning):
    """``delta / E`` is close to 1 near the bandwidth: the loop may limit-cycle (paper, "Stability" of the
    reset band, after Banos et al. 2009)."""


class NoResetWarning(ResetbandWarning):
    """The controller has no resetting state (every ``A_rho`` entry is 1): a reset band changes nothing."""


def check_loop(plant: Any, controller: Any, fs: float | None, delay: int, caller: str) -> None:
    """What every band rule and search checks first: the base linear loop is stable (a model's sampled at ``fs``
    with ``delay``, or continuous without ``fs``; measured data's by the Nyquist count of
    :func:`~resetband.margins.margins`; else :class:`~resetband.errors.UnstableLoopError`), and the controller has
    something to reset (else :class:`NoResetWarning`)."""
    plant = as_plant(plant)
    if not plant.is_data:
        require_stable_bls(plant, controller, fs, delay, caller)
    else:  # measured data has no poles: the Nyquist count of the measured loop (resetband.nyquist)
        verdict = margins(plant, controller, "bls").stability
        if verdict is not None and verdict.stable is False:
            raise UnstableLoopError(f"{verdict.text}; {caller} needs a stable base linear loop")
    if not np.any(as_reset_system(controller).resetting):
        warnings.warn(
            f"{caller}: the controller has nothing to reset (every A_rho entry is 1, e.g. gamma = 1): no reset law "
            "changes its state, so the band has no effect and the loop is the linear one",
            NoResetWarning,
            stacklevel=3,
        )


# --- closed-form rules ------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class DeltaRule:
    """The terms of a closed-form reset band: ``delta = k (tracking + quantization + noise + disturbance)``.

    ``tracking = sum_i |S_BLS(j omega_i)| |R_i|`` (eq. (bdelta_S), summed over the reference's components),
    ``quantization = q/2`` (Lemma 1), ``noise`` the largest noise amplitude, ``disturbance =
    sum_j |P S_BLS(j omega_j)| |d_j|``. ``error_amplitude`` is ``E``, the error amplitude at the frequency
    considered (``omega_e``, the component with the largest error); ``ratio = delta / E``.
    """

    delta: float
    k: float
    tracking: float
    quantization: float
    noise: float
    disturbance: float
    q: float
    omega: NDArray[np.float64]
    amplitude: NDArray[np.float64]
    sensitivity: NDArray[np.float64]
    disturbance_omega: NDArray[np.float64]
    disturbance_amplitude: NDArray[np.float64]
    process_sensitivity: NDArray[np.float64]
    omega_e: float
    omega_c: float
    offset: float = 0.0
    offset_sensitivity: float = 0.0
    label: str = "Lemma 2"

    @property
    def error_amplitude(self) -> float:
        """``E``: the error amplitude the rule covers (the tracking term, before ``k``)."""
        return self.tracking

    @property
    def ratio(self) -> float:
        """``delta / E``; limit cycling is possible as it tends to 1 (paper, "Stability")."""
        return self.delta / self.tracking if self.tracking > 0 else math.inf

    @property
    def near_bandwidth(self) -> bool:
        """``omega_e >= NEAR_BANDWIDTH_FACTOR * omega_c``."""
        return math.isfinite(self.omega_c) and self.omega_e >= NEAR_BANDWIDTH_FACTOR * self.omega_c

    @property
    def terms(self) -> dict[str, float]:
        """The terms by name (m), the safety factor and the result."""
        return {
            "tracking": self.tracking,
            "quantization": self.quantization,
            "noise": self.noise,
            "disturbance": self.disturbance,
            "sum": self.delta / self.k,
            "k": self.k,
            "delta": self.delta,
        }

    def __float__(self) -> float:
        return self.delta

    def __str__(self) -> str:
        rows = []
        for w, a, s in zip(self.omega, self.amplitude, self.sensitivity, strict=True):
            rows.append(
                (
                    f"|S_BLS| |r| at {_frequency(w)}",
                    s * a,
                    f"|S| = {s:.4g}, |r| = {_length(a)}",
                )
            )
        if self.offset:
            rows.append(
                ("|S_BLS(0)| |mean r|", self.offset_sensitivity * abs(self.offset), f"mean = {_length(self.offset)}")
            )
        rows.append(("q/2 (Lemma 1)", self.quantization, f"q = {_length(self.q)}"))
        rows.append(("noise (peak)", self.noise, ""))
        for w, a, ps in zip(self.disturbance_omega, self.disturbance_amplitude, self.process_sensitivity, strict=True):
            rows.append((f"|PS| |d| at {_frequency(w)}", ps * a, f"|PS| = {ps:.4g} m/N, |d| = {a:.4g} N"))
        rows.append(("sum", self.delta / self.k, ""))
        rows.append(("safety factor k", math.nan, f"{self.k:g}"))
        lines = [f"Reset band ({self.label}): delta = {_length(self.delta)}"]
        for name, value, note in rows:
            shown = "" if math.isnan(value) else _length(value)
            lines.append(f"  {name:<44} {shown:>11}  {note}")
        lines.append(f"  {'delta = k * sum':<44} {_length(self.delta):>11}")
        lines.append(
            f"  delta / E = {self.ratio:.3g} (E = {_length(self.tracking)} at {_frequency(self.omega_e)}; "
            f"crossover {_frequency(self.omega_c)})"
        )
        return "\n".join(lines)


def _crossover(plant: Any, controller: Any) -> float:
    """The crossover of ``L_BLS`` (rad/s): its lowest gain crossover (:attr:`resetband.margins.Margins.crossover`),
    or NaN."""
    return gain_crossovers(plant, controller, "bls").crossover


def _magnitude(fn: Any, plant: Any, controller: Any, omegas: NDArray[np.float64], name: str) -> NDArray[np.float64]:
    """``|fn(plant, controller, omegas)|`` (``S_BLS`` or ``PS_BLS``); ``_DC_OMEGA`` stands for 0 rad/s (a mean of
    ``name``).

    Measured plant data stops at its lowest frequency; with integral action in the controller (a pole at s = 0 of
    ``C_BLS``) both ``S_BLS(0) = 1 / (1 + P(0) C(0))`` and ``PS_BLS(0) = P(0) / (1 + P(0) C(0))`` are 0 for any
    plant without a zero at s = 0, which is what is returned there.
    """
    if not omegas.size:
        return np.zeros(0)
    dc = omegas == _DC_OMEGA
    if not as_plant(plant).is_data or not np.any(dc):
        return np.abs(fn(plant, controller, omegas))
    if not np.any(np.abs(as_reset_system(controller).base.poles()) < 1e-12):
        raise invalid(
            name,
            "a signal with a non-zero mean",
            "its mean needs the loop at 0 rad/s, which measured plant data does not reach and a controller without "
            "integral action does not fix: remove the mean or use a fitted model (resetband.fit)",
        )
    out = np.zeros(omegas.shape)
    if not np.all(dc):
        out[~dc] = np.abs(fn(plant, controller, omegas[~dc]))
    return out


def _components(signal: Signal | ArrayLike | None, fs: float | None, name: str) -> tuple[NDArray, NDArray, float]:
    """``(amplitudes, omegas, mean)`` of a sine, a multi-sine or samples (decomposed by FFT, needs ``fs``)."""
    sig = as_signal(signal, name)
    if sig is None:
        return np.zeros(0), np.zeros(0), 0.0
    if isinstance(sig, Sampled):
        if fs is None:
            raise invalid("fs", fs, f"a sampled {name} needs the sampling rate fs (Hz) for its Fourier decomposition")
        return _sampled_components(sig.values, positive("fs", fs), None, name)
    comps = sig.components
    return np.array([abs(c.amplitude) for c in comps]), np.array([c.omega for c in comps]), 0.0


def _spectrum(
    values: NDArray[np.float64], fs: float, period: float | None, tol: float, name: str
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], float]:
    """``(amplitudes, omegas, phases, mean)`` of the components of :func:`fourier_components` (as arrays)."""
    x = values
    if period is not None:
        n_period = round(positive("period", period) * fs)
        if n_period < 2 or n_period > x.size:
            raise invalid("period", period, f"must span 2 .. {x.size} samples at fs = {fs:g} Hz")
        x = x[x.size - (x.size // n_period) * n_period :]
    n = x.size
    if n < 2:
        raise invalid(name, f"{n} samples", "the Fourier decomposition needs at least 2 samples")
    spec = np.fft.rfft(x) / n
    mean = float(spec[0].real)
    amp = 2 * np.abs(spec[1:])
    if n % 2 == 0:
        amp[-1] /= 2
    phase = np.angle(spec[1:]) + np.pi / 2  # x = sum a sin(w t + phase)
    omega = 2 * np.pi * fs * np.arange(1, spec.size) / n
    keep = amp > tol * (np.max(amp) if amp.size else 0.0)
    if not np.any(keep):
        raise invalid(name, "a constant signal", "has no oscillating component to decompose")
    return amp[keep], omega[keep], np.angle(np.exp(1j * phase[keep])), mean


def _fourier(
    values: NDArray[np.float64], fs: float, period: float | None, tol: float, name: str
) -> tuple[MultiSine, float]:
    amp, omega, phase, mean = _spectrum(values, fs, period, tol, name)
    return MultiSine(
        [Sine(float(a), float(w), float(p)) for a, w, p in zip(amp, omega, phase, strict=True)]
    ), mean


def _sampled_components(
    values: NDArray[np.float64], fs: float, period: float | None, name: str
) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """``(amplitudes, omegas, mean)`` of sampled values, as :func:`_fourier`'s components would give them, without
    building one :class:`Sine` per component (a long record has tens of thousands)."""
    amp, omega, phase, mean = _spectrum(values, fs, period, 1e-6, name)
    if not (np.all(np.isfinite(amp)) and np.all(np.isfinite(phase))):
        _fourier(values, fs, period, 1e-6, name)  # raises the components' own error
    return amp, omega, mean


def fourier_components(samples: ArrayLike, fs: float, period: float | None = None, tol: float = 1e-6) -> MultiSine:
    """The sinusoidal decomposition of a sampled periodic reference (paper, "Sinusoidal Decomposition of
    Reference"): ``r(t_k) = mean + sum_i A_i sin(omega_i t_k + phi_i)``, with ``t_k = k / fs``.

    Parameters
    ----------
    samples
        One value per sample (``samples[k]`` at ``t_k = k / fs``).
    fs
        Sampling rate (Hz).
    period
        The reference's period (s). The last whole number of periods is decomposed; without it the whole
        record is taken as one period (a record that is not a whole number of periods leaks into neighbouring
        bins and over-estimates the rule).
    tol
        Components below ``tol`` times the largest amplitude are dropped.

    Returns
    -------
    MultiSine
        The components (the mean is not included; :func:`delta_multisine` accounts for it).
    """
    values = finite_array("samples", samples, 1)
    ms, _ = _fourier(values, positive("fs", fs), period, positive("tol", tol), "samples")
    return ms


def _rule(
    plant: Any,
    controller: Any,
    amplitudes: NDArray,
    omegas: NDArray,
    q: float,
    k: float,
    noise_peak: float | None,
    noise_rms: float | None,
    noise_sigmas: float,
    disturbance: Signal | ArrayLike | None,
    fs: float | None,
    offset: float = 0.0,
    label: str = "Lemma 2",
    warn: bool = True,
) -> DeltaRule:
    """The rule from validated components; ``q`` may be 0 (an ideal sensor)."""
    k = finite("k", k)
    if k < 1:
        raise invalid("k", k, "the safety factor must be >= 1 (delta_robust = k delta)")
    if noise_peak is not None and noise_rms is not None:
        raise invalid("noise_peak", noise_peak, "give the noise as noise_peak or as noise_rms, not both")
    noise = 0.0
    if noise_peak is not None:
        noise = finite("noise_peak", noise_peak)
        if noise < 0:
            raise invalid("noise_peak", noise_peak, "must be >= 0 (m)")
    elif noise_rms is not None:
        rms = finite("noise_rms", noise_rms)
        if rms < 0:
            raise invalid("noise_rms", noise_rms, "must be >= 0 (m)")
        noise = positive("noise_sigmas", noise_sigmas) * rms
    s = np.abs(sensitivity_bls(plant, controller, omegas))
    tracking = float(np.sum(s * amplitudes))
    dc = np.array([_DC_OMEGA])
    s_dc = float(_magnitude(sensitivity_bls, plant, controller, dc, "reference")[0]) if offset else 0.0
    tracking += abs(offset) * s_dc
    d_amp, d_omega, d_mean = _components(disturbance, fs, "disturbance")
    if d_mean:
        d_amp, d_omega = np.append(d_amp, abs(d_mean)), np.append(d_omega, _DC_OMEGA)
    ps = _magnitude(process_sensitivity_bls, plant, controller, d_omega, "disturbance")
    dist = float(np.sum(ps * d_amp))
    total = tracking + q / 2 + noise + dist
    contrib = s * amplitudes
    omega_e = float(omegas[int(np.argmax(contrib))])
    rule = DeltaRule(
        delta=k * total,
        k=k,
        tracking=tracking,
        quantization=q / 2,
        noise=noise,
        disturbance=dist,
        q=q,
        omega=omegas.copy(),
        amplitude=amplitudes.copy(),
        sensitivity=s,
        disturbance_omega=d_omega,
        disturbance_amplitude=d_amp,
        process_sensitivity=ps,
        omega_e=omega_e,
        omega_c=_crossover(plant, controller),
        offset=offset,
        offset_sensitivity=s_dc,
        label=label,
    )
    if warn and rule.near_bandwidth and rule.ratio < LIMIT_CYCLE_RATIO:
        warnings.warn(
            f"delta / E = {rule.ratio:.3g} < {LIMIT_CYCLE_RATIO:g} at {omega_e:.4g} rad/s, within a factor "
            f"{1 / NEAR_BANDWIDTH_FACTOR:g} of the crossover {rule.omega_c:.4g} rad/s: the error barely stays in the "
            f"band (delta = {_length(rule.delta)}, E = {_length(rule.tracking)}) and the loop may limit-cycle "
            "(Banos et al. 2009); raise k or tune for a lower omega_s",
            LimitCycleWarning,
            stacklevel=3,
        )
    return rule


@over_plants(SetRule)
def delta_lemma2(
    plant: Any,
    controller: Any,
    amplitude: float,
    omega_s: float,
    q: float,
    k: float = 1.0,
    *,
    noise_peak: float | None = None,
    noise_rms: float | None = None,
    noise_sigmas: float = 3.0,
    disturbance: Signal | ArrayLike | None = None,
    fs: float | None = None,
) -> DeltaRule:
    """The reset band of Lemma 2 with the paper's margins, eq. (bdelta_S) and ``delta_robust = k delta``:

    ``delta = k (|S_BLS(j omega_s)| |r| + q/2 + n_max + sum_j |P S_BLS(j omega_j)| |d_j|)``

    which keeps a sine reference of amplitude ``|r|`` free of resets for ``omega < omega_s``. Valid for rounding
    and truncation quantizers alike (Remark 1).

    With ``k = 1`` the rule falls below the simulation-verified band on the paper's own examples: the quantized
    loop feeds the quantization error back, so its steady-state error peak exceeds ``|S_BLS| |r| + q/2``. Mass
    example (5 mm reference, q = 9.77 um): 10.11 um by the rule against 18.48 um verified at 6.4 Hz (x 1.83) and
    14.54 um against 21.14 um at 50 rad/s (x 1.45); precision stage (30 um, q = 10 nm) at 7.9 Hz: 67.1 nm against
    71.2 nm (x 1.06). At the rule's band those loops still reset 42 to 87 times per period. Use
    :func:`resetband.search.tune_delta` for the band itself (this rule is its starting point), or a safety factor
    ``k`` of about 2.

    Parameters
    ----------
    plant, controller
        The loop; ``S_BLS = 1 / (1 + P C_BLS)`` uses the controller's base linear system. A
        :class:`~resetband.PlantSet` gives a :class:`~resetband.robust.SetRule`: the band of every member and the
        largest, naming the member.
    amplitude
        Reference amplitude ``|r|`` (m).
    omega_s
        The highest frequency (rad/s) that must stay linear.
    q
        Quantization step (m).
    k
        Safety factor ``k >= 1`` against model error and the describing-function approximation.
    noise_peak
        Largest measurement-noise amplitude (m), added to the band.
    noise_rms
        Or the noise rms (m): ``noise_sigmas * noise_rms`` is added (default 3 sigma).
    noise_sigmas
        How many standard deviations of ``noise_rms`` the band covers.
    disturbance
        Input disturbance (N): a :class:`Sine`, :class:`MultiSine` or samples (with ``fs``); its error
        ``|P S_BLS| |d|`` at each component is added.
    fs
        Sampling rate (Hz) of a sampled disturbance and of the controller: with it the BLS stability check is that
        of the sampled loop, without it that of the continuous loop.

    Returns
    -------
    DeltaRule
        The value as ``.delta`` and every term. Warns :class:`LimitCycleWarning` when ``delta / E <
        LIMIT_CYCLE_RATIO`` (1.25) at ``omega_s >= omega_c / 3``, where ``E = |S_BLS(j omega_s)| |r|`` is the
        error amplitude at ``omega_s`` and ``omega_c`` the crossover of ``L_BLS``, and :class:`NoResetWarning`
        when the controller has no resetting state. Raises :class:`~resetband.errors.UnstableLoopError` when the
        base linear loop is unstable (``S_BLS`` then describes no steady state): a model's by its poles, measured
        data's by the Nyquist count on the measured loop (:func:`resetband.margins`; no error where the data
        allows no verdict, ``|L| >= 1`` at its top).
    """
    amp = positive("amplitude", amplitude)
    w = positive("omega_s", omega_s)
    plant = as_plant(plant)
    check_loop(plant, controller, fs, 0, "delta_lemma2")
    return _rule(
        plant,
        controller,
        np.array([amp]),
        np.array([w]),
        positive("q", q),
        k,
        noise_peak,
        noise_rms,
        noise_sigmas,
        disturbance,
        fs,
    )


@over_plants(SetRule)
def delta_multisine(
    plant: Any,
    controller: Any,
    reference: Signal | ArrayLike,
    q: float,
    k: float = 1.0,
    *,
    fs: float | None = None,
    period: float | None = None,
    noise_peak: float | None = None,
    noise_rms: float | None = None,
    noise_sigmas: float = 3.0,
    disturbance: Signal | ArrayLike | None = None,
) -> DeltaRule:
    """Lemma 2 for a multi-sine or an arbitrary periodic reference (paper, "Multiple Sinusoid Reference"):

    ``delta = k (sum_i |S_BLS(j omega_i)| |R_i| + q/2 + n_max + sum_j |P S_BLS(j omega_j)| |d_j|)``

    Inside the band the loop is linear, so the error is the superposition of the components' errors and its peak
    is at most the sum of their amplitudes (the paper's double sine: 5 mm at 5 Hz + 5/3 mm at 25 Hz).

    Parameters
    ----------
    plant, controller
        The loop; ``S_BLS = 1 / (1 + P C_BLS)`` uses the controller's base linear system. A
        :class:`~resetband.PlantSet` gives a :class:`~resetband.robust.SetRule`: the band of every member and the
        largest, naming the member.
    reference
        A :class:`Sine`, a :class:`MultiSine`, or samples (one per ``1/fs``, decomposed by
        :func:`fourier_components`; their mean counts with ``|S_BLS(0)|``, zero with integral action).
    q
        Quantization step (m).
    k
        Safety factor ``k >= 1``.
    fs, period
        Sampling rate (Hz) and period (s) of a sampled reference.
    noise_peak, noise_rms, noise_sigmas, disturbance
        The noise and disturbance margins, as in :func:`delta_lemma2`.

    Returns
    -------
    DeltaRule
        As :func:`delta_lemma2` (and the same :class:`LimitCycleWarning`).
    """
    sig = as_signal(reference, "reference")
    if sig is None:
        raise invalid("reference", reference, "must be a Sine, a MultiSine or an array of samples")
    plant = as_plant(plant)
    check_loop(plant, controller, fs, 0, "delta_multisine")
    mean = 0.0
    if isinstance(sig, Sampled):
        if fs is None:
            raise invalid("fs", fs, "a sampled reference needs the sampling rate fs (Hz)")
        amps, omegas, mean = _sampled_components(sig.values, positive("fs", fs), period, "reference")
    else:
        amps = np.array([abs(c.amplitude) for c in sig.components])
        omegas = np.array([c.omega for c in sig.components])
    if not np.any(amps > 0):
        raise invalid("reference", reference, "needs a component with a non-zero amplitude")
    label = "Lemma 2, multi-sine" if amps.size > 1 else "Lemma 2"
    return _rule(
        plant,
        controller,
        amps,
        omegas,
        positive("q", q),
        k,
        noise_peak,
        noise_rms,
        noise_sigmas,
        disturbance,
        fs,
        offset=mean,
        label=label,
    )


def _loop_rule(loop: Loop, reference: Signal, period: float, noise_sigmas: float, warn: bool = True) -> DeltaRule:
    """The closed-form rule for a loop's own quantizer, noise and disturbance (``q = 0`` for an ideal sensor)."""
    q = loop.quantizer.q if loop.quantizer is not None else 0.0
    if isinstance(reference, Sampled):
        amps, omegas, mean = _sampled_components(reference.values, loop.fs, period, "reference")
    else:
        amps = np.array([abs(c.amplitude) for c in reference.components])
        omegas, mean = np.array([c.omega for c in reference.components]), 0.0
    return _rule(
        loop.plant,
        loop.controller,
        amps,
        omegas,
        q,
        1.0,
        None,
        loop.noise_std or None,
        noise_sigmas,
        loop.disturbance,
        loop.fs,
        offset=mean,
        warn=warn,
    )
