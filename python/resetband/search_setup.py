"""The machinery shared by the simulation-based searches of :mod:`resetband.search`: start conditions and their
timing, the validated setup of a search, its batched simulation (one core call per round over every candidate x
start x seed x reference variant) and the threshold search with its refinement, guard meshes and verification."""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import finite, in_range, invalid, positive
from .bands import DeltaRule, _loop_rule
from .errors import DivergenceWarning, ResetbandWarning
from .loop import MAX_STEPS, Loop
from .reset import Law, NoReset, ResetBand, Schedule, ZeroCrossing
from .signals import MultiSine, Sampled, Signal, Sine, as_signal, peak
from .sweep import run_scenarios
from .units import db as _db

__all__ = ["MAX_BOUNDS_FACTOR", "STARTS", "TUNE_LIMITS", "TuningWarning"]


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




# --- the batched simulation and the threshold search ------------------------------------------------------------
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


#: The steady-state test of :func:`tune_delta`'s ``early_stop`` (rb-core's ``early_stop``): a search run ends once
#: this many consecutive periods of its window had the same resets and the window's peak ``|r - y|`` grew over them
#: by at most this tolerance (relative).
STEADY_PERIODS, STEADY_RTOL = 10, 0.01
#: What a tuning result's text says when its search runs stopped early.
EARLY_STOP_NOTE = (
    f"search runs stopped early (early_stop: at a reset beyond the budget, or after {STEADY_PERIODS} settled "
    "periods): a failing value's figure covers its run up to its stop"
)


def reset_allowance(budget: float, periods: float) -> int:
    """The most window resets with ``resets / periods <= budget`` (the searches' pass test, in floating point)."""
    n = math.floor(budget * periods)
    while (n + 1) / periods <= budget:
        n += 1
    while n > 0 and n / periods > budget:
        n -= 1
    return n


def _simulate(
    loops: Sequence[Loop],
    variants: Sequence[_Variant],
    points: Sequence[tuple[str, float]],
    seeds: tuple[int, ...],
    periods: float,
    family: Callable[[float], Law],
    amplitudes: Sequence[float],
    stop: tuple[float, bool] | None = None,
) -> list[dict[str, Any]]:
    """One core call for every (start, p) x seed x plant (``loops``: one per member of a plant set) x reference
    variant, the law ``family(p)``; per point the worst variant (``rpp``, ``max_abs_e``, ``max_abs_e_q``) and, per
    reference, the worst S_sigma of the true and the measured error (``s``, ``s_q``) and resets per period
    (``rpp_ref``); inf where a run diverged.

    ``stop = (budget, steady)``: each run ends at its first window reset beyond ``budget`` resets per period (a
    run that fails is not continued) and, with ``steady``, once its window's peak has settled
    (:data:`STEADY_PERIODS`); its resets then count as their rate over the periods it ran
    (``resets * periods / periods run``) and ``stopped`` is set where a run ended early."""
    specs = []
    stops: list[Any] = []
    for start, p in points:
        law = family(p)
        for seed in seeds:
            for loop in loops:
                switched: dict[float, Loop] = {}
                for v in variants:
                    sw = v.timing.switch_time
                    if sw not in switched:
                        switched[sw] = loop.with_(reset=_switched(start, law, sw), seed=seed)
                    window = v.timing.duration(start, periods), v.timing.window_start(start)
                    specs.append((switched[sw], v.signal, *window))
                    if stop is not None:
                        spp = loop.fs * v.timing.period  # samples per period
                        steady = (spp, STEADY_PERIODS, STEADY_RTOL) if stop[1] and spp >= 2 else None
                        stops.append((reset_allowance(stop[0], periods), steady))
    if not specs:
        return []
    m = run_scenarios(specs, stops if stop is not None else None)
    stopped = ~np.isnan(m["stopped_after"])
    if np.any(stopped):
        resets = m["resets_window"].copy()
        for i in np.flatnonzero(stopped):
            lp, _, duration, start = specs[i]
            run = m["stopped_after"][i] - lp._window_step(start, lp._steps(duration))
            resets[i] *= periods / (run / (lp.fs * variants[i % len(variants)].timing.period))
        m = {**m, "resets_window": resets}
    n = len(seeds) * len(loops) * len(variants)
    owner = np.tile([v.index for v in variants], len(seeds) * len(loops))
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
                "stopped": bool(np.any(stopped[sl])),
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

    def simulate(
        self, points: Sequence[tuple[str, float]], periods: float, steady: bool | None = None
    ) -> list[dict[str, Any]]:
        """The points' runs; with the setup's ``early_stop`` and ``steady`` not None, stopped early (``steady``:
        also once the window's peak has settled)."""
        stop = (self.budget, steady) if self.setup.early_stop and steady is not None else None
        return self.setup.simulate(points, periods, self.family, stop)

    def evaluate(self, points: Sequence[tuple[str, float]]) -> None:
        """Simulates the points missing from the verification log over the verification window."""
        missing = [p for p in dict.fromkeys(points) if p not in self.verify_log]
        for p, r in zip(missing, self.simulate(missing, self.setup.vperiods), strict=True):
            self.verify_log[p] = r

    def test(self, points: list[tuple[str, float]], periods: float) -> None:
        for (s, d), r in zip(points, self.simulate(points, periods, steady=True), strict=True):
            self.trials.add(s, d, r["rpp"])

    def verify(self, points: list[tuple[str, float]], periods: float) -> bool:
        """Simulates the points over the verification window (with ``early_stop``, a failing run ends at its first
        reset beyond the budget, and only runs to the end are logged); failures join the trials. True if all
        pass."""
        points = [p for p in dict.fromkeys(points) if p not in self.verify_log]
        ok = True
        for p, r in zip(points, self.simulate(points, periods, steady=False), strict=True):
            if not r["stopped"]:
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
    loops: tuple[Loop, ...]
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
    #: Stop the search's runs early (:func:`_simulate`'s ``stop``).
    early_stop: bool = False
    #: Every simulated (family id, window, start, value) of this setup and its figures.
    done: dict[tuple[Any, ...], dict[str, Any]] = field(default_factory=dict)
    families: dict[int, Callable[[float], Law]] = field(default_factory=dict)

    def simulate(
        self,
        points: Sequence[tuple[str, float]],
        periods: float,
        family: Callable[[float], Law],
        stop: tuple[float, bool] | None = None,
    ) -> list[dict[str, Any]]:
        """:func:`_simulate` of the points on this setup; a (start, value) already simulated over the same window
        with the same family and stop (the escalated search repeats the first one's windows, its verification
        repeats its own tests) is taken from the setup's record, not run again: the same numbers, fewer runs."""
        done = self.done
        keys = [(id(family), periods, stop, s, p) for s, p in points]
        new = list(dict.fromkeys(pt for pt, k in zip(points, keys, strict=True) if k not in done))
        runs = _simulate(self.loops, self.variants, new, self.seeds, periods, family, self.amplitudes, stop)
        for (s, p), r in zip(new, runs, strict=True):
            done[(id(family), periods, stop, s, p)] = r
        self.families[id(family)] = family  # keeps the families whose ids key the record alive
        return [done[k] for k in keys]

    def lemma2(self, noise_sigmas: float) -> list[DeltaRule]:
        """The closed-form Lemma 2 band of each reference for this loop (over a plant set: the largest)."""
        pairs = zip(self.references, self.timings, strict=True)
        return [max((_loop_rule(lp, r, t.period, noise_sigmas) for lp in self.loops), key=float) for r, t in pairs]

    def baseline(self) -> _Baseline:
        """Step 1: the linear and zero-crossing loops, over the verification window of the switched starts."""
        specs = [
            (
                lp.with_(reset=law, seed=seed),
                v.signal,
                v.timing.duration("after_linear", self.vperiods),
                v.timing.window_start("after_linear"),
            )
            for law in (NoReset(), ZeroCrossing())
            for seed in self.seeds
            for lp in self.loops
            for v in self.variants
        ]
        m = run_scenarios(specs)
        n_var = len(self.seeds) * len(self.loops) * len(self.variants)
        owner = np.tile([v.index for v in self.variants], len(self.seeds) * len(self.loops))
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


