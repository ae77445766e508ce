"""Many closed-loop runs in one call: the core groups them into SIMD batches and spreads them over every core.

:func:`sweep` runs a grid over named axes (``omega``, ``amplitude``, ``delta`` or ``reset``, ``q``, ``noise_std``,
``seed``, ``plant``, ``controller``) and :func:`sweep_scenarios` a list of scenarios; both return a
:class:`SweepResult` of metrics only (S_sigma, RMS error, reset counts, divergence), so memory does not grow with
the run length. Scenarios are shipped to the core in chunks: locally (with a progress bar on long sweeps) or to
any :class:`concurrent.futures.Executor` (a Dask ``distributed.Client`` works too). Every scenario's result
depends on its own parameters and seed only, never on the chunking, the executor or the thread count.
"""

from __future__ import annotations

import functools
import gc
import itertools
import math
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any, ParamSpec, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import finite, invalid, positive
from .loop import (
    Loop,
    _delay,
    _u_limit,
    check_reference,
    check_s_sigma_window,
    divergence_bounds,
    steady_state_window,
)
from .plantset import PlantSet
from .quantizer import Quantizer
from .reset import Law, ResetBand, Schedule, as_schedule
from .robust import LoopSet
from .scenario_index import distinct, grid_index, zip_scenarios
from .signals import Sampled, Signal, Sine, as_signal, peak, wire
from .sweep_list import columnar_plan
from .sweep_result import FIELDS, REDUCTIONS, SweepResult
from .sweep_run import _execute, _fields, run_scenarios, warn_diverged
from .units import check_units, widest_band

__all__ = ["AXES", "FIELDS", "REDUCTIONS", "SweepResult", "run_scenarios", "sweep", "sweep_scenarios", "warn_diverged"]

#: Grid axes of :func:`sweep`, in the order they appear as dimensions (``delta`` and ``reset`` share a place).
AXES = (
    "omega",
    "amplitude",
    "delta",
    "reset",
    "q",
    "noise_std",
    "seed",
    "delay",
    "u_limit",
    "anti_windup",
    "plant",
    "controller",
)
#: A scenario's window keys; an explicit None is the call's value, as when the key is absent (like the list path).
_WINDOW = ("duration", "periods", "settle")
#: Keys a scenario of :func:`sweep_scenarios` may set (besides the axes).
SCENARIO_KEYS = (*AXES, "loop", "reference", *_WINDOW)
_OBJECT_AXES = ("reset", "u_limit", "anti_windup", "plant", "controller")
#: An axis not given: the loop keeps its own value (for ``anti_windup``, where None is a value).
_KEEP: Any = object()
P = ParamSpec("P")
R = TypeVar("R")


# --- axes and scenarios: parsing into the core's wire format ---------------------------------------------------
def _object_array(values: Sequence[Any]) -> NDArray[Any]:
    out = np.empty(len(values), dtype=object)
    out[:] = list(values)
    return out


def _axis(name: str, value: Any) -> tuple[bool, list[Any], NDArray[Any]]:
    """``(is_dimension, values, coordinate)`` of one axis argument (a scalar or a 1-D sequence; for ``plant``,
    ``controller`` and ``reset`` also a mapping of labels to values)."""
    if name == "u_limit":  # a list is an axis of magnitudes, (lo, hi) pairs or None; a lone pair is one value
        if isinstance(value, list):
            for v in value:
                _u_limit(v)
            return True, value, _object_array(value)
        _u_limit(value)
        return False, [value], _object_array([value]).reshape(())
    if name == "plant" and isinstance(value, PlantSet):  # a plant set: its members, labelled
        return True, list(value.members), np.asarray(value.labels)
    if name in _OBJECT_AXES:
        if isinstance(value, Mapping):
            labels, values = list(value.keys()), list(value.values())
            if all(isinstance(x, str) for x in labels) or all(isinstance(x, int) for x in labels):
                return True, values, np.asarray(labels)
            return True, values, _object_array(labels)
        if isinstance(value, list | tuple):
            return True, list(value), _object_array(value)
        return False, [value], _object_array([value]).reshape(())
    if isinstance(value, Mapping | str) or np.ndim(value) > 1:
        raise invalid(name, value, "must be a scalar or a 1-D sequence of values")
    fast = _numeric_axis(name, value)
    if fast is not None:
        return True, fast.tolist(), fast
    if np.ndim(value) == 0:
        values, is_dim = [value.item() if isinstance(value, np.ndarray | np.generic) else value], False
    else:
        values, is_dim = [v.item() if isinstance(v, np.generic) else v for v in value], True
    if name == "seed":
        for v in values:
            if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v < 2**64:
                raise invalid("seed", v, "seeds must be integers in [0, 2**64)")
        coord: NDArray[Any] = np.array(values, dtype=np.uint64)
    elif name == "delay":
        coord = np.array([_delay(v) for v in values], dtype=np.int64)
    elif name == "q":
        coord = np.array([math.nan if v is None else finite("q", v) for v in values], dtype=np.float64)
    else:
        coord = np.array([finite(name, v) for v in values], dtype=np.float64)
    return is_dim, values, coord if is_dim else coord.reshape(())


