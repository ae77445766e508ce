"""Your own stage from a transfer function: model, controller, loop, S_sigma.

A flexure-guided stage: moving mass m = 0.5 kg on flexures of stiffness k = 200 N/m with damping c = 1 N s/m,
driven by a Lorentz actuator (1 N per unit of controller output), measured by a 50 nm encoder at 10 kHz.
"""

import math

import numpy as np

import resetband as rb

# --- 1. The plant: P(s) = 1 / (m s^2 + c s + k), in m per N ---------------------------------------------------
m, c, k = 0.5, 1.0, 200.0
plant = rb.tf([1.0], [m, c, k])
print("plant poles (rad/s):", np.round(plant.poles(), 2))

# --- 2. A CgLp-PID for a 100 Hz crossover, with the paper's ratios (Table "Settingsmass" scaled) ---------------
wc = 2 * math.pi * 100.0  # wanted crossover (rad/s)
a = 1.78  # derivative lead: wd = wc / a, wt = wc a
shape = dict(wi=wc / 10, wd=wc / a, wt=wc * a, wra=0.17 * wc, wr=0.183 * wc, wf=10 * wc, gamma=0.5)
unit_gain = rb.cglp_pid(K=1.0, **shape)
# The describing function is linear in the output gain, so one division puts |L_DF(j wc)| = 1:
K = rb.calibrate_gain(plant, unit_gain, wc, method="df")
controller = rb.cglp_pid(K=K, **shape)
print(f"K = {K:.4g}")
print(f"crossover (SIDF loop) = {rb.crossover(plant, controller) / (2 * math.pi):.1f} Hz")
print(f"phase margin: SIDF {rb.phase_margin(plant, controller):.1f} deg, "
      f"BLS {rb.phase_margin(plant, controller, method='bls'):.1f} deg")  # fmt: skip

# --- 3. The open loop, BLS and SIDF -------------------------------------------------------------------------------
fig = rb.plotting.open_loop_plot(plant, controller, np.geomspace(10.0, 1e5, 300))
fig.savefig("own_stage_open_loop.png", dpi=100)

# --- 4. Stability: the H_beta condition (sufficient, not necessary) ----------------------------------------------
hb = rb.hbeta(plant, controller)
print("H_beta:", "certificate found" if hb.stable else hb.reason)

# --- 5. The sampled-data loop with the encoder -------------------------------------------------------------------
encoder = rb.Quantizer(50e-9)  # 50 nm, rounding
loop = rb.Loop(plant, controller, fs=10e3, quantizer=encoder)

# One run: a 100 um sine at 5 Hz, 2 s; the trajectories are recorded.
run = loop.simulate(rb.Sine(100e-6, 2 * math.pi * 5.0), duration=2.0)
print(f"5 Hz: max |e| = {run.metrics['max_abs_e'] * 1e9:.0f} nm over the last two periods, "
      f"{run.n_resets} resets in the run")  # fmt: skip
run.plot(unit="nm").savefig("own_stage_time_response.png", dpi=100)

# --- 6. S_sigma against frequency: ideal sensor, encoder, and the base linear loop -------------------------------
omega = np.geomspace(2 * math.pi * 1.0, 2 * math.pi * 300.0, 12)
curves = [
    loop.with_(quantizer=None).s_sigma(omega, 100e-6, label="ideal sensor"),
    loop.s_sigma(omega, 100e-6, label="50 nm encoder, zero crossing"),
    loop.with_(reset=rb.NoReset()).s_sigma(omega, 100e-6, label="no reset (BLS)"),
]
rb.plotting.s_sigma_plot(curves, resets=True).savefig("own_stage_s_sigma.png", dpi=100)
for w, s_ideal, s_enc, rpp in zip(omega, curves[0].s_db, curves[1].s_db, curves[1].resets_per_period, strict=True):
    print(f"{w / (2 * math.pi):7.1f} Hz  S_sigma ideal {s_ideal:6.1f} dB, encoder {s_enc:6.1f} dB, "
          f"{rpp:5.1f} resets/period")  # fmt: skip

# --- 7. The same loop as a config file for `resetband tune own_stage.toml` ---------------------------------------
from pathlib import Path  # noqa: E402

from resetband.config import load_config  # noqa: E402

cfg = load_config(Path(__file__).with_name("own_stage.toml"))
print(cfg.summary())
wc_toml = rb.crossover(cfg.loop.plant, cfg.loop.controller)
assert abs(wc_toml / wc - 1) < 1e-3, "the TOML file describes the loop built above"
