"""Describing functions against independent values: closed forms, the describing function measured on the Rust
core's simulation (numeric_hosidf), python-control on the linear parts, and the paper's design numbers."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from resetband import examples
from resetband.describing import (
    calibrate_gain,
    complementary_sensitivity_bls,
    complementary_sensitivity_df,
    crossover,
    hosidf,
    loop_df,
    numeric_hosidf,
    phase_margin,
    sensitivity_bls,
    sensitivity_df,
    sidf,
)
from resetband.elements import cglp, clegg, fore, pi_ci, sore
from resetband.errors import InvalidParameterError
from resetband.reset import NoReset, ResetBand
from resetband.systems import ResetSystem, series, tf

MASS = examples.mass()
STAGE = examples.stage()

#: (system, frequencies in rad/s) covering every element kind, multi-state chains and D feedthrough
CASES = {
    "CI": (clegg(), [1.0, 50.0]),
    "FORE": (fore(100.0), [30.0, 1000.0]),
    "GFORE": (fore(100.0, 0.5), [30.0, 300.0]),
    "SORE": (sore(100.0, 0.5), [50.0, 300.0]),
    "GSORE": (sore(100.0, 0.7, -0.3), [50.0, 300.0]),
    "CgLp": (cglp(160.0, 172.0, 9420.0, 0.5), [160.0, 942.0]),
    "PI+CI": (pi_ci(2.0, 30.0, 0.6), [10.0, 100.0]),
    "CgLp-PID": (MASS.controller, [100.0, 942.0]),
}


def _to_control(sys: ResetSystem) -> control.StateSpace:
    return control.ss(sys.A, sys.B[:, None], sys.C[None, :], [[sys.D]])


# --- closed forms --------------------------------------------------------------------------------------------------


def test_clegg_sidf_is_one_over_j_omega_times_one_plus_4j_over_pi() -> None:
    w = np.geomspace(0.1, 1e4, 9)
    np.testing.assert_allclose(sidf(clegg(), w), (1 / (1j * w)) * (1 + 4j / np.pi), rtol=1e-13)


def test_clegg_sidf_magnitude_times_omega_is_1_6190() -> None:
    g = sidf(clegg(), np.array([0.5, 7.0, 300.0]))
    np.testing.assert_allclose(np.abs(g) * [0.5, 7.0, 300.0], math.sqrt(1 + 16 / np.pi**2), rtol=1e-13)
    assert math.sqrt(1 + 16 / np.pi**2) == pytest.approx(1.6190, abs=1e-4)


def test_clegg_sidf_phase_is_minus_38_1_deg() -> None:
    phase = np.degrees(np.angle(sidf(clegg(), 3.0)))
    assert phase == pytest.approx(math.degrees(math.atan(4 / np.pi)) - 90.0, abs=1e-12)
    assert phase == pytest.approx(-38.15, abs=0.01)


def test_gfore_sidf_equals_guo_scalar_expression() -> None:
    wr, gamma = 120.0, 0.4
    w = np.geomspace(5.0, 5e3, 7)
    e = np.exp(-np.pi * wr / w)
    theta = (2 / np.pi) * (1 + e) * (1 - gamma) / (1 + gamma * e) / ((wr / w) ** 2 + 1)
    expected = wr / (1j * w + wr) * (1 + 1j * theta)
    np.testing.assert_allclose(sidf(fore(wr, gamma), w), expected, rtol=1e-12)


def test_output_of_a_linear_system_is_its_frequency_response() -> None:
    lin = tf([1 / 530, 1.0], [1 / 1680, 1.0])
    w = np.geomspace(1.0, 1e5, 11)
    expected = control.frequency_response(control.tf([1 / 530, 1.0], [1 / 1680, 1.0]), w).complex
    np.testing.assert_allclose(sidf(lin, w), expected, rtol=1e-12)
    assert np.all(hosidf(lin, w, 3) == 0)


def test_reset_matrix_identity_gives_the_bls_of_a_chain() -> None:
    c = MASS.controller
    linear = ResetSystem(c.A, c.B, c.C, c.D, np.ones(c.order))
    w = np.geomspace(1.0, 1e4, 13)
    np.testing.assert_allclose(sidf(linear, w), control.frequency_response(_to_control(c), w).complex, rtol=1e-11)


def test_sidf_keeps_the_shape_of_omega() -> None:
    w = np.array([[10.0, 20.0], [30.0, 40.0]])
    assert sidf(fore(50.0), w).shape == (2, 2)
    assert hosidf(fore(50.0), w, 3).shape == (2, 2)


@settings(max_examples=25, deadline=None)
@given(wr=st.floats(1.0, 1e4), gamma=st.floats(-0.9, 1.0), ratio=st.floats(0.01, 100.0), k=st.floats(0.01, 100.0))
def test_gfore_sidf_depends_on_omega_over_wr_only(wr: float, gamma: float, ratio: float, k: float) -> None:
    a = sidf(fore(wr, gamma), ratio * wr)
    b = sidf(fore(k * wr, gamma), ratio * k * wr)
    assert b == pytest.approx(a, rel=1e-9, abs=1e-12)


# --- formulas against the describing function measured on the simulated reset system ------------------------------


@pytest.mark.parametrize("name", list(CASES))
def test_sidf_matches_the_numerical_describing_function(name: str) -> None:
    sys, w = CASES[name]
    num = numeric_hosidf(sys, w, harmonics=(1,))[:, 0]
    np.testing.assert_allclose(sidf(sys, w), num, rtol=1e-6)


@pytest.mark.parametrize("name", ["CI", "GFORE", "GSORE", "CgLp", "CgLp-PID"])
def test_hosidf_matches_the_numerical_harmonics(name: str) -> None:
    sys, w = CASES[name]
    num = numeric_hosidf(sys, w, harmonics=(3, 5, 7))
    for k, n in enumerate((3, 5, 7)):
        np.testing.assert_allclose(hosidf(sys, w, n), num[:, k], rtol=1e-6)


def test_even_harmonics_vanish_and_hosidf_1_is_the_sidf() -> None:
    sys, w = CASES["CgLp-PID"]
    num = numeric_hosidf(sys, w, harmonics=(1, 2, 4))
    scale = np.abs(num[:, 0])
    assert np.all(np.abs(num[:, 1:]) < 1e-9 * scale[:, None])
    assert np.all(hosidf(sys, w, 2) == 0)
    np.testing.assert_array_equal(hosidf(sys, w, 1), sidf(sys, w))


@pytest.mark.parametrize("name", ["CI", "GFORE", "CgLp", "CgLp-PID"])
@pytest.mark.parametrize("ratio", [0.3, 0.7])
def test_reset_band_sidf_and_hosidf_match_the_numerics(name: str, ratio: float) -> None:
    sys, w = CASES[name]
    amp = 2.0
    num = numeric_hosidf(sys, w[1:], amplitude=amp, reset=ResetBand(ratio * amp), harmonics=(1, 3))
    np.testing.assert_allclose(sidf(sys, w[1:], ratio * amp, amp), num[:, 0], rtol=1e-6)
    np.testing.assert_allclose(hosidf(sys, w[1:], 3, ratio * amp, amp), num[:, 1], rtol=1e-6)


def _paper_generalized_df_clegg(omega: float, ratio: float) -> complex:
    """Eq. (GeneralizedDF) as printed, for the CI (A = 0, so Theta_rho = 4/pi and Theta_s = Theta_rho cos(phi))."""
    phi = np.pi - math.asin(ratio)
    return complex((1 / (1j * omega)) * (1 + np.exp(1j * phi) * 1j * (4 / np.pi) * math.cos(phi)))


@pytest.mark.parametrize(("ratio", "error"), [(0.3, 0.551), (0.7, 1.711)])
def test_printed_generalized_df_is_not_the_entering_band_describing_function(ratio: float, error: float) -> None:
    w = 10.0
    num = numeric_hosidf(clegg(), w, reset=ResetBand(ratio), harmonics=(1,))[0]
    assert abs(_paper_generalized_df_clegg(w, ratio) - num[0]) / abs(num[0]) == pytest.approx(error, abs=1e-3)
    assert abs(sidf(clegg(), w, ratio, 1.0) / num - 1) < 1e-8


def test_band_zero_is_the_standard_sidf() -> None:
    sys, w = CASES["CgLp-PID"]
    np.testing.assert_allclose(sidf(sys, w, 0.0, 1.0), sidf(sys, w), rtol=1e-14)
    np.testing.assert_allclose(hosidf(sys, w, 5, 0.0, 1.0), hosidf(sys, w, 5), rtol=1e-14)


@pytest.mark.parametrize("delta", [1.0, 1.5])
def test_band_at_or_above_the_amplitude_never_resets_and_gives_the_bls(delta: float) -> None:
    sys, w = CASES["CgLp"]
    bls = sys.base.frequency_response(w)
    np.testing.assert_array_equal(sidf(sys, w, delta, 1.0), bls)
    assert np.all(hosidf(sys, w, 3, delta, 1.0) == 0)
    np.testing.assert_allclose(numeric_hosidf(sys, w, reset=ResetBand(delta), harmonics=(1,))[:, 0], bls, rtol=1e-8)


def test_numeric_harness_without_reset_reproduces_the_bls_frequency_response() -> None:
    c = MASS.controller
    w = np.array([20.0, 942.0, 5000.0])
    num = numeric_hosidf(c, w, reset=NoReset(), harmonics=(1, 3))
    expected = control.frequency_response(_to_control(c), w).complex
    np.testing.assert_allclose(num[:, 0], expected, rtol=1e-9)
    assert np.all(np.abs(num[:, 1]) < 1e-9 * np.abs(expected))


def test_numeric_errors_are_first_order_with_a_band_second_order_without() -> None:
    sys, w = clegg(), 10.0
    exact_zc, exact_band = sidf(sys, w), sidf(sys, w, 0.5, 1.0)
    zc = [abs(numeric_hosidf(sys, w, harmonics=(1,), samples_per_period=n, extrapolate=False)[0] / exact_zc - 1)
          for n in (1024, 2048)]  # fmt: skip
    band = [
        abs(numeric_hosidf(sys, w, reset=ResetBand(0.5), harmonics=(1,), samples_per_period=n, extrapolate=False)[0]
            / exact_band - 1)
        for n in (1024, 2048)
    ]  # fmt: skip
    assert zc[0] / zc[1] == pytest.approx(4.0, rel=0.02)
    assert band[0] / band[1] == pytest.approx(2.0, rel=0.02)


def test_series_chain_with_feedthrough_matches_numerics() -> None:
    chain = series(tf([1 / 50, 1.0], [1 / 500, 1.0]), fore(80.0, 0.2), tf([2.0, 30.0], [1.0, 0.0]))
    w = np.array([40.0, 400.0])
    np.testing.assert_allclose(sidf(chain, w), numeric_hosidf(chain, w, harmonics=(1,))[:, 0], rtol=1e-6)


# --- loop quantities -----------------------------------------------------------------------------------------------


def test_loop_df_is_plant_times_sidf() -> None:
    w = np.geomspace(10.0, 1e4, 7)
    expected = MASS.plant.frequency_response(w) * sidf(MASS.controller, w)
    np.testing.assert_allclose(loop_df(MASS.plant, MASS.controller, w), expected, rtol=1e-14)
    np.testing.assert_allclose(sensitivity_df(MASS.plant, MASS.controller, w), 1 / (1 + expected), rtol=1e-13)
    np.testing.assert_allclose(
        complementary_sensitivity_df(MASS.plant, MASS.controller, w), expected / (1 + expected), rtol=1e-13
    )


def test_bls_sensitivities_match_python_control_feedback() -> None:
    p = control.tf([1.0], [1.0, 0.0, 0.0])
    c = _to_control(MASS.controller)
    w = np.geomspace(1.0, 1e4, 25)
    s_ref = control.frequency_response(control.feedback(1, p * c), w).complex
    t_ref = control.frequency_response(control.feedback(p * c, 1), w).complex
    np.testing.assert_allclose(sensitivity_bls(MASS.plant, MASS.controller, w), s_ref, rtol=1e-8)
    np.testing.assert_allclose(complementary_sensitivity_bls(MASS.plant, MASS.controller, w), t_ref, rtol=1e-8)


def test_mass_bls_sensitivity_at_6_4_hz() -> None:
    w = 2 * np.pi * 6.4
    p = control.tf([1.0], [1.0, 0.0, 0.0])
    ref = abs(control.frequency_response(control.feedback(1, p * _to_control(MASS.controller)), [w]).complex[0])
    assert abs(sensitivity_bls(MASS.plant, MASS.controller, w)) == pytest.approx(ref, rel=1e-9)
    assert ref == pytest.approx(1.045e-3, rel=1e-3)  # the paper quotes 0.00117 (reached at about 6.6 Hz)


def test_linear_crossover_and_phase_margin_match_python_control() -> None:
    p = control.tf([3.038e4], [1.0, 0.7413, 243.3])
    c = _to_control(STAGE.controller)
    _, pm, _, _, wc, _ = control.stability_margins(p * c)
    assert crossover(STAGE.plant, STAGE.controller, "bls") == pytest.approx(wc, rel=1e-8)
    assert phase_margin(STAGE.plant, STAGE.controller, "bls") == pytest.approx(pm, abs=1e-6)


def test_stage_table_is_designed_on_the_df_loop_at_150_hz_and_40_deg() -> None:
    wc = crossover(STAGE.plant, STAGE.controller)
    assert wc / (2 * np.pi) == pytest.approx(150.0, rel=1e-3)
    assert abs(loop_df(STAGE.plant, STAGE.controller, wc)) == pytest.approx(1.0, rel=1e-12)
    assert phase_margin(STAGE.plant, STAGE.controller) == pytest.approx(40.0, abs=0.2)
    assert calibrate_gain(STAGE.plant, STAGE.controller, 2 * np.pi * 150.0) == pytest.approx(1.0, abs=1e-3)
    assert crossover(STAGE.plant, STAGE.controller, "bls") / (2 * np.pi) < 145.0


@pytest.mark.parametrize("method", ["df", "bls"])
def test_calibrated_gain_puts_the_crossover_at_omega_c(method: str) -> None:
    k = calibrate_gain(MASS.plant, MASS.controller, 942.0, method)
    c = MASS.controller
    scaled = ResetSystem(c.A, c.B, k * c.C, k * c.D, c.A_rho)
    assert crossover(MASS.plant, scaled, method) == pytest.approx(942.0, rel=1e-10)
    np.testing.assert_allclose(sidf(scaled, [100.0, 942.0]), k * sidf(c, [100.0, 942.0]), rtol=1e-13)


def test_crossover_is_nan_when_the_loop_gain_never_falls_through_one() -> None:
    assert math.isnan(crossover(tf([1e-3], [1.0, 1.0]), fore(10.0)))
    assert math.isnan(phase_margin(tf([1e-3], [1.0, 1.0]), fore(10.0)))


# --- validation ----------------------------------------------------------------------------------------------------


def test_invalid_arguments_name_the_parameter() -> None:
    with pytest.raises(InvalidParameterError, match="omega"):
        sidf(clegg(), [1.0, -2.0])
    with pytest.raises(InvalidParameterError, match="amplitude"):
        sidf(clegg(), 1.0, delta=0.1)
    with pytest.raises(InvalidParameterError, match="delta"):
        sidf(clegg(), 1.0, delta=-0.1, amplitude=1.0)
    with pytest.raises(InvalidParameterError, match="n"):
        hosidf(clegg(), 1.0, 0)
    with pytest.raises(InvalidParameterError, match="method"):
        crossover(MASS.plant, MASS.controller, "nyquist")  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match="samples_per_period"):
        numeric_hosidf(clegg(), 1.0, samples_per_period=101)
    with pytest.raises(InvalidParameterError, match="reset"):
        numeric_hosidf(clegg(), 1.0, reset="band")  # type: ignore[arg-type]