def _numeric_axis(name: str, value: Any) -> NDArray[Any] | None:
    """The coordinate of a 1-D numeric axis checked as a whole (finite; seeds integers in [0, 2**64)), or None
    where the value-by-value path must decide (and name the bad value)."""
    if name not in ("omega", "amplitude", "delta", "noise_std", "seed") or np.ndim(value) != 1:
        return None
    arr = np.asarray(value)
    if name == "seed":
        if arr.dtype.kind == "u" or (arr.dtype.kind == "i" and (arr.size == 0 or arr.min() >= 0)):
            return arr.astype(np.uint64)
        return None
    if arr.dtype.kind not in "fiu":
        return None
    coord = arr.astype(np.float64)
    return coord if np.all(np.isfinite(coord)) else None


def _law_of(name: str, value: Any) -> Schedule:
    return as_schedule(ResetBand(value) if name == "delta" else value)


def _band_wires(lp: Loop, deltas: list[Any]) -> list[Any]:
    """The core's schedules of ``ResetBand(d)`` for each band ``d`` (m) of a ``delta`` axis: checked at once and
    wired from one template (a band law's wire differs only in its half-width), not one law object each."""
    d = np.asarray(deltas, dtype=np.float64)
    bad = np.flatnonzero(~(d >= 0))
    if bad.size:
        ResetBand(deltas[int(bad[0])])  # raises the law's own message
    (segment,) = _law_of("delta", float(d[0])).wire(lp)
    head, tail = ([itertools.repeat(x, d.size) for x in part] for part in (segment[:2], segment[3:]))
    segments = zip(*head, d.reshape(-1, 1).tolist(), *tail, strict=True)
    return list(map(list, zip(segments, strict=True)))  # [[(*head, [x], *tail)] for x in d], built in C


class _Plan:
    """Scenarios in the core's wire format plus what turning their metrics into results needs."""

    def __init__(self) -> None:
        self.loops: list[Any] = []
        self.signals: list[Any] = []
        self.scenarios: list[tuple[Any, ...]] = []
        self._loops: dict[tuple[int, int, int, int], tuple[int, Loop]] = {}
        self._signals: dict[Any, int] = {}
        self._disturbance: dict[int, int] = {}
        self._keep: list[Any] = []  # keeps the objects whose ids key the caches alive

    def loop(
        self, base: Loop, plant: Any = None, controller: Any = None, anti_windup: Any = _KEEP, limit: Any = None
    ) -> tuple[int, Loop]:
        """Index and loop of ``base`` with ``plant``, ``controller`` and/or ``anti_windup`` replaced (discretized
        once). ``limit``: an actuator limit of the sweep for a base loop without one (an anti-windup needs a
        limit to be built; the scenarios carry their own)."""
        key = (id(base), id(plant), id(controller), id(anti_windup))
        hit = self._loops.get(key)
        if hit is None:
            changes = {k: v for k, v in (("plant", plant), ("controller", controller)) if v is not None}
            if anti_windup is not _KEEP:
                changes["anti_windup"] = anti_windup
                if anti_windup is not None and base.u_limit is None and limit is not None:
                    changes["u_limit"] = limit
            lp = base.with_(**changes) if changes else base
            hit = (len(self.loops), lp)
            self.loops.append(lp._wire_loop())
            self._loops[key] = hit
            self._keep.append((base, plant, controller, anti_windup))
        return hit

    def disturbance(self, lp: Loop) -> int:
        """Signal index of the loop's input disturbance (the core checks sampled lengths per scenario)."""
        key = id(lp.disturbance)
        if key not in self._disturbance:
            self._disturbance[key] = self._signal(("d", key), wire(lp.disturbance, 0, "disturbance"))
            self._keep.append(lp.disturbance)
        return self._disturbance[key]

    def _signal(self, key: Any, wired: Any) -> int:
        ix = self._signals.get(key)
        if ix is None:
            ix = self._signals[key] = len(self.signals)
            self.signals.append(wired)
        return ix

    def window(
        self,
        lp: Loop,
        ref: Signal,
        duration: float | None,
        periods: float,
        settle: float | None,
        sine_key: tuple[float, float] | None = None,
    ) -> tuple[int, int, int, float, float, float]:
        """``(reference index, n_steps, window_start, bound, A, periods in the window)`` of one reference.

        The default window is :meth:`Loop.s_sigma`'s: the last ``periods`` periods after ``max(1 s, 20 periods)``
        (a sampled reference: its second half); with ``duration`` the run ends there and the window is its last
        ``periods`` periods (or starts at ``settle``).
        """
        check_reference(lp, ref, "reference" if sine_key is None else "amplitude")
        omega = None if isinstance(ref, Sampled) else min(c.omega for c in ref.components)
        if duration is None:
            if omega is None:
                end = ref.values.size / lp.fs  # type: ignore[union-attr]
                start = end / 2 if settle is None else settle
            else:
                check_s_sigma_window(lp.fs, np.array([omega]), periods, settle)
                start, end = steady_state_window(omega, periods, settle)
        else:
            end = duration
            if settle is not None:
                start = settle
            else:
                start = end / 2 if omega is None else max(0.0, end - periods * 2 * math.pi / omega)
        if start >= end:
            raise invalid("settle", settle, f"the metric window must start before the end of the run ({end:g} s)")
        n = lp._steps(end)
        k0 = lp._window_step(start, n)
        if omega is None:
            window_periods = math.nan
        elif duration is None and settle is None:
            window_periods = float(periods)
        else:
            window_periods = (end - start) * omega / (2 * math.pi)
        key = ("sine", *sine_key) if sine_key is not None else ("ref", id(ref), n)
        if key[0] == "ref":
            self._keep.append(ref)
        ref_ix = self._signal(key, wire(ref, n, "reference"))
        return ref_ix, n, k0, divergence_bounds(lp, peak(ref), None)[0], peak(ref), window_periods


