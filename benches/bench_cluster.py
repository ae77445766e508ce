"""A sweep on a real Dask cluster of two worker processes: chunks chosen from the cluster, each worker's share,
the time against the local sweep, and a worker killed mid-sweep.

Run: ``python benches/bench_cluster.py [--scenarios 2000 10000] [--duration 0.5]`` (needs ``distributed``).
"""

from __future__ import annotations

import argparse
import os
import signal
import threading
import time

import numpy as np
from distributed import Client, LocalCluster

import resetband as rb
from resetband.sweep import FIELDS, sweep


def grid(n: int, duration: float) -> dict[str, object]:
    """``n`` noisy runs of the mass loop: 8 bands x n / 8 seeds."""
    return {"omega": 50.0, "amplitude": 5e-3, "delta": np.linspace(0.0, 3e-5, 8), "noise_std": 1e-7,
            "seed": list(range(n // 8)), "duration": duration, "progress": False}  # fmt: skip


def identical(a: rb.SweepResult, b: rb.SweepResult) -> bool:
    """Every field bit for bit."""
    return all(np.array_equal(a[k], b[k], equal_nan=k not in ("diverged", "resets_window", "resets_total"))
               for k in FIELDS)  # fmt: skip


def main() -> None:
    """Prints one row per sweep size, then the killed-worker run."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenarios", type=int, nargs="*", default=[2000, 10000])
    parser.add_argument("--duration", type=float, default=0.5)
    args = parser.parse_args()
    loop = rb.examples.mass().loop()
    with (
        LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster,
        Client(cluster) as client,
    ):
        client.wait_for_workers(2)
        for n in args.scenarios:
            g = grid(n, args.duration)
            t0 = time.perf_counter()
            local = sweep(loop, **g)
            t_local = time.perf_counter() - t0
            t0 = time.perf_counter()
            remote = sweep(loop, **g, executor=client)
            t_remote = time.perf_counter() - t0
            share = ", ".join(f"{v}" for _, v in sorted(remote.attrs["workers"].items()))
            print(f"{n} scenarios: {remote.attrs['n_chunks']} chunks, per worker {share} scenarios, cluster "
                  f"{t_remote:.2f} s, local {t_local:.2f} s, bit-identical {identical(local, remote)}, "
                  f"load {os.getloadavg()[0]:.1f}", flush=True)  # fmt: skip
        n = args.scenarios[-1]
        g = grid(n, args.duration)
        local = sweep(loop, **g)
        victim = sorted(client.scheduler_info()["workers"])[0]
        pid = client.run(os.getpid, workers=[victim])[victim]
        out: dict[str, rb.SweepResult] = {}
        runner = threading.Thread(target=lambda: out.update(res=sweep(loop, **g, executor=client)))
        runner.start()
        while not client.processing(workers=[victim]).get(victim):
            time.sleep(0.005)
        time.sleep(0.2)
        os.kill(pid, signal.SIGKILL)
        runner.join()
        res = out["res"]
        print(f"killed worker {victim} (pid {pid}) mid-sweep of {n}: {res.attrs['n_chunks']} chunks, missing "
              f"{int(res['missing'].sum())}, per worker {dict(sorted(res.attrs['workers'].items()))}, bit-identical "
              f"{identical(local, res)}")  # fmt: skip


if __name__ == "__main__":
    main()
