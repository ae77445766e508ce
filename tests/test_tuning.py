"""Reset-band tuning against independent values: Lemma 2 by hand with python-control's sensitivity, the paper's
worked numbers, superposition of the multi-sine rule, an FFT of a sampled double sine, and the simulated band
checked by counting resets in an independent Loop.simulate run."""

from __future__ import annotations

import math

import control
import matplotlib.pyplot as plt
import numpy as np
import pytest
from scipy.optimize import brentq

import resetband as rb
from resetband import bands, search

MASS = rb.examples.mass()
Q_MASS = 5e-3 / 2**9
OMEGA_6_4_HZ = 2 * np.pi * 6.4


def _paper_loop_gain(
    K: float, wi: float, wd: float, wt: float, wra: float, wr: float, wf: float
) -> control.TransferFunction:
    """``P C_BLS`` of the mass system written out from eq. (CgLp-PID), the GFORE without its reset."""
    s = control.tf("s")
    c = K * (1 + wi / s) * (s / wd + 1) / (s / wt + 1) / (s / wra + 1) * (s / wr + 1) / (s / wf + 1)
    return c / s**2


L_MASS = _paper_loop_gain(6.0954e5, 94, 530, 1680, 160, 172, 9420)


def s_mass(omega: float) -> float:
    """``|S_BLS(j omega)|`` of the mass system by python-control."""
    return abs(1 / (1 + L_MASS(1j * omega)))


def window_resets(loop: rb.Loop, start: str, delta: float, tune: search.TuneResult, reference: rb.Signal) -> int:
    """Resets in the steady-state window of an independent recorded run, counted from ``result.reset``."""
    band = rb.ResetBand(delta)
    law = {
        "cold": band,
        "after_zero_crossing": rb.Schedule([(0.0, rb.ZeroCrossing()), (tune.switch_time, band)]),
        "after_linear": rb.Schedule([(0.0, rb.NoReset()), (tune.switch_time, band)]),
    }[start]
    res = loop.with_(reset=law).simulate(reference, tune.duration[start])
    return int(np.count_nonzero(res.reset[res.t >= tune.window_start[start]]))


# --- closed-form rules -------------------------------------------------------------------------------------------
@pytest.mark.parametrize("omega_s", [50.0, OMEGA_6_4_HZ])
def test_lemma2_is_s_bls_times_amplitude_plus_half_q(omega_s: float) -> None:
    rule = bands.delta_lemma2(MASS.plant, MASS.controller, 5e-3, omega_s, Q_MASS)
    expected = s_mass(omega_s) * 5e-3 + Q_MASS / 2
    assert rule.delta == pytest.approx(expected, rel=1e-9)
    assert rule.tracking == pytest.approx(s_mass(omega_s) * 5e-3, rel=1e-9)
    assert rule.quantization == Q_MASS / 2
    assert rule.noise == 0
    assert rule.disturbance == 0
    assert rule.k == 1


def test_lemma2_at_50_rad_s_is_14_5_um_while_the_paper_rounds_up_to_20_um_with_a_full_q() -> None:
    rule = bands.delta_lemma2(MASS.plant, MASS.controller, 5e-3, 50.0, Q_MASS)
    assert rule.tracking == pytest.approx(9.66e-6, abs=0.01e-6)  # the paper: "the error is noted to be 10 um"
    assert rule.delta == pytest.approx(14.54e-6, abs=0.01e-6)
    assert rule.tracking + Q_MASS == pytest.approx(19.4e-6, abs=0.1e-6)  # the paper's "delta ~ 20 um"