def _quantizer_wire(lp: Loop, q: Any) -> tuple[float, str, tuple[float, float] | None] | None:
    """The sensor of ``lp`` with step ``q`` (None: an ideal sensor), keeping the loop's mode and saturation."""
    if q is None:
        return None
    base = lp.quantizer
    quant = Quantizer(q) if base is None else Quantizer(q, base.mode, base.saturation)
    return (quant.q, quant.mode, quant.saturation)


def _loop_quantizer(lp: Loop) -> tuple[float, str, tuple[float, float] | None] | None:
    q = lp.quantizer
    return None if q is None else (q.q, q.mode, q.saturation)


def _structure(quant: tuple[float, str, Any] | None, noise: float) -> int:
    """A code of the kernel variant a scenario needs (sweeps sort by it so that chunks share SIMD batches)."""
    mode = 0 if quant is None else 1 + 2 * ("round", "floor", "ceil", "trunc").index(quant[1]) + (quant[2] is not None)
    return 2 * mode + (noise > 0)


def _options(periods: float, settle: float | None, duration: float | None) -> tuple[float, float | None, float | None]:
    positive("periods", periods)
    if settle is not None and finite("settle", settle) < 0:
        raise invalid("settle", settle, "must be >= 0 s")
    return periods, settle, None if duration is None else positive("duration", duration)


def _check_grid_units(windows: list[Any], quants: list[Any], noises: list[float], laws: list[Any]) -> None:
    """:func:`~resetband.units.check_units` over a grid: every combination exists, so the extremes decide."""
    amps = [w[4] for w in windows if w[4] > 0]
    steps = [w[0] for w in quants if w is not None]
    bands = [b for b in map(widest_band, laws) if math.isfinite(b)]
    if amps:
        check_units(min(amps), max(steps, default=None), max(noises), max(bands, default=None), stacklevel=4)


def _without_gc(build: Callable[P, R]) -> Callable[P, R]:
    """Runs ``build`` with the cyclic garbage collector paused: a sweep allocates a few small containers per
    scenario and none of them cycles, yet each collection would walk all of them (quadratic in the count)."""

    @functools.wraps(build)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        was = gc.isenabled()
        gc.disable()
        try:
            return build(*args, **kwargs)
        finally:
            if was:
                gc.enable()

    return wrapper


def _check_loop(loop: Any) -> Loop:
    if isinstance(loop, LoopSet):
        raise invalid("loop", loop, "a set of loops is swept by resetband.sweep (its plant axis); give one Loop here")
    if not isinstance(loop, Loop):
        raise invalid("loop", loop, "must be a resetband.Loop")
    return loop


