"""The paper's study on a built-in example: quantization hurts a reset controller, the reset band fixes it, this
is the delta, this is how robust it is.

``resetband study [--example mass|stage] [--out DIR]`` (or ``python -m resetband.study``) runs the sections below
and writes PNG figures, the CSV data behind each, ``results.json`` (every number of the report) and
``report.md`` (each figure explained, the key numbers beside the paper's). The code is meant to be read and
copied: each section is a few calls into :mod:`resetband`.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from . import bands, describing, plotting, pseudo, search, stability
from ._blas import one_thread
from ._figure_writer import FigureWriter, default_workers
from ._files import prepare_out
from .design import design_cglp_pid
from .examples import Example, mass, stage
from .flags import flag_note
from .loop import Loop, SimulationResult, SSigmaResult, steady_state_window
from .margins import margins
from .reset import NoReset, ResetBand, Schedule, ZeroCrossing
from .signals import MultiSine, Sine
from .study_common import TWO_PI, omega_grid, reference_cases, switch_duration
from .study_experiment import experiment_section
from .study_files import Study
from .study_mitigations import mitigations_section
from .units import db as _db
from .units import format_frequency as _freq
from .units import format_length as _len

__all__ = ["Study", "main", "run_study"]


#: The paper's published numbers, quoted beside ours in the report.
PAPER = {
    "mass": {
        "crossover_hz": 150.0,
        "S_bls_6_4_hz": 0.00117,
        "delta_6_4_hz_um": 16.0,
        "delta_50_rad_s_um": 20.0,
        "error_50_rad_s_ideal_um": 10.0,
        "bump_rad_s": 63.0,
        "cglp": {"wra": 160.0, "wr": 172.0, "wf": 9420.0, "gamma": 0.5},
        "pid": {"K": 6.0954e5, "wi": 94.0, "wd": 530.0, "wt": 1680.0},
    },
    "stage": {
        "crossover_hz": 150.0,
        "phase_margin_deg": 40.0,
        "zc_10nm_db": -43.5,
        "band_10nm_db": -52.6,
        "improvement_10nm_db": 9.0,
        "improvement_80nm_db": 6.0,
        "degradation_80nm_db": 2.0,
        "limit_10nm_db": -69.0,
        "limit_80nm_db": -51.5,
        "cglp": {"wra": 697.6, "wr": 812.1, "wf": 9420.0, "gamma": 0.0},
        "pid": {"K": 16.41, "wi": 94.25, "wd": 529.2, "wt": 1679.0},
    },
}


# --- sections ------------------------------------------------------------------------------------------------------
def loop_section(st: Study) -> None:
    """The loop: BLS vs SIDF open loop, crossover and phase margin, |S_BLS|, H_beta."""
    ex = st.example
    w = np.geomspace(1.0, 1e5, 400)
    loops = {method: margins(ex.plant, ex.controller, method) for method in ("bls", "df")}
    st.writer.submit(st.out, "open_loop", partial(plotting.open_loop_plot, ex.plant, ex.controller, w, margins=loops))
    num: dict[str, Any] = {}
    for method, m in loops.items():
        num[f"crossover_{method}_hz"] = m.crossover / TWO_PI  # the lowest crossover, as describing.crossover
        num[f"phase_margin_{method}_deg"] = m.phase_margin
        num[f"gain_to_design_crossover_{method}"] = describing.calibrate_gain(
            ex.plant, ex.controller, ex.omega_c, method
        )
        num[f"gain_margin_{method}_db"] = m.gain_margin
        num[f"peak_sensitivity_{method}"] = m.peak_sensitivity
        num[f"modulus_margin_{method}"] = m.modulus_margin
    f_s = 6.4 if ex.name == "mass" else 7.9
    num[f"S_bls_at_{f_s}_hz"] = float(np.abs(describing.sensitivity_bls(ex.plant, ex.controller, [TWO_PI * f_s]))[0])
    st.heading("The loop")
    hb = stability.hbeta(ex.plant, ex.controller)
    num["hbeta_stable"] = bool(hb.stable)
    num["hbeta_reason"] = hb.reason
    st.results["loop"] = num
    l_bls = describing.loop_bls(ex.plant, ex.controller, w)
    l_df = describing.loop_df(ex.plant, ex.controller, w)
    st.table(
        "open_loop",
        {
            "omega_rad_s": w,
            "freq_hz": w / TWO_PI,
            "L_bls_db": 20 * np.log10(np.abs(l_bls)),
            "L_bls_deg": plotting.loop_phase(ex.plant, ex.controller, w, l_bls),
            "L_df_db": 20 * np.log10(np.abs(l_df)),
            "L_df_deg": plotting.loop_phase(ex.plant, ex.controller, w, l_df),
        },
    )
    st.place(  # submitted above, as soon as the margins were known
        "open_loop",
        "Open loop L = P C of the base linear system (BLS) and of the sinusoidal-input describing function (SIDF, "
        "eq. (G)), every crossing marked (circles: gain crossovers, squares: phase crossovers). Reset adds phase "
        "at the crossover without the gain cost of a linear lead.",
    )
    st.text(
        f"{ex.description}. Crossover of the describing-function loop {num['crossover_df_hz']:.1f} Hz "
        f"({TWO_PI * num['crossover_df_hz']:.1f} rad/s) with {num['phase_margin_df_deg']:.1f} deg phase margin; of "
        f"the BLS loop {num['crossover_bls_hz']:.1f} Hz ({TWO_PI * num['crossover_bls_hz']:.1f} rad/s) with "
        f"{num['phase_margin_bls_deg']:.1f} deg. The gain that would put the crossover exactly at the design "
        f"{_freq(ex.omega_c)} is {num['gain_to_design_crossover_df']:.4f} x K on the DF loop and "
        f"{num['gain_to_design_crossover_bls']:.4f} x K on the BLS loop. |S_BLS| at {f_s} Hz = "
        f"{num[f'S_bls_at_{f_s}_hz']:.5f}. H_beta: {'holds' if hb.stable else 'not shown'} ({hb.reason}).",
    )
    st.text("Every crossing and margin (resetband.margins):", "", "```", str(loops["bls"]), str(loops["df"]), "```")
    _design_rule(st)


def _design_rule(st: Study) -> None:
    """The table's K, wi, wd, wt against :func:`~resetband.design_cglp_pid` with the table's CgLp (40 deg)."""
    ex, paper = st.example, PAPER[st.example.name]
    d = design_cglp_pid(ex.plant, ex.omega_c, 40.0, cglp=paper["cglp"])
    rows = [f"| {k} | {d.params[k]:.5g} | {v:.5g} | {100 * (d.params[k] / v - 1):+.2f} % |"
            for k, v in paper["pid"].items()]  # fmt: skip
    st.results["loop"]["design_rule"] = {"params": d.params, "crossovers_df_rad_s": d.crossovers,
                                         "phase_margins_df_deg": d.phase_margins}  # fmt: skip
    st.text(
        f"The design rule (`design_cglp_pid`, TU Delft CgLp-PID rule on the describing-function loop) with the "
        f"table's CgLp for a crossover at {ex.omega_c:g} rad/s and 40 deg gives a DF crossover at "
        f"{d.crossovers[0] / TWO_PI:.1f} Hz with {d.phase_margins[0]:.1f} deg (the tabled controller: "
        f"{st.results['loop']['crossover_df_hz']:.1f} Hz):",
        "",
        "| parameter | design rule | table | difference |",
        "|---|---|---|---|",
        *rows,
    )


def _ssigma_curves(st: Study, delta: float) -> dict[str, SSigmaResult]:
    ex = st.example
    w = omega_grid(ex, st.quick)
    amp = ex.amplitude
    curves = {
        "ideal, zero crossing": ex.loop(quantized=False).s_sigma(w, amp, label="no quantization, zero crossing"),
        "quantized, zero crossing": ex.loop().s_sigma(w, amp, label="quantized, zero crossing"),
        "quantized, reset band": ex.loop(reset=ResetBand(delta)).s_sigma(
            w, amp, label=f"quantized, reset band {_len(delta, 3)}"
        ),
        "quantized, linear (BLS)": ex.loop(reset=NoReset()).s_sigma(w, amp, label="quantized, no reset (BLS)"),
    }
    return curves


def s_sigma_section(st: Study, delta: float) -> None:
    """S_sigma versus frequency, with and without quantization, with the tuned band, and the linear loop."""
    ex = st.example
    st.heading("S_sigma against frequency")
    curves = _ssigma_curves(st, delta)
    pred = pseudo.pseudo_sensitivity(ex.plant, ex.controller, curves["ideal, zero crossing"].omega, label="HOSIDF")
    cols: dict[str, Any] = {"omega_rad_s": curves["ideal, zero crossing"].omega}
    for name, c in curves.items():
        key = name.replace(", ", "_").replace(" ", "_").replace("(", "").replace(")", "")
        cols[f"{key}_db"] = c.s_db
        cols[f"{key}_resets_per_period"] = c.resets_per_period
        if c.flagged.any():
            cols[f"{key}_flag"] = c.flags
    cols["hosidf_prediction_db"] = pred.peak_db
    st.table("s_sigma", cols)
    st.figure(
        "s_sigma",
        partial(plotting.s_sigma_plot, list(curves.values()), predicted=pred, resets=True),
        "S_sigma = max|e|/|r| in steady state against frequency (paper Figs. 'Ssigmar0' and 'Sqr0rb'), and the "
        "resets per period. Quantization fires unmodelled resets well below the bandwidth (the bump); the tuned "
        "reset band removes them and brings S_sigma back to the linear loop's, up to the frequency where the "
        "error starts to cross the band.",
    )
    w = curves["ideal, zero crossing"].omega
    # the damage done by quantization-induced resets: quantized reset loop against the quantized linear loop
    bump = curves["quantized, zero crossing"].s_db - curves["quantized, linear (BLS)"].s_db
    k = int(np.nanargmax(np.where(w < ex.omega_c / 3, bump, -np.inf)))
    st.results["s_sigma"] = {
        "omega_rad_s": w.tolist(),
        **{name: c.s_db.tolist() for name, c in curves.items()},
        "resets_per_period": {name: c.resets_per_period.tolist() for name, c in curves.items()},
        "hosidf_prediction_db": pred.peak_db.tolist(),
        "largest_quantization_bump_db": float(bump[k]),
        "largest_quantization_bump_rad_s": float(w[k]),
    }
    st.text(
        f"Quantization-induced resets raise S_sigma by up to {bump[k]:.1f} dB (at {_freq(w[k], 3)}) above the "
        "quantized linear loop, "
        f"with {curves['quantized, zero crossing'].resets_per_period[k]:.0f} resets per period instead of "
        f"{curves['ideal, zero crossing'].resets_per_period[k]:.0f}. With the band of {_len(delta, 3)} the "
        "quantized reset loop follows the linear one at low frequency.",
    )
    if note := flag_note(list(curves.values())):
        st.text(note)


def _steady(lp: Loop, w: float, amp: float) -> SimulationResult:
    start, duration = steady_state_window(w, periods=2)
    return lp.simulate(Sine(amp, w), duration, window_start=start)


def time_section(st: Study, good: float, bad: float, omega_band: float) -> None:
    """Steady-state time responses (paper Figs. 'lastper', 'rb_improvement', 'rb_deter')."""
    ex = st.example
    st.heading("Time responses")
    amp = ex.amplitude
    ws = [10.0, 63.0, 300.0] if ex.name == "mass" else [TWO_PI * 2, TWO_PI * 7.9, TWO_PI * 40]
    runs: dict[str, SimulationResult] = {}
    for w in ws:
        runs[f"{w:.3g} rad/s, ideal"] = _steady(ex.loop(quantized=False), w, amp)
        runs[f"{w:.3g} rad/s, quantized"] = _steady(ex.loop(), w, amp)
    band_runs = {
        "quantized, zero crossing": _steady(ex.loop(), omega_band, amp),
        f"reset band {_len(good, 3)} (well tuned)": _steady(ex.loop(reset=ResetBand(good)), omega_band, amp),
        f"reset band {_len(bad, 3)} (badly tuned)": _steady(ex.loop(reset=ResetBand(bad)), omega_band, amp),
    }
    st.figure(
        "last_periods",
        partial(plotting.time_responses_plot, runs, ncols=2),
        "Steady-state error over the last two periods at three frequencies, without (left) and with (right) "
        "quantization (paper Fig. 'lastper'); dots mark reset instants. Near standstill the quantized error "
        "chatters across zero and fires many resets.",
    )
    st.figure(
        "band_time_response",
        partial(plotting.time_responses_plot, band_runs, ncols=1),
        f"Steady state at {omega_band:.3g} rad/s with zero-crossing resets, a well-tuned and a badly tuned band "
        "(paper Figs. 'rb_improvement' and 'rb_deter').",
    )
    for name, group in (("last_periods", runs), ("band_time_response", band_runs)):
        cols: dict[str, Any] = {}
        for label, r in group.items():
            m = r.t >= r.window_start
            key = label.replace(" ", "_").replace(",", "").replace("/", "_per_")
            cols[f"{key}_t_s"] = r.t[m] - r.window_start
            cols[f"{key}_e_m"] = r.e[m]
            cols[f"{key}_reset"] = r.reset[m].astype(int)
        n = min(len(v) for v in cols.values())
        st.table(name, {k: list(v)[:n] for k, v in cols.items()})
    st.results["time_responses"] = {
        label: {"max_abs_e_m": r.metrics["max_abs_e"], "resets_in_window": r.metrics["resets_window"]}
        for label, r in {**runs, **band_runs}.items()
    }
    lines = ["| run | max abs e | resets in the last 2 periods |", "|---|---|---|"]
    for label, r in {**runs, **band_runs}.items():
        lines.append(f"| {label} | {_len(r.metrics['max_abs_e'], 3)} | {r.metrics['resets_window']:.0f} |")
    st.text(*lines)


def tuning_section(st: Study) -> dict[str, Any]:
    """Lemma 2, the simulation-verified band per start condition, S_sigma versus delta, the double sine."""
    ex = st.example
    st.heading(
        "Tuning the band",
        "Lemma 2 gives delta = |S_BLS(j omega_s)| |r| + q/2; the verified delta is the smallest band whose steady "
        "state has no resets, found by simulation from three start conditions (band active from t = 0, band "
        "switched on after a zero-crossing phase, after a linear phase).",
    )
    amp = ex.amplitude
    q = ex.quantizer.q
    cases = reference_cases(ex)
    out: dict[str, Any] = {}
    lines = [
        "| reference | Lemma 2 delta | verified delta (cold / after zero crossing / after linear) | recommended | "
        "S_sigma at recommended | S_sigma at Lemma 2 | zero crossing | linear |",
        "|---|---|---|---|---|---|---|---|",
    ]
    periods = 20 if st.quick else 50
    table_at = len(st.report)
    for name, w in cases.items():
        rule = bands.delta_lemma2(ex.plant, ex.controller, amp, w, q)
        tuned = search.tune_delta(ex.loop(), Sine(amp, w), periods=periods)
        by = tuned.delta_by_start
        out[name] = {
            "omega_rad_s": w,
            "lemma2_delta_m": rule.delta,
            "lemma2_terms_m": rule.terms,
            "verified_delta_m": tuned.delta,
            "verified_by_start_m": by,
            "margin_verified_over_lemma2": tuned.delta / rule.delta,
            "s_db_verified": tuned.s_db,
            "s_db_lemma2": tuned.s_db_lemma2,
            "s_db_zero_crossing": tuned.s_db_zero_crossing,
            "s_db_linear": tuned.s_db_linear,
        }
        starts = " / ".join(_len(by[s], 3) for s in tuned.starts)
        lines.append(
            f"| {_len(amp, 3)} at {_freq(w, 3)} | {_len(rule.delta, 3)} | {starts} | {_len(tuned.delta, 3)} | "
            f"{max(tuned.s_db.values()):.1f} dB | {max(tuned.s_db_lemma2.values()):.1f} dB | "
            f"{tuned.s_db_zero_crossing:.1f} dB | {tuned.s_db_linear:.1f} dB |"
        )
    first = next(iter(cases))
    w0 = cases[first]
    d_max = 2.5 * out[first]["verified_delta_m"]
    deltas = np.linspace(0.0, d_max, 11 if st.quick else 41)
    sens = search.delta_sensitivity(ex.loop(), Sine(amp, w0), deltas)
    st.table(
        "s_sigma_vs_delta",
        {"delta_m": deltas, "s_db": sens.s_db, "s_q_db": sens.s_q_db, "resets_per_period": sens.resets_per_period},
    )
    st.figure(
        "s_sigma_vs_delta",
        partial(
            plotting.delta_sensitivity_plot,
            sens,
            marks={"Lemma 2": out[first]["lemma2_delta_m"], "verified": out[first]["verified_delta_m"]},
        ),
        f"S_sigma against the band delta at {first} (paper Fig. 'Sqdelta'): a hard edge where the steady-state "
        "error stops touching the band.",
    )
    out["sensitivity"] = {"delta_m": deltas.tolist(), "s_db": sens.s_db.tolist()}
    st.report[table_at:table_at] = [*lines, ""]
    st.results["tuning"] = out
    if ex.name == "mass":
        double_sine_section(st)
    return out


def double_sine_section(st: Study) -> None:
    """The paper's double sine: 5 mm at 5 Hz plus 5/3 mm at 25 Hz, with the band of the multi-sine rule."""
    ex = st.example
    ref = MultiSine([Sine(5e-3, TWO_PI * 5), Sine(5e-3 / 3, TWO_PI * 25)])
    rule = bands.delta_multisine(ex.plant, ex.controller, ref, ex.quantizer.q)
    tuned = search.tune_delta(ex.loop(), ref, periods=20)
    duration = 1.2 if st.quick else 2.2
    marginal = ex.loop(reset=ResetBand(rule.delta)).simulate(ref, duration, window_start=duration - 0.2)
    res = ex.loop(reset=ResetBand(tuned.delta)).simulate(ref, duration, window_start=duration - 0.2)
    ideal = ex.loop(quantized=False, reset=ResetBand(tuned.delta)).simulate(ref, duration, window_start=duration - 0.2)
    s = describing.sensitivity_bls(ex.plant, ex.controller, [c.omega for c in ref.components])
    estimate = sum(
        abs(si) * c.amplitude * np.sin(c.omega * res.t + np.angle(si)) for si, c in zip(s, ref.components, strict=True)
    )
    st.figure(
        "double_sine",
        partial(plotting.error_estimate_plot, res, estimate, ideal=ideal),
        "Error for the double-sine reference (paper Fig. 'doublesine') with the simulation-verified band, beside "
        "the error without quantization and the linear estimate sum_i S_BLS(j w_i) R_i.",
    )
    m = res.t >= res.window_start
    st.table(
        "double_sine",
        {
            "t_s": res.t[m],
            "e_quantized_m": res.e[m],
            "e_ideal_m": ideal.e[m],
            "e_estimate_m": estimate[m],
            "reset": res.reset[m].astype(int),
        },
    )
    by = tuned.delta_by_start
    st.results["double_sine"] = {
        "multisine_rule_delta_m": rule.delta,
        "multisine_rule_ratio": rule.ratio,
        "verified_delta_m": tuned.delta,
        "verified_by_start_m": by,
        "resets_in_window_rule": marginal.metrics["resets_window"],
        "max_abs_e_rule_m": marginal.metrics["max_abs_e"],
        "resets_in_window_verified": res.metrics["resets_window"],
        "max_abs_e_verified_m": res.metrics["max_abs_e"],
        "max_abs_estimate_m": float(np.max(np.abs(estimate[m]))),
    }
    starts = " / ".join(_len(by[s], 3) for s in tuned.starts)
    st.text(
        f"Double sine (5 mm at 5 Hz + 5/3 mm at 25 Hz): the multi-sine rule gives delta = {_len(rule.delta, 3)} "
        f"(delta/E = {rule.ratio:.2f}). Started cold, the loop with that band settles into a resetting steady "
        f"state: {marginal.metrics['resets_window']:.0f} resets in the last 0.2 s and max |e| = "
        f"{_len(marginal.metrics['max_abs_e'], 3)}. The verified band depends on the start condition "
        f"(cold / after zero crossing / after linear: {starts}); with the recommended "
        f"{_len(tuned.delta, 3)} there are {res.metrics['resets_window']:.0f} resets and max |e| = "
        f"{_len(res.metrics['max_abs_e'], 3)} against the linear estimate "
        f"{_len(float(np.max(np.abs(estimate[m]))), 3)}.",
    )


