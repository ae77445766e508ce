"""Any one-parameter reset law tuned by simulation: :func:`tune_law` (the smallest worst S_sigma, or as
:func:`~resetband.search_band.tune_delta` does for the band, the smallest reset-free value)."""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import invalid
from .bands import check_loop
from .families import Family
from .loop import Loop
from .reset import Law
from .search_setup import (
    EARLY_STOP_NOTE,
    MAX_BOUNDS_FACTOR,
    STARTS,
    TUNE_LIMITS,
    TuningWarning,
    _bounds,
    _covered,
    _db_array,
    _int,
    _prepare,
    _reference,
    _Setup,
    _Trials,
    diverged_values,
    members,
    warn_diverged_values,
)
from .signals import MultiSine, Sampled, Signal, Sine

if TYPE_CHECKING:
    from matplotlib.figure import Figure


__all__ = ["NEAR_DB", "OBJECTIVES", "TuneLawResult", "tune_law"]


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
    ``resets_per_period_zero_crossing`` the zero-crossing loop's resets per period there. ``early_stop``: the
    search runs ended early (``tune_law(..., early_stop=True)``), so a failing value's figure in ``trials`` covers
    its run up to its stop.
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
    early_stop: bool = False

    @property
    def worst_db(self) -> float:
        """The worst S_sigma (dB, true error) at the tuned law over starts and references."""
        return float(np.max(self.s_db)) if self.s_db.size else math.nan

    @property
    def at_bound(self) -> bool:
        """The tuned value is an end of ``bounds``: the optimum may lie outside them."""
        return self.value in self.bounds

    @property
    def diverged(self) -> dict[str, NDArray[np.float64]]:
        """Per start, the parameter values some of whose runs diverged on the search window (never chosen; a
        :class:`~resetband.errors.DivergenceWarning` named them)."""
        return diverged_values(self.trials)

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
        if self.early_stop:
            lines.append(f"  {EARLY_STOP_NOTE}")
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
    early_stop: bool = False,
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
        The loop (plant, controller, quantizer, noise, disturbance), or a :class:`~resetband.robust.LoopSet`
        (``loop.with_(plant=PlantSet)``): every member is simulated like another seed and the worst counts.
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
    early_stop
        ``"no_resets"`` only: as in :func:`tune_delta` (runs end at their first reset beyond the budget or at a
        settled window peak).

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

    loop, loops = members(loop)
    if objective not in OBJECTIVES:
        raise invalid("objective", objective, f"must be one of {OBJECTIVES}")
    refs = _references(references)
    n_verify = _int("n_verify", n_verify, 1, TUNE_LIMITS["n_grid"])
    setup = _prepare(loop, refs, loops=loops, seeds=seeds, starts=starts, resets_per_period=resets_per_period,
                     phases=phases, periods=periods, verify_periods=verify_periods, settle=settle,
                     switch_time=switch_time, period=period, n_grid=n_grid, n_refine=n_refine, rtol=rtol, guard=guard,
                     max_iter=max_iter, early_stop=early_stop)  # fmt: skip
    for lp in loops:
        check_loop(lp.plant, lp.controller, lp.fs, lp.delay, "tune_law")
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
        trials = {s: (tr.arrays(s)[0], _db_array(tr.arrays(s)[1])) for s in st}
        if math.isfinite(checked[best]):
            value = cands[best]
            at = dict(zip(st, runs[best * len(st) : (best + 1) * len(st)], strict=True))
        else:  # every candidate diverged on the verification window: none is chosen
            value, at = math.nan, {}
            warnings.warn(
                f"tune_law: every {fam.name} candidate diverged on the verification window "
                f"({', '.join(f'{c:.4g}' for c in cands)}): no value is chosen",
                TuningWarning,
                stacklevel=2,
            )
        verified = bool(at) and all(np.all(np.isfinite(r["s"])) for r in at.values())
    warn_diverged_values(diverged_values(trials), "tune_law")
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
        early_stop=setup.early_stop,
    )
