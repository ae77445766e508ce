"""Wall time of the user's workflows and the share of it spent in the compiled core.

Workflows (each in a fresh Python process, so that nothing is cached between them; "wall s" is the command's own
time, from ``cli.main`` being called to its return, without the interpreter's start and the imports; "command s"
is the whole ``python -m resetband ...`` as a user runs it, from the process's start to its exit, measured in a
second, uninstrumented process):

- ``resetband study --example mass``
- ``resetband study --example stage``
- ``resetband tune examples/stage_frd.toml``
- ``resetband tune examples/stage_frd.toml --quick``
- ``resetband study --example mass --quick``
- ``resetband tune examples/flexible.toml`` (a measured FRF with two resonances and its delay estimated, the
  controller designed and shaped by notches)

The core's share is the time spent inside ``resetband._core.simulate`` and ``resetband._core.sweep`` (timers
wrapped around them in the child process) over the wall time. "figures s" is the main process's time spent on
figures: drawing them (``resetband._figure_writer.render``) and waiting for the figure workers at the end
(``FigureWriter.wait``). The process's CPU time (user + system, all threads; the core runs on every core) is
printed too, and the figure workers' CPU time apart: on a loaded machine the wall time mostly measures the wait
for a CPU, the CPU time much less so. The machine's load average (``os.getloadavg``) is printed beside each
number: on a shared machine a number means little without it. So is a speed index, "speed s": the time of a plain
Python loop of 2e6 additions run just before the workflow (a VM's speed can move by 2-3x within an hour, the load
staying the same; compare numbers only at similar indices).

Run: ``python benches/bench_workflows.py [--only NAME ...] [--repeat N] [--workers N] [--json FILE]``
(``--workers``: figure worker processes, ``RESETBAND_FIGURE_WORKERS``; 0 draws in the main process).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

WORKFLOWS: dict[str, list[str]] = {
    "mass study": ["study", "--example", "mass"],
    "stage study": ["study", "--example", "stage"],
    "tune stage_frd": ["tune", str(ROOT / "examples" / "stage_frd.toml")],
    "tune --quick": ["tune", str(ROOT / "examples" / "stage_frd.toml"), "--quick"],
    "study --quick": ["study", "--example", "mass", "--quick"],
    "tune flexible": ["tune", str(ROOT / "examples" / "flexible.toml")],
}

CHILD = r"""
import json, sys, time, contextlib, io
import resetband._core as core
import matplotlib
matplotlib.use("Agg")
import matplotlib.figure
from resetband import cli

from resetband import _figure_writer

spent = {"core": 0.0, "figures": 0.0}
waiting = [False]

def timed(kind, fn, wait=False):
    def wrapper(*args, **kwargs):
        if waiting[0] and not wait:  # a figure drawn while waiting: counted in the wait
            return fn(*args, **kwargs)
        t = time.perf_counter()
        waiting[0] = waiting[0] or wait
        try:
            return fn(*args, **kwargs)
        finally:
            waiting[0] = waiting[0] and not wait
            spent[kind] += time.perf_counter() - t
    return wrapper

core.simulate = timed("core", core.simulate)
core.sweep = timed("core", core.sweep)
_figure_writer.render = timed("figures", _figure_writer.render)
_figure_writer.FigureWriter.wait = timed("figures", _figure_writer.FigureWriter.wait, wait=True)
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
rc = resource.getrusage(resource.RUSAGE_CHILDREN)
print(json.dumps({"status": status, "wall_s": wall, "cpu_s": ru.ru_utime + ru.ru_stime - cpu0,
                  "worker_cpu_s": rc.ru_utime + rc.ru_stime, **{k + "_s": v for k, v in spent.items()}}))
"""


def speed_index() -> float:
    """Seconds of a plain Python loop of 2e6 additions: this machine's speed at the moment (smaller is faster)."""
    t0 = time.perf_counter()
    total = 0
    for i in range(2_000_000):
        total += i
    return time.perf_counter() - t0


def run_one(argv: list[str], workers: int | None = None) -> dict[str, float]:
    """Runs one workflow in a child process (with ``workers`` figure workers, None: the default); returns its wall
    time, CPU time, core and figure time, and the whole command's time in a second process (seconds)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT / "python"),
           **({} if workers is None else {"RESETBAND_FIGURE_WORKERS": str(workers)})}  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        speed = speed_index()
        load_before = os.getloadavg()[0]
        proc = subprocess.run([sys.executable, "-c", CHILD, json.dumps([*argv, "--out", f"{tmp}/out"])],
                              capture_output=True, text=True, check=False, env=env)  # fmt: skip
        if proc.returncode != 0:
            raise RuntimeError(f"{argv} failed:\n{proc.stderr}")
        result = json.loads(proc.stdout.strip().splitlines()[-1])
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "resetband", *argv, "--out", f"{tmp}/command"], capture_output=True,
                       check=True, env=env)  # fmt: skip
        result["command_s"] = time.perf_counter() - t0
        result["load_1min"] = 0.5 * (load_before + os.getloadavg()[0])
        result["speed_s"] = speed
        return result


def main() -> None:
    """Runs the workflows and prints one table row each."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--only", nargs="*", choices=list(WORKFLOWS), help="workflows to run (default: all)")
    parser.add_argument("--repeat", type=int, default=1, help="runs per workflow; the fastest is reported")
    parser.add_argument("--workers", type=int, help="figure worker processes (default: resetband's default)")
    parser.add_argument("--json", help="also write the rows to this file")
    args = parser.parse_args()
    names = args.only or list(WORKFLOWS)
    print(f"{'workflow':16s} {'wall s':>8s} {'cpu s':>8s} {'worker cpu s':>12s} {'core s':>8s} {'core %':>7s} "
          f"{'figures s':>9s} {'command s':>9s} {'load 1m':>8s} {'speed s':>8s}")  # fmt: skip
    rows = {}
    for name in names:
        runs = [run_one(WORKFLOWS[name], args.workers) for _ in range(args.repeat)]
        best = min(runs, key=lambda r: r["wall_s"])
        best["command_s"] = min(r["command_s"] for r in runs)
        rows[name] = best
        share = 100 * best["core_s"] / best["wall_s"]
        print(f"{name:16s} {best['wall_s']:8.2f} {best['cpu_s']:8.2f} {best['worker_cpu_s']:12.2f} "
              f"{best['core_s']:8.2f} {share:7.1f} {best['figures_s']:9.2f} {best['command_s']:9.2f} "
              f"{best['load_1min']:8.2f} {best['speed_s']:8.3f}", flush=True)  # fmt: skip
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
