"""Deploy the tuned controller: the mass example's CgLp-PID with the band switched on mid-run, written as C for a
real-time target, its port checked by the generated harness, and the same controller stepped from Python against a
plant resetband does not model (a mass with Coulomb friction), as in hardware-in-the-loop.

The paper's mass example (Table "Settingsmass"): plant 1/s^2, CgLp-PID at 150 Hz, 10 kHz, a 5 mm / 2**9 encoder
(q = 9.77 um) and a 5 mm sine reference at 50 rad/s.
"""

import shutil
import subprocess

import matplotlib.pyplot as plt
import numpy as np

import resetband as rb

ex = rb.examples.mass()
ref = rb.Sine(ex.amplitude, 50.0)

# --- 1. The tuned loop: zero crossing, then the verified band from t = 1 s (the paper's experiment) -------------
band = rb.tune_delta(ex.loop(), ref, periods=20).delta
loop = ex.loop(reset=rb.Schedule([(0.0, rb.ZeroCrossing()), (1.0, rb.ResetBand(band))]))
print(f"verified band {band * 1e6:.1f} um, switched on at t = 1 s")

# --- 2. The C code ------------------------------------------------------------------------------------------------
exp = rb.export_c(loop, "controller", reference=ref, duration=2.0)  # the vectors: the 5 mm, 50 rad/s run
print(f"wrote {', '.join(p.name for p in exp.files)}: {exp.code_bytes} bytes, {exp.code_lines} lines of C99")
for code, law in enumerate(exp.laws):
    print(f"  law {code}: {law}")
print(f"  the harness switches with rb_controller_set_law at (sample, law) {exp.switches}")

# --- 3. Check the port: compile the harness as the target's toolchain would, and run it -------------------------
cc = shutil.which("cc")
if cc is None:
    print("no C compiler here: compile controller/rb_controller.c and rb_controller_test.c on the target")
else:
    flags = ["-std=c99", "-O2", "-ffp-contract=off", "-Wall", "-Wextra", "-pedantic"]
    subprocess.run([cc, *flags, "rb_controller.c", "rb_controller_test.c", "-o", "check"], cwd="controller", check=True)
    out = subprocess.run(["./check", "rb_controller_vectors.csv", "u_c.txt"], cwd="controller", capture_output=True,
                         text=True)  # fmt: skip
    print(out.stdout.splitlines()[-1])  # PASS/FAIL, the largest relative deviation

# --- 4. Co-simulation: the same controller against a plant with friction ----------------------------------------
# rb.Controller runs the kernel's own controller step: given the encoder's reading it returns u[k]. Here the plant
# is a 1 kg mass with 0.5 N Coulomb friction (smoothed over 1 um/s), integrated with 20 sub-steps per sample.
ctrl = rb.Controller(loop)
fs, n = ex.fs, int(2.0 * ex.fs)
h = 1.0 / fs / 20
x = v = 0.0
t = np.arange(n) / fs
r = ref(t)
y_cosim = np.empty(n)
for k in range(n):
    y_cosim[k] = x
    y_meas = float(ex.quantizer.apply(x))  # the encoder (hardware)
    u = ctrl.step(r[k], y_meas)
    for _ in range(20):  # zero-order hold over the sample
        v += h * (u - 0.5 * np.tanh(v / 1e-6))
        x += h * v
print(f"co-simulation with friction: {ctrl.n_resets} resets; max |e| in the last period with the band "
      f"{np.max(np.abs(r - y_cosim)[-1257:]) * 1e6:.1f} um")  # fmt: skip

sim = loop.simulate(ref, 2.0)  # resetband's own loop, without friction
print(f"resetband's loop without friction: {sim.n_resets} resets; max |e| in the last period "
      f"{np.max(np.abs(sim.e)[-1257:]) * 1e6:.1f} um")  # fmt: skip
fig, ax = plt.subplots(figsize=(7, 3.5))
ax.plot(sim.t, 1e6 * sim.e, label="resetband's loop (no friction)")
ax.plot(t, 1e6 * (r - y_cosim), label="co-simulation with friction", alpha=0.8)
ax.axvline(1.0, color="k", lw=0.8, ls=":")
ax.set(xlabel="t (s)", ylabel="e (um)", title="Zero crossing, then the verified band from t = 1 s")
ax.legend()
fig.tight_layout()
fig.savefig("deploy_cosimulation.png", dpi=120)
