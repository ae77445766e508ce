"""The precision-stage experiment section of :func:`~resetband.study.run_study`: the stage with sensor noise and a
floor vibration, the simulated error map against the paper's measured one, and the mitigations on the noisy stage."""

from __future__ import annotations

from functools import partial
from typing import Any

import numpy as np

from . import plotting
from .examples import Example, stage
from .reset import NoReset, ResetBand, Schedule, ZeroCrossing
from .signals import Sine
from .study_common import TWO_PI, switch_duration, tune_options
from .study_files import Study
from .study_mitigations import tune_mitigations
from .sweep import sweep_scenarios

# --- the stage experiment explained ---------------------------------------------------------------------------------
#: The paper's four measured numbers at 7.9 Hz (dB): the 10 nm encoder's S_sigma with zero crossing and with the
#: 80 nm band, and the 80 nm encoder's improvement (before / after, dB) with the 150 nm and the mistuned 100 nm band.
EXPERIMENT = {
    "10 nm, zero crossing (dB)": -43.5,
    "10 nm, band 80 nm (dB)": -52.6,
    "80 nm, improvement with the 150 nm band (dB)": 6.0,
    "80 nm, improvement with the 100 nm band (dB)": -2.0,
}
#: The floor-vibration model's band (Hz): white Gaussian force through a 2nd-order Butterworth band-pass.
FLOOR_BAND_HZ = (5.0, 50.0)


def floor_vibration(ex: Example, n: int, seed: int) -> np.ndarray:
    """A floor-vibration force at the plant input, ``n`` samples at ``ex.fs``: white Gaussian noise (numpy
    ``default_rng(seed)``) through a 2nd-order Butterworth band-pass over :data:`FLOOR_BAND_HZ` (scipy
    ``sosfilt``, 2 s of start-up discarded), scaled so that it causes an RMS true error of 1 m in the
    ideal-sensor linear loop (the error scales linearly with it: multiply by the level in m)."""
    import scipy.signal

    sos = scipy.signal.butter(2, FLOOR_BAND_HZ, btype="bandpass", fs=ex.fs, output="sos")
    lead = int(2 * ex.fs)
    force = scipy.signal.sosfilt(sos, np.random.default_rng(seed).standard_normal(n + lead))[lead:]
    lin = ex.loop(quantized=False, reset=NoReset(), disturbance=force)
    rms = lin.simulate(Sine(0.0, 1.0), n / ex.fs, record=False, window_start=1.0).metrics["rms_e"]
    return force / rms


def _experiment_grid(quick: bool) -> tuple[list[float], list[float], list[int]]:
    """Noise levels (m rms), floor-vibration levels (m rms error) and seeds of the fit."""
    if quick:
        return [0.0, 10e-9, 30e-9], [0.0, 10e-9, 40e-9], [0, 1]
    noise = [0.0, 1e-9, 2e-9, 3e-9, 5e-9, 7.5e-9, 10e-9, 15e-9, 20e-9, 30e-9]
    return noise, [0.0, 2e-9, 5e-9, 10e-9, 20e-9, 40e-9, 80e-9], [0, 1, 2, 3]


