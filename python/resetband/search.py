"""Simulation-based reset-band searches: the smallest verified reset-free band, S_sigma against ``delta`` and the
linear frequency range.

:func:`tune_delta` finds the smallest ``delta`` that really keeps the steady state free of resets, by batched
simulation over start conditions and noise seeds, and :func:`delta_sensitivity` / :func:`linear_range` reproduce
the paper's ``S_sigma`` versus ``delta`` and the linear frequency range. The closed-form rules they are compared
with are in :mod:`resetband.bands`.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import finite, finite_array, in_range, invalid, positive
from .bands import DeltaRule, _loop_rule, check_loop
from .describing import sensitivity_bls
from .loop import MAX_STEPS, Loop, SSigmaDecibels, s_sigma_fields
from .reset import NoReset, ResetBand, Schedule, ZeroCrossing
from .sampled import require_stable_bls
from .signals import MultiSine, Sampled, Signal, Sine, as_signal, peak
from .sweep import run_scenarios
from .units import db as _db
from .units import format_length as _length
from .units import length_unit as _unit

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from .plotting import ControlPlot

__all__ = [
    "STARTS",
    "DeltaSensitivityResult",
    "LinearRangeResult",
    "TuneResult",
    "TuningWarning",
    "delta_sensitivity",
    "linear_range",
    "tune_delta",
]


#: The start conditions of :func:`tune_delta`.
STARTS = ("cold", "after_zero_crossing", "after_linear")


class TuningWarning(UserWarning):
    """The simulation search could not establish a reset-free ``delta``."""


# --- start conditions and timing --------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Timing:
    period: float
    settle: float
    switch_time: float

    def window_start(self, start: str) -> float:
        return self.settle if start == "cold" else self.switch_time + self.settle

    def duration(self, start: str, periods: float) -> float:
        return self.window_start(start) + periods * self.period


def _timing(reference: Signal, period: float | None, settle: float | None, switch_time: float | None) -> _Timing:
    if period is None:
        if isinstance(reference, Sampled):
            raise invalid("period", period, "a sampled reference needs its period (s) for the steady-state window")
        per = float(reference.period)
    else:
        per = positive("period", period)
    st = max(1.0, 20 * per) if settle is None else positive("settle", settle)
    sw = st if switch_time is None else positive("switch_time", switch_time)
    return _Timing(per, st, sw)


def _starts(starts: Sequence[str] | str, name: str = "starts") -> tuple[str, ...]:
    out = (starts,) if isinstance(starts, str) else tuple(starts)
    if not out or len(set(out)) != len(out) or any(s not in STARTS for s in out):
        raise invalid(name, starts, f"must be distinct names among {STARTS}")
    return out


def _law(start: str, delta: float, switch_time: float) -> ResetBand | Schedule:
    """The reset law of a start condition: the band from t = 0, or after a zero-crossing or linear phase."""
    band = ResetBand(delta)
    if start == "cold":
        return band
    first = ZeroCrossing() if start == "after_zero_crossing" else NoReset()
    return Schedule([(0.0, first), (switch_time, band)])


def _amplitude(reference: Signal) -> float:
    """``|R|`` of S_sigma: a sine's amplitude, else the peak of the reference."""
    return abs(reference.amplitude) if isinstance(reference, Sine) else peak(reference)


def _reference(reference: Signal | ArrayLike) -> Signal:
    sig = as_signal(reference, "reference")
    if sig is None:
        raise invalid("reference", reference, "must be a Sine, a MultiSine or an array of samples")
    return sig


# --- the simulation-verified search -----------------------------------------------------------------------------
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
    ``duration`` give each start's verification run (band switched on at ``switch_time``).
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


