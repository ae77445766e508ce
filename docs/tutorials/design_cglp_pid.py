"""Design a CgLp-PID: the CgLp on its describing function, the CgLp-PID for a crossover and a phase margin, on a
model and on measured data, and the margins that check it.

The targets are the paper's: a 150 Hz crossover with 40 deg of phase margin on the describing-function loop, for
the mass example (P = 1/s^2, 10 kHz, a 5 mm / 2**9 encoder) and for the precision stage's measured FRF.
"""

import math
from pathlib import Path

import numpy as np

import resetband as rb

wc = 2 * math.pi * 150.0  # target crossover (rad/s)
pm = 40.0  # target phase margin (deg)

# --- 1. The CgLp alone: unit gain and a given phase lead at wc, on its SIDF (eq. (G)) ----------------------------
for gamma in (0.0, 0.5):
    print(f"gamma = {gamma}: a unit-gain CgLp leads by at most {rb.cglp_max_phase(gamma):.2f} deg")
cg = rb.design_cglp(wc, phase=15.0, gamma=0.0)
h1 = rb.sidf(cg.element, [wc])[0]  # an independent evaluation of the designed element's SIDF
print(f"CgLp: wra = {cg.wra:.1f}, wr = {cg.wr:.1f}, wf = {cg.wf:.1f} rad/s; "
      f"|H_1(j wc)| = {abs(h1):.12f}, arg H_1 = {math.degrees(np.angle(h1)):.9f} deg")  # fmt: skip

# --- 2. A CgLp-PID for the mass example (the TU Delft rule on the describing-function loop) ----------------------
ex = rb.examples.mass()
design = rb.design_cglp_pid(ex.plant, wc, pm, gamma=0.5)
print(design)  # the parameters, the phase budget at wc and every crossover of L_DF
design.plot().savefig("design_cglp_pid_open_loop.png", dpi=100)

# With the paper's own CgLp (Table "Settingsmass"), the rule gives the paper's derivative corners back:
paper_cglp = {"wra": 160.0, "wr": 172.0, "wf": 9420.0, "gamma": 0.5}
with_paper = rb.design_cglp_pid(ex.plant, wc, pm, cglp=paper_cglp)
p = with_paper.params
print(f"paper's CgLp: wd = {p['wd']:.1f} (table 530), wt = {p['wt']:.1f} (table 1680), "
      f"K = {p['K']:.4g} (table 6.0954e5)")  # fmt: skip

# --- 3. Check it: margins of the DF and base linear loops, the sampled loop ----------------------------------------
df = rb.margins(ex.plant, design.controller)
bls = rb.margins(ex.plant, design.controller, method="bls")
print(df)
print(f"BLS loop: crossover {bls.crossover / (2 * math.pi):.1f} Hz, phase margin {bls.phase_margin:.1f} deg")
df.plot(hz=True).savefig("design_cglp_pid_margins.png", dpi=100)
paper = rb.margins(ex.plant, ex.controller)
print(f"the paper's K: DF crossover {paper.crossover / (2 * math.pi):.1f} Hz, PM {paper.phase_margin:.1f} deg")
loop = ex.loop().with_(controller=design.controller)
print(loop.sampled_stability())  # the base linear loop as the core runs it at 10 kHz

# The designed loop against the paper's, with the encoder: S_sigma at a few frequencies
omega = np.geomspace(10.0, 3000.0, 8)
curves = [
    ex.loop().s_sigma(omega, ex.amplitude, label="paper's CgLp-PID"),
    loop.s_sigma(omega, ex.amplitude, label="designed CgLp-PID"),
]
rb.plotting.s_sigma_plot(curves, resets=True).savefig("design_cglp_pid_s_sigma.png", dpi=100)
for w, a, b in zip(omega, curves[0].s_db, curves[1].s_db, strict=True):
    print(f"{w:7.1f} rad/s: S_sigma paper {a:6.1f} dB, designed {b:6.1f} dB")

# --- 4. On measured data: the precision stage's FRF --------------------------------------------------------------
data = rb.FrequencyResponse.from_csv(Path(__file__).resolve().parents[2] / "examples" / "stage_frf.csv")
on_data = rb.design_cglp_pid(data, wc, pm)  # gamma = 0, as the paper's stage controller
on_model = rb.design_cglp_pid(rb.examples.stage().plant, wc, pm)
for name in ("K", "wd", "wt", "wra", "wr"):
    a, b = on_data.params[name], on_model.params[name]
    print(f"{name:>4}: on the data {a:10.5g}, on the model {b:10.5g} ({100 * (a / b - 1):+.2f} %)")
m = rb.margins(data, on_data.controller)  # checked on the data, within the measured range
print(f"on the data: crossover {m.crossover / (2 * math.pi):.2f} Hz, phase margin {m.phase_margin:.2f} deg, "
      f"peak |S| {m.peak_sensitivity:.3f}")  # fmt: skip
