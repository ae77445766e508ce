"""Python's cost per scenario of a sweep, for grid and list sweeps at 1e3, 1e5 and 1e6 scenarios.

Each scenario runs 2 samples, so the core's share is small and what is timed is resetband's own work: parsing the
axes or the scenario mappings, wiring the laws, quantizers and references, building the scenario arrays, and
turning the core's metrics into the result. Reported per scenario: the wall time of the sweep call minus the time
inside ``resetband._core.sweep``, and the build time alone (``res.attrs["build_time"]``). The time per scenario
must not grow with the count (no quadratic step).

- grid: ``sweep(loop, omega=[50], amplitude=[5e-3], delta=N distinct bands)`` (one wiring per distinct value)
- grid-seeds: ``sweep(loop, omega=[50], amplitude=[5e-3], delta=[2e-5], seed=range(N))`` (one law, N seeds)
- list: ``sweep_scenarios(loop, [{"omega": 50, "amplitude": 5e-3, "delta": d_i, "seed": i}, ...])``

Run: ``python benches/bench_sweep_overhead.py [--counts 1000 100000 1000000]``.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
from core_timer import SPENT, reset

import resetband as rb
from resetband.sweep import sweep, sweep_scenarios


def run(kind: str, n: int) -> tuple[float, float, float, float]:
    """``(python us per scenario, build us per scenario, core s, us per scenario to make the list)`` of one sweep
    of ``n`` scenarios (the last: the caller's own cost of making the scenario dicts, a yardstick of the
    machine's speed at that moment; NaN for grids)."""
    ex = rb.examples.mass()
    lp = ex.loop()
    duration = 2 / ex.fs
    deltas = 1e-6 * (1 + np.arange(n) / n)
    reset()
    making = float("nan")
    if kind == "list":
        t0 = time.perf_counter()
        scenarios = [{"omega": 50.0, "amplitude": 5e-3, "delta": d, "seed": i} for i, d in enumerate(deltas.tolist())]
        making = 1e6 * (time.perf_counter() - t0) / n
        t0 = time.perf_counter()
        res = sweep_scenarios(lp, scenarios, duration=duration, settle=0.0, progress=False)
    elif kind == "grid":
        t0 = time.perf_counter()
        res = sweep(lp, omega=[50.0], amplitude=[5e-3], delta=deltas, duration=duration, settle=0.0, progress=False)
    else:
        t0 = time.perf_counter()
        res = sweep(lp, omega=[50.0], amplitude=[5e-3], delta=[2e-5], seed=list(range(n)), duration=duration,
                    settle=0.0, progress=False)  # fmt: skip
    wall = time.perf_counter() - t0
    assert res["s"].size == n
    return 1e6 * (wall - SPENT["core"]) / n, 1e6 * res.attrs["build_time"] / n, SPENT["core"], making


def main() -> None:
    """Prints one row per sweep kind and count."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--counts", type=int, nargs="*", default=[1000, 100_000, 1_000_000])
    parser.add_argument("--kinds", nargs="*", default=["grid", "grid-seeds", "list"])
    args = parser.parse_args()
    print(f"{'sweep':12s} {'scenarios':>10s} {'python us/sc':>13s} {'build us/sc':>12s} {'core s':>8s} "
          f"{'dicts us/sc':>12s} {'load 1m':>8s}")  # fmt: skip
    for kind in args.kinds:
        for n in args.counts:
            py, build, core_s, making = run(kind, n)
            print(f"{kind:12s} {n:>10d} {py:13.2f} {build:12.2f} {core_s:8.2f} {making:12.2f} "
                  f"{os.getloadavg()[0]:8.2f}", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