def stage_section(st: Study) -> None:
    """The precision stage at 7.9 Hz, q = 10 nm and 80 nm, band switched on mid-run, with and without noise."""
    st.heading("The stage experiment in simulation")
    w = TWO_PI * 7.9
    setups = {"10 nm": (10e-9, 80e-9, 60e-9, 2.75), "80 nm": (80e-9, 150e-9, 100e-9, 3.5)}
    duration = switch_duration(st.quick)
    runs: dict[str, SimulationResult] = {}
    out: dict[str, Any] = {}
    for name, (q, good, bad, t_on) in setups.items():
        ex = stage(q)
        out[name] = {}
        for noise in (0.0, 3e-9):
            tag = f"{name}, {'noise 3 nm rms' if noise else 'no noise'}"
            for label, delta in (("well tuned", good), ("badly tuned", bad)):
                sched = Schedule([(0.0, ZeroCrossing()), (t_on, ResetBand(delta))])
                period = TWO_PI / w
                r = ex.loop(reset=sched, noise_std=noise, seed=1).simulate(
                    Sine(ex.amplitude, w), duration, window_start=t_on - 3 * period
                )
                before = (r.t > t_on - 2 * period) & (r.t < t_on)
                after = r.t > duration - 2 * period
                e_b, e_a = np.max(np.abs(r.e[before])), np.max(np.abs(r.e[after]))
                out[name][f"{tag}, {label}"] = {
                    "delta_m": delta,
                    "switch_time_s": t_on,
                    "before_db": _db(e_b / ex.amplitude),
                    "after_db": _db(e_a / ex.amplitude),
                    "improvement_db": _db(e_b / e_a),
                }
                if label == "well tuned" or not noise:
                    runs[f"{tag}, band {_len(delta, 3)} at {t_on} s"] = r
    st.results["stage_experiment"] = out
    st.figure(
        "stage_band_switch",
        partial(plotting.time_responses_plot, runs, ncols=2, unit="nm"),
        "Precision stage at 7.9 Hz: zero-crossing resets, then the reset band switched on mid-run as in the "
        "paper's experiment (Figs. 'r0_good_bad_f7_9' and 'Q3_r0_good_bad_f7_9').",
    )
    cols: dict[str, Any] = {}
    for label, r in runs.items():
        key = label.replace(" ", "_").replace(",", "")
        cols[f"{key}_e_m"] = r.e[::10]
    cols = {"t_s": next(iter(runs.values())).t[::10], **cols}
    st.table("stage_band_switch", cols)
    lines = ["| encoder, noise, band | before (dB) | after (dB) | improvement (dB) |", "|---|---|---|---|"]
    for group in out.values():
        for tag, v in group.items():
            lines.append(
                f"| {tag} ({_len(v['delta_m'], 3)}) | {v['before_db']:.1f} | {v['after_db']:.1f} | "
                f"{v['improvement_db']:+.1f} |"
            )
    st.text(*lines)


