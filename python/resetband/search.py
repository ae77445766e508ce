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
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import finite, finite_array, in_range, invalid, positive
from .bands import DeltaRule, _loop_rule, check_loop
from .describing import sensitivity_bls
from .errors import ResetbandWarning
from .families import Family
from .loop import MAX_STEPS, Loop, SSigmaDecibels, s_sigma_fields
from .reset import Law, NoReset, ResetBand, Schedule, ZeroCrossing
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
    "NEAR_DB",
    "OBJECTIVES",
    "STARTS",
    "DeltaSensitivityResult",
    "LinearRangeResult",
    "TuneLawResult",
    "TuneResult",
    "TuningWarning",
    "delta_sensitivity",
    "linear_range",
    "tune_delta",
    "tune_law",
]


#: The start conditions of :func:`tune_delta`.
STARTS = ("cold", "after_zero_crossing", "after_linear")


class TuningWarning(ResetbandWarning):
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


def _switched(start: str, law: Law, switch_time: float) -> Law | Schedule:
    """The reset law of a start condition: ``law`` from t = 0, or after a zero-crossing or linear phase."""
    if start == "cold":
        return law
    first = ZeroCrossing() if start == "after_zero_crossing" else NoReset()
    return Schedule([(0.0, first), (switch_time, law)])


def _law(start: str, delta: float, switch_time: float) -> ResetBand | Schedule:
    """The reset band ``delta`` of a start condition."""
    return _switched(start, ResetBand(delta), switch_time)  # type: ignore[return-value]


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


@dataclass(frozen=True)
class _Variant:
    """One simulated reference: a phase variant of reference number ``index``, with that reference's timing."""

    signal: Signal
    timing: _Timing
    index: int