@_without_gc
def sweep(
    loop: Loop,
    *,
    omega: ArrayLike | None = None,
    amplitude: ArrayLike | None = None,
    delta: ArrayLike | None = None,
    reset: Law | Schedule | Sequence[Law | Schedule] | Mapping[Any, Law | Schedule] | None = None,
    q: ArrayLike | None = None,
    noise_std: ArrayLike | None = None,
    seed: int | Sequence[int] | None = None,
    delay: int | Sequence[int] | None = None,
    u_limit: Any = None,
    anti_windup: Any = _KEEP,
    plant: Any = None,
    controller: Any = None,
    reference: Signal | ArrayLike | None = None,
    duration: float | None = None,
    periods: float = 2,
    settle: float | None = None,
    scenarios: Sequence[Mapping[str, Any]] | None = None,
    executor: Any = None,
    chunk_size: int | None = None,
    progress: bool | None = None,
) -> SweepResult:
    """Runs ``loop`` over the grid of every combination of the given axes and returns their metrics.

    Each axis is a scalar (held fixed) or a 1-D sequence (a dimension of the result, in the order of
    :data:`AXES`); an axis not given keeps the loop's own value. With ``reference=None`` each scenario tracks
    ``Sine(amplitude, omega)`` and its metrics cover :meth:`Loop.s_sigma`'s window, the last ``periods`` periods
    after ``settle`` (default ``max(1 s, 20 periods)``), so ``sweep(loop, omega=w, amplitude=A)["s"]`` equals
    ``loop.s_sigma(w, A).s``: ``S_sigma(omega) = max |e(t)| / A`` (eq. (Ssigma)).

    Parameters
    ----------
    loop
        The closed loop every scenario starts from, or a :class:`~resetband.robust.LoopSet` (its nominal loop with
        its plants as the ``plant`` axis).
    omega, amplitude
        Sine reference frequency (rad/s) and amplitude (m).
    delta
        Reset band half-widths (m): the law becomes ``ResetBand(delta)`` (eq. (RBdef)).
    reset
        Reset laws or :class:`Schedule` s (a sequence, or a mapping ``{label: law}`` whose labels become the
        coordinate). Give ``delta`` or ``reset``, not both.
    q
        Quantization steps (m): the sensor becomes ``Quantizer(q, mode, saturation)`` with the loop's mode and
        saturation (``"round"`` without one); ``None`` in the sequence is an ideal sensor.
    noise_std, seed
        Measurement noise standard deviation (m) and seed. The noise stream of a scenario is fixed by its seed
        alone: scenarios with the same seed see the same noise (paired comparisons across ``delta``); pass
        ``seed=range(n)`` for ``n`` independent realizations.
    delay, u_limit
        Computation delays (whole samples) and actuator limits (a magnitude ``U``, a pair ``(lo, hi)`` or None for
        no limit; a list is an axis, a lone pair one value): see :class:`~resetband.Loop`.
    anti_windup
        Anti-windup laws (None, ``"clamp"``, :class:`~resetband.Clamp`, :class:`~resetband.BackCalculation`; a
        list or a mapping ``{label: law}`` is an axis): see :mod:`resetband.antiwindup`. Not given: the loop's.
    plant, controller
        Systems, a sequence of them (plant spread) or a mapping ``{label: system}``; a :class:`~resetband.PlantSet`
        (or a :class:`~resetband.robust.LoopSet` as ``loop``) is the ``plant`` axis labelled by the set. Lanes of
        one SIMD batch may carry different plants of one size class.
    reference
        A reference for every scenario instead of the sine (a :class:`Sine`, :class:`MultiSine` or samples);
        ``A`` is then its peak and ``omega``/``amplitude`` must not be given.
    duration
        Run length (s) instead of the S_sigma window; the window is then the last ``periods`` periods of the
        reference (the second half of a sampled one) or starts at ``settle``.
    periods, settle
        The metric window (periods of the reference, s).
    scenarios
        A list of scenarios instead of a grid: see :func:`sweep_scenarios`.
    executor
        Runs the chunks: a :class:`concurrent.futures.Executor` or a Dask ``distributed.Client`` (None: this
        process, every core). The results are identical. Each chunk ships the loops, signals and scenario
        tuples (plain numbers and numpy arrays) to ``resetband.sweep._run_chunk``, so workers need resetband
        installed. Forked workers are safe: in a child forked after its thread pool started, the core runs
        single-threaded.
    chunk_size
        Scenarios per core call (None: about :data:`CHUNK_RUN_STEPS` run-steps per chunk when chunks help, i.e.
        with an executor or a visible progress bar; otherwise one call).
    progress
        A tqdm progress bar: None shows it only on a terminal (and on sweeps long enough), True always,
        False never.

    Returns
    -------
    SweepResult
        ``res["s"]`` has one axis per swept parameter; ``res.to_pandas()`` is the long table.

    Notes
    -----
    Ctrl-C stops a local sweep within a fraction of a second with :class:`KeyboardInterrupt`; with an executor
    the chunks not yet started are cancelled (running ones finish in their workers).
    """
    if isinstance(loop, LoopSet):  # the set is the plant axis of its nominal loop
        if plant is not None:
            raise invalid("plant", plant, "a LoopSet carries its plants: give no plant axis")
        loop, plant = loop.base, loop.plants
    lp = _check_loop(loop)
    given = {
        name: value
        for name, value in (
            ("omega", omega),
            ("amplitude", amplitude),
            ("delta", delta),
            ("reset", reset),
            ("q", q),
            ("noise_std", noise_std),
            ("seed", seed),
            ("delay", delay),
            ("u_limit", u_limit),
            ("anti_windup", anti_windup),
            ("plant", plant),
            ("controller", controller),
        )
        if value is not None and value is not _KEEP
    }
    if anti_windup is None:  # None is a value here: no anti-windup
        given["anti_windup"] = None
    if scenarios is not None:
        if given:
            raise invalid("scenarios", f"with axes {sorted(given)}", "give either grid axes or a list of scenarios")
        return sweep_scenarios(
            lp,
            scenarios,
            reference=reference,
            duration=duration,
            periods=periods,
            settle=settle,
            executor=executor,
            chunk_size=chunk_size,
            progress=progress,
        )
    t_start = time.perf_counter()
    periods, settle, duration = _options(periods, settle, duration)
    if "delta" in given and "reset" in given:
        raise invalid("delta", given["delta"], "give either delta (reset bands) or reset (laws), not both")
    ref = as_signal(reference, "reference")
    if ref is not None:
        for name in ("omega", "amplitude"):
            if name in given:
                raise invalid(name, given[name], "a sweep with an explicit reference takes no omega or amplitude")
    else:
        for name, what in (("omega", "frequencies (rad/s)"), ("amplitude", "an amplitude (m)")):
            if name not in given:
                raise invalid(name, None, f"give {what} for the sine reference, or a reference")
    axes = {name: _axis(name, value) for name, value in given.items()}
    for name in ("omega", "amplitude"):
        if name in axes and any(v <= 0 for v in axes[name][2].reshape(-1)):
            raise invalid(name, axes[name][1], "must be > 0")
    if "noise_std" in axes and any(v < 0 for v in axes["noise_std"][2].reshape(-1)):
        raise invalid("noise_std", axes["noise_std"][1], "must be >= 0")
    for name, (is_dim, values, _) in axes.items():
        if is_dim and not values:
            raise invalid(name, values, "an axis needs at least one value")

    repeats = {name: distinct(v, c) for name, (is_dim, v, c) in axes.items() if is_dim}
    axes = {name: (d, repeats[name][0] if name in repeats else v, c) for name, (d, v, c) in axes.items()}

    def values(name: str, default: Any) -> list[Any]:
        return axes[name][1] if name in axes else [default]

    plan = _Plan()
    # Windows and references over (omega, amplitude).
    if ref is None:
        windows = [
            plan.window(lp, Sine(a, w), duration, periods, settle, (w, a))
            for w in values("omega", None)
            for a in values("amplitude", None)
        ]
    else:
        windows = [plan.window(lp, ref, duration, periods, settle)]
    # Laws, sensors and noise.
    law_name = "delta" if "delta" in axes else "reset"
    if law_name == "delta":
        schedules = _band_wires(lp, axes["delta"][1])
    elif law_name in axes:
        schedules = [_law_of(law_name, v).wire(lp) for v in axes[law_name][1]]
    else:
        schedules = [lp.reset.wire(lp)]
    quants = [_quantizer_wire(lp, v) for v in axes["q"][1]] if "q" in axes else [_loop_quantizer(lp)]
    noises = [float(v) for v in values("noise_std", lp.noise_std)]
    seeds = [int(v) for v in values("seed", lp.seed)]
    sides = [(_delay(dl), _u_limit(ul)) for dl in values("delay", lp.delay) for ul in values("u_limit", lp.u_limit)]
    laws = [max(axes["delta"][1])] if law_name == "delta" else axes[law_name][1] if law_name in axes else [lp.reset]
    _check_grid_units(windows, quants, noises, laws)
    # each side with its bound on |u| (computed once per side, not per scenario)
    sides_u = [(side, divergence_bounds(lp, 0.0, side[1])[1]) for side in sides]
    codes = np.array([[_structure(qw, nz) for nz in noises] for qw in quants])  # the kernel variant of each pair
    # Plants and controllers.
    limit = next((ul for _, ul in sides if ul is not None), None)
    inner = [
        plan.loop(lp, p, c, aw, limit)[0]
        for aw in values("anti_windup", _KEEP)
        for p in values("plant", None)
        for c in values("controller", None)
    ]
    dist = plan.disturbance(lp)
    # Scenarios in the order of the grid: windows, laws, sensors, noises, seeds, sides, loops.
    grid = (len(windows), len(schedules), len(quants), len(noises), len(seeds), len(sides), len(inner))
    at = [grid_index(grid, axis) for axis in range(len(grid))]
    refs, steps, starts = ([w[i] for w in windows] for i in range(3))
    bounds = [(w[3], ub) for w in windows for _, ub in sides_u]  # over (window, side)
    plan.scenarios = zip_scenarios(
        (inner, at[6]),
        (quants, at[2]),
        (noises, at[3]),
        (seeds, at[4]),
        (schedules, at[1]),
        (refs, at[0]),
        ([dist], at[0]),
        (steps, at[0]),
        (starts, at[0]),
        (bounds, at[0] * len(sides) + at[5]),
        (sides, at[5]),
    )
    amp = np.array([w[4] for w in windows])[at[0]]
    window_periods = np.array([w[5] for w in windows])[at[0]]
    n_steps = np.array(steps, dtype=np.int64)[at[0]]
    structure = codes[at[2], at[3]] * (len(plan.loops) + 1) + np.array(inner)[at[6]]

    dims: list[str] = []
    coords: dict[str, NDArray[Any]] = {}
    for name in AXES:
        if name in axes:
            is_dim, _, coord = axes[name]
            coords[name] = coord
            if is_dim:
                dims.append(name)
    # A grid's shape, in the order the scenarios were built (omega, amplitude, law, q, noise, seed, delay,
    # u_limit, anti_windup, plant, ctrl).
    shape = tuple(len(axes[d][1]) for d in dims)
    build_time = time.perf_counter() - t_start
    group = np.zeros(len(plan.scenarios), dtype=np.int64)
    metrics, info = _execute(plan, n_steps, structure, group, executor, chunk_size, progress)
    data = _fields(metrics, amp, window_periods, shape)
    for i, d in enumerate(dims):  # repeated axis values: copy the one run
        if repeats[d][1].size != shape[i]:
            data = {k: np.take(v, repeats[d][1], axis=i) for k, v in data.items()}
    info.update(fs=lp.fs, periods=periods, build_time=build_time, elapsed=time.perf_counter() - t_start)
    res = SweepResult(tuple(dims), coords, data, info)
    warn_diverged(res.data["diverged"], res.scenario_label, saturation=res.data["saturation"])
    return res