class _Trials:
    """Worst resets per period (over seeds and phases) of every simulated (start, delta)."""

    def __init__(self, starts: tuple[str, ...]) -> None:
        self.rpp: dict[str, dict[float, float]] = {s: {} for s in starts}

    def add(self, start: str, delta: float, value: float) -> None:
        self.rpp[start][delta] = max(value, self.rpp[start].get(delta, -math.inf))

    def arrays(self, start: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        items = sorted(self.rpp[start].items())
        return np.array([d for d, _ in items]), np.array([r for _, r in items])

    def threshold(self, start: str, budget: float) -> tuple[float, float]:
        """``(T, f)``: the smallest tested delta above which every tested delta passes, and the largest failing
        delta (``-inf`` if none fails; ``T = inf`` if the largest fails)."""
        d, r = self.arrays(start)
        bad = np.flatnonzero(~(r <= budget))
        if bad.size == 0:
            return float(d[0]), -math.inf
        if bad[-1] == d.size - 1:
            return math.inf, float(d[-1])
        return float(d[bad[-1] + 1]), float(d[bad[-1]])


def _shifted(reference: Signal, phase: float, period: float) -> Signal:
    """The reference delayed by ``phase / (2 pi)`` of its period (every component by the same time)."""
    if phase == 0.0:
        return reference
    tau = phase * period / (2 * math.pi)
    if isinstance(reference, Sine):
        return Sine(reference.amplitude, reference.omega, reference.phase + reference.omega * tau)
    if isinstance(reference, MultiSine):
        return MultiSine([Sine(c.amplitude, c.omega, c.phase + c.omega * tau) for c in reference.components])
    raise invalid("phases", phase, "phase variants need a Sine or MultiSine reference")


def _simulate(
    loop: Loop,
    refs: Sequence[Signal],
    timing: _Timing,
    points: Sequence[tuple[str, float]],
    seeds: tuple[int, ...],
    periods: float,
) -> list[dict[str, float]]:
    """One core call for every (start, delta) x seed x reference variant; per point the worst variant."""
    specs = []
    for start, delta in points:
        law = _law(start, delta, timing.switch_time)
        for seed in seeds:
            lp = loop.with_(reset=law, seed=seed)
            for ref in refs:
                specs.append((lp, ref, timing.duration(start, periods), timing.window_start(start)))
    if not specs:
        return []
    m = run_scenarios(specs)
    n = len(seeds) * len(refs)
    out = []
    for i in range(len(points)):
        sl = slice(i * n, (i + 1) * n)
        diverged = bool(np.any(~np.isnan(m["diverged_at"][sl])))
        out.append(
            {
                "rpp": math.inf if diverged else float(np.max(m["resets_window"][sl])) / periods,
                "max_abs_e": math.inf if diverged else float(np.max(m["max_abs_e"][sl])),
                "max_abs_e_q": math.inf if diverged else float(np.max(m["max_abs_e_q"][sl])),
            }
        )
    return out


def _covered(tested: NDArray[np.float64], points: NDArray[np.float64], tol: float) -> NDArray[np.bool_]:
    """Which ``points`` have a tested delta within ``tol``."""
    if tested.size == 0:
        return np.zeros(points.size, bool)
    return np.min(np.abs(tested[None, :] - points[:, None]), axis=1) <= tol


def _int(name: str, value: Any, lo: int, hi: int | None = None) -> int:
    top = math.inf if hi is None else hi
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or not lo <= value <= top:
        allowed = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise invalid(name, value, f"must be an integer {allowed}")
    return int(value)


#: Limits of :func:`tune_delta`'s mesh parameters: each tested band is a batch of simulations, and these keep a
#: search to minutes and its memory small (``guard / rtol`` is the number of bands of one guard mesh).
TUNE_LIMITS = {"n_grid": 1000, "n_refine": 100, "max_iter": 1000, "rtol": (1e-5, 0.5), "guard": 10.0, "mesh": 1000}
#: A ``bounds`` pair of :func:`tune_delta` may reach this many times the default bracket's top.
MAX_BOUNDS_FACTOR = 1e3


def _tune_checks(loop: Loop, timing: _Timing, periods: float, vperiods: float, rtol: float, guard: float) -> None:
    """Refuses a guard mesh of more than ``TUNE_LIMITS["mesh"]`` bands and runs longer than the core takes,
    naming the parameter that makes them so."""
    if guard / rtol > TUNE_LIMITS["mesh"]:
        raise invalid(
            "guard",
            guard,
            f"guard / rtol = {guard / rtol:.3g} bands per guard mesh (rtol = {rtol:g}); at most {TUNE_LIMITS['mesh']}: "
            "lower guard or raise rtol",
        )
    parts = {
        "settle": timing.settle,
        "switch_time": timing.switch_time,
        "periods": periods * timing.period,
        "verify_periods": vperiods * timing.period,
    }
    run = timing.switch_time + timing.settle + max(periods, vperiods) * timing.period
    if run * loop.fs > MAX_STEPS:
        name = max(parts, key=lambda k: parts[k])
        value = {"periods": periods, "verify_periods": vperiods}.get(name, parts[name])
        raise invalid(
            name,
            value,
            f"the longest run of the search lasts {run:.6g} s, more than {MAX_STEPS / loop.fs:.6g} s ({MAX_STEPS} "
            f"samples at fs = {loop.fs:g} Hz)",
        )


def _seeds(seeds: Sequence[int] | None, loop: Loop) -> tuple[int, ...]:
    if seeds is None:
        return (0, 1, 2, 3) if loop.noise_std > 0 else (loop.seed,)
    out = tuple(seeds)
    if not out:
        raise invalid("seeds", seeds, "must not be empty")
    for s in out:
        if isinstance(s, bool) or not isinstance(s, int | np.integer) or not 0 <= s < 2**64:
            raise invalid("seeds", seeds, "must be integers in [0, 2**64)")
    out = tuple(dict.fromkeys(int(s) for s in out))
    return out if loop.noise_std > 0 else out[:1]  # without noise every seed gives the same run


class _Search:
    """Steps 2-4 of :func:`tune_delta` for one search window."""

    def __init__(
        self,
        loop: Loop,
        refs: Sequence[Signal],
        timing: _Timing,
        starts: tuple[str, ...],
        seeds: tuple[int, ...],
        budget: float,
        rtol: float,
        guard: float,
        n_refine: int,
    ) -> None:
        self.loop, self.refs, self.timing, self.starts, self.seeds = loop, refs, timing, starts, seeds
        self.budget, self.rtol, self.guard, self.n_refine = budget, rtol, guard, n_refine
        self.trials = _Trials(starts)
        self.verify_log: dict[tuple[str, float], dict[str, float]] = {}
        self.escalate = False

    def simulate(self, points: Sequence[tuple[str, float]], periods: float) -> list[dict[str, float]]:
        return _simulate(self.loop, self.refs, self.timing, points, self.seeds, periods)

    def test(self, points: list[tuple[str, float]], periods: float) -> None:
        for (s, d), r in zip(points, self.simulate(points, periods), strict=True):
            self.trials.add(s, d, r["rpp"])

    def verify(self, points: list[tuple[str, float]], periods: float) -> bool:
        """Simulates the points over the verification window; failures join the trials. True if all pass."""
        points = [p for p in dict.fromkeys(points) if p not in self.verify_log]
        ok = True
        for p, r in zip(points, self.simulate(points, periods), strict=True):
            self.verify_log[p] = r
            if not r["rpp"] <= self.budget:
                self.trials.add(p[0], p[1], r["rpp"])
                ok = False
        return ok

    def run(self, lo: float, hi: float, n_grid: int, periods: float, vperiods: float, max_iter: int) -> bool:
        """True if the search ends with a verified band; sets ``escalate`` when a band that passed the search
        window reset over the longer verification window."""
        st, budget, rtol = self.starts, self.budget, self.rtol
        # 2. the grid, widened while its top resets
        self.test([(s, float(d)) for d in np.linspace(lo, hi, n_grid) for s in st], periods)
        for _ in range(4):
            if all(self.trials.threshold(s, budget)[0] < math.inf for s in st):
                break
            top, hi = hi, 2 * hi
            self.test([(s, float(d)) for d in np.linspace(top, hi, n_grid // 2 + 1)[1:] for s in st], periods)
        # 3-4. refinement, guard meshes and verification
        n_mesh = math.floor(self.guard / rtol)
        for _ in range(max_iter):
            thr = {s: self.trials.threshold(s, budget) for s in st}
            if any(t == math.inf for t, _ in thr.values()):
                return False
            rec = max(t for t, _ in thr.values())
            new: list[tuple[str, float]] = []
            for s, (t, f) in thr.items():
                if f > -math.inf and t - f > rtol * t:
                    new += [(s, float(d)) for d in np.linspace(f, t, self.n_refine + 2)[1:-1]]
                tested = self.trials.arrays(s)[0]
                for anchor in {t, rec}:
                    mesh = anchor * (1 + np.arange(1, n_mesh + 1) * rtol)
                    new += [(s, float(d)) for d in mesh[~_covered(tested, mesh, 0.5 * rtol * anchor)]]
            if new:
                self.test(new, periods)
                continue
            if self.verify([(s, rec) for s in st] + [(s, t) for s, (t, _) in thr.items()], vperiods):
                return True
            if vperiods > periods:
                self.escalate = True
                return False
        return False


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
        The loop (plant, controller, quantizer, noise, disturbance).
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

    Returns
    -------
    TuneResult
        ``.delta`` (holds for all starts and variants), per-start thresholds, the Lemma 2 value and the margin.
        Warns :class:`TuningWarning` (and gives ``delta = nan`` if nothing passed) when the search did not end
        with a verified band, and :class:`~resetband.bands.NoResetWarning` when the controller has no resetting
        state. Raises :class:`~resetband.errors.UnstableLoopError` when the sampled base linear loop (at the loop's
        ``fs``, with its delay) is unstable: no band can be tuned on it.
    """
    if not isinstance(loop, Loop):
        raise invalid("loop", loop, "must be a resetband.Loop")
    ref = _reference(reference)
    st = _starts(starts)
    budget = finite("resets_per_period", resets_per_period)
    if budget < 0:
        raise invalid("resets_per_period", resets_per_period, "must be >= 0")
    lim = TUNE_LIMITS
    n_grid, n_refine = _int("n_grid", n_grid, 3, lim["n_grid"]), _int("n_refine", n_refine, 1, lim["n_refine"])
    max_iter = _int("max_iter", max_iter, 1, lim["max_iter"])
    rtol = in_range("rtol", rtol, *lim["rtol"])
    guard = in_range("guard", guard, 0.0, lim["guard"])
    periods = in_range("periods", periods, 1.0, math.inf)
    vperiods = 2 * periods if verify_periods is None else in_range("verify_periods", verify_periods, 1.0, math.inf)
    timing = _timing(ref, period, settle, switch_time)
    _tune_checks(loop, timing, periods, vperiods, rtol, guard)
    seed_t = _seeds(seeds, loop)
    phase_t = tuple(dict.fromkeys(finite("phases", p) for p in phases))
    if not phase_t:
        raise invalid("phases", phases, "must not be empty")
    refs = [_shifted(ref, p, timing.period) for p in phase_t]
    amp = _amplitude(ref)
    check_loop(loop.plant, loop.controller, loop.fs, loop.delay, "tune_delta")
    lemma = _loop_rule(loop, ref, timing.period, noise_sigmas)

    # 1. the linear and zero-crossing loops, over the verification window of the switched starts
    n_var = len(seed_t) * len(refs)
    specs = [
        (
            loop.with_(reset=law, seed=seed),
            r,
            timing.duration("after_linear", vperiods),
            timing.window_start("after_linear"),
        )
        for law in (NoReset(), ZeroCrossing())
        for seed in seed_t
        for r in refs
    ]
    m = run_scenarios(specs)
    lin, zc = slice(0, n_var), slice(n_var, 2 * n_var)
    e_linear = float(np.max(m["max_abs_e_q"][lin]))
    s_db_linear = _db(float(np.max(m["max_abs_e"][lin])) / amp)
    s_db_zc = _db(float(np.max(m["max_abs_e"][zc])) / amp)

    if bounds is None:
        lo, hi = 0.5 * min(lemma.delta, e_linear), 2.5 * max(lemma.delta, e_linear)
    else:
        try:
            lo, hi = (finite("bounds", b) for b in bounds)
        except (TypeError, ValueError) as exc:
            raise invalid("bounds", bounds, "must be a pair (lo, hi) of bands in m") from exc
        if not 0 <= lo < hi:
            raise invalid("bounds", bounds, "must satisfy 0 <= lo < hi")
        top = MAX_BOUNDS_FACTOR * 2.5 * max(lemma.delta, e_linear)
        if hi > top:
            raise invalid(
                "bounds",
                bounds,
                f"hi must be at most {top:.3g} m ({MAX_BOUNDS_FACTOR:g} x the default bracket's top 2.5 max(Lemma 2 "
                f"{lemma.delta:.3g} m, e_linear {e_linear:.3g} m)): a wider bracket cannot be resolved to rtol",
            )

    search = _Search(loop, refs, timing, st, seed_t, budget, rtol, guard, n_refine)
    verified, escalated = search.run(lo, hi, n_grid, periods, vperiods, max_iter), False
    if not verified and search.escalate:
        # the short window passed bands that reset later: search again on the verification window
        search = _Search(loop, refs, timing, st, seed_t, budget, rtol, guard, n_refine)
        verified, escalated = search.run(lo, hi, n_grid, vperiods, vperiods, max_iter), True
    trials, verify_log = search.trials, search.verify_log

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
    missing = [p for p in dict.fromkeys(points) if p not in verify_log]
    for p, r in zip(missing, _simulate(loop, refs, timing, missing, seed_t, vperiods), strict=True):
        verify_log[p] = r
    s_db = {s: _db(verify_log[(s, rec)]["max_abs_e"] / amp) if math.isfinite(rec) else math.nan for s in st}
    s_db_l = {s: _db(verify_log[(s, lemma.delta)]["max_abs_e"] / amp) for s in st}
    rpp_l = {s: verify_log[(s, lemma.delta)]["rpp"] for s in st}

    arrays = {s: trials.arrays(s) for s in st}
    islands = {s: d[(r <= budget) & (d < by_start[s])] for s, (d, r) in arrays.items()}
    return TuneResult(
        delta=rec,
        delta_by_start=by_start,
        verified=verified,
        lemma2=lemma,
        e_linear=e_linear,
        starts=st,
        seeds=seed_t,
        phases=phase_t,
        resets_per_period=budget,
        trials=arrays,
        islands=islands,
        s_db=s_db,
        s_db_lemma2=s_db_l,
        resets_per_period_lemma2=rpp_l,
        s_db_zero_crossing=s_db_zc,
        s_db_linear=s_db_linear,
        amplitude=amp,
        window_start={s: timing.window_start(s) for s in st},
        duration={s: timing.duration(s, vperiods) for s in st},
        switch_time=timing.switch_time,
        periods=vperiods if escalated else periods,
        verify_periods=vperiods,
        rtol=rtol,
        escalated=escalated,
    )


# --- S_sigma versus delta and the linear range ------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class DeltaSensitivityResult(SSigmaDecibels):
    """``S_sigma`` against the band ``delta`` at one reference (the paper's Fig. "Sqdelta"): true error ``s``,
    measured error ``s_q`` and steady-state resets per period for each delta."""

    delta: NDArray[np.float64]
    s: NDArray[np.float64]
    s_q: NDArray[np.float64]
    resets_per_period: NDArray[np.float64]
    amplitude: float
    start: str
    diverged: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, bool))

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
