"""The simulation-verified reset band: :func:`tune_delta`, the smallest ``delta`` that really keeps the steady
state free of resets, by batched simulation over start conditions, noise seeds and reference phases."""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import invalid
from .bands import DeltaRule, check_loop
from .loop import Loop
from .reset import ResetBand
from .search_setup import (
    EARLY_STOP_NOTE,
    MAX_BOUNDS_FACTOR,
    STARTS,
    TuningWarning,
    _bounds,
    _prepare,
    _reference,
    diverged_values,
    members,
    warn_diverged_values,
)
from .signals import Signal
from .units import db as _db
from .units import format_length as _length
from .units import length_unit as _unit

if TYPE_CHECKING:
    from matplotlib.figure import Figure


__all__ = ["TuneResult", "tune_delta"]


@dataclass(frozen=True, eq=False)
class TuneResult:
    """The smallest reset band keeping the steady state free of resets, per start condition and for all.

    ``delta`` is the recommendation (holds for every start, seed and phase; verified on the longer window);
    ``delta_by_start`` the threshold of each start; ``lemma2`` the closed-form rule for the same loop and
    reference (``margin = delta / lemma2.delta``). ``trials[start] = (deltas, resets_per_period)`` lists every
    simulated band (worst variant; inf where the loop diverged) and ``islands[start]`` the reset-free bands below
    the threshold (the reset-free set need not be an interval). ``e_linear`` is the peak measured error
    ``|r - y_q|`` of the linear (NoReset) loop over the verification window: the band that keeps its steady state
    inside. ``s_db_*`` are ``S_sigma`` in dB (true error ``r - y``, worst variant, verification window) at the
    recommended band, at the Lemma 2 band, with zero-crossing resets and without reset. ``window_start`` and
    ``duration`` give each start's verification run (band switched on at ``switch_time``). ``early_stop``: the
    search runs ended early (``tune_delta(..., early_stop=True)``), so a failing band's resets per period in
    ``trials`` is its rate up to its stop, not over the whole window.
    """

    delta: float
    delta_by_start: dict[str, float]
    verified: bool
    lemma2: DeltaRule
    e_linear: float
    starts: tuple[str, ...]
    seeds: tuple[int, ...]
    phases: tuple[float, ...]
    resets_per_period: float
    trials: dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]]
    islands: dict[str, NDArray[np.float64]]
    s_db: dict[str, float]
    s_db_lemma2: dict[str, float]
    resets_per_period_lemma2: dict[str, float]
    s_db_zero_crossing: float
    s_db_linear: float
    amplitude: float
    window_start: dict[str, float]
    duration: dict[str, float]
    switch_time: float
    periods: float
    verify_periods: float
    rtol: float
    escalated: bool = False
    early_stop: bool = False

    @property
    def margin(self) -> float:
        """``delta / lemma2.delta``: how far the closed-form rule is from the simulated threshold."""
        return self.delta / self.lemma2.delta

    @property
    def starts_differ(self) -> bool:
        """The start conditions need different bands (beyond twice the search resolution ``rtol``): the loop has
        more than one steady state."""
        v = np.array(list(self.delta_by_start.values()))
        return bool(np.all(np.isfinite(v)) and v.max() - v.min() > 2 * self.rtol * v.max())

    @property
    def diverged(self) -> dict[str, NDArray[np.float64]]:
        """Per start, the simulated bands some of whose runs diverged (never recommended; a
        :class:`~resetband.errors.DivergenceWarning` named them)."""
        return diverged_values(self.trials)

    def __float__(self) -> float:
        return self.delta

    def __str__(self) -> str:
        n_var = len(self.seeds) * len(self.phases)
        lines = [
            f"Verified reset band: delta = {_length(self.delta)} ({'verified' if self.verified else 'NOT verified'}"
            f" over {self.verify_periods:g} periods, <= {self.resets_per_period:g} resets per period, "
            f"{n_var} seed/phase variant(s))",
            f"  Lemma 2: {_length(self.lemma2.delta)} (margin delta / Lemma 2 = {self.margin:.3g}); "
            f"peak |r - y_q| of the linear loop = {_length(self.e_linear)}",
            f"  S_sigma: zero crossing {self.s_db_zero_crossing:.1f} dB, no reset {self.s_db_linear:.1f} dB",
            f"  {'start':<22} {'delta':>11} {'S_sigma':>9}   {'Lemma 2: S_sigma':>16} {'resets/period':>14} "
            f"{'islands':>8}",
        ]
        for s in self.starts:
            lines.append(
                f"  {s:<22} {_length(self.delta_by_start[s]):>11} {self.s_db[s]:>6.1f} dB "
                f"{self.s_db_lemma2[s]:>16.1f} dB {self.resets_per_period_lemma2[s]:>11.3g} {self.islands[s].size:>8}"
            )
        if self.starts_differ:
            lines.append("  the start conditions need different bands: the loop has more than one steady state")
        if self.escalated:
            lines.append(
                f"  bands that passed a shorter window reset later: searched again on {self.periods:g} periods"
            )
        if self.early_stop:
            lines.append(f"  {EARLY_STOP_NOTE}")
        return "\n".join(lines)

    def plot(self) -> Figure:
        """Resets per period against ``delta`` for each start, with the recommendation and Lemma 2."""
        import matplotlib.pyplot as plt

        scale, unit = _unit(self.lemma2.delta)
        fig, ax = plt.subplots()
        for s in self.starts:
            d, r = self.trials[s]
            ax.plot(d / scale, np.where(np.isfinite(r), r, np.nan), ".", label=s)
        if math.isfinite(self.delta):
            ax.axvline(self.delta / scale, color="k", label="verified")
        ax.axvline(self.lemma2.delta / scale, color="k", ls="--", label="Lemma 2")
        ax.set_xlabel(f"delta ({unit})")
        ax.set_ylabel("resets per period")
        ax.legend()
        return fig