def members(loop: Any) -> tuple[Loop, tuple[Loop, ...]]:
    """``(base loop, loops searched)``: a :class:`~resetband.Loop` alone, or the nominal loop and every member's
    loop of a :class:`~resetband.robust.LoopSet` (``loop.with_(plant=PlantSet)``: plants are a variant like seeds
    and phases, the worst over them counts)."""
    from .robust import LoopSet

    if isinstance(loop, LoopSet):
        return loop.base, loop.loops
    if not isinstance(loop, Loop):
        raise invalid("loop", loop, "must be a resetband.Loop or a LoopSet (loop.with_(plant=PlantSet))")
    return loop, (loop,)


def _prepare(
    loop: Loop,
    references: Sequence[Signal],
    *,
    loops: tuple[Loop, ...] | None = None,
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
    early_stop: bool = False,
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
    loops = (loop,) if loops is None else loops
    for t in timings:
        for lp in loops:
            _tune_checks(lp, t, periods, vperiods, rtol, guard)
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
        loops=loops,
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
        early_stop=_flag("early_stop", early_stop),
    )


def _flag(name: str, value: Any) -> bool:
    if not isinstance(value, bool | np.bool_):
        raise invalid(name, value, "must be True or False")
    return bool(value)


def _bounds(bounds: Any, what: str) -> tuple[float, float]:
    try:
        lo, hi = (finite("bounds", b) for b in bounds)
    except (TypeError, ValueError) as exc:
        raise invalid("bounds", bounds, f"must be a pair (lo, hi) of {what}") from exc
    if not 0 <= lo < hi:
        raise invalid("bounds", bounds, "must satisfy 0 <= lo < hi")
    return lo, hi


def _db_array(s: NDArray[np.float64]) -> NDArray[np.float64]:
    """``20 log10`` elementwise (inf stays inf, NaN stays NaN)."""
    with np.errstate(divide="ignore"):
        return 20 * np.log10(np.asarray(s, dtype=float))


Trials = dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]]


def diverged_values(trials: Trials) -> dict[str, NDArray[np.float64]]:
    """Per start, the tested values some of whose runs (a seed, phase or reference) diverged: the trials' figure
    is inf there. A search never chooses them."""
    return {s: v[np.isposinf(f)] for s, (v, f) in trials.items()}


def warn_diverged_values(diverged: dict[str, NDArray[np.float64]], what: str) -> None:
    """One :class:`~resetband.errors.DivergenceWarning` naming the values whose runs diverged; nothing if none."""
    bad = {s: v for s, v in diverged.items() if v.size}
    if bad:
        listed = "; ".join(f"{s}: {', '.join(f'{x:.4g}' for x in v[:5])}{' ...' if v.size > 5 else ''}"
                           for s, v in bad.items())  # fmt: skip
        warnings.warn(
            f"{what}: the runs of {len(np.unique(np.concatenate(list(bad.values()))))} tested value(s) diverged "
            f"(never chosen; .diverged lists them): {listed}",
            DivergenceWarning,
            stacklevel=3,
        )