def _simulate(
    loop: Loop,
    variants: Sequence[_Variant],
    points: Sequence[tuple[str, float]],
    seeds: tuple[int, ...],
    periods: float,
    family: Callable[[float], Law],
    amplitudes: Sequence[float],
) -> list[dict[str, Any]]:
    """One core call for every (start, p) x seed x reference variant, the law ``family(p)``; per point the worst
    variant (``rpp``, ``max_abs_e``, ``max_abs_e_q``) and, per reference, the worst S_sigma of the true and the
    measured error (``s``, ``s_q``) and resets per period (``rpp_ref``); inf where a run diverged."""
    specs = []
    for start, p in points:
        law = family(p)
        for seed in seeds:
            loops: dict[float, Loop] = {}
            for v in variants:
                sw = v.timing.switch_time
                if sw not in loops:
                    loops[sw] = loop.with_(reset=_switched(start, law, sw), seed=seed)
                specs.append((loops[sw], v.signal, v.timing.duration(start, periods), v.timing.window_start(start)))
    if not specs:
        return []
    m = run_scenarios(specs)
    n = len(seeds) * len(variants)
    owner = np.tile([v.index for v in variants], len(seeds))
    amps = np.asarray(amplitudes, dtype=float)

    def worst(x: NDArray[np.float64], bad: NDArray[np.bool_], scale: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.array(
            [math.inf if np.any(bad[owner == j]) else float(np.max(x[owner == j])) / scale[j] for j in range(amps.size)]
        )

    out = []
    for i in range(len(points)):
        sl = slice(i * n, (i + 1) * n)
        bad = ~np.isnan(m["diverged_at"][sl])
        diverged = bool(np.any(bad))
        out.append(
            {
                "rpp": math.inf if diverged else float(np.max(m["resets_window"][sl])) / periods,
                "max_abs_e": math.inf if diverged else float(np.max(m["max_abs_e"][sl])),
                "max_abs_e_q": math.inf if diverged else float(np.max(m["max_abs_e_q"][sl])),
                "s": worst(m["max_abs_e"][sl], bad, amps),
                "s_q": worst(m["max_abs_e_q"][sl], bad, amps),
                "rpp_ref": worst(m["resets_window"][sl], bad, np.full(amps.size, float(periods))),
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
    """Steps 2-4 of :func:`tune_delta` for one search window, on the laws ``family(p)``."""

    def __init__(self, setup: _Setup, family: Callable[[float], Law]) -> None:
        self.setup, self.family, self.starts = setup, family, setup.starts
        self.budget, self.rtol, self.guard, self.n_refine = setup.budget, setup.rtol, setup.guard, setup.n_refine
        self.trials = _Trials(setup.starts)
        self.verify_log: dict[tuple[str, float], dict[str, Any]] = {}
        self.escalate = False

    def simulate(self, points: Sequence[tuple[str, float]], periods: float) -> list[dict[str, Any]]:
        return self.setup.simulate(points, periods, self.family)

    def evaluate(self, points: Sequence[tuple[str, float]]) -> None:
        """Simulates the points missing from the verification log over the verification window."""
        missing = [p for p in dict.fromkeys(points) if p not in self.verify_log]
        for p, r in zip(missing, self.simulate(missing, self.setup.vperiods), strict=True):
            self.verify_log[p] = r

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


@dataclass(frozen=True)
class _Baseline:
    """Per reference, over the switched starts' verification window (worst seed and phase): the linear loop's
    peak ``|r - y_q|`` (m), S_sigma (dB, true error) of the linear and the zero-crossing loop, and the
    zero-crossing loop's resets per period."""

    e_linear: NDArray[np.float64]
    s_db_linear: NDArray[np.float64]
    s_db_zero_crossing: NDArray[np.float64]
    resets_per_period_zero_crossing: NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class _Setup:
    """The validated inputs of a simulation search: the loop, the reference variants with their timing, starts,
    seeds, the reset budget and the search options."""

    loop: Loop
    references: tuple[Signal, ...]
    timings: tuple[_Timing, ...]
    variants: tuple[_Variant, ...]
    amplitudes: tuple[float, ...]
    starts: tuple[str, ...]
    seeds: tuple[int, ...]
    phases: tuple[float, ...]
    budget: float
    n_grid: int
    n_refine: int
    max_iter: int
    rtol: float
    guard: float
    periods: float
    vperiods: float

    def simulate(
        self, points: Sequence[tuple[str, float]], periods: float, family: Callable[[float], Law]
    ) -> list[dict[str, Any]]:
        """:func:`_simulate` of the points on this setup."""
        return _simulate(self.loop, self.variants, points, self.seeds, periods, family, self.amplitudes)

    def lemma2(self, noise_sigmas: float) -> list[DeltaRule]:
        """The closed-form Lemma 2 band of each reference for this loop."""
        pairs = zip(self.references, self.timings, strict=True)
        return [_loop_rule(self.loop, r, t.period, noise_sigmas) for r, t in pairs]

    def baseline(self) -> _Baseline:
        """Step 1: the linear and zero-crossing loops, over the verification window of the switched starts."""
        specs = [
            (
                self.loop.with_(reset=law, seed=seed),
                v.signal,
                v.timing.duration("after_linear", self.vperiods),
                v.timing.window_start("after_linear"),
            )
            for law in (NoReset(), ZeroCrossing())
            for seed in self.seeds
            for v in self.variants
        ]
        m = run_scenarios(specs)
        n_var = len(self.seeds) * len(self.variants)
        owner = np.tile([v.index for v in self.variants], len(self.seeds))
        lin = {k: m[k][:n_var] for k in ("max_abs_e", "max_abs_e_q")}
        zc = m["max_abs_e"][n_var : 2 * n_var]
        zc_resets = m["resets_window"][n_var : 2 * n_var]
        refs = range(len(self.references))
        amps = self.amplitudes
        return _Baseline(
            e_linear=np.array([float(np.max(lin["max_abs_e_q"][owner == j])) for j in refs]),
            s_db_linear=np.array([_db(float(np.max(lin["max_abs_e"][owner == j])) / amps[j]) for j in refs]),
            s_db_zero_crossing=np.array([_db(float(np.max(zc[owner == j])) / amps[j]) for j in refs]),
            resets_per_period_zero_crossing=np.array([float(np.max(zc_resets[owner == j])) for j in refs])
            / self.vperiods,
        )

    def band_bracket(self, base: _Baseline, lemmas: Sequence[DeltaRule]) -> tuple[float, float]:
        """``(0.5 min, 2.5 max)`` of the Lemma 2 bands and the linear loops' peak measured errors (m)."""
        rule = [r.delta for r in lemmas]
        return 0.5 * min(min(rule), float(np.min(base.e_linear))), 2.5 * max(max(rule), float(np.max(base.e_linear)))

    def threshold_search(self, family: Callable[[float], Law], lo: float, hi: float) -> tuple[_Search, bool, bool]:
        """Steps 2-4 on ``family``: ``(search, verified, escalated)``."""
        search = _Search(self, family)
        verified, escalated = search.run(lo, hi, self.n_grid, self.periods, self.vperiods, self.max_iter), False
        if not verified and search.escalate:
            # the short window passed values that reset later: search again on the verification window
            search = _Search(self, family)
            verified, escalated = search.run(lo, hi, self.n_grid, self.vperiods, self.vperiods, self.max_iter), True
        return search, verified, escalated


def _prepare(
    loop: Loop,
    references: Sequence[Signal],
    *,
    seeds: Sequence[int] | None,
    starts: Sequence[str],
    resets_per_period: float,
    phases: Sequence[float],
    periods: float,
    verify_periods: float | None,
    settle: float | None,
    switch_time: float | None,
    period: float | Sequence[float | None] | None,
    n_grid: int,
    n_refine: int,
    rtol: float,
    guard: float,
    max_iter: int,
) -> _Setup:
    """Validates the search options and builds the reference variants (each reference delayed by each phase)."""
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
    if isinstance(period, Sequence):
        if len(period) != len(references):
            raise invalid("period", period, f"give one period (s) or None per reference ({len(references)})")
        per = list(period)
    else:
        per = [period] * len(references)
    timings = tuple(_timing(r, p, settle, switch_time) for r, p in zip(references, per, strict=True))
    for t in timings:
        _tune_checks(loop, t, periods, vperiods, rtol, guard)
    seed_t = _seeds(seeds, loop)
    phase_t = tuple(dict.fromkeys(finite("phases", p) for p in phases))
    if not phase_t:
        raise invalid("phases", phases, "must not be empty")
    variants = tuple(
        _Variant(_shifted(r, p, t.period), t, j)
        for j, (r, t) in enumerate(zip(references, timings, strict=True))
        for p in phase_t
    )
    return _Setup(
        loop=loop,
        references=tuple(references),
        timings=timings,
        variants=variants,
        amplitudes=tuple(_amplitude(r) for r in references),
        starts=st,
        seeds=seed_t,
        phases=phase_t,
        budget=budget,
        n_grid=n_grid,
        n_refine=n_refine,
        max_iter=max_iter,
        rtol=rtol,
        guard=guard,
        periods=periods,
        vperiods=vperiods,
    )


def _bounds(bounds: Any, what: str) -> tuple[float, float]:
    try:
        lo, hi = (finite("bounds", b) for b in bounds)
    except (TypeError, ValueError) as exc:
        raise invalid("bounds", bounds, f"must be a pair (lo, hi) of {what}") from exc
    if not 0 <= lo < hi:
        raise invalid("bounds", bounds, "must satisfy 0 <= lo < hi")
    return lo, hi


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
    setup = _prepare(loop, [_reference(reference)], seeds=seeds, starts=starts, resets_per_period=resets_per_period,
                     phases=phases, periods=periods, verify_periods=verify_periods, settle=settle,
                     switch_time=switch_time, period=period, n_grid=n_grid, n_refine=n_refine, rtol=rtol, guard=guard,
                     max_iter=max_iter)  # fmt: skip
    check_loop(loop.plant, loop.controller, loop.fs, loop.delay, "tune_delta")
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
    )


# --- any one-parameter law ----------------------------------------------------------------------------------------
#: The objectives of :func:`tune_law`.
OBJECTIVES = ("s_sigma", "no_resets")
#: Values within this many dB of the search's minimum count as a plateau, re-judged on the verification window.
NEAR_DB = 0.1


@dataclass(frozen=True, eq=False)
class TuneLawResult:
    """The tuned parameter of a one-parameter reset-law family, with its figures per start and per reference.

    ``value`` is the parameter and ``law`` the tuned law (None if nothing passed); ``value_by_start`` the value
    each start condition alone would choose (``"no_resets"``: its threshold; ``"s_sigma"``: its minimizer).
    ``trials[start] = (values, figure)`` lists every simulated parameter with the start's worst figure over seeds,
    phases and references on the search window: resets per period (``"no_resets"``) or S_sigma in dB
    (``"s_sigma"``, true error). At the tuned law, over the verification window and worst over seeds and phases,
    ``s_db``, ``s_q_db`` (S_sigma in dB of ``r - y`` and ``r - y_q``) and ``resets_per_period`` are arrays of shape
    ``(len(starts), len(references))``; ``s_db_linear`` and ``s_db_zero_crossing`` give per reference the linear
    (NoReset) and zero-crossing loops over the switched starts' verification window, and
    ``resets_per_period_zero_crossing`` the zero-crossing loop's resets per period there.
    """

    value: float
    law: Law | None
    family: str
    parameter: str
    objective: str
    verified: bool
    value_by_start: dict[str, float]
    bounds: tuple[float, float]
    references: tuple[Signal, ...]
    amplitudes: tuple[float, ...]
    starts: tuple[str, ...]
    seeds: tuple[int, ...]
    phases: tuple[float, ...]
    trials: dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]]
    s_db: NDArray[np.float64]
    s_q_db: NDArray[np.float64]
    resets_per_period: NDArray[np.float64]
    s_db_linear: NDArray[np.float64]
    s_db_zero_crossing: NDArray[np.float64]
    resets_per_period_zero_crossing: NDArray[np.float64]
    budget: float
    periods: float
    verify_periods: float
    escalated: bool = False

    @property
    def worst_db(self) -> float:
        """The worst S_sigma (dB, true error) at the tuned law over starts and references."""
        return float(np.max(self.s_db)) if self.s_db.size else math.nan

    @property
    def at_bound(self) -> bool:
        """The tuned value is an end of ``bounds``: the optimum may lie outside them."""
        return self.value in self.bounds

    def __float__(self) -> float:
        return self.value

    def __str__(self) -> str:
        what = "smallest value without steady-state resets" if self.objective == "no_resets" else "min worst S_sigma"
        n_ref = len(self.references)
        lines = [
            f"Tuned {self.family} law ({what}): {self.parameter} = {self.value:.5g} "
            f"({'verified' if self.verified else 'NOT verified'} over {self.verify_periods:g} periods; bounds "
            f"{self.bounds[0]:.4g} to {self.bounds[1]:.4g}{', at a bound' if self.at_bound else ''})",
            f"  {'start':<22} {'value':>11}  " + "  ".join(f"{f'reference {j + 1}':>18}" for j in range(n_ref)),
        ]
        for i, s in enumerate(self.starts):
            db, rpp = self.s_db[i], self.resets_per_period[i]
            cells = "  ".join(f"{db[j]:>7.1f} dB {rpp[j]:>5.3g} r/p" for j in range(n_ref))
            lines.append(f"  {s:<22} {self.value_by_start[s]:>11.5g}  {cells}")
        lines.append(
            "  linear: " + ", ".join(f"{v:.1f} dB" for v in self.s_db_linear)
            + "; zero crossing: " + ", ".join(f"{v:.1f} dB" for v in self.s_db_zero_crossing)
        )  # fmt: skip
        return "\n".join(lines)

    def plot(self) -> Figure:
        """The search's figure (resets per period or S_sigma in dB) against the parameter for each start, the
        tuned value marked."""
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots()
        for s in self.starts:
            p, f = self.trials[s]
            ax.plot(p, np.where(np.isfinite(f), f, np.nan), ".", label=s)
        if math.isfinite(self.value):
            ax.axvline(self.value, color="k", label="tuned")
        ax.set_xlabel(self.parameter)
        ax.set_ylabel("resets per period" if self.objective == "no_resets" else "worst S_sigma (dB)")
        ax.legend()
        return fig


