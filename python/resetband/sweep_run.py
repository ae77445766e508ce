"""Running a sweep's scenarios in the core: one call per chunk, locally (with a progress bar on long sweeps) or on
any :class:`concurrent.futures.Executor` (a Dask ``distributed.Client`` works too), and the result fields from
the core's metrics. Every scenario's result depends on its own parameters and seed only, never on the chunking,
the executor or the thread count."""

from __future__ import annotations

import concurrent.futures
import itertools
import math
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from . import _core
from ._validate import invalid
from .errors import DivergenceWarning, ResetbandWarning, SaturationWarning
from .flags import SATURATION_FLAG

if TYPE_CHECKING:
    from .loop import Loop
    from .signals import Signal
    from .sweep import _Plan

__all__ = [
    "CHUNKS_PER_THREAD",
    "CHUNK_MULTIPLE",
    "CHUNK_RUN_STEPS",
    "MIN_CHUNK_RUN_STEPS",
    "RETRIES",
    "IncompleteSweepWarning",
    "cluster_chunk_size",
    "run_scenarios",
    "warn_diverged",
]

#: Target work of one chunk in run-steps (about a second on two cores) when chunks are chosen automatically.
CHUNK_RUN_STEPS = 3e8
#: Automatic chunks are multiples of this many scenarios (SIMD lanes times a few threads).
CHUNK_MULTIPLE = 16
#: On a Dask cluster: chunks per worker thread, the least run-steps of a chunk, and how often a chunk lost with
#: its worker is run again.
CHUNKS_PER_THREAD = 4
MIN_CHUNK_RUN_STEPS = 5e6
RETRIES = 2


class IncompleteSweepWarning(ResetbandWarning):
    """Some chunks of a sweep failed on the executor: their scenarios are marked ``missing`` (metrics NaN)."""


#: The per-run metrics of the core's ``sweep``.
CORE_METRICS = (
    "max_abs_e",
    "rms_e",
    "max_abs_e_q",
    "rms_e_q",
    "resets_window",
    "resets_total",
    "saturation_window",
    "saturation_total",
    "u_peak",
    "diverged_at",
    "diverged_value",
    "diverged_on_u",
    "stopped_after",
)


#: An early stop of one run (rb-core's ``early_stop``): ``(resets, steady)``, the run ending at its first window
#: reset beyond ``resets`` (None: never) or once ``steady = (period in samples, periods, rtol)`` repeats (None:
#: never). Its metrics then cover the window up to ``stopped_after`` samples.
EarlyStop = tuple[int | None, tuple[float, int, float] | None]


def run_scenarios(
    specs: Sequence[tuple[Loop, Signal, float, float]], early: Sequence[EarlyStop | None] | None = None
) -> dict[str, NDArray[np.float64]]:
    """Metrics of each ``(loop, reference, duration, window_start)`` run (arrays in input order; ``diverged_at``
    is NaN where the run stayed bounded, ``stopped_after`` where it ran to the end). Identical loops are
    discretized once. ``early``: each run's :data:`EarlyStop` (default: none)."""
    loops: list[Any] = []
    loop_index: dict[int, int] = {}
    signals: list[Any] = []
    signal_index: dict[int, int] = {}  # one copy of each distinct signal object, however many runs share it
    scenarios = []
    for lp, ref, duration, start in specs:
        key = id(lp)
        if key not in loop_index:
            loop_index[key] = len(loops)
            loops.append(lp._wire_loop())
        n = lp._steps(duration)
        k0 = lp._window_step(start, n)
        scenario, wired = lp._wire_scenario(ref, n, k0, loop_index[key])
        ix = []
        for obj, w in zip((ref, lp.disturbance), wired, strict=True):
            if id(obj) not in signal_index:
                signal_index[id(obj)] = len(signals)
                signals.append(w)
            ix.append(signal_index[id(obj)])
        stop = None if early is None else early[len(scenarios)]
        bounds = scenario[9] if stop is None else (*scenario[9], *stop)
        scenarios.append((*scenario[:5], *ix, scenario[7], scenario[8], bounds, scenario[10]))
    return _core.sweep(loops, signals, scenarios)


