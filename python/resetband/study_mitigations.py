"""The mitigations section of :func:`~resetband.study.run_study`: every mitigation law tuned for the paper's mass
example over its references (``tune_law``), compared with the band, and on the double sine."""

from __future__ import annotations

from typing import Any

import numpy as np

from . import search
from .compare import compare_laws
from .examples import Example
from .families import Family
from .flags import flag_note, with_flag
from .loop import Loop
from .observer import kalman_observer
from .reset import NoReset, ObserverTrigger, ResetBand, ZeroCrossing
from .search import TuneLawResult
from .search_setup import _switched
from .signals import MultiSine, Sine
from .study_common import TWO_PI, omega_grid, reference_cases, tune_options
from .study_files import Study
from .sweep import sweep_scenarios
from .units import format_frequency as _freq
from .units import format_length as _len

# --- beyond the paper ----------------------------------------------------------------------------------------------
#: Frequencies (rad/s) of the comparison table: the mass example's, and the stage's at 1 to 100 Hz.
TABLE_OMEGA = {
    "mass": [10.0, 30.0, 50.0, 63.0, 100.0, 300.0, 1000.0],
    "stage": [TWO_PI * f for f in (1.0, 3.0, 5.0, 7.9, 10.0, 30.0, 100.0)],
}
#: The one-parameter families of the comparison: (registry name or None for the observer, label).
MITIGATIONS = (
    ("band", "reset band"),
    ("hysteresis", "hysteresis band"),
    ("tau", "time regularization"),
    ("lowpass", "low-pass shaped trigger"),
    (None, "observer trigger"),
    ("adaptive", "adaptive band"),
)


def _observer_family(ex: Example, references: list[Sine]) -> Family:
    """``ObserverTrigger(ZeroCrossing(), kalman_observer(plant, fs, p))`` over the process noise ``p``, searched on
    a log grid from 1e-3 to 1e3 times the plant input the references need (``max |R| / |P(j w)|``)."""
    u = max(r.amplitude / abs(ex.plant.frequency_response([r.omega])[0]) for r in references)
    return Family(
        "observer",
        lambda p: ObserverTrigger(ZeroCrossing(), kalman_observer(ex.plant, ex.fs, p)),
        "process_std (plant input units)",
        scale="log",
        default_bounds=(1e-3 * u, 1e3 * u),
    )


def tune_mitigations(st: Study, loop: Loop, references: list[Sine], **options: Any) -> dict[str, TuneLawResult]:
    """Every family of :data:`MITIGATIONS` tuned by :func:`~resetband.tune_law` (worst S_sigma over the references
    and the three start conditions)."""
    opts = {**tune_options(st.quick), **options}
    out = {}
    for name, label in MITIGATIONS:
        family = name if name is not None else _observer_family(st.example, references)
        out[label] = search.tune_law(loop, references, family, **opts)
    return out