def experiment_section(st: Study) -> None:
    """The stage experiment explained: measurement noise and floor vibration fitted to the four measured numbers,
    and the mitigation that would have done best on the noisy stage."""
    ex = st.example
    w = TWO_PI * 7.9
    period = TWO_PI / w
    duration = switch_duration(st.quick)
    noises, dists, seeds = _experiment_grid(st.quick)
    setups = {"10 nm": (10e-9, [80e-9], 2.75), "80 nm": (80e-9, [150e-9, 100e-9], 3.5)}
    shapes = {s: floor_vibration(ex, int(duration * ex.fs) + 1, 1000 + s) for s in seeds}
    scen, keys = [], []
    for name, (q, deltas, t_on) in setups.items():
        base = stage(q)
        for d in dists:
            for s in seeds:
                lp = base.loop(disturbance=shapes[s] * d if d else None)
                for nz in noises:
                    common = {"loop": lp, "noise_std": nz, "seed": s}
                    scen.append({**common, "reset": ZeroCrossing(), "duration": t_on, "settle": t_on - 2 * period})
                    keys.append((name, d, nz, "before"))
                    for delta in deltas:
                        sched = Schedule([(0.0, ZeroCrossing()), (t_on, ResetBand(delta))])
                        scen.append({**common, "reset": sched, "duration": duration, "settle": duration - 2 * period})
                        keys.append((name, d, nz, delta))
    res = sweep_scenarios(ex.loop(), scen, reference=Sine(ex.amplitude, w))
    db = 20 * np.log10(res.max_abs_e / ex.amplitude)
    runs: dict[tuple[str, float, float, Any], list[float]] = {}
    for k, v in zip(keys, db, strict=True):
        runs.setdefault(k, []).append(float(v))
    m = {k: float(np.mean(v)) for k, v in runs.items()}  # the mean over seeds, in dB
    sim = np.array(
        [
            [
                [
                    m[("10 nm", d, nz, "before")],
                    m[("10 nm", d, nz, 80e-9)],
                    m[("80 nm", d, nz, "before")] - m[("80 nm", d, nz, 150e-9)],
                    m[("80 nm", d, nz, "before")] - m[("80 nm", d, nz, 100e-9)],
                ]
                for nz in noises
            ]
            for d in dists
        ]
    )  # (disturbance, noise, number)
    target = np.array(list(EXPERIMENT.values()))
    resid = sim - target
    cost = np.sqrt(np.mean(resid**2, axis=-1))
    i, j = np.unravel_index(int(np.argmin(cost)), cost.shape)
    fits = np.all(np.abs(resid) <= 1.0, axis=-1)
    t1 = np.abs(resid[..., 0]) <= 1.0
    st.heading(
        "The stage experiment explained",
        "The paper names measurement noise and floor vibrations for the gap between its measured and simulated "
        "stage. Both are swept here on the switched experiment of the previous section: white Gaussian measurement "
        f"noise of 0 to {max(noises) * 1e9:g} nm rms, and a floor-vibration force at the plant input (white "
        f"Gaussian noise through a 2nd-order Butterworth band-pass {FLOOR_BAND_HZ[0]:g}-{FLOOR_BAND_HZ[1]:g} Hz, one "
        "realization per seed; its level is the rms error it causes in the ideal-sensor linear loop, 0 to "
        f"{max(dists) * 1e9:g} nm), {len(seeds)} seeds per level (the figures are the mean in dB).",
    )
    cols: dict[str, Any] = {"noise_m": [], "floor_vibration_m": [], "rms_residual_db": []}
    for k in range(4):
        cols[f"number_{k + 1}_db"] = []
    for a, d in enumerate(dists):
        for b, nz in enumerate(noises):
            cols["noise_m"].append(nz)
            cols["floor_vibration_m"].append(d)
            cols["rms_residual_db"].append(float(cost[a, b]))
            for k in range(4):
                cols[f"number_{k + 1}_db"].append(float(sim[a, b, k]))
    st.table("experiment_fit", cols)
    st.figure("experiment_fit", partial(_experiment_plot, sim, noises, dists, (i, j)),
              "The four measured numbers of the stage experiment (dashed) against the measurement noise, one curve per "
              "floor-vibration level; the best fit circled.")  # fmt: skip
    rows = ["| number | measured | best fit | residual |", "|---|---|---|---|"]
    rows += [f"| {name} | {target[k]:+.1f} | {sim[i, j, k]:+.1f} | {resid[i, j, k]:+.1f} |"
             for k, name in enumerate(EXPERIMENT)]  # fmt: skip
    if t1.any():
        t2 = sim[..., 1][t1]
        conflict = (
            f"The levels that give the measured zero-crossing error within 1 dB ({int(t1.sum())} of {t1.size}) give "
            f"the 80 nm band {t2.max():.1f} dB at best, not -52.6 dB: whatever raises the zero-crossing error lets "
            "the error cross the 80 nm band as well."
        )
    else:
        conflict = f"No level gives the measured zero-crossing error: the largest is {sim[..., 0].max():.1f} dB."
    verdict = (
        f"{int(fits.sum())} grid level(s) reproduce all four numbers within 1 dB."
        if fits.any()
        else "No single level reproduces all four numbers (within 1 dB each). " + conflict
    )
    fit = {
        "noise_m": noises[j], "floor_vibration_m": dists[i], "rms_residual_db": float(cost[i, j]),
        "simulated_db": dict(zip(EXPERIMENT, sim[i, j].tolist(), strict=True)),
        "residual_db": dict(zip(EXPERIMENT, resid[i, j].tolist(), strict=True)),
        "reproduced": bool(fits.any()), "floor_band_hz": FLOOR_BAND_HZ,
        "verdict": f"The stage experiment explained (measurement noise and floor vibration fitted): {verdict}",
    }  # fmt: skip
    st.text(
        f"Best fit (smallest rms residual over the four numbers, {cost[i, j]:.1f} dB): noise "
        f"{noises[j] * 1e9:g} nm rms, floor vibration {dists[i] * 1e9:g} nm rms.",
        "",
        *rows,
        "",
        verdict,
    )
    # the noisy stage: the measured zero-crossing error, the best of the rest
    pick = np.where(t1, cost, np.inf) if t1.any() else np.abs(resid[..., 0])
    a, b = np.unravel_index(int(np.argmin(pick)), pick.shape)
    fit["noisy_stage"] = {"noise_m": noises[b], "floor_vibration_m": dists[a]}
    st.results["experiment_fit"] = fit
    _noisy_stage_mitigations(st, noises[b], dists[a], seeds)


