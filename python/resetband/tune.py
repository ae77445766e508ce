"""``resetband tune CONFIG.toml [--out DIR] [--csv FILE] [--export-c DIR] [--force]``: the reset band for a user's
own loop.

Reads the loop from a TOML file (:mod:`resetband.config`), checks that its sampled base linear loop is stable
(else it prints the designed controller, if the file designs one, and one line naming the unstable pole with the
advice for its cause: a notch or ``shape = true`` at a plant resonance above the crossover, phase lead at the
crossover otherwise; exit status 2), prints every crossover of the BLS and describing-function
loops with its margins (:func:`resetband.margins.margins`), the closed-form band of Lemma 2 with its terms, the
simulation-verified band per start condition and the margin between them, and writes the study's
figures for that loop (open loop, S_sigma against frequency, S_sigma against delta, the steady state with the
recommended band) with their CSV data, ``results.json`` and ``report.md`` to ``DIR`` (new, empty or written by
resetband before; ``--force`` for any other folder), checked before the computation.

With a measured plant (``[plant] frd``) the closed-form analysis (crossover, Lemma 2, open loop) runs on the data
and the simulations on the fitted model; the report puts the two side by side with the fit's error.

``--export-c DIR`` also writes the loop's controller with the recommended band as C code for a real-time target
(:func:`resetband.export.export_c`: ``rb_controller.h``, ``.c``, a harness and test vectors from the steady-state
run); ``DIR`` must be new, empty or written by an earlier export (``--force`` for any other folder), and is
checked before the computation.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from . import bands, describing, plotting, search
from ._blas import one_thread
from ._figure_writer import FigureWriter, default_workers
from ._files import prepare_out
from .config import TuneConfig, load_config
from .delay import delay_split
from .design import advice
from .errors import UnstableLoopError
from .examples import Example
from .export import export_c, prepare_export_folder
from .flags import flag_columns, flag_note, with_flag
from .loop import SSigmaResult, steady_state_window
from .margins import Margins, default_omega_range, margins
from .reset import NoReset, ResetBand, ZeroCrossing
from .sampled import require_stable_bls, sampled_stability
from .study_files import Study
from .units import format_frequency, format_length, markdown_text

__all__ = ["add_arguments", "run", "tune_config"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``resetband tune``."""
    parser.add_argument(
        "config",
        metavar="FILE.toml",
        help="TOML file describing the loop; 'resetband init FILE.toml [--example NAME]' writes a commented one",
    )
    parser.add_argument("--out", default="resetband-tune", help="output folder (default: ./resetband-tune)")
    parser.add_argument("--quick", action="store_true", help="reduced grids")
    parser.add_argument("--csv", help="CSV file of the reference samples ([reference] csv), read wherever it lies")
    parser.add_argument(
        "--export-c", metavar="DIR", help="also write the tuned controller as C code (rb_controller.h, .c, harness)"
    )
    parser.add_argument("--force", action="store_true", help="write into a non-empty folder not written by resetband")
    parser.add_argument("--timings", action="store_true", help="print how long each part of the tuning took")


def _omega_grid(omega_ref: float, omega_c: float, fs: float, n: int) -> np.ndarray:
    hi = min(3 * omega_c, math.pi * fs / 3) if math.isfinite(omega_c) else math.pi * fs / 3
    return np.geomspace(min(omega_ref / 10, hi / 100), hi, n)


class _Stages:
    """The progress of ``resetband tune`` on stderr: a line as each stage starts (its number and the time so far)
    above a bar over the stages, which tqdm removes when done (no stale bar). Shown on a terminal (``progress``
    None), always (True) or never (False)."""

    def __init__(self, total: int, progress: bool | None) -> None:
        from tqdm.auto import tqdm

        self.bar = tqdm(total=total, desc="resetband tune", unit="stage", leave=False, file=sys.stderr,
                        disable=None if progress is None else not progress)  # fmt: skip
        self.t0 = time.perf_counter()
        self.started = 0

    def __call__(self, stage: str) -> None:
        if self.started:
            self.bar.update()
        self.started += 1
        if not self.bar.disable:
            elapsed = time.perf_counter() - self.t0
            self.bar.write(f"resetband tune [{self.started}/{self.bar.total}, {elapsed:.1f} s] {stage}", sys.stderr)

    def close(self) -> None:
        self.bar.close()