def test_paper_16_um_example_does_not_follow_from_its_own_formula() -> None:
    paper = 5000e-6 * 0.00117 + 0.5 * 5000e-6 / 2**9
    assert paper == pytest.approx(10.73e-6, abs=0.01e-6)
    assert abs(paper - 16e-6) > 5e-6, "the paper's arithmetic gives 10.7 um, not 16 um"
    assert 5000e-6 * 0.00117 + Q_MASS == pytest.approx(16e-6, abs=0.4e-6), "16 um needs a full q"
    # and |S_BLS| = 0.00117 is at 6.66 Hz; at 6.4 Hz it is 0.00105
    assert s_mass(OMEGA_6_4_HZ) == pytest.approx(0.001045, abs=2e-6)
    f_117 = brentq(lambda w: s_mass(w) - 0.00117, 30.0, 60.0) / (2 * np.pi)
    assert f_117 == pytest.approx(6.66, abs=0.01)
    rule = bands.delta_lemma2(MASS.plant, MASS.controller, 5e-3, OMEGA_6_4_HZ, Q_MASS)
    assert rule.delta == pytest.approx(10.11e-6, abs=0.01e-6)


def test_safety_factor_scales_the_sum_of_all_terms() -> None:
    d = rb.Sine(0.5, 30.0)
    one = bands.delta_lemma2(MASS.plant, MASS.controller, 5e-3, 50.0, Q_MASS, noise_peak=2e-6, disturbance=d)
    k = bands.delta_lemma2(MASS.plant, MASS.controller, 5e-3, 50.0, Q_MASS, 1.5, noise_peak=2e-6, disturbance=d)
    assert k.delta == pytest.approx(1.5 * one.delta, rel=1e-12)
    assert one.delta == pytest.approx(one.tracking + one.quantization + one.noise + one.disturbance, rel=1e-12)
    assert k.terms["sum"] == pytest.approx(one.delta, rel=1e-12)


def test_noise_margin_is_the_peak_or_a_multiple_of_the_rms() -> None:
    base = bands.delta_lemma2(MASS.plant, MASS.controller, 5e-3, 50.0, Q_MASS)
    peak = bands.delta_lemma2(MASS.plant, MASS.controller, 5e-3, 50.0, Q_MASS, noise_peak=3e-6)
    rms = bands.delta_lemma2(MASS.plant, MASS.controller, 5e-3, 50.0, Q_MASS, noise_rms=1e-6, noise_sigmas=4)
    assert peak.delta - base.delta == pytest.approx(3e-6, rel=1e-9)
    assert rms.delta - base.delta == pytest.approx(4e-6, rel=1e-9)


def test_disturbance_margin_is_the_process_sensitivity_times_the_disturbance() -> None:
    d = rb.MultiSine([rb.Sine(0.2, 30.0), rb.Sine(0.05, 300.0)])
    rule = bands.delta_lemma2(MASS.plant, MASS.controller, 5e-3, 50.0, Q_MASS, disturbance=d)
    s = control.tf("s")
    ps = (1 / s**2) / (1 + L_MASS)
    expected = 0.2 * abs(ps(30j)) + 0.05 * abs(ps(300j))
    assert rule.disturbance == pytest.approx(expected, rel=1e-9)


def test_multisine_rule_equals_the_sum_of_single_sine_rules() -> None:
    double = rb.MultiSine([rb.Sine(5e-3, 2 * np.pi * 5), rb.Sine(5e-3 / 3, 2 * np.pi * 25)])
    multi = bands.delta_multisine(MASS.plant, MASS.controller, double, Q_MASS)
    singles = [
        bands.delta_lemma2(MASS.plant, MASS.controller, c.amplitude, c.omega, Q_MASS) for c in double.components
    ]
    assert multi.tracking == pytest.approx(sum(r.tracking for r in singles), rel=1e-12)
    assert multi.delta == pytest.approx(sum(r.delta for r in singles) - Q_MASS / 2, rel=1e-12)
    hand = 5e-3 * s_mass(2 * np.pi * 5) + 5e-3 / 3 * s_mass(2 * np.pi * 25) + Q_MASS / 2
    assert multi.delta == pytest.approx(hand, rel=1e-9)