def warn_diverged(
    diverged: NDArray[np.bool_],
    describe: Callable[[int], str],
    stacklevel: int = 3,
    saturation: NDArray[np.float64] | None = None,
) -> None:
    """One :class:`~resetband.errors.DivergenceWarning` naming how many runs diverged and the first one
    (``describe(flat index)``: the run and the quantity that left its bound), and one
    :class:`~resetband.errors.SaturationWarning` naming how many bounded runs had more than
    :data:`~resetband.flags.SATURATION_FLAG` of their window at the actuator limit (``saturation``) and the worst;
    nothing if none did."""
    flat = np.asarray(diverged, dtype=bool).reshape(-1)
    n = int(np.count_nonzero(flat))
    if n:
        warnings.warn(
            f"{n} of {flat.size} scenarios diverged (their S_sigma and error metrics are NaN, diverged=True); the "
            f"first: {describe(int(np.flatnonzero(flat)[0]))}",
            DivergenceWarning,
            stacklevel=stacklevel,
        )
    if saturation is None:
        return
    sat = np.where(flat, 0.0, np.asarray(saturation, dtype=float).reshape(-1))
    m = int(np.count_nonzero(sat > SATURATION_FLAG))
    if m:
        worst = int(np.argmax(sat))
        warnings.warn(
            f"{m} of {flat.size} scenarios had the actuator at its limit over more than "
            f"{100 * SATURATION_FLAG:.0f} % of the window (flagged 'saturated': their S_sigma measures the limit, "
            f"not the controller); the worst, saturated {100 * sat[worst]:.0f} %: {describe(worst)}",
            SaturationWarning,
            stacklevel=stacklevel,
        )


def _run_chunk(loops: list[Any], signals: list[Any], scenarios: list[Any]) -> dict[str, NDArray[np.float64]]:
    """One core call (module level so that executors can pickle it by name)."""
    return _core.sweep(loops, signals, scenarios)


def _as_executor(executor: Any) -> concurrent.futures.Executor | None:
    if executor is None or isinstance(executor, concurrent.futures.Executor):
        return executor
    if callable(getattr(executor, "get_executor", None)):  # a Dask distributed.Client
        ex = executor.get_executor()
        if isinstance(ex, concurrent.futures.Executor):
            return ex
    raise invalid("executor", executor, "must be a concurrent.futures.Executor, a Dask distributed.Client or None")


def _is_dask_client(executor: Any) -> bool:
    return all(callable(getattr(executor, k, None)) for k in ("scatter", "submit", "nthreads", "who_has"))


class _Shared:
    """The loops and signals of a sweep as one object, scattered once to a cluster's workers."""

    def __init__(self, loops: list[Any], signals: list[Any]) -> None:
        self.loops, self.signals = loops, signals


def _run_shared(shared: _Shared, scenarios: list[Any]) -> dict[str, NDArray[np.float64]]:
    """One core call on the scattered loops and signals (module level: workers import it by name)."""
    return _core.sweep(shared.loops, shared.signals, scenarios)


def cluster_chunk_size(n: int, total_steps: int, threads: int) -> int:
    """Scenarios per chunk on a cluster of ``threads`` worker threads: about :data:`CHUNKS_PER_THREAD` chunks per
    thread (so that a slow or lost worker delays little), but each at least :data:`MIN_CHUNK_RUN_STEPS`
    run-steps (the ~1 ms task overhead stays negligible) and at most :data:`CHUNK_RUN_STEPS`; a multiple of
    :data:`CHUNK_MULTIPLE`.

    Parameters
    ----------
    n
        Scenarios in the sweep.
    total_steps
        Their run-steps (samples summed over the scenarios).
    threads
        Worker threads of the cluster (>= 1).

    Returns
    -------
    int
        The chunk size (>= 1).
    """
    per = max(total_steps, 1) / max(n, 1)  # run-steps per scenario
    size = math.ceil(n / (CHUNKS_PER_THREAD * max(threads, 1)))
    size = max(size, math.ceil(MIN_CHUNK_RUN_STEPS / per))
    size = min(size, max(1, math.floor(CHUNK_RUN_STEPS / per)))
    return max(1, min(n, CHUNK_MULTIPLE * math.ceil(size / CHUNK_MULTIPLE)))


