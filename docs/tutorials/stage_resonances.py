"""A stage with resonances: why a plain CgLp-PID goes unstable, notches by hand, and shape_loop.

The measurement is examples/flexible_frf.csv: a 2 kg stage with a collocated antiresonance/resonance pair at
300/420 Hz and a non-collocated mode at 1.1 kHz, measured through the drive at 10 kHz (1.5 samples of delay) with
1 % noise (examples/make_flexible_frf.py wrote it from resetband.examples.flexible()). Target: crossover 100 Hz,
DF phase margin 60 deg, gamma = 0.5.
"""

import math
import warnings
from pathlib import Path

import resetband as rb

CSV = Path(__file__).resolve().parents[2] / "examples" / "flexible_frf.csv"
data = rb.FrequencyResponse.from_csv(CSV)
true = rb.examples.flexible()  # the model behind the data: to check the result independently
wc, pm, gamma, fs, delay = 2 * math.pi * 100, 60.0, 0.5, 10e3, 1
data.plot(hz=True).savefig("resonances_frf.png", dpi=100)

# --- 1. The plain design meets its targets and is unstable -------------------------------------------------------
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always", rb.UnstableDesignWarning)
    plain = rb.design_cglp_pid(data, wc, pm, gamma=gamma)
print(plain)
print("warning:", caught[0].message if caught else "none")
print("on the true plant, sampled:", rb.sampled_stability(true.plant, plain.controller, fs, delay))

# --- 2. Notches by hand: the filters enter the gain and the lead budget ------------------------------------------
notches = [rb.notch(420.0, 0.01, 0.26, hz=True), rb.notch(1100.0, 0.01, 0.1, hz=True)]
by_hand = rb.design_cglp_pid(data, wc, pm, gamma=gamma, filters=notches)
print("by hand:", by_hand.verdicts[0], f"| BLS crossovers: {by_hand.bls_margins.crossovers.size}")

# --- 3. shape_loop chooses the filters and says why --------------------------------------------------------------
shaped = rb.shape_loop(data, wc, pm, gamma=gamma, fs=fs, delay=delay)
for step in shaped.steps:
    print(step)
for m in (shaped.bls_margins, shaped.df_margins):
    print(f"{m.label}: {m.crossovers.size} crossover(s), modulus margin {m.modulus_margin:.3f}; {m.verdict}")
shaped.bls_margins.plot(hz=True).savefig("resonances_shaped_margins.png", dpi=100)

# --- 4. The check on the true plant: continuous and sampled with the delay ---------------------------------------
print(rb.margins(true.plant, shaped.controller, "bls").verdict)
sampled = rb.sampled_stability(true.plant, shaped.controller, fs, delay)
print(sampled)
assert sampled.stable