def test_fourier_decomposition_of_a_sampled_double_sine_recovers_its_components() -> None:
    fs = 10e3
    t = np.arange(round(3 * 0.2 * fs)) / fs  # three periods of 5 Hz
    r = 5e-3 * np.sin(2 * np.pi * 5 * t + 0.3) + 5e-3 / 3 * np.sin(2 * np.pi * 25 * t - 1.1) + 1e-3
    comps = bands.fourier_components(r, fs).components
    assert len(comps) == 2
    np.testing.assert_allclose([c.amplitude for c in comps], [5e-3, 5e-3 / 3], rtol=1e-9)
    np.testing.assert_allclose([c.omega for c in comps], [2 * np.pi * 5, 2 * np.pi * 25], rtol=1e-12)
    np.testing.assert_allclose([c.phase for c in comps], [0.3, -1.1], atol=1e-9)
    # a record that is not a whole number of periods: `period` keeps the last whole periods
    trimmed = bands.fourier_components(np.concatenate([r[:777], r]), fs, period=0.2).components
    np.testing.assert_allclose([c.amplitude for c in trimmed], [5e-3, 5e-3 / 3], rtol=1e-9)


def test_sampled_reference_rule_equals_the_multisine_rule() -> None:
    fs = 10e3
    double = rb.MultiSine([rb.Sine(5e-3, 2 * np.pi * 5), rb.Sine(5e-3 / 3, 2 * np.pi * 25)])
    samples = double(np.arange(2000) / fs)
    sampled = bands.delta_multisine(MASS.plant, MASS.controller, samples, Q_MASS, fs=fs)
    closed = bands.delta_multisine(MASS.plant, MASS.controller, double, Q_MASS)
    assert sampled.delta == pytest.approx(closed.delta, rel=1e-9)


def test_limit_cycle_warning_near_the_bandwidth_only() -> None:
    with pytest.warns(bands.LimitCycleWarning, match="delta / E"):
        near = bands.delta_lemma2(MASS.plant, MASS.controller, 5e-3, 400.0, Q_MASS)
    assert near.ratio < bands.LIMIT_CYCLE_RATIO
    assert near.near_bandwidth
    # the same frequency with a safety factor, and a low frequency with delta / E ~ 1, do not warn
    assert bands.delta_lemma2(MASS.plant, MASS.controller, 5e-3, 400.0, Q_MASS, k=1.3).ratio > 1.25
    far = bands.delta_lemma2(MASS.plant, MASS.controller, 0.5, 50.0, Q_MASS)
    assert far.ratio < 1.01
    assert not far.near_bandwidth
    omega_c = brentq(lambda w: abs(L_MASS(1j * w)) - 1, 100.0, 1e4)
    assert near.omega_c == pytest.approx(omega_c, rel=1e-6)


def test_rule_table_lists_every_term() -> None:
    rule = bands.delta_lemma2(MASS.plant, MASS.controller, 5e-3, 50.0, Q_MASS, 1.2, noise_peak=1e-6)
    text = str(rule)
    for part in ("Lemma 2", "|S_BLS| |r| at 50 rad/s", "9.66 um", "q/2", "4.883 um", "noise", "1 um", "k", "1.2"):
        assert part in text, part
    assert float(rule) == rule.delta


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"k": 0.5}, "k"),
        ({"q": 0.0}, "q"),
        ({"q": -1e-6}, "q"),
        ({"q": math.nan}, "q"),
        ({"amplitude": math.nan}, "amplitude"),
        ({"omega_s": 0.0}, "omega_s"),
        ({"omega_s": -50.0}, "omega_s"),
        ({"omega_s": math.inf}, "omega_s"),
        ({"noise_peak": -1e-6}, "noise_peak"),
        ({"noise_peak": 1e-6, "noise_rms": 1e-6}, "noise_peak"),
    ],
)
def test_bad_rule_inputs_name_the_parameter(kwargs: dict[str, float], name: str) -> None:
    args = {"amplitude": 5e-3, "omega_s": 50.0, "q": Q_MASS} | kwargs
    with pytest.raises(rb.InvalidParameterError, match=f"invalid {name} ="):
        bands.delta_lemma2(MASS.plant, MASS.controller, **args)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"starts": ("warm",)}, "starts"),
        ({"starts": ()}, "starts"),
        ({"resets_per_period": -1.0}, "resets_per_period"),
        ({"resets_per_period": math.nan}, "resets_per_period"),
        ({"periods": 0.0}, "periods"),
        ({"bounds": (2e-5, 1e-5)}, "bounds"),
        ({"seeds": ()}, "seeds"),
    ],
)
def test_bad_search_inputs_name_the_parameter(kwargs: dict[str, object], name: str) -> None:
    with pytest.raises(rb.InvalidParameterError, match=f"invalid {name} ="):
        search.tune_delta(MASS.loop(), rb.Sine(5e-3, 50.0), **kwargs)  # type: ignore[arg-type]