@_without_gc
def sweep_scenarios(
    loop: Loop,
    scenarios: Sequence[Mapping[str, Any]],
    *,
    reference: Signal | ArrayLike | None = None,
    duration: float | None = None,
    periods: float = 2,
    settle: float | None = None,
    executor: Any = None,
    chunk_size: int | None = None,
    progress: bool | None = None,
) -> SweepResult:
    """Runs a list of scenarios, each a mapping of parameters that replace the loop's own.

    Keys (any subset, see :func:`sweep` for their meaning): ``omega``, ``amplitude``, ``delta`` or ``reset``,
    ``q`` (None: ideal sensor), ``noise_std``, ``seed``, ``delay``, ``u_limit``, ``anti_windup``, ``plant``,
    ``controller``, ``loop`` (another base
    loop, e.g. at another ``fs``), ``reference``, ``duration``, ``periods``, ``settle``; the keyword arguments
    are the defaults of the last four (a key given as None takes its default too).
    ``{"omega": 50.0, "amplitude": 5e-3, "delta": 20e-6}`` runs :meth:`Loop.s_sigma`'s window at 50 rad/s with a
    20 um band.

    Parameters
    ----------
    loop
        The base loop.
    scenarios
        One mapping per scenario (keys above).
    reference, duration, periods, settle
        Defaults of the scenarios' keys of the same name, as in :func:`sweep`.
    executor, chunk_size, progress
        As in :func:`sweep`.

    Returns
    -------
    SweepResult
        Dimension ``scenario``; a coordinate along it per key any scenario sets (NaN or None where unset);
        ``res.sel(delta=20e-6)`` keeps the scenarios with that band.
    """
    base = _check_loop(loop)
    t_start = time.perf_counter()
    periods0, settle0, duration0 = _options(periods, settle, duration)
    ref0 = as_signal(reference, "reference")
    if isinstance(scenarios, Mapping) or not isinstance(scenarios, Sequence):
        raise invalid("scenarios", scenarios, "must be a sequence of mappings (one per scenario)")
    if not scenarios:
        raise invalid("scenarios", scenarios, "needs at least one scenario")
    columns = None
    if ref0 is None and all(type(sc) is dict for sc in scenarios):
        keys = _keys(scenarios)
        columns = columnar_plan(base, scenarios, keys, (periods0, settle0, duration0))
    if columns is None:
        plan, arrays, keys = _scenario_plan(base, scenarios, ref0, periods0, settle0, duration0)
    else:
        plan, arrays = columns
    amp, window_periods, effective = arrays["amp"], arrays["window_periods"], arrays["effective"]
    check_units(amp, effective["q"], effective["noise_std"], arrays["bands"], stacklevel=3)
    known = {**arrays.get("columns", {}), **effective}
    coords: dict[str, NDArray[Any]] = {"scenario": np.arange(len(scenarios))}
    for k in keys:
        coords[k] = known[k] if k in known else _column(k, [sc.get(k) for sc in scenarios])
    build_time = time.perf_counter() - t_start
    metrics, info = _execute(plan, arrays["n_steps"], arrays["structure"], arrays["group"], executor, chunk_size,
                             progress)  # fmt: skip
    data = _fields(metrics, amp, window_periods, (len(scenarios),))
    info.update(fs=base.fs, periods=periods0, build_time=build_time, elapsed=time.perf_counter() - t_start)
    res = SweepResult(("scenario",), coords, data, info)
    warn_diverged(res.data["diverged"], res.scenario_label, saturation=res.data["saturation"])
    return res