def _references(references: Any) -> list[Signal]:
    """One reference or a sequence of them (a list of numbers is one sampled reference)."""
    signals = Sine | MultiSine | Sampled
    if isinstance(references, Sequence) and references and all(isinstance(r, signals) for r in references):
        return list(references)
    return [_reference(references)]


def _grid(lo: float, hi: float, n: int, scale: str) -> NDArray[np.float64]:
    return np.geomspace(lo, hi, n) if scale == "log" else np.linspace(lo, hi, n)


def _minimize(setup: _Setup, family: Callable[[float], Law], lo: float, hi: float, scale: str) -> tuple[_Trials, float]:
    """The worst S_sigma (over seeds, phases, references) per start on a grid over ``[lo, hi]``, widened upwards
    (at most 4 doublings of ``hi``) while the minimum is at its top, then refined around the minimum of the worst
    over starts until its neighbours are within ``rtol``: one core call per round. Returns the trials and the top
    of the searched range."""
    trials = _Trials(setup.starts)

    def test(values: Sequence[float]) -> None:
        points = [(s, float(p)) for p in values for s in setup.starts]
        for (s, p), r in zip(points, setup.simulate(points, setup.periods, family), strict=True):
            trials.add(s, p, float(np.max(r["s"])))

    test(_grid(lo, hi, setup.n_grid, scale))
    for _ in range(4):
        p, worst = _worst(trials, setup.starts)
        if int(np.argmin(worst)) != p.size - 1:
            break
        top, hi = hi, 2 * hi
        test(_grid(top, hi, setup.n_grid // 2 + 1, scale)[1:])
    for _ in range(setup.max_iter):
        p, worst = _worst(trials, setup.starts)
        i = int(np.argmin(worst))
        a, b = p[max(i - 1, 0)], p[min(i + 1, p.size - 1)]
        if b - a <= setup.rtol * max(abs(p[i]), 1e-300):
            break
        new = _grid(a, b, setup.n_refine + 2, scale if a > 0 else "linear")[1:-1]
        new = new[~_covered(p, new, 0.5 * setup.rtol * abs(p[i]))]
        if new.size == 0:
            break
        test(new)
    return trials, hi


def _worst(trials: _Trials, starts: Sequence[str]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Tested values and the worst figure over ``starts`` at each (every start tests every value)."""
    p = trials.arrays(starts[0])[0]
    return p, np.max([trials.arrays(s)[1] for s in starts], axis=0)


def tune_law(
    loop: Loop,
    references: Signal | Sequence[Signal] | ArrayLike,
    family: str | Callable[[float], Law] | Family,
    bounds: tuple[float, float] | None = None,
    *,
    objective: str = "s_sigma",
    starts: Sequence[str] = STARTS,
    seeds: Sequence[int] | None = None,
    resets_per_period: float = 0.0,
    phases: Sequence[float] = (0.0,),
    periods: float = 50,
    verify_periods: float | None = None,
    settle: float | None = None,
    switch_time: float | None = None,
    period: float | Sequence[float | None] | None = None,
    n_grid: int = 25,
    n_refine: int = 8,
    rtol: float = 0.005,
    guard: float = 0.2,
    noise_sigmas: float = 3.0,
    max_iter: int = 60,
    n_verify: int = 3,
) -> TuneLawResult:
    """The parameter ``p`` of a one-parameter reset-law family ``p -> law`` tuned by simulation, over start
    conditions, noise seeds, reference phases and every reference at once.

    ``objective="s_sigma"`` minimizes the worst ``S_sigma = max |e| / |R|`` (eq. (Ssigma), true error ``r - y``)
    over every start, seed, phase and reference on the search window: a grid of ``n_grid`` values over ``bounds``,
    then ``n_refine`` values between the neighbours of the current minimum, until they are within ``rtol``
    (relative) of it (a grid search: a narrower minimum between grid points can be missed); the ``n_verify`` best
    values, and ``n_verify`` values spread evenly over those within :data:`NEAR_DB` of the minimum (a plateau, such
    as every band wide enough to stay reset-free), are then simulated on the verification window and the best there
    (the smallest parameter among equals) is the result: a short window can flatter a value that resets rarely.
    ``"no_resets"`` finds the smallest ``p`` with at most ``resets_per_period`` steady-state resets for every
    variant (the largest, for a family whose resets fall as ``p`` falls, such as ``"lowpass"``), by
    :func:`tune_delta`'s threshold search, refinement, guard meshes and verification; with ``family="band"`` it is
    :func:`tune_delta` itself (the same value, per-start thresholds and trials). The start conditions, windows and
    timing (per reference, from its period) are :func:`tune_delta`'s; the loop's own reset law is replaced, its
    quantizer, noise and disturbance kept. Each round of either search is one batched call into the core over
    every candidate x start x variant.

    Parameters
    ----------
    loop
        The loop (plant, controller, quantizer, noise, disturbance).
    references
        A :class:`Sine`, :class:`MultiSine` or samples, or a sequence of :class:`Sine`/:class:`MultiSine`/
        :class:`Sampled` references, all met by one parameter; ``|R|`` of each is a sine's amplitude, else its peak.
    family
        A name of :data:`resetband.families.FAMILIES` (``"band"``, ``"hysteresis"``, ``"tau"``, ``"lowpass"``,
        ``"adaptive"``: see :mod:`resetband.families`), a callable ``p -> law`` (e.g.
        ``lambda tau: rb.TimeRegularized(rb.ZeroCrossing(), tau)``) or a :class:`~resetband.families.Family`.
    bounds
        ``(lo, hi)`` of the initial grid, ``0 <= lo < hi`` in the parameter's unit (None: the family's default
        bracket; a callable has none; at most :data:`MAX_BOUNDS_FACTOR` times the default top). Both objectives
        widen it upwards (at most 4 doublings): ``"no_resets"`` while its top resets, ``"s_sigma"`` while the
        minimum is at its top; ``.bounds`` is the range searched.
    objective
        ``"s_sigma"`` or ``"no_resets"`` (:data:`OBJECTIVES`).
    starts, seeds, resets_per_period, phases, periods, verify_periods
        As in :func:`tune_delta` (``resets_per_period`` for ``"no_resets"`` only).
    settle, switch_time, n_grid, n_refine, rtol, guard, max_iter
        As in :func:`tune_delta` (``guard`` for ``"no_resets"`` only).
    period
        The references' period (s), one value or one per reference; required for samples.
    noise_sigmas
        The Lemma 2 value of the band families' default bracket adds ``noise_sigmas * noise_std``.
    n_verify
        ``"s_sigma"``: how many of the search's best values (and of its plateau) are judged again on the
        verification window (>= 1).

    Returns
    -------
    TuneLawResult
        ``.value``, ``.law``, the figures per start and per reference, ``.plot()``. Warns :class:`TuningWarning`
        (``value = nan``, ``law = None``) when ``"no_resets"`` ends without a verified value on the default
        bracket (raises :class:`~resetband.errors.InvalidParameterError` naming ``bounds`` on given ones), and
        :class:`~resetband.bands.NoResetWarning` when the controller has nothing to reset. Raises
        :class:`~resetband.errors.UnstableLoopError` when the sampled base linear loop is unstable.

    Examples
    --------
    >>> import resetband as rb
    >>> ex = rb.examples.mass()
    >>> res = rb.tune_law(ex.loop(), rb.Sine(5e-3, 50.0), "tau", (0.0, 0.02), starts=("cold",), periods=5, n_grid=5)
    >>> res.law
    TimeRegularized(law=ZeroCrossing(), tau=...)
    """
    from .families import family as _family

    if not isinstance(loop, Loop):
        raise invalid("loop", loop, "must be a resetband.Loop")
    if objective not in OBJECTIVES:
        raise invalid("objective", objective, f"must be one of {OBJECTIVES}")
    refs = _references(references)
    n_verify = _int("n_verify", n_verify, 1, TUNE_LIMITS["n_grid"])
    setup = _prepare(loop, refs, seeds=seeds, starts=starts, resets_per_period=resets_per_period, phases=phases,
                     periods=periods, verify_periods=verify_periods, settle=settle, switch_time=switch_time,
                     period=period, n_grid=n_grid, n_refine=n_refine, rtol=rtol, guard=guard,
                     max_iter=max_iter)  # fmt: skip
    check_loop(loop.plant, loop.controller, loop.fs, loop.delay, "tune_law")
    base = setup.baseline()
    omegas = [c.omega for r in refs if not isinstance(r, Sampled) for c in r.components]
    q = loop.quantizer.q if loop.quantizer is not None else 0.0
    bracket = setup.band_bracket(base, setup.lemma2(noise_sigmas))
    fam = _family(family, band_bracket=bracket, periods=[t.period for t in setup.timings],
                  omegas=omegas or [2 * math.pi / t.period for t in setup.timings], fs=loop.fs, q=q)  # fmt: skip
    if bounds is None:
        if fam.default_bounds is None:
            raise invalid("bounds", bounds, f"the {fam.name} family has no default bracket: give (lo, hi)")
        lo, hi = fam.default_bounds
    else:
        lo, hi = _bounds(bounds, fam.parameter)
        top = None if fam.default_bounds is None else MAX_BOUNDS_FACTOR * fam.default_bounds[1]
        if top is not None and hi > top:
            raise invalid(
                "bounds",
                bounds,
                f"hi must be at most {top:.4g} ({MAX_BOUNDS_FACTOR:g} x the {fam.name} family's default top "
                f"{fam.default_bounds[1]:.4g})",  # type: ignore[index]
            )
    if fam.scale == "log" and lo <= 0:
        raise invalid("bounds", (lo, hi), f"the {fam.name} family searches a log grid: lo must be > 0")
    st = setup.starts
    escalated = False
    if objective == "no_resets":
        if not fam.increasing and lo <= 0:
            raise invalid("bounds", (lo, hi), f"the {fam.name} family's resets fall with p: lo must be > 0")
        # a family whose resets fall as p falls is searched in u = 1 / p (its resets fall as u grows)
        to_p: Callable[[float], float] = (lambda u: u) if fam.increasing else (lambda u: 1.0 / u)
        search, verified, escalated = setup.threshold_search(
            (lambda u: fam(to_p(u))), *((lo, hi) if fam.increasing else (1.0 / hi, 1.0 / lo))
        )
        thr = {s: search.trials.threshold(s, setup.budget)[0] for s in st}
        rec = max(thr.values())
        if not verified:
            if bounds is not None:
                raise invalid(
                    "bounds",
                    bounds,
                    f"no {fam.name} law in them passed verification with at most {setup.budget:g} resets per period: "
                    "widen bounds or raise max_iter",
                )
            warnings.warn(
                f"tune_law found no verified {fam.name} law with at most {setup.budget:g} resets per period in "
                f"{lo:.4g} to {hi:.4g}: widen bounds, raise max_iter or the resets_per_period budget",
                TuningWarning,
                stacklevel=2,
            )
        u = rec if math.isfinite(rec) else math.nan
        if math.isfinite(u):
            search.evaluate([(s, u) for s in st])
        at = {s: search.verify_log[(s, u)] for s in st} if math.isfinite(u) else {}
        by_start = {s: to_p(t) if math.isfinite(t) else math.nan for s, t in thr.items()}
        trials = {}
        for s in st:
            d, r = search.trials.arrays(s)
            pv = np.array([to_p(x) for x in d])
            order = np.argsort(pv, kind="stable")
            trials[s] = (pv[order], r[order])
        value = to_p(u) if math.isfinite(u) else math.nan
        tested = np.concatenate([t[0] for t in trials.values()])
        lo, hi = min(lo, float(tested.min())), max(hi, float(tested.max()))
    else:
        tr, hi = _minimize(setup, fam, lo, hi, fam.scale)
        p, worst = _worst(tr, st)
        by_start = {s: float(p[int(np.argmin(tr.arrays(s)[1]))]) for s in st}
        # the best candidates of the search window, judged again on the verification window
        near = np.flatnonzero(worst <= np.min(worst) * 10 ** (NEAR_DB / 20))
        spread = near[np.round(np.linspace(0, near.size - 1, min(n_verify, near.size))).astype(int)]
        pick = np.concatenate([np.argsort(worst, kind="stable")[:n_verify], spread])
        cands = [float(x) for x in p[np.unique(pick)]]
        runs = setup.simulate([(s, c) for c in cands for s in st], setup.vperiods, fam)
        checked = [max(float(np.max(r["s"])) for r in runs[k * len(st) : (k + 1) * len(st)]) for k in range(len(cands))]
        best = int(np.argmin(checked))
        value = cands[best]
        at = dict(zip(st, runs[best * len(st) : (best + 1) * len(st)], strict=True))
        verified = all(np.all(np.isfinite(r["s"])) for r in at.values())
        trials = {s: (tr.arrays(s)[0], _db_array(tr.arrays(s)[1])) for s in st}
    n_ref = len(refs)
    empty = np.full((len(st), n_ref), np.nan)

    def table(key: str) -> NDArray[np.float64]:
        return np.array([at[s][key] for s in st]) if at else empty

    return TuneLawResult(
        value=value,
        law=fam(value) if math.isfinite(value) else None,
        family=fam.name,
        parameter=fam.parameter,
        objective=objective,
        verified=verified,
        value_by_start=by_start,
        bounds=(lo, hi),
        references=tuple(refs),
        amplitudes=setup.amplitudes,
        starts=st,
        seeds=setup.seeds,
        phases=setup.phases,
        trials=trials,
        s_db=_db_array(table("s")),
        s_q_db=_db_array(table("s_q")),
        resets_per_period=table("rpp_ref"),
        s_db_linear=base.s_db_linear,
        s_db_zero_crossing=base.s_db_zero_crossing,
        resets_per_period_zero_crossing=base.resets_per_period_zero_crossing,
        budget=setup.budget,
        periods=setup.vperiods if escalated else setup.periods,
        verify_periods=setup.vperiods,
        escalated=escalated,
    )


def _db_array(s: NDArray[np.float64]) -> NDArray[np.float64]:
    """``20 log10`` elementwise (inf stays inf, NaN stays NaN)."""
    with np.errstate(divide="ignore"):
        return 20 * np.log10(np.asarray(s, dtype=float))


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
