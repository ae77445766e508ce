"""Wall time of the user's workflows and the share of it spent in the compiled core.

Workflows (each in a fresh Python process, so that nothing is cached between them; the time is the command's own,
from ``cli.main`` being called to its return, without the interpreter's start and the imports):

- ``resetband study --example mass``
- ``resetband study --example stage``
- ``resetband tune examples/stage_frd.toml``
- ``resetband tune examples/stage_frd.toml --quick``

The core's share is the time spent inside ``resetband._core.simulate`` and ``resetband._core.sweep`` (timers
wrapped around them in the child process) over the wall time; ``savefig`` is timed the same way. The process's
CPU time (user + system, all threads; the core runs on every core) is printed too: on a loaded machine the wall
time mostly measures the wait for a CPU, the CPU time much less so. The machine's load average
(``os.getloadavg``) is printed beside each number: on a shared machine a number means little without it.

Run: ``python benches/bench_workflows.py [--only NAME ...] [--repeat N] [--json FILE]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

WORKFLOWS: dict[str, list[str]] = {
    "mass study": ["study", "--example", "mass"],
    "stage study": ["study", "--example", "stage"],
    "tune stage_frd": ["tune", str(ROOT / "examples" / "stage_frd.toml")],
    "tune --quick": ["tune", str(ROOT / "examples" / "stage_frd.toml"), "--quick"],
}

CHILD = r"""
import json, sys, time, contextlib, io
import resetband._core as core
import matplotlib
matplotlib.use("Agg")
import matplotlib.figure
from resetband import cli

spent = {"core": 0.0, "savefig": 0.0}

def timed(kind, fn):
    def wrapper(*args, **kwargs):
        t = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            spent[kind] += time.perf_counter() - t
    return wrapper

core.simulate = timed("core", core.simulate)
core.sweep = timed("core", core.sweep)
matplotlib.figure.Figure.savefig = timed("savefig", matplotlib.figure.Figure.savefig)
argv = json.loads(sys.argv[1])
import resource
_ru = resource.getrusage(resource.RUSAGE_SELF)
cpu0 = _ru.ru_utime + _ru.ru_stime
t0 = time.perf_counter()
with contextlib.redirect_stdout(io.StringIO()):
    status = cli.main(argv)
wall = time.perf_counter() - t0
import resource
ru = resource.getrusage(resource.RUSAGE_SELF)
print(json.dumps({"status": status, "wall_s": wall, "cpu_s": ru.ru_utime + ru.ru_stime - cpu0,
                  **{k + "_s": v for k, v in spent.items()}}))
"""


def run_one(argv: list[str]) -> dict[str, float]:
    """Runs one workflow in a child process; returns its wall time, core and savefig time (seconds)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = str(Path(tmp) / "out")
        load_before = os.getloadavg()[0]
        proc = subprocess.run(
            [sys.executable, "-c", CHILD, json.dumps([*argv, "--out", out])],
            capture_output=True,
            text=True,
            check=False,
            env={**os.environ, "PYTHONPATH": str(ROOT / "python")},
        )
        if proc.returncode != 0:
            raise RuntimeError(f"{argv} failed:\n{proc.stderr}")
        result = json.loads(proc.stdout.strip().splitlines()[-1])
        result["load_1min"] = 0.5 * (load_before + os.getloadavg()[0])
        return result


def main() -> None:
    """Runs the workflows and prints one table row each."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--only", nargs="*", choices=list(WORKFLOWS), help="workflows to run (default: all)")
    parser.add_argument("--repeat", type=int, default=1, help="runs per workflow; the fastest is reported")
    parser.add_argument("--json", help="also write the rows to this file")
    args = parser.parse_args()
    names = args.only or list(WORKFLOWS)
    print(f"{'workflow':16s} {'wall s':>8s} {'cpu s':>8s} {'core s':>8s} {'core %':>7s} {'savefig s':>9s} "
          f"{'load 1m':>8s}")  # fmt: skip
    rows = {}
    for name in names:
        runs = [run_one(WORKFLOWS[name]) for _ in range(args.repeat)]
        best = min(runs, key=lambda r: r["wall_s"])
        rows[name] = best
        share = 100 * best["core_s"] / best["wall_s"]
        print(f"{name:16s} {best['wall_s']:8.2f} {best['cpu_s']:8.2f} {best['core_s']:8.2f} {share:7.1f} "
              f"{best['savefig_s']:9.2f} "
              f"{best['load_1min']:8.2f}", flush=True)  # fmt: skip
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
