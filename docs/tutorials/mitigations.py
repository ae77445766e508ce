"""Mitigations beyond the band: every reset law of resetband.reset on the mass example, compared where the
quantization-induced resets hurt (50 rad/s) and where the reset action is wanted (the crossover).

The paper's mass example (Table "Settingsmass"): plant 1/s^2, CgLp-PID at 150 Hz, 10 kHz, a 5 mm / 2**9 encoder
(q = 9.77 um) and a 5 mm sine reference. Each law is passed to rb.sweep as reset={name: law}, so every law runs on
the same loop, the same reference and the same steady-state window.
"""

import math

import matplotlib.pyplot as plt
import numpy as np

import resetband as rb

ex = rb.examples.mass()
loop = ex.loop()  # quantized sensor, zero-crossing resets
q = ex.quantizer.q
w_c = rb.crossover(ex.plant, ex.controller)  # crossover of the describing-function loop (rad/s)
A = ex.amplitude

# --- 1. The laws ----------------------------------------------------------------------------------------------------
# The reset band of the tuning tutorial: the smallest band verified reset-free at 50 rad/s.
band = rb.tune_delta(loop, rb.Sine(A, 50.0), periods=20).delta
lowpass = rb.tf([1.0], [1.0 / w_c, 1.0])  # first-order low-pass at the crossover, for the shaped trigger
kalman = rb.kalman_observer(ex.plant, ex.fs, process_std=1.0)  # 1 N rms force noise; q^2/12 from the loop's encoder
laws = {
    "zero crossing": rb.ZeroCrossing(),
    "reset band": rb.ResetBand(band),
    "hysteresis": rb.HysteresisBand(delta_on=q, delta_off=2 * q),  # re-arms only beyond two quantization steps
    "adaptive band": rb.AdaptiveBand(kappa=1.0, window=0.05),  # the recent peak outside the band, over 50 ms
    "time-regularized": rb.TimeRegularized(rb.ZeroCrossing(), tau=2e-3),  # at least 2 ms between resets
    "shaped (low-pass)": rb.Shaped(rb.ZeroCrossing(), lowpass),  # decides on the filtered error
    "observer (Kalman)": rb.ObserverTrigger(rb.ZeroCrossing(), kalman),  # decides on r - y_hat
    "no reset (BLS)": rb.NoReset(),
}

# --- 2. At 50 rad/s and at the crossover: S_sigma and resets per period --------------------------------------------
res = rb.sweep(loop, omega=[50.0, w_c], amplitude=A, reset=laws)
s_db, rpp = 20 * np.log10(res["s"]), res["resets_per_period"]  # shape (omega, reset)
print(f"band {band * 1e6:.2f} um; crossover {w_c:.0f} rad/s ({w_c / (2 * math.pi):.0f} Hz)")
print(f"{'law':<20} {'50 rad/s':>22} {'crossover':>22}")
for j, name in enumerate(laws):
    print(f"{name:<20} {s_db[0, j]:7.1f} dB {rpp[0, j]:5.1f} resets {s_db[1, j]:7.1f} dB {rpp[1, j]:5.1f} resets")

# --- 3. S_sigma against frequency for every law ---------------------------------------------------------------------
omega = np.geomspace(10.0, 3000.0, 12)
curves = rb.sweep(loop, omega=omega, amplitude=A, reset=laws)
curves.plot(resets=True).savefig("mitigations_s_sigma.png", dpi=100)

# --- 4. Each law's parameter: what it trades at 50 rad/s against the crossover -----------------------------------
scan = {f"tau = {t * 1e3:g} ms": rb.TimeRegularized(rb.ZeroCrossing(), tau=t) for t in (1e-3, 2e-3, 4e-3, 8e-3)}
scan |= {f"kappa = {k:g}": rb.AdaptiveBand(kappa=k, window=0.05) for k in (0.5, 0.8, 1.0)}
scan |= {f"delta_off = {n} q": rb.HysteresisBand(delta_on=0.0, delta_off=n * q) for n in (1, 2)}
scan |= {f"process_std = {p:g} N": rb.ObserverTrigger(rb.ZeroCrossing(), rb.kalman_observer(ex.plant, ex.fs, p))
         for p in (0.1, 10.0, 100.0)}  # fmt: skip
res = rb.sweep(loop, omega=[50.0, w_c], amplitude=A, reset=scan)
s_db, rpp = 20 * np.log10(res["s"]), res["resets_per_period"]
for j, name in enumerate(scan):
    print(f"{name:<20} {s_db[0, j]:7.1f} dB {rpp[0, j]:5.1f} resets {s_db[1, j]:7.1f} dB {rpp[1, j]:5.1f} resets")

# --- 5. With measurement noise: 3 um rms before the encoder, the worst of four seeds ---------------------------
noisy = loop.with_(noise_std=3e-6)  # the Kalman observer's measurement noise becomes q^2/12 + (3 um)^2
robust = laws | {"hysteresis, 3 q": rb.HysteresisBand(delta_on=q, delta_off=3 * q)}
worst = rb.sweep(noisy, omega=50.0, amplitude=A, reset=robust, seed=range(4)).reduce("seed", "max")
for name, s, r in zip(robust, 20 * np.log10(worst["s"]), worst["resets_per_period"], strict=True):
    print(f"noisy, {name:<20} {s:7.1f} dB {r:5.1f} resets (worst seed)")

# --- 6. The steady state at 50 rad/s: zero crossing, hysteresis, observer -----------------------------------------
fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 7))
for ax, name in zip(axes, ("zero crossing", "hysteresis", "observer (Kalman)"), strict=True):
    # 20 periods to settle, then the two periods of the S_sigma window (the metrics' default window)
    run = loop.with_(reset=laws[name]).simulate(rb.Sine(A, 50.0), duration=22 * 2 * math.pi / 50.0)
    rb.plotting.time_response_plot(run, ax=ax, label=name, window=True)
    print(f"{name}: {int(run.metrics['resets_window'])} resets in the last two periods")
fig.savefig("mitigations_time_response.png", dpi=100)