def _keys(scenarios: Sequence[dict[str, Any]]) -> dict[str, None]:
    """Every key the scenarios set, in order of first appearance (read up to the scenario that sets the last)."""
    every = set().union(*scenarios)
    keys: dict[str, None] = {}
    for sc in scenarios:
        keys.update(dict.fromkeys(sc))
        if len(keys) == len(every):
            break
    return keys


def _scenario_plan(
    base: Loop,
    scenarios: Sequence[Mapping[str, Any]],
    ref0: Signal | None,
    periods0: float,
    settle0: float | None,
    duration0: float | None,
) -> tuple[_Plan, dict[str, Any], dict[str, None]]:
    """The plan of a list of scenarios built scenario by scenario (any keys; errors name the scenario), the arrays
    :func:`sweep_scenarios` needs and the keys set, in order of first appearance."""
    plan = _Plan()
    keys: dict[str, None] = {}
    loops: dict[tuple[int, int, int, int], tuple[int, Loop, int, Any, int]] = {}
    quants: dict[tuple[int, Any], Any] = {}
    laws: dict[tuple[int, str, Any], Any] = {}
    windows: dict[tuple[Any, ...], tuple[int, int, int, float, float, float]] = {}
    rates: dict[float, int] = {}
    used: list[tuple[tuple[int, int, int, float, float, float], Any, float, int, int, int]] = []
    bands: list[float] = []
    for i, sc in enumerate(scenarios):
        if type(sc) is not dict and not isinstance(sc, Mapping):
            raise invalid(f"scenarios[{i}]", sc, "each scenario must be a mapping of parameter names to values")
        for k in sc:
            if k not in keys:
                if k not in SCENARIO_KEYS:
                    raise invalid(f"scenarios[{i}] key", k, f"must be one of {SCENARIO_KEYS}")
                keys[k] = None
        get = sc.get
        for k in ("omega", "amplitude", "q", *_WINDOW):
            v = get(k)
            if v is not None and (isinstance(v, bool) or not isinstance(v, int | float | np.integer | np.floating)):
                raise invalid(f"scenarios[{i}] {k}", v, "must be a real number (or absent)")
        lp0 = get("loop")
        if lp0 is None:
            lp0 = base
        elif not isinstance(lp0, Loop):
            raise invalid(f"scenarios[{i}] loop", lp0, "must be a resetband.Loop (or absent: the base loop)")
        plant, controller, aw = get("plant"), get("controller"), get("anti_windup", _KEEP)
        lkey = (id(lp0), id(plant), id(controller), id(aw))
        hit = loops.get(lkey)
        if hit is None:
            limit = _u_limit(sc["u_limit"]) if "u_limit" in sc else None
            li, lp = plan.loop(_check_loop(lp0), plant, controller, aw, limit)
            hit = loops[lkey] = (
                li,
                lp,
                plan.disturbance(lp),
                _loop_quantizer(lp),
                rates.setdefault(lp.fs, len(rates)),
            )
        li, lp, dist, qw, fs_group = hit
        # Sensor.
        if "q" in sc:
            qv = get("q")
            qk = (li, qv)
            qw = quants.get(qk, False)
            if qw is False:
                qw = quants[qk] = _quantizer_wire(lp, None if qv is None else positive("q", qv))
        # Law.
        if "delta" in sc:
            if "reset" in sc:
                raise invalid(f"scenarios[{i}]", dict(sc), "give either delta or reset, not both")
            name, law_value = "delta", get("delta")
        else:
            name, law_value = "reset", get("reset")
        lk = (li, name, law_value if isinstance(law_value, int | float) else id(law_value))
        sched = laws.get(lk)
        if sched is None:
            sched = laws[lk] = (lp.reset if law_value is None else _law_of(name, law_value)).wire(lp)
            plan._keep.append(law_value)
        bands.append(widest_band(lp.reset if law_value is None else law_value))
        # Noise.
        nz = get("noise_std")
        if nz is None:
            nz = lp.noise_std
        elif isinstance(nz, bool) or not (
            isinstance(nz, int | float | np.integer | np.floating) and 0 <= nz < math.inf
        ):
            raise invalid(f"scenarios[{i}] noise_std", nz, "must be a finite number >= 0 (m)")
        sd = get("seed")
        if sd is None:
            sd = lp.seed
        elif isinstance(sd, bool) or not isinstance(sd, int | np.integer) or not 0 <= sd < 2**64:
            raise invalid("seed", sd, "seeds must be integers in [0, 2**64)")
        # Reference and window.
        ref = get("reference", ref0)
        given = map(get, _WINDOW)
        opts = tuple(d if v is None else v for v, d in zip(given, (duration0, periods0, settle0), strict=True))
        if ref is None:
            w, a = get("omega"), get("amplitude")
            wk = (li, w, a, *opts)
            win = windows.get(wk)
            if win is None:
                if w is None or a is None:
                    raise invalid(f"scenarios[{i}]", dict(sc), "needs omega and amplitude (a sine) or a reference")
                w, a = positive("omega", w), positive("amplitude", a)
                periods_i, settle_i, duration_i = _options(opts[1], opts[2], opts[0])
                win = windows[wk] = plan.window(lp, Sine(a, w), duration_i, periods_i, settle_i, (w, a))
        else:
            if "omega" in sc or "amplitude" in sc:
                raise invalid(f"scenarios[{i}]", dict(sc), "a scenario with a reference takes no omega or amplitude")
            wk = (li, "ref", id(ref), *opts)
            win = windows.get(wk)
            if win is None:
                periods_i, settle_i, duration_i = _options(opts[1], opts[2], opts[0])
                sig = as_signal(ref, "reference")
                win = windows[wk] = plan.window(lp, sig, duration_i, periods_i, settle_i)  # type: ignore[arg-type]
                plan._keep.append(ref)
        nz, sd = float(nz), int(sd)
        side = (_delay(get("delay", lp.delay)), _u_limit(sc["u_limit"]) if "u_limit" in sc else lp.u_limit)
        bounds = (win[3], divergence_bounds(lp, 0.0, side[1])[1])
        plan.scenarios.append((li, qw, nz, sd, sched, win[0], dist, win[1], win[2], bounds, side))
        used.append((win, qw, nz, sd, li, fs_group))
    wins = np.array([u[0][1:] for u in used])
    arrays = {
        "n_steps": wins[:, 0].astype(np.int64),
        "amp": wins[:, 3],
        "window_periods": wins[:, 4],
        "group": np.array([u[5] for u in used], dtype=np.int64),
        "structure": np.array([_structure(u[1], u[2]) * 4096 + u[4] for u in used], dtype=np.int64),
        "effective": {
            "q": np.array([math.nan if u[1] is None else u[1][0] for u in used]),
            "noise_std": np.array([u[2] for u in used]),
            "seed": np.array([u[3] for u in used], dtype=np.uint64),
        },
        "bands": np.array(bands),
    }
    return plan, arrays, keys


def _column(key: str, values: list[Any]) -> NDArray[Any]:
    """A coordinate along ``scenario``: float (NaN where unset) for numeric keys, else objects."""
    if key in ("omega", "amplitude", "delta", "duration", "periods", "settle"):
        try:
            return np.array(values, dtype=np.float64)
        except (TypeError, ValueError):
            pass
    return _object_array(values)