def tune_config(
    path: str | Path,
    out: str | Path = "resetband-tune",
    quick: bool = False,
    *,
    csv: str | Path | None = None,
    export_dir: str | Path | None = None,
    force: bool = False,
    progress: bool | None = None,
) -> Study:
    """Tunes the reset band of the loop in ``path`` (with the reference samples of ``csv``, if given: see
    :func:`~resetband.config.load_config`) and writes the report to ``out`` (see
    :func:`~resetband.study.run_study` for the folder rules); with ``export_dir``, also the C code of the
    controller with the recommended band (see :func:`~resetband.export.prepare_export_folder` for the folder
    rules); returns the study. ``progress``: a line per stage and a bar on stderr (None: on a terminal only)."""
    t0 = time.perf_counter()
    with FigureWriter(default_workers()) as writer, one_thread():  # the writer first: its start overlaps the rest
        cfg = load_config(path, csv=csv)
        lp = cfg.loop
        folder = prepare_out(out, force)
        c_folder = None if export_dir is None else prepare_export_folder(export_dir, force=force)
        try:
            require_stable_bls(lp.plant, lp.controller, lp.fs, lp.delay, "resetband tune")
        except UnstableLoopError as exc:
            if cfg.design is not None:  # the design is what the user asked for: show it before the error
                print(str(cfg.design))
            raise UnstableLoopError(_unstable_advice(str(exc), cfg, lp)) from exc
        stage = _Stages(8 + (c_folder is not None) + (cfg.fit is not None), progress)
        try:
            return _tune(cfg, path, folder, c_folder, quick, force, stage, t0, writer)
        finally:
            stage.close()


