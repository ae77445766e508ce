"""Tune the band and verify it: Lemma 2, the simulation-verified band, its linear range and its edge.

The paper's mass example (Table "Settingsmass"): plant 1/s^2, CgLp-PID at 150 Hz, 10 kHz, a 5 mm / 2**9 encoder
(q = 9.77 um) and a 5 mm sine reference at 50 rad/s.
"""

import numpy as np

import resetband as rb

ex = rb.examples.mass()
loop = ex.loop()  # quantized sensor, zero-crossing resets
reference = rb.Sine(ex.amplitude, 50.0)

# --- 1. The closed-form band: Lemma 2, eq. (bdelta_S): delta = k (|S_BLS(j omega_s)| |r| + q/2 + noise) ----------
rule = rb.delta_lemma2(ex.plant, ex.controller, amplitude=ex.amplitude, omega_s=50.0, q=ex.quantizer.q)
print(rule)  # every term, delta / E and the crossover

# --- 2. The simulation-verified band ------------------------------------------------------------------------------
# The smallest delta whose steady state has no resets, from three start conditions (cold, after zero-crossing
# resets, after the linear loop), verified on a window twice as long. periods=20 keeps this tutorial fast; the
# default of 50 periods is the robust choice.
tuned = rb.tune_delta(loop, reference, periods=20)
print(f"Lemma 2: {rule.delta * 1e6:.2f} um, verified: {tuned.delta * 1e6:.2f} um "
      f"({tuned.margin:.2f} x Lemma 2)")  # fmt: skip
for start, d in tuned.delta_by_start.items():
    print(f"  {start:<22} {d * 1e6:.2f} um")
tuned.plot().savefig("tune_band_search.png", dpi=100)

# A safety factor k >= 1 covers model error (the paper's delta_robust = k delta):
delta = 1.1 * tuned.delta

# --- 3. Verify: S_sigma with the band against the zero-crossing and linear loops ---------------------------------
omega = np.geomspace(10.0, 3000.0, 16)
curves = [
    loop.s_sigma(omega, ex.amplitude, label="zero crossing"),
    loop.with_(reset=rb.ResetBand(delta)).s_sigma(omega, ex.amplitude, label=f"band {delta * 1e6:.1f} um"),
    loop.with_(reset=rb.NoReset()).s_sigma(omega, ex.amplitude, label="no reset (BLS)"),
]
rb.plotting.s_sigma_plot(curves, resets=True).savefig("tune_band_s_sigma.png", dpi=100)
i50 = int(np.argmin(np.abs(omega - 50.0)))
print(f"S_sigma near 50 rad/s: zero crossing {curves[0].s_db[i50]:.1f} dB, band {curves[1].s_db[i50]:.1f} dB, "
      f"BLS {curves[2].s_db[i50]:.1f} dB")  # fmt: skip

# --- 4. The linear range of the band: up to which frequency does it keep the loop free of resets? ----------------
lr = rb.linear_range(loop, delta, ex.amplitude, np.geomspace(20.0, 120.0, 16))
print(f"reset-free up to {lr.omega_s:.1f} rad/s (Lemma 2 predicts {lr.omega_s_lemma2:.1f} rad/s)")
lr.plot().savefig("tune_band_linear_range.png", dpi=100)

# --- 5. The edge: S_sigma against delta at the reference (the paper's Fig. "Sqdelta") ----------------------------
deltas = np.linspace(0.0, 2.5 * tuned.delta, 26)
sens = rb.delta_sensitivity(loop, reference, deltas)
marks = {"Lemma 2": rule.delta, "verified": tuned.delta}
rb.plotting.delta_sensitivity_plot(sens, marks).savefig("tune_band_s_sigma_vs_delta.png", dpi=100)
edge = deltas[np.argmax(sens.resets_per_period == 0)]
print(f"smallest reset-free band on this grid: {edge * 1e6:.1f} um")