def test_sampled_reference_needs_its_period_for_the_search() -> None:
    with pytest.raises(rb.InvalidParameterError, match="invalid period ="):
        search.tune_delta(MASS.loop(), np.zeros(1000))


# --- the simulation-verified band --------------------------------------------------------------------------------
STAGE = rb.examples.stage(q=10e-9)
STAGE_REF = rb.Sine(30e-6, 2 * np.pi * 7.9)
MASS_REF = rb.Sine(5e-3, 50.0)


@pytest.fixture(scope="module")
def stage_tune() -> search.TuneResult:
    return search.tune_delta(STAGE.loop(), STAGE_REF)


@pytest.fixture(scope="module")
def mass_tune() -> search.TuneResult:
    return search.tune_delta(MASS.loop(), MASS_REF)


@pytest.mark.parametrize("start", search.STARTS)
def test_verified_band_has_no_steady_state_resets_and_0_9_of_it_has(stage_tune: search.TuneResult, start: str) -> None:
    assert stage_tune.verified
    assert window_resets(STAGE.loop(), start, stage_tune.delta, stage_tune, STAGE_REF) == 0
    assert window_resets(STAGE.loop(), start, 0.9 * stage_tune.delta, stage_tune, STAGE_REF) > 0


@pytest.mark.parametrize("start", search.STARTS)
def test_mass_band_at_50_rad_s_holds_for_every_start(mass_tune: search.TuneResult, start: str) -> None:
    assert window_resets(MASS.loop(), start, mass_tune.delta, mass_tune, MASS_REF) == 0
    assert window_resets(MASS.loop(), start, 0.9 * mass_tune.delta, mass_tune, MASS_REF) > 0


def test_result_carries_lemma2_for_the_same_loop(stage_tune: search.TuneResult) -> None:
    rule = bands.delta_lemma2(STAGE.plant, STAGE.controller, 30e-6, 2 * np.pi * 7.9, 10e-9)
    assert stage_tune.lemma2.delta == pytest.approx(rule.delta, rel=1e-12)
    assert stage_tune.margin == pytest.approx(stage_tune.delta / rule.delta, rel=1e-12)
    assert stage_tune.resets_per_period_lemma2["cold"] > 0, "Lemma 2's band resets in simulation"
    assert "Lemma 2" in str(stage_tune)
    assert "after_linear" in str(stage_tune)


def test_after_linear_threshold_is_the_linear_loops_peak_measured_error(stage_tune: search.TuneResult) -> None:
    start = stage_tune.window_start["after_linear"]
    res = STAGE.loop(reset=rb.NoReset()).simulate(STAGE_REF, stage_tune.duration["after_linear"])
    e_lin = np.max(np.abs(res.e_q[res.t >= start]))
    assert stage_tune.e_linear == pytest.approx(e_lin, rel=1e-12)
    assert 0.99 * e_lin <= stage_tune.delta_by_start["after_linear"] <= 1.02 * e_lin