def mitigations_section(st: Study) -> dict[str, Any]:
    """Beyond the paper: every mitigation law tuned by tune_law for the paper's references, S_sigma and resets per
    period against frequency beside the linear and the ideal reset loop, the high-frequency cost, the double sine."""
    ex = st.example
    amp = ex.amplitude
    cases = reference_cases(ex)
    refs = [Sine(amp, w) for w in cases.values()]
    starts = tune_options(st.quick).get("starts", search.STARTS)
    tuned = tune_mitigations(st, ex.loop(), refs)
    st.heading(
        "Beyond the paper: other mitigations",
        "Each mitigation law is a one-parameter family; `tune_law` picks the parameter that minimizes the worst "
        f"S_sigma over the paper's references ({', '.join(f'{_len(amp, 3)} at {c}' for c in cases)}) and the start "
        f"conditions ({', '.join(starts)}; windows of "
        f"{tune_options(st.quick)['periods']} periods, then checked on twice as many). The families: the reset band "
        "delta; the hysteresis band delta_on (re-armed at 2 delta_on); time regularization tau (zero crossing with a "
        "minimum dwell); a zero-crossing trigger on the error low-passed at a cutoff p rad/s (shaped reset); an "
        "observer trigger (zero crossing of r - y_hat, steady-state Kalman observer with the q^2/12 encoder model) "
        "over its process noise; an adaptive band kappa times the error peak of the last period (at least one "
        "encoder step).",
    )
    laws: dict[str, Any] = {"zero crossing": ZeroCrossing(), **{k: r.law for k, r in tuned.items()}}
    table_w = TABLE_OMEGA[ex.name]
    grid = omega_grid(ex, st.quick)
    apart = np.min(np.abs(grid[:, None] / np.array(table_w)[None, :] - 1), axis=1) > 0.01
    w = np.unique(np.concatenate([grid[apart], table_w]))
    cmp = compare_laws(ex.loop(), w, amp, laws)
    excess = cmp.excess_db()
    near = (w >= ex.omega_c / 3) & (w <= ex.omega_c)
    cost = {law: float(np.max(excess[near, i])) for i, law in enumerate(cmp.laws)}
    above = (w > max(cases.values())) & (w <= ex.omega_c)
    cost_above = {law: float(np.max(excess[above, i])) for i, law in enumerate(cmp.laws)}
    cols: dict[str, Any] = {"omega_rad_s": w}
    for i, law in enumerate(cmp.laws):
        key = law.replace(" ", "_").replace("-", "_")
        cols[f"{key}_db"] = cmp.s_db[:, i]
        cols[f"{key}_resets_per_period"] = cmp.resets_per_period[:, i]
        if cmp.flagged[:, i].any():
            cols[f"{key}_flag"] = cmp.flags[:, i]
    st.table("mitigations", cols)
    st.figure(
        "mitigations",
        cmp.plot,
        "S_sigma (top) and steady-state resets per period (bottom) against frequency for every mitigation law "
        "tuned for the paper's references, on the quantized loop; dashed: the linear loop (black, no reset) and "
        "the ideal reset loop (grey, zero crossing without quantization).",
    )
    if note := flag_note(cmp.s_sigma_curves()):
        st.text(note, f"Best law: {cmp.best()[1]}.")
    # the tuning table
    names = list(cases)
    head = " | ".join(f"S_sigma at {c}" for c in names)
    lines = [
        f"| law | parameter | tuned value | {head} | resets per period ({' / '.join(names)}) | "
        "cost near the bandwidth | largest excess above the references |",
        "|---|---|---|" + "---|" * len(names) + "---|---|---|",
    ]
    first = next(iter(tuned.values()))
    zc_db, zc_rpp = first.s_db_zero_crossing, first.resets_per_period_zero_crossing
    lines.append(
        "| zero crossing | - | - | " + " | ".join(f"{v:.1f} dB" for v in zc_db) + " | "
        + " / ".join(f"{v:.3g}" for v in zc_rpp)
        + f" | {cost['zero crossing']:+.1f} dB | {cost_above['zero crossing']:+.1f} dB |"
    )  # fmt: skip
    out: dict[str, Any] = {"references": list(cases), "laws": {}}
    for label, r in tuned.items():
        worst = np.max(r.s_db, axis=0)
        rpp = np.max(r.resets_per_period, axis=0)
        out["laws"][label] = {
            "family": r.family,
            "parameter": r.parameter,
            "value": r.value,
            "s_db_worst_start": dict(zip(names, worst.tolist(), strict=True)),
            "resets_per_period_worst_start": dict(zip(names, rpp.tolist(), strict=True)),
            "high_frequency_cost_db": cost[label],
            "largest_excess_above_references_db": cost_above[label],
            "at_bound": r.at_bound,
        }
        lines.append(
            f"| {label} | {r.parameter} | {r.value:.4g}{' (at a bound)' if r.at_bound else ''} | "
            + " | ".join(f"{v:.1f} dB" for v in worst) + " | " + " / ".join(f"{v:.3g}" for v in rpp)
            + f" | {cost[label]:+.1f} dB | {cost_above[label]:+.1f} dB |"
        )  # fmt: skip
    lin_db = tuned["reset band"].s_db_linear
    lines.append(
        "| linear (no reset) | - | - | " + " | ".join(f"{v:.1f} dB" for v in lin_db) + " | 0 | "
        f"{cost['linear']:+.1f} dB | {cost_above['linear']:+.1f} dB |"
    )
    freq = ["| law | " + " | ".join(_freq(x, 3) for x in table_w) + " |", "|---|" + "---|" * len(table_w)]
    at = [int(np.argmin(np.abs(w - x))) for x in table_w]
    for i, law in enumerate(cmp.laws):
        freq.append(f"| {law} | " + " | ".join(with_flag(f"{cmp.s_db[k, i]:.1f}", cmp.flags[k, i]) for k in at) + " |")
    out["s_sigma_db_at"] = {law: dict(zip([f"{x:.4g}" for x in table_w], [float(cmp.s_db[k, i]) for k in at],
                                          strict=True)) for i, law in enumerate(cmp.laws)}  # fmt: skip
    out["high_frequency_cost_db"] = cost
    out["cost_band_rad_s"] = [ex.omega_c / 3, ex.omega_c]
    best = min(tuned, key=lambda k: float(np.max(tuned[k].s_db)))
    close = [k for k in tuned if float(np.max(tuned[k].s_db)) <= float(np.max(tuned[best].s_db)) + 1.0]
    cheapest = min(close, key=lambda k: cost[k])
    out["best_at_references"], out["best_within_1_db_cheapest"] = best, cheapest
    costly = [k for k in tuned if cost[k] > 1.0]
    st.text(
        "Tuned laws, S_sigma worst over the start conditions (verification window) and resets per period there "
        "(zero crossing and linear: after the switching time); the cost near the bandwidth is the largest excess "
        "of S_sigma over the ideal reset loop between "
        f"omega_c/3 and omega_c ({ex.omega_c / 3:.0f} to {ex.omega_c:.0f} rad/s, cold start, 2-period window), and "
        "the last column the same excess over every frequency between the fastest reference and omega_c (where a "
        "band's error starts to cross it):",
        "",
        *lines,
        "",
        "S_sigma (dB, cold start, the standard 2-period window) at the table's frequencies:",
        "",
        *freq,
    )
    st.text(
        f"At the references the smallest worst-case S_sigma is the {best}'s ({np.max(tuned[best].s_db):.1f} dB); "
        f"of the laws within 1 dB of it the {cheapest} costs least near the bandwidth ({cost[cheapest]:+.1f} dB "
        f"against the ideal reset loop; the linear loop costs {cost['linear']:+.1f} dB, which is the reset's phase "
        "advantage). "
        + (
            f"Costing more than 1 dB there, so giving part of that advantage back: {', '.join(costly)}."
            if costly
            else "No tuned law costs more than 1 dB there."
        ),
    )
    st.results["mitigations"] = out
    if ex.name == "mass":
        _double_sine_mitigations(st, laws)
    return out