def _tune(
    cfg: TuneConfig,
    path: str | Path,
    folder: Path,
    c_folder: Path | None,
    quick: bool,
    force: bool,
    stage: _Stages,
    t0: float,
    writer: FigureWriter,
) -> Study:
    """The stages of :func:`tune_config`, after its checks."""
    lp = cfg.loop
    plant, ctrl = cfg.plant, lp.controller
    if cfg.fit is not None:  # the figures are submitted as soon as their data are known, placed in their sections
        writer.submit(folder, "fit", cfg.fit.plot)
    stage("margins of the BLS and describing-function loops")
    loops = {"bls": margins(plant, ctrl, "bls"), "df": margins(plant, ctrl, "df")}
    omega_c = loops["df"].crossover
    top = max((float(m.crossovers.max()) for m in loops.values() if m.crossovers.size), default=1e3)
    w = np.geomspace(min(1.0, omega_c / 1e3), max(1e5, 100 * top), 300) if cfg.frd is None else cfg.frd.omega
    writer.submit(folder, "open_loop", partial(plotting.open_loop_plot, plant, ctrl, w, margins=loops))
    amp = cfg.amplitude
    ex = Example(cfg.name or Path(path).stem, lp.plant, ctrl, lp.fs, lp.quantizer, amp, omega_c, cfg.description)
    st = Study(ex, folder, quick, started=t0, writer=writer)
    st.lap("config, margins")
    stage("the Lemma 2 band")
    rule = cfg.lemma2()
    stage("the simulation-verified band (a search over the start conditions)")
    tuned = cfg.tune(**({"periods": 20} if quick else {}))
    st.lap("Lemma 2, tune_delta")
    robust = tuned.delta * cfg.safety_factor
    st.results["config"] = cfg.to_dict()
    st.results["margins"] = {k: margins_dict(m) for k, m in loops.items()}
    st.results["lemma2"] = {"delta_m": rule.delta, "terms_m": rule.terms, "ratio_delta_over_E": rule.ratio}
    st.results["verified"] = {
        "delta_m": tuned.delta,
        "by_start_m": tuned.delta_by_start,
        "starts_differ": len({round(v, 12) for v in tuned.delta_by_start.values()}) > 1,
        "verified": tuned.verified,
        "safety_factor": cfg.safety_factor,
        "recommended_m": robust,
        "margin_over_lemma2": tuned.delta / rule.delta,
        "s_db": tuned.s_db,
        "s_db_zero_crossing": tuned.s_db_zero_crossing,
        "s_db_linear": tuned.s_db_linear,
    }
    title = f"# resetband tune: {markdown_text(ex.name)}"
    st.text(title, "", cfg.summary(markdown=True), "", "```", str(rule), "```", "")
    if cfg.design is not None:
        d = cfg.design
        st.results["design"] = {"params": d.params, "budget_deg": d.budget, "crossovers_rad_s": d.crossovers,
                                "phase_margins_deg": d.phase_margins}  # fmt: skip
        st.text("## The designed controller", "", "```", str(d), "```")
    st.text("## Loop margins", "", "```", str(loops["bls"]), str(loops["df"]), "```")
    if loops["bls"].crossovers.size > 1 or loops["df"].crossovers.size > 1:
        st.text(
            f"The open loop crosses 0 dB more than once; the bandwidth is the lowest crossover, "
            f"{format_frequency(omega_c)} on the describing-function loop."
        )
    starts = ", ".join(f"{s}: {format_length(v)}" for s, v in tuned.delta_by_start.items())
    st.text(
        "## The reset band",
        "",
        f"Simulation-verified band (smallest with no steady-state resets): {format_length(tuned.delta)} "
        f"({starts}){' — the start conditions disagree' if st.results['verified']['starts_differ'] else ''}. "
        f"Recommended with the safety factor k = {cfg.safety_factor:g}: **{format_length(robust)}**; that is "
        f"{tuned.delta / rule.delta:.2f} x the Lemma 2 band. S_sigma with it: "
        f"{max(tuned.s_db.values()):.1f} dB (zero crossing {tuned.s_db_zero_crossing:.1f} dB, linear "
        f"{tuned.s_db_linear:.1f} dB).",
    )

    if cfg.fit is not None:
        stage("the measured plant beside its fit")
        _measured(st, cfg, rule)
        st.lap("measured plant")
    stage("the open loop")
    st.place("open_loop", "Open loop of the BLS and of the SIDF, every crossing marked (circles: gain crossovers, "
             "squares: phase crossovers).")  # fmt: skip
    l_bls, l_df = describing.loop_bls(plant, ctrl, w), describing.loop_df(plant, ctrl, w)
    st.table("open_loop", {"omega_rad_s": w, "freq_hz": w / (2 * math.pi), "L_bls_db": 20 * np.log10(np.abs(l_bls)),
                           "L_bls_deg": plotting.loop_phase(plant, ctrl, w, l_bls),
                           "L_df_db": 20 * np.log10(np.abs(l_df)),
                           "L_df_deg": plotting.loop_phase(plant, ctrl, w, l_df)})  # fmt: skip
    st.lap("open loop")

    omega_ref = 2 * math.pi / cfg.period
    grid = _omega_grid(omega_ref, omega_c, lp.fs, 8 if quick else 30)
    stage(f"S_sigma at {grid.size} frequencies")
    curves: list[SSigmaResult] = [
        lp.with_(quantizer=None).s_sigma(grid, amp, label="no quantization, zero crossing"),
        lp.with_(reset=ZeroCrossing()).s_sigma(grid, amp, label="quantized, zero crossing"),
        lp.with_(reset=ResetBand(robust)).s_sigma(grid, amp, label=f"reset band {format_length(robust, 3)}"),
        lp.with_(reset=NoReset()).s_sigma(grid, amp, label="no reset (BLS)"),
    ]
    if "reset" in cfg.spec:  # the [reset] law of the config beside the band
        label = _law_label(cfg.spec["reset"])
        curves.append(lp.s_sigma(grid, amp, label=f"configured law: {label}"))
        at_ref = lp.s_sigma([omega_ref], amp)
        st.results["configured_law"] = {
            "spec": cfg.spec["reset"],
            "omega_rad_s": omega_ref,
            "s_db": float(at_ref.s_db[0]),
            "resets_per_period": float(at_ref.resets_per_period[0]),
            "flag": str(at_ref.flags[0]),
            "saturation": float(at_ref.saturation[0]),
            "u_peak": float(at_ref.u_peak[0]),
        }
        st.text(
            f"The configured law ({label}) at the reference's frequency: S_sigma "
            f"{with_flag(f'{at_ref.s_db[0]:.1f} dB', at_ref.flags[0])} with "
            f"{at_ref.resets_per_period[0]:g} resets per period."
        )
    st.figure("s_sigma", partial(plotting.s_sigma_plot, curves, resets=True), "S_sigma and resets per period.")
    if note := flag_note(curves):
        st.text(note)
    st.table("s_sigma", {"omega_rad_s": grid, **{c.label: c.s_db for c in curves}, **flag_columns(curves)})
    st.lap("S_sigma")

    deltas = np.linspace(0.0, 2.5 * tuned.delta, 11 if quick else 31)
    stage(f"S_sigma at {deltas.size} bands")
    sens = search.delta_sensitivity(lp, cfg.simulation_reference(cfg.tune_duration()), deltas, period=cfg.period)
    marks = {"Lemma 2": rule.delta, "recommended": robust}
    st.figure("s_sigma_vs_delta", partial(plotting.delta_sensitivity_plot, sens, marks),
              "S_sigma against the band at the configured reference.")  # fmt: skip
    st.table("s_sigma_vs_delta", {"delta_m": deltas, "s_db": sens.s_db, "resets_per_period": sens.resets_per_period})
    st.lap("S_sigma vs delta")

    stage("the steady state with the recommended band")
    start, duration = steady_state_window(omega_ref, periods=2)
    ref = cfg.simulation_reference(duration)
    runs = {
        "zero crossing": lp.with_(reset=ZeroCrossing()).simulate(ref, duration, window_start=start),
        f"band {format_length(robust, 3)}": lp.with_(reset=ResetBand(robust)).simulate(
            ref, duration, window_start=start
        ),
    }
    st.figure("band_time_response", partial(plotting.time_responses_plot, runs, unit="um" if amp > 1e-6 else "nm"),
              "Steady state with zero-crossing resets and with the recommended band.")  # fmt: skip
    st.results["time_responses"] = {k: r.metrics for k, r in runs.items()}
    st.lap("time responses")
    if c_folder is not None:
        stage("the controller as C code")
        exp = export_c(lp.with_(reset=ResetBand(robust)), c_folder, reference=ref, duration=duration, force=force)
        st.results["export_c"] = {
            "folder": str(c_folder),
            "files": [p.name for p in exp.files],
            "code_bytes": exp.code_bytes,
            "code_lines": exp.code_lines,
            "laws": exp.laws,
        }
        st.text(
            "## The controller as C code",
            "",
            f"`{c_folder}`: {', '.join(p.name for p in exp.files)} — the controller with the recommended band "
            f"({exp.code_bytes} bytes, {exp.code_lines} lines of C99), its harness and the steady-state run's "
            f"vectors. Check the port: `cc -std=c99 -O2 -ffp-contract=off rb_controller.c rb_controller_test.c -o "
            f"rb_controller_test && ./rb_controller_test rb_controller_vectors.csv`.",
        )
    if c_folder is not None:
        st.lap("export C")
    stage("figures and report")
    st.wait_figures()
    st.results["wall_time_s"] = time.perf_counter() - t0
    st.results["timings_s"] = dict(st.timings)
    st.text(f"The tuning took {st.results['wall_time_s']:.1f} s.")
    st.finish()
    return st