def tune_delta(
    loop: Loop,
    reference: Signal | ArrayLike,
    *,
    seeds: Sequence[int] | None = None,
    starts: Sequence[str] = STARTS,
    resets_per_period: float = 0.0,
    phases: Sequence[float] = (0.0,),
    periods: float = 50,
    verify_periods: float | None = None,
    settle: float | None = None,
    switch_time: float | None = None,
    period: float | None = None,
    bounds: tuple[float, float] | None = None,
    n_grid: int = 25,
    n_refine: int = 8,
    rtol: float = 0.005,
    guard: float = 0.2,
    noise_sigmas: float = 3.0,
    max_iter: int = 60,
    early_stop: bool = False,
) -> TuneResult:
    """The smallest reset band ``delta`` whose steady state has no resets (or at most ``resets_per_period``),
    verified by simulation over start conditions, noise seeds and reference phases.

    A reset-band loop can settle into different steady states depending on how it was started, so every band is
    simulated from each start in ``starts``:

    - ``"cold"``: the band from t = 0, judged on ``periods`` periods after ``settle``;
    - ``"after_zero_crossing"``: zero-crossing resets until ``switch_time``, then the band;
    - ``"after_linear"``: no reset (the BLS) until ``switch_time``, then the band (the paper's experiments switch
      the band on at 2.75 s);

    the switched starts are judged on ``periods`` periods after ``switch_time + settle``. ``settle`` defaults to
    ``max(1 s, 20 periods)`` and ``switch_time`` to ``settle``. The loop's own reset law is replaced; its
    quantizer, noise and disturbance are kept. Even without resets the quantized loop is not periodic: its
    measured error peak keeps growing slowly with the window (the quantizer lets the loop rest anywhere within a
    step, and the sampling and reference periods are incommensurate), so the window must be long (default 50
    periods, verified on ``verify_periods``, default ``2 periods``) and a band is only "reset-free" for the window
    it was checked on. ``phases`` (rad of the reference period) delays the reference to try other quantization
    patterns; every ``seed x phase`` variant must pass.

    The search (every step is one batched call into the core over all candidate bands x starts x variants):

    1. the linear and zero-crossing loops give ``e_linear`` (peak ``|r - y_q|`` without reset) and the reference
       S_sigma values; with Lemma 2 they set the default bracket ``bounds = (0.5 min, 2.5 max)`` of
       (Lemma 2, ``e_linear``), doubled (at most 4 times) while its top still resets;
    2. a grid of ``n_grid`` bands over the bracket; for each start the threshold is the smallest tested band
       above which every tested band passes. The reset-free set need not be an interval: passing bands below a
       threshold are reported as ``islands`` and never recommended;
    3. refinement: ``n_refine`` bands between each start's threshold and the largest failing band below it,
       repeated until the two are within ``rtol`` (relative), plus a guard mesh of spacing ``rtol`` over
       ``[T, T (1 + guard)]`` above each start's threshold ``T`` and above the recommendation (the largest
       threshold), to catch failing bands just above them;
    4. verification: the recommendation and each start's threshold are simulated again over ``verify_periods``;
       a failure marks that band as failing and the search resumes from step 3.

    Parameters
    ----------
    loop
        The loop (plant, controller, quantizer, noise, disturbance), or a :class:`~resetband.robust.LoopSet`
        (``loop.with_(plant=PlantSet)``): every member is simulated like another seed and the worst counts.
    reference
        A :class:`Sine`, :class:`MultiSine` or samples (with ``period``, long enough for the longest run).
    seeds
        Noise seeds (default: ``(0, 1, 2, 3)`` with noise, the loop's seed without).
    starts
        Start conditions among :data:`STARTS`.
    resets_per_period
        The budget of steady-state resets per period (0: none).
    phases
        Delays of the reference, as phases of its period (rad); Sine and MultiSine only.
    periods, verify_periods
        Windows of the search and of the verification, in periods of the reference.
    settle, switch_time
        Settling time (s) before the window (default ``max(1 s, 20 periods)``) and the switching time (s) of the
        switched starts (default ``settle``).
    period
        The reference's period (s); required for samples, default the (slowest) sine's period.
    bounds
        ``(lo, hi)`` of the initial grid (m).
    n_grid, n_refine
        Bands in the initial grid (>= 3), and bands per refinement step between a threshold and the largest
        failing band below it (>= 1).
    rtol, guard
        Relative resolution of the thresholds, and relative width of the guard meshes.
    noise_sigmas
        The Lemma 2 value for comparison adds ``noise_sigmas * noise_std``.
    max_iter
        Most refinement and verification rounds (>= 1).
    early_stop
        End runs once their answer is known (off by default: every run over its whole window): a run ends at its
        first window reset beyond the budget (the band fails; verification runs too), and a search run (not a
        verification) once its window's peak ``|r - y|`` grew by at most 1 % over 10 periods with the same
        number of resets each (``search_setup.STEADY_PERIODS``, ``STEADY_RTOL``). Several
        times faster for slow references (``benches/bench_tune_low_freq.py``); the band found may differ from
        the full runs' by the search's resolution, and a failing band's resets per period in ``trials`` is then
        its rate up to the stop.

    Returns
    -------
    TuneResult
        ``.delta`` (holds for all starts and variants), per-start thresholds, the Lemma 2 value and the margin.
        Warns :class:`TuningWarning` (and gives ``delta = nan`` if nothing passed) when the search did not end
        with a verified band, and :class:`~resetband.bands.NoResetWarning` when the controller has no resetting
        state. Raises :class:`~resetband.errors.UnstableLoopError` when the sampled base linear loop (at the loop's
        ``fs``, with its delay) is unstable: no band can be tuned on it.
    """
    loop, loops = members(loop)
    setup = _prepare(loop, [_reference(reference)], loops=loops, seeds=seeds, starts=starts,
                     resets_per_period=resets_per_period, phases=phases, periods=periods,
                     verify_periods=verify_periods, settle=settle, switch_time=switch_time, period=period,
                     n_grid=n_grid, n_refine=n_refine, rtol=rtol, guard=guard, max_iter=max_iter,
                     early_stop=early_stop)  # fmt: skip
    for lp in loops:
        check_loop(lp.plant, lp.controller, lp.fs, lp.delay, "tune_delta")
    (lemma,) = setup.lemma2(noise_sigmas)
    base = setup.baseline()
    bracket = setup.band_bracket(base, [lemma])
    lo, hi = bracket if bounds is None else _bounds(bounds, "bands in m")
    if bounds is not None and hi > MAX_BOUNDS_FACTOR * bracket[1]:
        raise invalid(
            "bounds",
            bounds,
            f"hi must be at most {MAX_BOUNDS_FACTOR * bracket[1]:.3g} m ({MAX_BOUNDS_FACTOR:g} x the default "
            f"bracket's top 2.5 max(Lemma 2 {lemma.delta:.3g} m, e_linear {float(np.max(base.e_linear)):.3g} m)): "
            "a wider bracket cannot be resolved to rtol",
        )
    search, verified, escalated = setup.threshold_search(ResetBand, lo, hi)
    st, budget, trials, verify_log = setup.starts, setup.budget, search.trials, search.verify_log
    warn_diverged_values(diverged_values({s: trials.arrays(s) for s in st}), "tune_delta")
    thr = {s: trials.threshold(s, budget) for s in st}
    by_start = {s: t for s, (t, _) in thr.items()}
    rec = max(by_start.values())
    if not verified:
        top = max(float(trials.arrays(s)[0][-1]) for s in st)
        if bounds is not None:
            raise invalid(
                "bounds", bounds, f"no band up to {_length(top)} passed verification: widen bounds or raise max_iter"
            )
        warnings.warn(
            f"tune_delta found no verified reset-free band up to {_length(top)} (thresholds "
            f"{', '.join(f'{s}: {_length(t)}' for s, t in by_start.items())}): widen bounds, raise max_iter or the "
            "resets_per_period budget",
            TuningWarning,
            stacklevel=2,
        )
    if not math.isfinite(rec):
        rec = math.nan

    # S_sigma at the recommended band and at the Lemma 2 band, over the verification window
    points = [(s, lemma.delta) for s in st] + ([(s, rec) for s in st] if math.isfinite(rec) else [])
    search.evaluate(points)
    amp = setup.amplitudes[0]
    s_db = {s: _db(verify_log[(s, rec)]["max_abs_e"] / amp) if math.isfinite(rec) else math.nan for s in st}
    s_db_l = {s: _db(verify_log[(s, lemma.delta)]["max_abs_e"] / amp) for s in st}
    rpp_l = {s: verify_log[(s, lemma.delta)]["rpp"] for s in st}

    arrays = {s: trials.arrays(s) for s in st}
    islands = {s: d[(r <= budget) & (d < by_start[s])] for s, (d, r) in arrays.items()}
    timing = setup.timings[0]
    return TuneResult(
        delta=rec,
        delta_by_start=by_start,
        verified=verified,
        lemma2=lemma,
        e_linear=float(np.max(base.e_linear)),
        starts=st,
        seeds=setup.seeds,
        phases=setup.phases,
        resets_per_period=budget,
        trials=arrays,
        islands=islands,
        s_db=s_db,
        s_db_lemma2=s_db_l,
        resets_per_period_lemma2=rpp_l,
        s_db_zero_crossing=float(base.s_db_zero_crossing[0]),
        s_db_linear=float(base.s_db_linear[0]),
        amplitude=amp,
        window_start={s: timing.window_start(s) for s in st},
        duration={s: timing.duration(s, setup.vperiods) for s in st},
        switch_time=timing.switch_time,
        periods=setup.vperiods if escalated else setup.periods,
        verify_periods=setup.vperiods,
        rtol=setup.rtol,
        escalated=escalated,
        early_stop=setup.early_stop,
    )