def test_start_conditions_need_different_bands_and_the_recommendation_covers_all(
    mass_tune: search.TuneResult,
) -> None:
    assert mass_tune.starts_differ
    assert mass_tune.delta == max(mass_tune.delta_by_start.values())
    assert mass_tune.delta > 1.3 * mass_tune.lemma2.delta, "Lemma 2 under-estimates the band at 50 rad/s"
    for start in mass_tune.starts:
        deltas, rpp = mass_tune.trials[start]
        tail = deltas >= mass_tune.delta_by_start[start]
        assert np.all(rpp[tail] == 0)
        assert np.all(mass_tune.islands[start] < mass_tune.delta_by_start[start])
    fig = mass_tune.plot()
    plt.close(fig)


def test_noise_seeds_each_stay_reset_free() -> None:
    loop = MASS.loop(noise_std=1e-6)
    tune = search.tune_delta(loop, MASS_REF, seeds=(0, 1), starts=("after_linear",), periods=10)
    assert tune.seeds == (0, 1)
    assert tune.verified
    assert tune.lemma2.noise == pytest.approx(3e-6)
    for seed in (0, 1):
        assert window_resets(loop.with_(seed=seed), "after_linear", tune.delta, tune, MASS_REF) == 0


def test_remark1_truncation_needs_about_the_same_band_as_rounding() -> None:
    floor = MASS.with_quantizer(rb.Quantizer(Q_MASS, "floor")).loop()
    a = search.tune_delta(floor, MASS_REF, starts=("after_linear",), periods=20)
    b = search.tune_delta(MASS.loop(), MASS_REF, starts=("after_linear",), periods=20)
    assert a.lemma2.delta == b.lemma2.delta
    assert a.delta == pytest.approx(b.delta, rel=0.1)


def test_a_reset_budget_allows_a_smaller_band(stage_tune: search.TuneResult) -> None:
    tune = search.tune_delta(STAGE.loop(), STAGE_REF, starts=("cold",), resets_per_period=5)
    assert tune.delta <= stage_tune.delta_by_start["cold"]
    n = window_resets(STAGE.loop(), "cold", tune.delta, tune, STAGE_REF)
    assert n <= 5 * tune.verify_periods


# --- S_sigma versus delta, linear range --------------------------------------------------------------------------
def test_delta_sensitivity_matches_s_sigma_and_shows_the_hard_border() -> None:
    deltas = np.array([5e-6, 10e-6, 20e-6, 30e-6])
    res = search.delta_sensitivity(MASS.loop(), rb.Sine(5e-3, OMEGA_6_4_HZ), deltas)
    for d, s in zip(deltas, res.s, strict=True):
        ref = MASS.loop(reset=rb.ResetBand(float(d))).s_sigma([OMEGA_6_4_HZ], 5e-3)
        assert s == pytest.approx(ref.s[0], rel=1e-12)
    assert np.all(res.resets_per_period[:2] > 0)
    assert np.all(res.resets_per_period[2:] == 0)
    assert np.all(res.s_db[2:] < res.s_db[1] - 8.0)
    cp = res.plot()
    assert len(cp.axes) == 2
    plt.close(cp.figure)


def test_linear_range_ends_below_the_lemma2_prediction() -> None:
    delta = 20e-6
    omega = np.arange(10.0, 101.0, 5.0)
    res = search.linear_range(MASS.loop(), delta, 5e-3, omega)
    ref = MASS.loop(reset=rb.ResetBand(delta)).s_sigma(omega, 5e-3, periods=20)
    np.testing.assert_array_equal(res.linear, ref.resets_per_period == 0)
    first_reset = omega[np.argmax(ref.resets_per_period > 0)]
    assert res.omega_s == first_reset - 5.0
    hand = brentq(lambda w: s_mass(w) * 5e-3 + Q_MASS / 2 - delta, 10.0, 100.0)
    assert res.omega_s_lemma2 == pytest.approx(hand, rel=1e-6)
    assert res.omega_s < res.omega_s_lemma2, "quantization feedback shrinks the linear range below Lemma 2's"
    plt.close(res.plot())