def _cell(text: str) -> str:
    """``text`` safe inside a markdown table cell."""
    return text.replace("|", "\\|")


def key_numbers(st: Study) -> None:
    """The key numbers beside the paper's, and where they disagree."""
    ex, r = st.example, st.results
    paper = PAPER[ex.name]
    rows: list[tuple[str, str, str]] = [
        (
            "DF-loop crossover",
            f"{r['loop']['crossover_df_hz']:.1f} Hz ({TWO_PI * r['loop']['crossover_df_hz']:.0f} rad/s)",
            f"{paper['crossover_hz']:g} Hz",
        ),
    ]
    if ex.name == "mass":
        t = r["tuning"]
        rows += [
            ("|S_BLS| at 6.4 Hz", f"{r['loop']['S_bls_at_6.4_hz']:.5f}", f"{paper['S_bls_6_4_hz']}"),
            ("Lemma 2 delta at 6.4 Hz", f"{t['6.4 Hz']['lemma2_delta_m'] * 1e6:.2f} um", "16 um"),
            ("verified delta at 6.4 Hz", f"{t['6.4 Hz']['verified_delta_m'] * 1e6:.2f} um", "-"),
            ("Lemma 2 delta at 50 rad/s", f"{t['50 rad/s']['lemma2_delta_m'] * 1e6:.2f} um", "about 20 um"),
            ("verified delta at 50 rad/s", f"{t['50 rad/s']['verified_delta_m'] * 1e6:.2f} um", "-"),
            (
                "largest reset-induced degradation (quantized ZC vs linear)",
                f"{r['s_sigma']['largest_quantization_bump_db']:.1f} dB at "
                f"{_freq(r['s_sigma']['largest_quantization_bump_rad_s'], 3)}",
                "bump around 63 rad/s",
            ),
        ]
    else:
        rows.append(("DF-loop phase margin", f"{r['loop']['phase_margin_df_deg']:.1f} deg", "40 deg"))
        s10 = r["stage_experiment"]["10 nm"]["10 nm, no noise, well tuned"]
        s80 = r["stage_experiment"]["80 nm"]["80 nm, no noise, well tuned"]
        b80 = r["stage_experiment"]["80 nm"]["80 nm, no noise, badly tuned"]
        rows += [
            ("10 nm, zero crossing at 7.9 Hz", f"{s10['before_db']:.1f} dB", "-43.5 dB (measured)"),
            ("10 nm, band 80 nm", f"{s10['after_db']:.1f} dB", "-52.6 dB (measured)"),
            ("80 nm, improvement with 150 nm band", f"{s80['improvement_db']:+.1f} dB", "+6 dB (measured)"),
            ("80 nm, badly tuned band", f"{b80['improvement_db']:+.1f} dB", "-2 dB (measured)"),
        ]
        fit = r.get("experiment_fit")
        if fit is not None:
            rows.append((
                "noise + floor vibration fitting the four measured numbers best",
                f"{fit['noise_m'] * 1e9:g} nm + {fit['floor_vibration_m'] * 1e9:g} nm rms, rms residual "
                f"{fit['rms_residual_db']:.1f} dB ({'reproduced' if fit['reproduced'] else 'not reproduced'})",
                "noise and floor vibrations named",
            ))  # fmt: skip
    lines = ["| quantity | this simulation | paper |", "|---|---|---|"]
    lines += [f"| {_cell(a)} | {_cell(b)} | {_cell(c)} |" for a, b, c in rows]
    r["key_numbers"] = [{"quantity": a, "simulation": b, "paper": c} for a, b, c in rows]
    st.report[2:2] = ["## Key numbers", "", *lines, ""]


