"""``tune_delta`` at low reference frequencies on a fast loop: the run lengths of a search grow as the period.

The loop: a flexible stage sampled at 20 kHz, a 1 kg moving mass with a 1 kHz resonance (damping 0.02) above the
150 Hz crossover, ``P(s) = w_p^2 / (m s^2 (s^2 + 2 zeta w_p s + w_p^2))``, a CgLp-PID from
``design_cglp_pid(P, 2 pi 150, 45 deg)``, a 1 nm encoder (round) and 0.2 nm Gaussian sensor noise (so four noise
seeds). The search: ``tune_delta(loop, Sine(50 um, 2 pi f), verify_periods=100)`` (50-period search window,
100-period verification), as a new user would call it, for ``f`` = 3, 20 and 50 Hz, with the full windows and with
``early_stop=True`` (runs end at their first reset beyond the budget, search runs also once their window's peak has
settled), one after the other in this process.

Run: ``python benches/bench_tune_low_freq.py [--freqs 3 20 50] [--modes full early]``; prints the wall time, the
core's share, the number of core calls, the samples the core ran and the band found, with the load average beside
each.
"""

from __future__ import annotations

import argparse
import math
import os
import time

from core_timer import SPENT, reset

import resetband as rb
from resetband.design import design_cglp_pid

FS = 20e3
MASS = 1.0
W_P, ZETA = 2 * math.pi * 1000.0, 0.02


def flexible_stage_loop() -> rb.Loop:
    """The 20 kHz flexible-stage loop of the module docstring."""
    plant = rb.tf([W_P**2], [MASS, 2 * ZETA * W_P * MASS, W_P**2 * MASS, 0.0, 0.0])
    design = design_cglp_pid(plant, 2 * math.pi * 150.0, 45.0)
    return rb.Loop(plant, design.controller, FS, quantizer=rb.Quantizer(1e-9), noise_std=0.2e-9)


def main() -> None:
    """Times one search per frequency."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--freqs", type=float, nargs="*", default=[3.0, 20.0, 50.0])
    parser.add_argument("--modes", nargs="*", choices=["full", "early"], default=["full", "early"])
    args = parser.parse_args()
    loop = flexible_stage_loop()
    print(f"{'f Hz':>6s} {'mode':>6s} {'wall s':>8s} {'core %':>7s} {'calls':>6s} {'delta nm':>9s} {'verified':>9s} "
          f"{'load 1m':>8s}")  # fmt: skip
    for f in args.freqs:
        for mode in args.modes:
            reset()
            load = os.getloadavg()[0]
            t0 = time.perf_counter()
            res = rb.tune_delta(loop, rb.Sine(50e-6, 2 * math.pi * f), verify_periods=100, early_stop=mode == "early")
            wall = time.perf_counter() - t0
            load = 0.5 * (load + os.getloadavg()[0])
            print(f"{f:6g} {mode:>6s} {wall:8.1f} {100 * SPENT['core'] / wall:7.1f} {SPENT['calls']:6d} "
                  f"{res.delta * 1e9:9.3f} {res.verified!s:>9s} {load:8.2f}", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