def _progress_bar(progress: bool | None, total: int) -> Any:
    if progress is False:
        return None
    if progress is not None and not isinstance(progress, bool):
        raise invalid("progress", progress, "must be True, False or None (a bar only on a terminal)")
    try:
        from tqdm.auto import tqdm
    except ImportError:  # pragma: no cover - tqdm is a dependency
        return None
    bar = tqdm(
        total=total,
        unit="run",
        desc="resetband sweep",
        leave=None,  # kept alone, removed when nested in a stage bar (resetband tune, study): no stale bars
        disable=None if progress is None else not progress,
        delay=0.5 if progress is None else 0.0,
    )
    return None if bar.disable else bar


def _execute(
    plan: _Plan,
    n_steps: NDArray[np.int64],
    structure: NDArray[np.int64],
    group: NDArray[np.int64],
    executor: Any,
    chunk_size: int | None,
    progress: bool | None,
) -> tuple[dict[str, NDArray[np.float64]], dict[str, Any]]:
    """Runs the plan's scenarios in chunks (locally or on ``executor``) and returns the core's metrics in plan
    order with run information."""
    client = executor if _is_dask_client(executor) else None
    ex = None if client is not None else _as_executor(executor)
    n = len(plan.scenarios)
    total_steps = int(n_steps.sum())
    if chunk_size is not None:
        if isinstance(chunk_size, bool) or not isinstance(chunk_size, int | np.integer) or chunk_size < 1:
            raise invalid("chunk_size", chunk_size, "must be a positive integer or None")
        size = int(chunk_size)
    elif client is not None:
        size = cluster_chunk_size(n, total_steps, sum(client.nthreads().values()))
    else:
        size = CHUNK_MULTIPLE * math.ceil(n * CHUNK_RUN_STEPS / max(total_steps, 1) / CHUNK_MULTIPLE)
    bar = _progress_bar(progress, n)
    if chunk_size is None and ex is None and client is None and bar is None:
        size = n
    size = min(size, n)
    # Chunks of similar runs keep the SIMD batches full (results do not depend on the order). Scenarios of
    # different sample rates never share a core call: the core's batches assume one sample period.
    if size < n or group.any():
        order = np.lexsort((n_steps, structure, group))
        cuts = [0, *(np.flatnonzero(np.diff(group[order])) + 1).tolist(), n]
        chunks = [order[i : min(i + size, b)] for a, b in itertools.pairwise(cuts) for i in range(a, b, size)]
    else:
        chunks = [np.arange(n)]
    out = {k: np.full(n, np.nan) for k in CORE_METRICS}
    missing = np.zeros(n, dtype=bool)
    core_time = 0.0
    scen = plan.scenarios
    info: dict[str, Any] = {}

    def store(ix: NDArray[np.intp], res: Mapping[str, NDArray[np.float64]]) -> None:
        for k, v in out.items():
            v[ix] = res[k]
        if bar is not None:
            bar.update(len(ix))

    try:
        if client is not None:
            failures = _on_cluster(client, plan, chunks, store, info)
        elif ex is None:
            failures = []
            for ix in chunks:
                part = scen if len(chunks) == 1 else [scen[i] for i in ix]
                t0 = time.perf_counter()
                res = _core.sweep(plan.loops, plan.signals, part)
                core_time += time.perf_counter() - t0
                store(ix, res)
        else:
            futures = {ex.submit(_run_chunk, plan.loops, plan.signals, [scen[i] for i in ix]): ix for ix in chunks}
            failures = _gather(futures, store)
    finally:
        if bar is not None:
            bar.close()
    for ix, _ in failures:
        missing[ix] = True
    if failures:
        warnings.warn(
            f"{len(failures)} of {len(chunks)} chunks failed ({int(missing.sum())} of {n} scenarios, marked "
            f"missing, their metrics NaN); the first: {type(failures[0][1]).__name__}: {failures[0][1]}",
            IncompleteSweepWarning,
            stacklevel=4,
        )
    info.update(
        n_scenarios=n,
        n_chunks=len(chunks),
        run_steps=total_steps,
        core_time=core_time if ex is None and client is None else math.nan,
    )
    return out, info


#: What a chunk that fails on an executor may raise and still leave the other chunks' results (a Ctrl-C, a
#: resetband error in the inputs or a bug in the caller's code propagate).
_CHUNK_FAILURES = (OSError, RuntimeError, MemoryError, EOFError, concurrent.futures.CancelledError)