def _measured(st: Study, cfg: TuneConfig, rule: bands.DeltaRule) -> None:
    """The measured plant beside its fit: crossover, phase margin and Lemma 2 on each, the fit error, a figure."""
    assert cfg.fit is not None
    fit, ctrl = cfg.fit, cfg.loop.controller
    on_fit = cfg.lemma2(fit)  # the fit as measured: its rational part times the data's delay
    side = {}
    for name, p, r in (("data", cfg.plant, rule), ("fit", fit, on_fit)):
        side[name] = {
            "crossover_df_hz": describing.crossover(p, ctrl, "df") / (2 * math.pi),
            "phase_margin_df_deg": describing.phase_margin(p, ctrl, "df"),
            "lemma2_delta_m": r.delta,
        }
    st.results["measured_plant"] = {
        "on_data": side["data"],
        "on_fit": side["fit"],
        "fit": {
            "order": fit.system.order,
            "integrators": fit.integrators,
            "relative_degree": fit.relative_degree,
            "poles": fit.poles,
            "zeros": fit.zeros,
            "max_error_db": fit.max_error_db,
            "rms_error_db": fit.rms_error_db,
            "max_error_deg": fit.max_error_deg,
            "rms_error_deg": fit.rms_error_deg,
        },
    }
    delay_text = ""
    if fit.delay_source != "none":
        split = delay_split(fit.delay, cfg.loop.fs, cfg.loop.delay)
        st.results["measured_plant"]["delay"] = {
            "delay_s": fit.delay, "source": fit.delay_source, "samples": split.total, "zoh_samples": split.zoh,
            "computation_samples": split.computation, "remainder_samples": split.remainder,
        }  # fmt: skip
        delay_text = (
            f" The data contain a delay of {fit.delay * 1e6:.4g} us ({fit.delay_source}): {split}; the fit is made on "
            "the data without it, the simulations represent the ZOH and the computation delay."
        )
    rows = [
        ("crossover (DF)", *(f"{side[k]['crossover_df_hz']:.4g} Hz" for k in side)),
        ("phase margin (DF)", *(f"{side[k]['phase_margin_df_deg']:.4g} deg" for k in side)),
        ("Lemma 2 delta", *(format_length(side[k]["lemma2_delta_m"]) for k in side)),
    ]
    st.text(
        "## Measured plant and its fit",
        "",
        f"The closed-form analysis uses the measured data; the simulations use a fit of order {fit.system.order} "
        f"({fit.integrators} integrator(s), relative degree {fit.relative_degree}; vector fitting) with an error of "
        f"{fit.max_error_db:.3g} dB / {fit.max_error_deg:.3g} deg at most (rms {fit.rms_error_db:.3g} dB / "
        f"{fit.rms_error_deg:.3g} deg) over the fitted points.{delay_text}",
        "",
        "| | measured data | fitted model |",
        "|---|---|---|",
        *(f"| {a} | {b} | {c} |" for a, b, c in rows),
    )
    st.place("fit", "Measured frequency response and the fitted model, with the fit error.")
    st.table("fit", {"omega_rad_s": fit.omega, "data_db": fit.data.magnitude_db, "data_deg": fit.data.phase_deg,
                     "error_db": fit.error_db, "error_deg": fit.error_deg})  # fmt: skip


