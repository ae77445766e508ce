"""Plant sets: the speed of a plant sweep against a band sweep per run-step, and the whole robust workflow against
the per-plant loop in Python.

The plants are a flexible stage: a 1 kg moving mass with a non-collocated resonance (zeta = 0.02) at 1500 Hz
moving +-10 % over the stroke, under the mass example's CgLp-PID (150 Hz crossover, fs = 10 kHz, 5 mm / 2**9
encoder). Both sweeps run the same number of scenarios of the same length on 4th-order plants:

- band sweep: the nominal plant, ``n`` bands x ``n`` frequencies;
- plant sweep: ``n`` plants x ``n`` frequencies at one band (each SIMD batch then carries different plants).

The per-run-step time is ``core_time / run_steps`` (best of ``--repeats``, the two interleaved); the target is a
ratio within 1.3.

The robust workflow: ``margins(set)``, ``delta_lemma2(set)`` and one ``LoopSet.sweep`` verifying the band on every
plant over a frequency grid, against the same analyses and ``Loop.s_sigma`` called plant by plant in a Python loop.

Run: ``python benches/bench_plantset.py [--quick] [--repeats N]``.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

import resetband as rb

EX = rb.examples.mass()


def flexible(f_res_hz: float, zeta: float = 0.02) -> rb.StateSpace:
    """``1 / s^2`` times ``w_r^2 / (s^2 + 2 zeta w_r s + w_r^2)``."""
    wr = 2 * math.pi * f_res_hz
    return rb.tf([wr**2], np.polymul([1.0, 0.0, 0.0], [1.0, 2 * zeta * wr, wr**2]))


def best(f: Callable[[], Any], repeats: int) -> tuple[float, Any]:
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t0)
    return min(times), out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer scenarios and shorter runs")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    n = 8 if args.quick else 16
    duration = 0.5 if args.quick else 1.0
    positions = rb.PlantSet([flexible(1500.0 * (1 + x)) for x in np.linspace(-0.1, 0.1, n)])
    loop = EX.loop().with_(plant=positions.nominal)
    omegas = np.geomspace(20.0, 400.0, n)
    deltas = np.linspace(10e-6, 40e-6, n)
    band_core, plant_core = [], []
    for _ in range(args.repeats):  # interleaved: the machine's load affects both alike
        b = rb.sweep(loop, omega=omegas, amplitude=EX.amplitude, delta=deltas, duration=duration, progress=False)
        p = rb.sweep(loop, omega=omegas, amplitude=EX.amplitude, delta=25e-6, plant=positions, duration=duration,
                     progress=False)  # fmt: skip
        band_core.append(b.attrs["core_time"] / b.attrs["run_steps"])
        plant_core.append(p.attrs["core_time"] / p.attrs["run_steps"])
    tb, tp = min(band_core), min(plant_core)
    print(f"scenarios per sweep: {n * n}, run-steps: {b.attrs['run_steps']}")
    print(f"band sweep : {tb * 1e9:.2f} ns per run-step (core)")
    print(f"plant sweep: {tp * 1e9:.2f} ns per run-step (core)")
    print(f"ratio plant / band: {tp / tb:.3f} (target <= 1.3)")

    nine = rb.PlantSet([flexible(1500.0 * (1 + x)) for x in np.linspace(-0.1, 0.1, 9)])
    base = EX.loop()
    w = np.geomspace(20.0, 300.0, 6 if args.quick else 12)
    q, amp = EX.quantizer.q, EX.amplitude

    def robust() -> float:
        rb.margins(nine, EX.controller)
        rule = rb.delta_lemma2(nine, EX.controller, amp, 50.0, q, k=2.0)
        res = base.with_(plant=nine, reset=rb.ResetBand(rule.delta)).s_sigma(w, amp)
        return float(res.reduce("plant", "max")["s"].max())

    def per_plant() -> float:
        worst = 0.0
        bands = []
        for p in nine:
            rb.margins(p, EX.controller)
            bands.append(rb.delta_lemma2(p, EX.controller, amp, 50.0, q, k=2.0).delta)
        for p in nine:
            worst = max(worst, float(base.with_(plant=p, reset=rb.ResetBand(max(bands))).s_sigma(w, amp).s.max()))
        return worst

    delta = rb.delta_lemma2(nine, EX.controller, amp, 50.0, q, k=2.0).delta
    t_set_sweep, _ = best(lambda: base.with_(plant=nine, reset=rb.ResetBand(delta)).s_sigma(w, amp), args.repeats)
    t_loop_sweep, _ = best(
        lambda: [base.with_(plant=p, reset=rb.ResetBand(delta)).s_sigma(w, amp) for p in nine], args.repeats
    )
    print(f"simulations alone: one LoopSet.s_sigma {t_set_sweep:.3f} s; Loop.s_sigma per plant {t_loop_sweep:.3f} s "
          f"(x {t_loop_sweep / t_set_sweep:.2f})")  # fmt: skip
    t_robust, s_robust = best(robust, args.repeats)
    t_loop, s_loop = best(per_plant, args.repeats)
    assert s_robust == s_loop, (s_robust, s_loop)
    print(f"robust workflow (9 plants, {w.size} frequencies): {t_robust:.3f} s; per-plant Python loop: {t_loop:.3f} s "
          f"(x {t_loop / t_robust:.2f}); worst S_sigma equal: {s_robust:.6g}")  # fmt: skip
    flexible_example(args.repeats if not args.quick else 1)
    return 0


def moved(x: float) -> rb.StateSpace:
    """resetband.examples.flexible_plant() with its 300/420 Hz pair moved by the factor 1 + x."""
    old = dict(rb.examples.FLEXIBLE)
    rb.examples.FLEXIBLE.update(f_anti=old["f_anti"] * (1 + x), f_res=old["f_res"] * (1 + x))
    try:
        return rb.examples.flexible_plant()
    finally:
        rb.examples.FLEXIBLE.update(old)


def flexible_example(repeats: int) -> None:
    """The flexible-stage example with its resonance moving +-10 % over 9 positions: the design shaped on the set,
    margins per position and the worst, the band verified on all, against the same analyses plant by plant."""
    ex = rb.examples.flexible()
    positions = rb.PlantSet([moved(x) for x in np.linspace(-0.1, 0.1, 9)])
    t0 = time.perf_counter()
    d = rb.shape_loop(positions, ex.omega_c, 60.0, 0.5, fs=ex.fs, delay=ex.delay)
    t_design = time.perf_counter() - t0
    print(f"flexible example, 9 positions (420 Hz +-10 %): shape_loop on the set {t_design:.1f} s")
    for w in d.widened:
        centres = ", ".join(f"{f.params['omega'] / (2 * math.pi):.1f}" for f in w.widened)
        print(f"  notch {w.nominal.params['omega'] / (2 * math.pi):.1f} Hz -> {centres} Hz (resonance "
              f"{w.spread[0] / (2 * math.pi):.1f}..{w.spread[1] / (2 * math.pi):.1f} Hz)")  # fmt: skip
    w = np.geomspace(5.0, 50.0, 6)  # the band must keep the loop reset-free up to omega_s = 50 rad/s
    factors = np.array([1.0, 1.5, 2.0, 3.0, 4.0, 6.0])
    base = ex.loop().with_(controller=d.controller)

    def verified(res: Any, rule_delta: float) -> float:
        """The smallest band of the grid with no steady-state reset at any frequency (and plant)."""
        worst = res.reduce("omega", "max")
        if "plant" in worst.dims:
            worst = worst.reduce("plant", "max")
        ok = np.flatnonzero(worst["resets_per_period"] == 0)
        return float(factors[ok[0]] * rule_delta) if ok.size else math.nan

    def robust() -> tuple[Any, Any, float]:
        m = rb.margins(positions, d.controller)
        rule = rb.delta_lemma2(positions, d.controller, ex.amplitude, 50.0, ex.quantizer.q, k=2.0, fs=ex.fs)
        grid = base.with_(plant=positions).sweep(omega=w, amplitude=ex.amplitude, delta=factors * rule.delta)
        return m, rule, verified(grid, rule.delta)

    def per_plant() -> float:
        bands = []
        for p in positions:
            rb.margins(p, d.controller)
            rule = rb.delta_lemma2(p, d.controller, ex.amplitude, 50.0, ex.quantizer.q, k=2.0, fs=ex.fs)
            grid = rb.sweep(base.with_(plant=p), omega=w, amplitude=ex.amplitude, delta=factors * rule.delta)
            bands.append(verified(grid, rule.delta))
        return max(bands)

    t_robust, (m, rule, band) = best(robust, repeats)
    t_loop, band_loop = best(per_plant, repeats)
    assert band == band_loop, (band, band_loop)
    print("  position  PM (deg)  GM (dB)  modulus margin")
    for lab, mm in zip(m.labels, m, strict=True):
        print(f"  {lab:>8} {mm.phase_margin:9.2f} {mm.gain_margin:8.2f} {mm.modulus_margin:10.3f}")
    worst = (
        f"PM {m.phase_margin:.2f} deg on {m.phase_margin_plant}, GM {m.gain_margin:.2f} dB on {m.gain_margin_plant}, "
        f"modulus margin {m.modulus_margin:.3f} on {m.modulus_margin_plant}"
    )
    print(f"  worst: {worst}; {m.verdict}")
    print(f"  Lemma 2 band (k = 2) {rule.delta * 1e9:.1f} nm (largest on {rule.plant}); the smallest of "
          f"{factors.tolist()} x that reset-free on all 9 positions at {w.size} frequencies up to 50 rad/s: "
          f"{band * 1e9:.1f} nm")  # fmt: skip
    print(f"  analyses + verification: on the set {t_robust:.2f} s, plant by plant in Python {t_loop:.2f} s "
          f"(x {t_loop / t_robust:.2f})")  # fmt: skip


if __name__ == "__main__":
    raise SystemExit(main())
