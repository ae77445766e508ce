"""Sweeps on a real Dask cluster (two worker processes): bit-identical to the local sweep, both workers used, the
loop shipped once, a worker killed mid-sweep; a chunk that still fails leaves the others' results and marks its
scenarios missing."""

from __future__ import annotations

import concurrent.futures
import os
import signal
import sys
import threading
import time
from typing import Any

import numpy as np
import pytest

import resetband as rb
from resetband import sweep_run
from resetband.sweep import FIELDS, sweep
from resetband.sweep_run import IncompleteSweepWarning, cluster_chunk_size

distributed = pytest.importorskip("distributed")

MASS = rb.examples.mass()
#: 64 noisy scenarios of 0.3 s: long enough for 16 chunks of 4, short enough for a test.
GRID: dict[str, Any] = {
    "omega": [40.0, 80.0],
    "amplitude": 5e-3,
    "delta": [0.0, 1e-6, 1e-5, 2e-5],
    "noise_std": 1e-7,
    "seed": list(range(8)),
    "duration": 0.3,
    "progress": False,
}


def _same(a: rb.SweepResult, b: rb.SweepResult) -> None:
    for name in (*FIELDS, "missing"):
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


@pytest.fixture(scope="module")
def client():  # type: ignore[no-untyped-def]
    with (
        distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c,
        distributed.Client(c) as cl,
    ):
        cl.wait_for_workers(2)
        yield cl


def test_a_cluster_sweep_is_bit_identical_to_the_local_one_and_uses_both_workers(client) -> None:  # type: ignore[no-untyped-def]
    local = sweep(MASS.loop(), **GRID)
    remote = sweep(MASS.loop(), **GRID, executor=client, chunk_size=4)
    _same(remote, local)
    assert remote.attrs["n_chunks"] == 16
    workers = remote.attrs["workers"]
    assert len(workers) == 2
    assert sum(workers.values()) == local.size


def test_the_loop_is_scattered_once_not_pickled_into_every_chunk(client, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    scattered, submitted = [], []
    real_scatter, real_submit = client.scatter, client.submit

    def scatter(data, **kwargs):  # type: ignore[no-untyped-def]
        scattered.append(data)
        return real_scatter(data, **kwargs)

    def submit(fn, *args, **kwargs):  # type: ignore[no-untyped-def]
        submitted.append(args)
        return real_submit(fn, *args, **kwargs)

    monkeypatch.setattr(client, "scatter", scatter)
    monkeypatch.setattr(client, "submit", submit)
    sweep(MASS.loop(), **GRID, executor=client, chunk_size=8)
    assert len(scattered) == 1
    assert len(submitted) == 8
    assert all(isinstance(args[0], distributed.Future) for args in submitted)  # the loops: a reference
    assert all(len(args[1]) == 8 for args in submitted)  # each chunk: its scenarios only


def test_a_worker_killed_mid_sweep_is_replaced_and_the_result_is_complete(client) -> None:  # type: ignore[no-untyped-def]
    grid = {**GRID, "duration": 40.0}  # 16 chunks of 4 runs of 4e5 samples
    local = sweep(MASS.loop(), **grid)
    victim = sorted(client.scheduler_info()["workers"])[0]
    pid = client.run(os.getpid, workers=[victim])[victim]
    out: dict[str, Any] = {}
    runner = threading.Thread(target=lambda: out.update(res=sweep(MASS.loop(), **grid, executor=client, chunk_size=4)))
    runner.start()
    deadline = time.monotonic() + 60
    while not client.processing(workers=[victim]).get(victim) and time.monotonic() < deadline:
        time.sleep(0.005)
    assert client.processing(workers=[victim]).get(victim), "the victim never ran a chunk"
    os.kill(pid, signal.SIGKILL)  # a chunk is running there: it is lost with its worker
    runner.join(120)
    remote = out["res"]
    _same(remote, local)
    assert not remote["missing"].any()
    client.wait_for_workers(2, timeout=60)
    assert pid not in client.run(os.getpid).values()  # the nanny started a new worker


def test_a_chunk_that_keeps_failing_leaves_a_partial_result_marked_missing() -> None:
    local = sweep(MASS.loop(), **GRID)

    class FlakyExecutor(concurrent.futures.ThreadPoolExecutor):
        """Fails the chunk holding the first scenario of the grid."""

        def submit(self, fn, /, *args, **kwargs):  # type: ignore[no-untyped-def]
            if any(sc is plan_first[0] for sc in args[2]):
                fut: concurrent.futures.Future[Any] = concurrent.futures.Future()
                fut.set_exception(OSError("worker lost"))
                return fut
            return super().submit(fn, *args, **kwargs)

    plan_first: list[Any] = []
    real = sweep_run._execute

    def spy(plan, *args, **kwargs):  # type: ignore[no-untyped-def]
        plan_first.append(plan.scenarios[0])
        return real(plan, *args, **kwargs)

    with FlakyExecutor(2) as ex, pytest.MonkeyPatch.context() as mp:
        mp.setattr(sys.modules["resetband.sweep"], "_execute", spy)  # resetband.sweep is also the function
        with pytest.warns(IncompleteSweepWarning, match=r"1 of 16 chunks failed \(4 of 64 scenarios.*worker lost"):
            res = sweep(MASS.loop(), **GRID, executor=ex, chunk_size=4)
    missing = res["missing"]
    assert missing.sum() == 4
    assert missing.reshape(-1)[0]
    assert np.all(np.isnan(res["s"][missing]))
    assert np.all(res["resets_total"][missing] == -1)
    for name in ("s", "s_q", "rms", "resets_total", "diverged_at"):
        np.testing.assert_array_equal(res[name][~missing], local[name][~missing], err_msg=name)


@pytest.mark.parametrize(
    ("n", "steps", "threads", "expected"),
    [
        (10_000, 10_000 * 3_000, 4, 1680),  # 4 per thread would be 625 runs; 5e6 run-steps need 1 667 -> 1 680
        (100_000, 100_000 * 30_000, 4, 6256),  # 4 chunks per thread: 6 250, rounded up to 16 lanes
        (64, 64 * 10**8, 2, 16),  # long runs: at most 3e8 run-steps per chunk -> 3 runs, rounded up to 16
        (5, 5 * 100, 8, 5),  # a tiny sweep is one chunk
    ],
)
def test_cluster_chunks_are_a_few_per_thread_and_long_enough(n: int, steps: int, threads: int, expected: int) -> None:
    assert cluster_chunk_size(n, steps, threads) == expected