def _unstable_advice(message: str, cfg: TuneConfig, lp: Any) -> str:
    """``message`` of an unstable loop with the advice that fits its cause: a notch (or ``shape = true``) when the
    unstable frequency is a plant resonance above the crossover, lead at the crossover otherwise."""
    st = sampled_stability(lp.plant, lp.controller, lp.fs, lp.delay)
    omega_c = margins(cfg.plant, lp.controller, "df").crossover
    if not math.isfinite(omega_c):
        return message
    lo, hi = default_omega_range(cfg.plant, lp.controller)
    text = advice(cfg.plant, omega_c, [st.natural_frequency], (lo, hi))
    if "notch" not in text:
        return message
    for generic in (  # require_stable_bls's advice, which assumes the crossover is the cause
        "lower the controller gain (calibrate_gain) or add phase lead at the crossover (see resetband.margins)",
        "the continuous-time loop is stable, so the sampling and the delay cost the phase: reduce the delay, "
        "raise fs, or lower the crossover",
    ):
        if generic in message:
            return message.replace(generic, text)
    return f"{message}; {text}"


def margins_dict(m: Margins) -> dict[str, Any]:
    """The numbers of a :class:`~resetband.margins.Margins` result for ``results.json`` (rad/s, Hz, deg, dB)."""
    two_pi = 2 * math.pi
    return {
        "crossovers_rad_s": m.crossovers,
        "crossovers_hz": m.crossovers / two_pi,
        "phase_margins_deg": m.phase_margins,
        "phase_crossovers_rad_s": m.phase_crossovers,
        "phase_crossovers_hz": m.phase_crossovers / two_pi,
        "gain_margins_db": m.gain_margins,
        "phase_margin_deg": m.phase_margin,
        "gain_margin_db": m.gain_margin,
        "peak_sensitivity": m.peak_sensitivity,
        "peak_sensitivity_rad_s": m.peak_sensitivity_omega,
        "modulus_margin": m.modulus_margin,
        "text": str(m),
    }