DISAGREEMENTS = {
    "mass": [
        "The mass table's K = 6.0954e5 puts the crossover of the describing-function loop at 171 Hz, not the "
        "stated 150 Hz (40 deg phase margin either way): K x 0.821 would give 150 Hz (calibrate_gain). The study "
        "keeps the tabled K.",
        "The paper's worked example '16 um = 5000 um x 0.00117 + q/2' does not add up: the right-hand side is "
        "10.7 um (16 um needs a whole q, not q/2), and |S_BLS| at 6.4 Hz of the tabled loop is 0.00105 "
        "(0.00117 is reached at 6.66 Hz).",
        "Lemma 2 underestimates the band in simulation: the quantized linear loop feeds the quantization error back "
        "and its steady-state error peak exceeds |S_BLS| |r| + q/2, so a band at the Lemma 2 value still sees "
        "resets. The verified delta (and a safety factor k of about 2) removes them.",
        "The simulated quantizer rounds (the paper's stated focus); its double-sine figure shows truncation. By "
        "Remark 1 the band is the same for both.",
    ],
    "stage": [
        "The measured 10 nm degradation at 7.9 Hz (200 nm, -43.5 dB) came with noise and floor vibrations that "
        "the model does not contain. In simulation the 10 nm stage shows no zero-crossing damage at 7.9 Hz even "
        "with 3 nm rms measurement noise (the bump sits at lower frequencies, see the S_sigma figure), so the "
        "well-tuned band changes nothing there while a band of 60 nm, which the error keeps entering, costs "
        "about 6 dB.",
        "The 80 nm case is reproduced qualitatively: the 150 nm band improves the error and a mistuned one "
        "degrades it, by amounts that differ from the measured ones by a few dB.",
    ],
}