def _gather(
    futures: Mapping[Any, NDArray[np.intp]], store: Callable[[NDArray[np.intp], Any], None]
) -> list[tuple[NDArray[np.intp], BaseException]]:
    """Stores each chunk's result as it finishes; returns the chunks that failed with their exception."""
    failures = []
    try:
        for fut in concurrent.futures.as_completed(futures):
            try:
                res = fut.result()
            except _CHUNK_FAILURES as exc:
                failures.append((futures[fut], exc))
                continue
            store(futures[fut], res)
    except BaseException:
        for fut in futures:
            fut.cancel()
        raise
    return failures


def _on_cluster(
    client: Any,
    plan: _Plan,
    chunks: list[NDArray[np.intp]],
    store: Callable[[NDArray[np.intp], Any], None],
    info: dict[str, Any],
) -> list[tuple[NDArray[np.intp], BaseException]]:
    """Runs the chunks on a Dask cluster: the loops and signals scattered once (each chunk ships only its
    scenarios), a lost worker's chunks retried :data:`RETRIES` times by Dask, results stored as chunks finish. A
    chunk that fails even so (its task or the scattered data lost with a worker) is submitted once more, with the
    loops scattered again; after that it counts as failed. Sets ``info["workers"]``: scenarios per worker
    address."""
    from distributed import as_completed

    def scatter() -> Any:
        return client.scatter(_Shared(plan.loops, plan.signals), broadcast=True, hash=False)

    shared = [scatter()]
    scen = plan.scenarios

    def submit(ix: NDArray[np.intp]) -> Any:
        return client.submit(_run_shared, shared[-1], [scen[i] for i in ix], pure=False, retries=RETRIES)

    futures = {submit(ix): ix for ix in chunks}
    second: set[int] = set()  # chunks (by their first scenario) already submitted twice
    failures = []
    workers: dict[str, int] = {}
    pending = as_completed(list(futures))
    try:
        for fut in pending:
            ix = futures[fut]
            try:
                res = fut.result()
            except (*_CHUNK_FAILURES, _killed_worker()) as exc:
                if int(ix[0]) in second:
                    failures.append((ix, exc))
                else:
                    second.add(int(ix[0]))
                    shared.append(scatter())
                    again = submit(ix)
                    futures[again] = ix
                    pending.add(again)
                continue
            for address in client.who_has(fut).get(fut.key, ()):
                workers[address] = workers.get(address, 0) + len(ix)
            store(ix, res)
    except BaseException:
        client.cancel(list(futures))
        raise
    finally:
        client.cancel(shared)
    info["workers"] = workers
    return failures


def _killed_worker() -> type[BaseException]:
    from distributed.scheduler import KilledWorker

    return KilledWorker


def _fields(
    m: dict[str, NDArray[np.float64]],
    amp: NDArray[np.float64],
    window_periods: NDArray[np.float64],
    shape: tuple[int, ...],
) -> dict[str, NDArray[Any]]:
    """The result fields from the core's metrics (flat, in scenario order; NaN for a scenario whose chunk failed:
    ``missing``, its counts -1), reshaped to ``shape``."""
    diverged = ~np.isnan(m["diverged_at"])
    missing = np.isnan(m["resets_total"])

    def count(x: NDArray[np.float64]) -> NDArray[np.int64]:
        return np.where(missing, -1, np.nan_to_num(x)).astype(np.int64)

    def error(x: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.where(diverged, np.nan, x)

    def normalized(x: NDArray[np.float64]) -> NDArray[np.float64]:
        out = np.full(x.shape, np.nan)
        np.divide(x, amp, out=out, where=~diverged & (amp > 0))
        return out

    fields = {
        "s": normalized(m["max_abs_e"]),
        "s_q": normalized(m["max_abs_e_q"]),
        "max_abs_e": error(m["max_abs_e"]),
        "max_abs_e_q": error(m["max_abs_e_q"]),
        "rms": error(m["rms_e"]),
        "rms_q": error(m["rms_e_q"]),
        "resets_per_period": m["resets_window"] / window_periods,
        "resets_window": count(m["resets_window"]),
        "resets_total": count(m["resets_total"]),
        "diverged": diverged,
        "diverged_at": m["diverged_at"].copy(),
        "missing": missing,
        "diverged_u": m["diverged_on_u"] == 1,
        "diverged_value": m["diverged_value"].copy(),
        "saturation": m["saturation_window"].copy(),
        "saturation_total": m["saturation_total"].copy(),
        "u_peak": m["u_peak"].copy(),
    }
    return {k: v.reshape(shape) for k, v in fields.items()}