def _double_sine_mitigations(st: Study, laws: dict[str, Any]) -> None:
    """The tuned laws, unchanged, on the paper's double sine from each start condition, beside the fixed bands."""
    ex = st.example
    ds = st.results["double_sine"]
    ref = MultiSine([Sine(5e-3, TWO_PI * 5), Sine(5e-3 / 3, TWO_PI * 25)])
    bands_ = {
        f"band {_len(ds['multisine_rule_delta_m'], 3)} (multi-sine rule)": ResetBand(ds["multisine_rule_delta_m"]),
        f"band {_len(ds['verified_delta_m'], 3)} (verified for the double sine)": ResetBand(ds["verified_delta_m"]),
    }
    cands = {"linear (no reset)": NoReset(), **bands_, **laws}
    duration, switch = (1.6, 0.8) if st.quick else (3.0, 1.0)
    window = duration - 0.4  # the last two periods of the 5 Hz component
    scen = [
        {"reset": _switched(start, law, switch), "duration": duration, "settle": window}
        for law in cands.values()
        for start in search.STARTS
    ]
    res = sweep_scenarios(ex.loop(), scen, reference=ref)
    e = res.max_abs_e.reshape(len(cands), len(search.STARTS))
    rpp = res.resets_per_period.reshape(len(cands), len(search.STARTS))
    estimate = ds["max_abs_estimate_m"]
    lines = ["| law | max \\|e\\| (cold / after zero crossing / after linear) | resets per period | worst / linear "
             "estimate |", "|---|---|---|---|"]  # fmt: skip
    out = {}
    for i, label in enumerate(cands):
        ratio = float(np.max(e[i]) / estimate)
        out[label] = {"max_abs_e_m": dict(zip(search.STARTS, e[i].tolist(), strict=True)),
                      "resets_per_period": dict(zip(search.STARTS, rpp[i].tolist(), strict=True)),
                      "worst_over_linear_estimate": ratio}  # fmt: skip
        lines.append(
            f"| {label} | {' / '.join(_len(x, 3) for x in e[i])} | {' / '.join(f'{x:.3g}' for x in rpp[i])} | "
            f"{ratio:.2f} |"
        )
    handles = [k for k in laws if out[k]["worst_over_linear_estimate"] <= 1.2]
    hf = st.results["mitigations"]["high_frequency_cost_db"]
    linear_like = [k for k in handles if abs(hf[k] - hf["linear"]) <= 0.5]
    st.results["mitigations"]["double_sine"] = out
    st.results["mitigations"]["double_sine_handled_by"] = handles
    st.text(
        "The double sine (5 mm at 5 Hz + 5/3 mm at 25 Hz) with each law tuned above for the single sines, "
        f"unchanged, from each start condition (the law from t = 0, or after {switch:g} s of zero crossing or of "
        f"the linear loop; max |e| over the last 0.4 s of {duration:g} s), beside the linear loop and the two fixed "
        f"bands of the tuning section, against the linear estimate sum_i |S_BLS(j w_i)| R_i = {_len(estimate, 3)}:",
        "",
        *lines,
        "",
        "Within 20 % of the linear estimate from every start, without retuning: "
        + (", ".join(handles) if handles else "none of the tuned laws")
        + (
            f" ({' and '.join(linear_like)} cost{'s' if len(linear_like) == 1 else ''} as much as the linear loop "
            f"near the bandwidth: {', '.join(f'{hf[k]:+.1f} dB' for k in linear_like)} against "
            f"{hf['linear']:+.1f} dB)"
            if linear_like
            else ""
        )
        + f". The multi-sine rule's band ({_len(ds['multisine_rule_delta_m'], 3)}) keeps resetting; the band tuned "
        "for the single sines is far too narrow for the double sine's error.",
    )
