"""Your own stage from a measured FRF: the data, margins on the data, a fitted model, the band tuned on the fit.

The measurement is examples/stage_frf.csv: the frequency response of the paper's precision stage from 1 Hz to
2 kHz (300 points, columns freq_hz, mag_db, phase_deg) with 1 % noise, as a network analyser would give it
(examples/make_stage_frf.py wrote it from the paper's model). The controller is the paper's CgLp-PID at 150 Hz,
the encoder 10 nm at 10 kHz, the reference 30 um at 7.9 Hz.
"""

import math
from pathlib import Path

import numpy as np

import resetband as rb

CSV = Path(__file__).resolve().parents[2] / "examples" / "stage_frf.csv"

# --- 1. The data: a CSV file with a header row, or arrays you already have ---------------------------------------
data = rb.FrequencyResponse.from_csv(CSV)  # freq_hz or omega; re, im or mag, phase_deg or mag_db, phase_deg
print(data)
# The same data from arrays: rb.frd takes omega (rad/s) and the complex response P(j omega).
freq_hz, mag_db, phase_deg = np.loadtxt(CSV, delimiter=",", skiprows=2, unpack=True)
same = rb.frd(2 * math.pi * freq_hz, 10 ** (mag_db / 20) * np.exp(1j * np.radians(phase_deg)), name="stage")
assert np.allclose(same.response, data.response, rtol=1e-12, atol=0)
data.plot().savefig("own_stage_frf_data.png", dpi=100)

# --- 2. Margins on the data: every crossing of the measured open loop -------------------------------------------
ex = rb.examples.stage()  # the paper's CgLp-PID (K = 16.41, wc = 150 Hz), 10 kHz, 10 nm encoder
controller = ex.controller
on_data = rb.margins(data, controller)  # the describing-function loop P(j w) H_1(j w), within the measured range
print(on_data)
print(rb.margins(data, controller, method="bls"))
on_data.plot(hz=True).savefig("own_stage_frf_margins.png", dpi=100)

# --- 3. A model for simulation: relaxed vector fitting, order 2 (a mass on a spring) -----------------------------
model = rb.fit(data, order=2)  # integrators and relative degree from the data's slopes (here 0 and 2)
print(model)
print("fitted poles (rad/s):", np.round(model.poles, 4))
model.plot().savefig("own_stage_frf_fit.png", dpi=100)

# --- 4. Margins on the data against margins on the fit ----------------------------------------------------------
on_fit = rb.margins(model.system, controller)
print(f"crossover: data {on_data.crossover / (2 * math.pi):.2f} Hz, fit {on_fit.crossover / (2 * math.pi):.2f} Hz; "
      f"phase margin: data {on_data.phase_margin:.2f} deg, fit {on_fit.phase_margin:.2f} deg")  # fmt: skip

# --- 5. The band: Lemma 2 on the data, the simulation-verified band on the fit -----------------------------------
w_ref = 2 * math.pi * 7.9
reference = rb.Sine(30e-6, w_ref)
rule = rb.delta_lemma2(data, controller, amplitude=30e-6, omega_s=w_ref, q=ex.quantizer.q)
rule_fit = rb.delta_lemma2(model.system, controller, amplitude=30e-6, omega_s=w_ref, q=ex.quantizer.q)
loop = ex.loop().with_(plant=model.system)  # simulation needs a model: the fit
tuned = rb.tune_delta(loop, reference, periods=20)
print(f"Lemma 2: {rule.delta * 1e9:.1f} nm on the data, {rule_fit.delta * 1e9:.1f} nm on the fit; "
      f"verified on the fit: {tuned.delta * 1e9:.1f} nm")  # fmt: skip

# --- 6. S_sigma on the fitted loop: zero crossing, the verified band, the linear loop ----------------------------
w_c = 2 * math.pi * 150.0
omega = np.sort(np.concatenate([np.geomspace(2 * math.pi * 1.0, 2 * math.pi * 300.0, 9), [w_ref, w_c]]))
curves = [
    loop.s_sigma(omega, 30e-6, label="zero crossing"),
    loop.with_(reset=rb.ResetBand(tuned.delta)).s_sigma(omega, 30e-6, label=f"band {tuned.delta * 1e9:.0f} nm"),
    loop.with_(reset=rb.NoReset()).s_sigma(omega, 30e-6, label="no reset (BLS)"),
]
rb.plotting.s_sigma_plot(curves, resets=True, hz=True).savefig("own_stage_frf_s_sigma.png", dpi=100)
for w in (w_ref, w_c):
    i = int(np.flatnonzero(omega == w)[0])
    print(f"{w / (2 * math.pi):5.1f} Hz: " + ", ".join(
        f"{c.label} {c.s_db[i]:.1f} dB ({c.resets_per_period[i]:.0f} resets/period)" for c in curves))  # fmt: skip