def run_study(
    example: str = "mass",
    out: str | Path = "resetband-study",
    quick: bool = False,
    progress: bool | None = None,
    force: bool = False,
) -> Study:
    """Runs the study of ``example`` ("mass" or "stage") and writes its files to ``out``; returns the study.

    ``out`` must be a new or empty folder, or one resetband wrote before (``force``: any folder); it is checked
    before the computation (:func:`resetband._files.prepare_out`) and ``Study.out`` is its real path. Files are
    replaced through a rename, never written through a symlink."""
    t0 = time.perf_counter()
    makers: dict[str, Callable[[], Example]] = {"mass": mass, "stage": stage}
    if example not in makers:
        from ._validate import invalid

        raise invalid("example", example, "must be 'mass' or 'stage'")
    folder = prepare_out(out, force)
    with FigureWriter(default_workers()) as writer, one_thread():  # the writer first: its start overlaps the rest
        import matplotlib

        matplotlib.use("Agg", force=False)
        st = Study(makers[example](), folder, quick, writer=writer)
        _sections(st, progress)
        st.wait_figures()
        elapsed = time.perf_counter() - t0
        st.results["wall_time_s"] = elapsed
        st.results["timings_s"] = dict(st.timings)
        st.text(f"The study took {elapsed:.1f} s{' (reduced grid)' if quick else ''}.")
        st.finish()
    return st