def _law_label(spec: dict[str, Any]) -> str:
    """``band delta=2e-05, tau=0.002, shaped`` from a ``[reset]`` spec."""
    words = [spec["law"], *(f"{k}={v:g}" for k, v in spec.items() if isinstance(v, float))]
    return " ".join(words) + "".join(f", {k}" for k in ("shaping", "observer") if k in spec)


def run(args: argparse.Namespace) -> int:
    """``resetband tune``: prints the margins and the band and writes the report."""
    export = {} if args.export_c is None else {"export_dir": args.export_c}
    st = tune_config(args.config, args.out, quick=args.quick, csv=args.csv, force=args.force, **export)
    r: dict[str, Any] = st.results
    print(st.report[2])
    print()
    for m in r["margins"].values():
        print(m["text"])
    print()
    print("\n".join(st.report[st.report.index("```") + 1 : st.report.index("```", st.report.index("```") + 1)]))
    v = r["verified"]
    print()
    for start, d in v["by_start_m"].items():
        print(f"  verified, {start:<22} {format_length(d):>11}")
    print(
        f"  verified (all starts)          {format_length(v['delta_m']):>11}  = {v['margin_over_lemma2']:.2f} x Lemma 2"
    )
    print(f"recommended delta (k = {v['safety_factor']:g}): {format_length(v['recommended_m'])}")
    if "configured_law" in r:
        c = r["configured_law"]
        s_db = with_flag(f"{c['s_db']:.1f} dB", c["flag"])
        print(f"configured law ({_law_label(c['spec'])}): S_sigma {s_db}, {c['resets_per_period']:g} "
              "resets per period at the reference")  # fmt: skip
    if "measured_plant" in r:
        m = r["measured_plant"]
        print(
            f"measured plant: Lemma 2 delta {format_length(m['on_data']['lemma2_delta_m'])} on the data, "
            f"{format_length(m['on_fit']['lemma2_delta_m'])} on the fit (order {m['fit']['order']}, error max "
            f"{m['fit']['max_error_db']:.3g} dB / {m['fit']['max_error_deg']:.3g} deg); simulated on the fit"
        )
    if "export_c" in r:
        e = r["export_c"]
        print(f"wrote the controller as C code ({e['code_bytes']} bytes) to {e['folder']}/: {', '.join(e['files'])}")
    print(f"wrote {len(st.files) + 2} files to {st.out}/ in {r['wall_time_s']:.1f} s; see {st.out / 'report.md'}")
    if getattr(args, "timings", False):
        print(st.timings_text())
    return 0