def _experiment_plot(sim: np.ndarray, noises: list[float], dists: list[float], best: tuple[int, int]) -> Any:
    import matplotlib.pyplot as plt

    from ._layout import GridLayout

    fig, axes = plt.subplots(2, 2, figsize=(9, 6.5), sharex=True, layout=GridLayout())
    x = np.array(noises) * 1e9
    for k, (ax, (name, value)) in enumerate(zip(axes.ravel(), EXPERIMENT.items(), strict=True)):
        for a, d in enumerate(dists):
            ax.plot(x, sim[a, :, k], marker="o", markersize=3, label=f"floor {d * 1e9:g} nm")
        ax.axhline(value, color="k", ls="--", label="measured")
        ax.plot(x[best[1]], sim[best[0], best[1], k], "o", mfc="none", mec="r", ms=10)
        ax.set_title(name, fontsize=9)
        ax.grid(True, alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("measurement noise (nm rms)")
    axes[0, 0].legend(fontsize=7)
    return plotting.ControlPlot(fig, axes.ravel())


def _noisy_stage_mitigations(st: Study, noise: float, floor: float, seeds: list[int]) -> None:
    """Every mitigation tuned by tune_law on the 10 nm stage with the fitted noise and floor vibration."""
    ex = st.example
    w = TWO_PI * 7.9
    ref = Sine(ex.amplitude, w)
    opts = tune_options(st.quick)
    settle = max(1.0, 20 * TWO_PI / w)
    n = int((2 * settle + 2 * opts["periods"] * TWO_PI / w + 0.5) * ex.fs)
    dist = floor_vibration(ex, n, 1000 + seeds[0]) * floor if floor else None
    loop = ex.loop(noise_std=noise, disturbance=dist)
    # the experiment's start: zero crossing, then the law switched on
    tuned = tune_mitigations(st, loop, [ref], seeds=seeds[:2] if noise else None, starts=("after_zero_crossing",))
    first = next(iter(tuned.values()))
    lines = ["| law | tuned value | S_sigma (worst start and seed) | resets per period |", "|---|---|---|---|",
             f"| zero crossing | - | {first.s_db_zero_crossing[0]:.1f} dB | - |",
             f"| linear (no reset) | - | {first.s_db_linear[0]:.1f} dB | 0 |"]  # fmt: skip
    out = {"zero crossing": first.s_db_zero_crossing[0], "linear": first.s_db_linear[0]}
    for label, r in tuned.items():
        out[label] = float(np.max(r.s_db))
        lines.append(f"| {label} | {r.parameter} = {r.value:.4g} | {np.max(r.s_db):.1f} dB | "
                     f"{np.max(r.resets_per_period):.3g} |")  # fmt: skip
    best = min(tuned, key=lambda k: out[k])
    ties = [k for k in tuned if k != best and out[k] <= out[best] + 0.5]
    st.results["experiment_fit"]["mitigations_db"] = out
    st.results["experiment_fit"]["best_mitigation"] = best
    st.text(
        f"On the stage as noisy as the measured zero-crossing error says (noise {noise * 1e9:g} nm rms, floor "
        f"vibration {floor * 1e9:g} nm rms, 10 nm encoder, 30 um at 7.9 Hz), every mitigation tuned by tune_law "
        "(switched on after a zero-crossing phase, as in the experiment; worst over "
        f"{min(len(seeds), 2) if noise else 1} noise seed(s), floor vibration of seed {seeds[0]}):",
        "",
        *lines,
        "",
        f"The {best} would have done best there ({out[best]:.1f} dB against {out['zero crossing']:.1f} dB with "
        f"zero crossing and {out['linear']:.1f} dB without reset)"
        + (f"; within 0.5 dB of it (as good, given the seeds' spread): {', '.join(ties)}." if ties else "."),
    )
