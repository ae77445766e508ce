"""A stage whose resonance moves over the stroke: margins on every position, the worst named, one reset band
verified on all of them in one batched sweep."""

import math

import numpy as np

import resetband as rb

ex = rb.examples.mass()


def stage_at(f_res_hz: float, m: float = 1.0) -> rb.StateSpace:
    """A moving mass m (kg) with a non-collocated resonance (zeta = 0.02) at f_res_hz, above the 150 Hz crossover."""
    wr = 2 * math.pi * f_res_hz
    return rb.tf([wr**2], np.polymul([m, 0.0, 0.0], [1.0, 0.04 * wr, wr**2]))


# 9 positions over the stroke: the resonance moves from 1350 Hz to 1650 Hz (+-10 %)
f_res = 1500.0 * (1 + np.linspace(-0.1, 0.1, 9))
positions = rb.PlantSet([stage_at(f) for f in f_res], labels=[f"x{i}" for i in range(9)])
print(positions)

# margins on every position and the worst, naming the position
m = rb.margins(positions, ex.controller)
print(m)

# one band for the whole stroke: the largest Lemma 2 band over the set, with a safety factor of 2
rule = rb.delta_lemma2(positions, ex.controller, ex.amplitude, 50.0, ex.quantizer.q, k=2.0)
print(rule)

# verified on every position in one batched core call: the set is the sweep's plant axis
loops = ex.loop().with_(plant=positions)
check = loops.sweep(omega=[10.0, 25.0, 50.0], amplitude=ex.amplitude, delta=rule.delta)
print("resets per period (omega x position):")
print(check["resets_per_period"])
print("worst S_sigma over the stroke (dB):", np.round(check.reduce("plant", "max").s_db, 2))

# parameter uncertainty instead: mass +-10 % (uniform) and the resonance 1500 Hz +- 5 % (normal), 20 draws
spread = rb.uncertain(lambda m, f: stage_at(f, m), n=20, seed=1, m=(0.9, 1.1), f=rb.normal(1500.0, 75.0))
mc = rb.margins(spread, ex.controller)
print(f"Monte Carlo: worst phase margin {mc.phase_margin:.1f} deg on draw {mc.phase_margin_plant} "
      f"(m = {spread.samples['m'][mc.phase_margin_plant]:.3f} kg)")  # fmt: skip

m.plot(hz=True).savefig("plant_set_margins.png", dpi=100)
