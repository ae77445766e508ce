"""Monte Carlo over noise seeds and bands: how robust is a band to measurement noise?

The paper's mass example with Gaussian measurement noise of 2 um rms added before the 9.77 um encoder. One call
to ``rb.sweep`` runs every (band, seed) pair on every core with the batched SIMD kernel.
"""

from concurrent.futures import ThreadPoolExecutor

import numpy as np

import resetband as rb

ex = rb.examples.mass()
noisy = ex.loop(noise_std=2e-6)  # m rms, seeded Gaussian noise before the quantizer
deltas = np.linspace(0.0, 40e-6, 17)  # m
seeds = range(32)  # 32 independent noise realizations

# --- 1. A grid: band x seed at one reference (5 mm at 50 rad/s, S_sigma's steady-state window) -----------------
res = rb.sweep(noisy, omega=50.0, amplitude=ex.amplitude, delta=deltas, seed=seeds)
print(res)  # dims (delta, seed)
s_db = res.s_db  # shape (17, 32): S_sigma in dB per band and seed
resets = res["resets_per_period"]
print(f"{res.attrs['n_scenarios']} runs, {res.attrs['run_steps']:.3g} run-steps in {res.attrs['elapsed']:.2f} s")

# --- 2. Statistics over the seeds ---------------------------------------------------------------------------------
p_reset_free = (resets == 0).mean(axis=1)  # fraction of seeds with no steady-state reset
median, p95 = np.median(s_db, axis=1), np.percentile(s_db, 95, axis=1)
for d, pr, m, hi in zip(deltas, p_reset_free, median, p95, strict=True):
    print(f"delta {d * 1e6:5.1f} um: reset-free in {pr:4.0%} of seeds, S_sigma median {m:6.1f} dB, 95% {hi:6.1f} dB")

# The smallest band that is reset-free for every seed on this grid:
robust = deltas[np.argmax(p_reset_free == 1.0)] if np.any(p_reset_free == 1.0) else np.nan
print(f"reset-free for all {len(seeds)} seeds from delta = {robust * 1e6:.1f} um")

# Lemma 2 with the noise margin: 3 sigma of the noise is added to the band.
rule = rb.delta_lemma2(ex.plant, ex.controller, ex.amplitude, 50.0, ex.quantizer.q, noise_rms=2e-6)
print(f"Lemma 2 with a 3-sigma noise margin: {rule.delta * 1e6:.1f} um")

# --- 3. The same grid in long form (one row per run), e.g. for pandas: res.to_pandas() -------------------------
sel = res.sel(delta=deltas[8])  # one band, every seed
print(f"delta = {deltas[8] * 1e6:.1f} um: S_sigma over the seeds {sel.s_db.min():.1f} .. {sel.s_db.max():.1f} dB")

# --- 4. Any concurrent.futures.Executor (a Dask distributed.Client too) runs the chunks; results are identical ----
with ThreadPoolExecutor(max_workers=2) as pool:
    again = rb.sweep(noisy, omega=50.0, amplitude=ex.amplitude, delta=deltas, seed=seeds, executor=pool)
assert np.array_equal(again["s"], res["s"]), "an executor changes where the runs execute, not their results"

# --- 5. Figures: S_sigma against delta, median and 5-95 % band over the seeds ----------------------------------
import matplotlib.pyplot as plt  # noqa: E402

fig, (a0, a1) = plt.subplots(2, 1, sharex=True, figsize=(6.4, 5.0))
a0.fill_between(deltas * 1e6, np.percentile(s_db, 5, axis=1), p95, alpha=0.3, label="5-95 % over seeds")
a0.plot(deltas * 1e6, median, marker="o", markersize=3, label="median")
a0.set_ylabel("S_sigma (dB)")
a0.legend(fontsize="small")
a1.plot(deltas * 1e6, p_reset_free, marker="o", markersize=3, color="C3")
a1.set_ylabel("reset-free fraction")
a1.set_xlabel("reset band delta (um)")
fig.savefig("monte_carlo.png", dpi=100)
