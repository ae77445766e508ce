"""The paper's S_sigma scans with the reset band: :func:`delta_sensitivity` (S_sigma against ``delta``, Fig.
"Sqdelta") and :func:`linear_range` (the frequency range a band keeps free of resets)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import finite, finite_array, invalid, positive
from .describing import sensitivity_bls
from .loop import Loop, SSigmaDecibels, s_sigma_fields
from .sampled import require_stable_bls
from .search_setup import _amplitude, _law, _reference, _starts, _Timing, _timing
from .signals import Signal, Sine
from .sweep import run_scenarios

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from .plotting import ControlPlot

__all__ = ["DeltaSensitivityResult", "LinearRangeResult", "delta_sensitivity", "linear_range"]


@dataclass(frozen=True, eq=False)
class DeltaSensitivityResult(SSigmaDecibels):
    """``S_sigma`` against the band ``delta`` at one reference (the paper's Fig. "Sqdelta"): true error ``s``,
    measured error ``s_q`` and steady-state resets per period for each delta, with each run's ``diverged``,
    ``saturation`` (share of the window at the actuator limit), ``saturation_total`` and ``u_peak``."""

    delta: NDArray[np.float64]
    s: NDArray[np.float64]
    s_q: NDArray[np.float64]
    resets_per_period: NDArray[np.float64]
    amplitude: float
    start: str
    diverged: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, bool))
    saturation: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    saturation_total: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    u_peak: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))

    def plot(self, marks: dict[str, float] | None = None) -> ControlPlot:
        """S_sigma (dB) and resets per period against delta (:func:`resetband.plotting.delta_sensitivity_plot`)."""
        from .plotting import delta_sensitivity_plot

        return delta_sensitivity_plot(self, marks)


def _sweep_deltas(
    loop: Loop, ref: Signal, deltas: NDArray[np.float64], start: str, periods: float, timing: _Timing
) -> dict[str, NDArray[np.float64]]:
    specs = [
        (
            loop.with_(reset=_law(start, float(d), timing.switch_time)),
            ref,
            timing.duration(start, periods),
            timing.window_start(start),
        )
        for d in deltas
    ]
    return run_scenarios(specs)


def delta_sensitivity(
    loop: Loop,
    reference: Signal | ArrayLike,
    deltas: ArrayLike,
    *,
    start: str = "cold",
    periods: float = 2,
    settle: float | None = None,
    switch_time: float | None = None,
    period: float | None = None,
) -> DeltaSensitivityResult:
    """``S_sigma = max |e| / |R|`` over the steady-state window for each band in ``deltas`` (m), eq. (Ssigma)
    with the reset band (paper, "Sensitivity to delta"). ``|R|`` is a sine's amplitude, else the reference's
    peak. ``start`` and the timing are those of :func:`tune_delta`; with ``"cold"`` the window is
    :meth:`Loop.s_sigma`'s. Raises :class:`~resetband.errors.UnstableLoopError` if the sampled BLS loop is
    unstable.

    Parameters
    ----------
    loop
        The loop; its reset law is replaced by ``ResetBand(delta)`` for each delta.
    reference
        A :class:`Sine`, :class:`MultiSine` or samples (with ``period``).
    deltas
        Reset band half-widths (m, >= 0), 1-D.
    start
        One start condition of :data:`STARTS` (``"cold"``, ``"after_zero_crossing"``, ``"after_linear"``).
    periods
        Window length in periods of the reference.
    settle, switch_time, period
        Timing as in :func:`tune_delta` (s).

    Returns
    -------
    DeltaSensitivityResult
        ``s``, ``s_q`` and ``resets_per_period`` per delta.
    """
    if not isinstance(loop, Loop):
        raise invalid("loop", loop, "must be a resetband.Loop")
    require_stable_bls(loop.plant, loop.controller, loop.fs, loop.delay, "delta_sensitivity")
    ref = _reference(reference)
    d = finite_array("deltas", deltas, 1)
    if np.any(d < 0):
        raise invalid("deltas", d.tolist(), "reset bands must be >= 0 (m)")
    (st,) = _starts(start, "start")
    periods = positive("periods", periods)
    timing = _timing(ref, period, settle, switch_time)
    amp = _amplitude(ref)
    fields = s_sigma_fields(_sweep_deltas(loop, ref, d, st, periods, timing), amp, periods)
    return DeltaSensitivityResult(delta=d, amplitude=amp, start=st, **fields)


@dataclass(frozen=True, eq=False)
class LinearRangeResult(SSigmaDecibels):
    """Where a band keeps the loop linear: steady-state resets per period and ``S_sigma`` at each ``omega``.

    ``linear`` marks the frequencies within the budget; ``omega_s`` is the highest grid frequency of the
    contiguous linear range starting at the lowest one (NaN if the lowest already resets), ``omega_s_lemma2``
    the Lemma 2 prediction (``|S_BLS(j omega)| A + q/2 = delta``, NaN if never reached on the grid's span).
    """

    omega: NDArray[np.float64]
    s: NDArray[np.float64]
    s_q: NDArray[np.float64]
    resets_per_period: NDArray[np.float64]
    linear: NDArray[np.bool_]
    omega_s: float
    omega_s_lemma2: float
    delta: float
    amplitude: float

    def plot(self, hz: bool = False) -> Figure:
        """S_sigma (dB) against frequency (rad/s, or Hz with ``hz``), the linear range shaded, Lemma 2's omega_s
        dashed."""
        import matplotlib.pyplot as plt

        k = 1 / (2 * math.pi) if hz else 1.0
        fig, ax = plt.subplots()
        ax.semilogx(self.omega * k, self.s_db, ".-")
        if math.isfinite(self.omega_s):
            ax.axvspan(self.omega[0] * k, self.omega_s * k, alpha=0.15, label="linear (no resets)")
        if math.isfinite(self.omega_s_lemma2):
            ax.axvline(self.omega_s_lemma2 * k, color="k", ls="--", label="Lemma 2 omega_s")
        ax.set_xlabel("frequency (Hz)" if hz else "omega (rad/s)")
        ax.set_ylabel("S_sigma (dB)")
        ax.legend()
        return fig


def _omega_s_closed_form(loop: Loop, delta: float, amplitude: float, lo: float, hi: float) -> float:
    """The lowest omega in [lo, hi] with ``|S_BLS(j omega)| A + q/2 = delta`` (bisection on a log grid)."""
    q = loop.quantizer.q if loop.quantizer is not None else 0.0

    def f(w: float) -> float:
        return abs(sensitivity_bls(loop.plant, loop.controller, [w])[0]) * amplitude + q / 2 - delta

    grid = np.logspace(math.log10(lo), math.log10(hi), 400)
    vals = np.abs(sensitivity_bls(loop.plant, loop.controller, grid)) * amplitude + q / 2 - delta
    idx = np.flatnonzero((vals[:-1] < 0) & (vals[1:] >= 0))
    if idx.size == 0:
        return math.nan
    a, b = math.log(grid[idx[0]]), math.log(grid[idx[0] + 1])
    for _ in range(60):
        mid = 0.5 * (a + b)
        a, b = (mid, b) if f(math.exp(mid)) < 0 else (a, mid)
    return math.exp(0.5 * (a + b))


def linear_range(
    loop: Loop,
    delta: float,
    amplitude: float,
    omega: ArrayLike,
    *,
    start: str = "cold",
    resets_per_period: float = 0.0,
    periods: float = 20,
    settle: float | None = None,
    switch_time: float | None = None,
) -> LinearRangeResult:
    """The frequency range in which the band ``delta`` (m) keeps a sine reference of ``amplitude`` (m) free of
    steady-state resets (the paper's ``omega < omega_s``), from an S_sigma sweep over ``omega`` (rad/s, sorted
    here). ``start`` and the timing are those of :func:`tune_delta`; the window is ``periods`` periods (longer
    than S_sigma's 2, since the quantized loop's error peak still grows over tens of periods). Raises
    :class:`~resetband.errors.UnstableLoopError` if the sampled BLS loop is unstable.

    Parameters
    ----------
    loop
        The loop; its reset law is replaced by ``ResetBand(delta)``.
    delta
        Reset band half-width (m, >= 0).
    amplitude
        Amplitude of the sine reference (m).
    omega
        Reference frequencies (rad/s, > 0), 1-D.
    start
        One start condition of :data:`STARTS`.
    resets_per_period
        The budget of steady-state resets per period that still counts as linear.
    periods
        Window length in periods of the reference.
    settle, switch_time
        Timing as in :func:`tune_delta` (s).

    Returns
    -------
    LinearRangeResult
        Resets per period and ``S_sigma`` per omega, the linear mask, ``omega_s`` and the Lemma 2 ``omega_s``.
    """
    if not isinstance(loop, Loop):
        raise invalid("loop", loop, "must be a resetband.Loop")
    require_stable_bls(loop.plant, loop.controller, loop.fs, loop.delay, "linear_range")
    d = finite("delta", delta)
    if d < 0:
        raise invalid("delta", delta, "the reset band must be >= 0 (m)")
    amp = positive("amplitude", amplitude)
    w = np.sort(finite_array("omega", omega, 1))
    if np.any(w <= 0):
        raise invalid("omega", w.tolist(), "frequencies must be > 0 rad/s")
    (st,) = _starts(start, "start")
    budget = finite("resets_per_period", resets_per_period)
    if budget < 0:
        raise invalid("resets_per_period", resets_per_period, "must be >= 0")
    periods = positive("periods", periods)
    specs = []
    for wk in w:
        ref = Sine(amp, float(wk))
        timing = _timing(ref, None, settle, switch_time)
        specs.append(
            (
                loop.with_(reset=_law(st, d, timing.switch_time)),
                ref,
                timing.duration(st, periods),
                timing.window_start(st),
            )
        )
    fields = s_sigma_fields(run_scenarios(specs), amp, periods)
    rpp = np.where(fields["diverged"], np.inf, fields["resets_per_period"])
    linear = rpp <= budget
    n_lin = w.size if linear.all() else int(np.argmin(linear))
    return LinearRangeResult(
        omega=w,
        s=fields["s"],
        s_q=fields["s_q"],
        resets_per_period=rpp,
        linear=linear,
        omega_s=float(w[n_lin - 1]) if n_lin else math.nan,
        omega_s_lemma2=_omega_s_closed_form(loop, d, amp, float(w[0]), float(w[-1])),
        delta=d,
        amplitude=amp,
    )