def _sections(st: Study, progress: bool | None) -> None:
    """The sections of :func:`run_study`, in reading order, each timed (:meth:`Study.lap`)."""
    from tqdm.auto import tqdm

    ex = st.example
    st.text(f"# resetband study: the {ex.name} example", "", ex.description + ".")
    steps = ["loop", "tuning", "S_sigma", "time responses", "mitigations"]
    steps += ["stage experiment", "experiment explained"] if ex.name == "stage" else []
    bar = tqdm(steps, desc="resetband study", disable=None if progress is None else not progress, leave=False)
    st.lap("setup")
    loop_section(st)
    st.lap("loop")
    bar.update()
    tuned = tuning_section(st)
    st.lap("tuning")
    bar.update()
    case = "50 rad/s" if ex.name == "mass" else "7.9 Hz"
    good = tuned[case]["verified_delta_m"]
    s_sigma_section(st, good)
    st.lap("S_sigma")
    bar.update()
    bad = good / 2 if ex.name == "mass" else 60e-9
    time_section(st, good, bad, tuned[case]["omega_rad_s"])
    st.lap("time responses")
    bar.update()
    mitigations_section(st)
    st.lap("mitigations")
    bar.update()
    if ex.name == "stage":
        stage_section(st)
        st.lap("stage")
        bar.update()
        experiment_section(st)
        st.lap("stage experiment")
        bar.update()
    bar.close()
    key_numbers(st)
    notes = list(DISAGREEMENTS[ex.name])
    if "experiment_fit" in st.results:
        notes.append(st.results["experiment_fit"]["verdict"])
    st.text("## Where the simulation disagrees with the paper, and why", "", *[f"- {d}" for d in notes])


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``resetband study``."""
    parser.add_argument("--example", choices=["mass", "stage"], default="mass", help="built-in set-up (default: mass)")
    parser.add_argument("--out", default="resetband-study", help="output folder (default: ./resetband-study)")
    parser.add_argument("--quick", action="store_true", help="reduced grids (a smoke run in a few seconds)")
    parser.add_argument("--force", action="store_true", help="write into a non-empty folder not written by resetband")
    parser.add_argument("--timings", action="store_true", help="print how long each section took")


def main(argv: list[str] | None = None) -> int:
    """``python -m resetband.study [options]``: the same as ``resetband study [options]``."""
    import sys

    from .cli import main as cli_main

    return cli_main(["study", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    raise SystemExit(main())
