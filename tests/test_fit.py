"""Fitting a model to frequency-response data (resetband.fit) against known truth: data sampled from the paper's
stage, a free mass 1/s^2 and a two-mass stage with rigid-body poles, with and without 2 % complex Gaussian noise;
poles and zeros against np.roots of the true polynomials, the fitted model evaluated by python-control, and the
reset band (Lemma 2 and the simulation-verified tune_delta) on the fit against the one on the true model."""

from __future__ import annotations

import re

import control
import numpy as np
import pytest

import resetband as rb
from resetband import search
from resetband.plotting import ControlPlot

M1, M2, K, C = 0.5, 0.2, 2e5, 2.0
#: name: (numerator, denominator, measured omega (rad/s), order)
PLANTS = {
    "stage": ([3.038e4], [1.0, 0.7413, 243.3], np.geomspace(2 * np.pi * 0.5, 2 * np.pi * 2000.0, 300), 2),
    "free_mass": ([1.0], [1.0, 0.0, 0.0], np.geomspace(1.0, 1e4, 200), 2),
    "two_mass": (
        [M2, C, K],
        np.polymul([1.0, 0.0, 0.0], [M1 * M2, (M1 + M2) * C, (M1 + M2) * K]),
        np.geomspace(10.0, 1e5, 400),
        4,
    ),
}
NOISE = 0.02


def measured(name: str, noise: float, seed: int = 0) -> tuple[rb.FrequencyResponse, control.TransferFunction]:
    """The true TF (python-control) and its response at the plant's frequencies with relative complex Gaussian
    noise ``P (1 + noise (n_re + j n_im) / sqrt(2))``."""
    num, den, w, _ = PLANTS[name]
    true = control.tf(num, den)
    h = np.asarray(true(1j * w), complex)
    rng = np.random.default_rng(seed)
    h = h * (1 + noise * (rng.standard_normal(w.size) + 1j * rng.standard_normal(w.size)) / np.sqrt(2))
    return rb.frd(w, h, name), true


def assert_roots_match(fitted: np.ndarray, truth: np.ndarray, rtol: float) -> None:
    """Each true root has a fitted one within ``rtol`` of its modulus (exact zeros: within 1e-12)."""
    assert fitted.size == truth.size
    left = list(fitted)
    for r in sorted(truth, key=abs):
        k = int(np.argmin([abs(f - r) for f in left]))
        assert abs(left[k] - r) <= max(rtol * abs(r), 1e-12), (left[k], r)
        left.pop(k)


def evaluate(system: rb.StateSpace, w: np.ndarray) -> np.ndarray:
    """The fitted model's response by python-control (independent of StateSpace.frequency_response)."""
    g = control.ss(system.A, system.B.reshape(-1, 1), system.C.reshape(1, -1), system.D)
    return np.asarray(g(1j * w), complex)


@pytest.mark.parametrize("noise", [0.0, NOISE], ids=["exact", "noise2pct"])
@pytest.mark.parametrize("name", list(PLANTS))
def test_fitted_poles_and_zeros_match_the_truth(name: str, noise: float) -> None:
    num, den, _, order = PLANTS[name]
    data, _ = measured(name, noise)
    result = rb.fit(data, order)
    rtol = 1e-4 if noise == 0 else 0.03
    assert_roots_match(result.poles, np.roots(den), rtol)
    assert_roots_match(result.zeros, np.roots(num), rtol)
    assert result.converged
    assert result.system.order == order
    assert result.system.D == 0.0
    assert result.relative_degree == len(den) - len(num)
    assert result.integrators == (0 if name == "stage" else 2)


@pytest.mark.parametrize("name", list(PLANTS))
def test_fit_error_is_reported_per_frequency_in_db_and_degrees(name: str) -> None:
    data, true = measured(name, NOISE)
    result = rb.fit(data, PLANTS[name][3])
    ratio = evaluate(result.system, data.omega) / data.response
    np.testing.assert_allclose(result.error_db, 20 * np.log10(np.abs(ratio)), atol=1e-9)
    np.testing.assert_allclose(result.error_deg, np.degrees(np.angle(ratio)), atol=1e-7)
    assert result.max_error_db == pytest.approx(np.max(np.abs(20 * np.log10(np.abs(ratio)))), abs=1e-9)
    assert result.rms_error_db == pytest.approx(np.sqrt(np.mean((20 * np.log10(np.abs(ratio))) ** 2)), abs=1e-9)
    assert result.max_error_deg == pytest.approx(np.max(np.abs(np.degrees(np.angle(ratio)))), abs=1e-7)
    # 2 % complex noise is NOISE/sqrt(2) per component: 0.123 dB and 0.81 deg rms; the fit error against the data
    # is that noise, and against the truth far less (largest at the lightly damped resonance)
    assert result.rms_error_db == pytest.approx(20 / np.log(10) * NOISE / np.sqrt(2), rel=0.1)
    assert result.rms_error_deg == pytest.approx(np.degrees(NOISE / np.sqrt(2)), rel=0.1)
    truth_error = evaluate(result.system, data.omega) / np.asarray(true(1j * data.omega), complex)
    assert np.max(np.abs(20 * np.log10(np.abs(truth_error)))) < 0.15
    assert np.max(np.abs(np.degrees(np.angle(truth_error)))) < 0.5


@pytest.mark.parametrize("name", list(PLANTS))
def test_without_noise_the_fit_is_the_truth_at_every_frequency(name: str) -> None:
    data, true = measured(name, 0.0)
    result = rb.fit(data, PLANTS[name][3])
    assert result.max_error_db < 1e-6
    assert result.max_error_deg < 1e-5
    w = np.geomspace(data.omega[0] / 100, data.omega[-1] * 100, 50)  # well outside the data as well
    np.testing.assert_allclose(evaluate(result.system, w), np.asarray(true(1j * w), complex), rtol=1e-5)


def test_a_free_mass_comes_back_as_a_double_integrator() -> None:
    data, _ = measured("free_mass", NOISE)
    result = rb.fit(rb.frd(data.omega, data.response / 0.5), 2)  # m = 0.5 kg
    sys = result.system
    np.testing.assert_array_equal(result.poles, [0.0, 0.0])
    np.testing.assert_array_equal(np.linalg.matrix_power(sys.A, 2), np.zeros((2, 2)))  # nilpotent: 1/s^2
    assert sys.D == 0.0
    w = np.array([1e-3, 1.0, 1e6])
    gain = evaluate(sys, w) * (1j * w) ** 2
    np.testing.assert_allclose(gain, gain[0], rtol=1e-12)  # exactly k / s^2 ...
    assert gain[0].real == pytest.approx(2.0, rel=0.01)  # ... with k = 1/m to the noise's precision
    assert abs(gain[0].imag) < 1e-12


def test_the_fit_is_real_and_strictly_proper_and_runs_in_a_loop() -> None:
    data, _ = measured("two_mass", NOISE)
    sys = rb.fit(data, 4).system
    for m in (sys.A, sys.B, sys.C):
        assert m.dtype == np.float64
    assert sys.D == 0.0
    ctrl = rb.cglp_pid(K=1.2e5, wi=94.0, wd=530.0, wt=1680.0, wra=160.0, wr=172.0, wf=9420.0, gamma=0.5)
    res = rb.Loop(sys, ctrl, 10e3).simulate(rb.Sine(1e-3, 40.0), 0.5)
    assert np.all(np.isfinite(res.metrics["max_abs_e"]))


def test_python_control_data_and_an_explicit_structure() -> None:
    num, den, w, _ = PLANTS["two_mass"]
    cfrd = control.frd(control.tf(num, den), w)
    result = rb.fit(cfrd, 4, relative_degree=2, integrators=2)
    assert_roots_match(result.zeros, np.roots(num), 1e-6)
    with pytest.raises(rb.InvalidParameterError, match=r"relative_degree = 1: must be >= integrators = 2"):
        rb.fit(cfrd, 4, relative_degree=1, integrators=2)


def test_an_imposed_relative_degree_leaves_no_spurious_zeros() -> None:
    data, _ = measured("stage", NOISE)
    free = rb.fit(data, 2, relative_degree=1)
    exact = rb.fit(data, 2, relative_degree=2)
    assert free.zeros.size == 1  # a far-away zero fitted to the noise
    assert exact.zeros.size == 0
    w = np.array([1e5, 1e6])
    slope = np.diff(np.log10(np.abs(evaluate(exact.system, w))))[0]
    assert slope == pytest.approx(-2.0, abs=1e-6)


def test_unstable_poles_are_reflected_unless_stable_is_false() -> None:
    num, den = [100.0], [1.0, -2.0, 101.0]  # poles 1 +- 10j
    w = np.geomspace(0.5, 500.0, 200)
    data = rb.frd(w, np.asarray(control.tf(num, den)(1j * w), complex))
    free = rb.fit(data, 2, stable=False)
    assert_roots_match(free.poles, np.roots(den), 1e-6)
    with pytest.warns(rb.FitWarning, match=r"well above the data's noise"):  # stable poles cannot follow them
        stable = rb.fit(data, 2)
    assert np.all(stable.poles.real < 0)


def test_zero_weight_ignores_corrupted_points() -> None:
    data, _ = measured("stage", 0.0)
    bad = data.response.copy()
    bad[100:110] *= 3.0
    weight = np.ones(bad.size)
    weight[100:110] = 0.0
    result = rb.fit(rb.frd(data.omega, bad), 2, weight=weight)
    assert_roots_match(result.poles, np.roots(PLANTS["stage"][1]), 1e-8)
    assert result.max_error_db == pytest.approx(20 * np.log10(3.0), rel=1e-6)  # the corrupted points, reported


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"order": 0}, r"order = 0: must be an integer in \[1, 16\]"),
        ({"order": 2.0}, r"order = 2\.0: must be an integer"),
        ({"order": 17}, r"order = 17: must be an integer in \[1, 16\].*at most 16, the largest plant a Loop"),
        ({"order": "six"}, r"order = 'six': must be an integer number of states or 'auto'"),
        ({"order": 2, "delay": -1e-6}, r"delay = -1e-06: the pure delay must be >= 0 s"),
        ({"order": 2, "delay": "guess"}, r"delay = 'guess': must be a delay in s"),
        ({"order": 2, "integrators": 3}, r"integrators = 3: must be an integer in \[0, 2\]"),
        ({"order": 2, "relative_degree": 3}, r"relative_degree = 3: must be an integer in \[1, 2\]"),
        ({"order": 2, "weight": [1.0, 2.0]}, r"weight = .*: must be 300 non-negative numbers"),
        ({"order": 2, "weight": -np.ones(300)}, r"weight = .*: must be 300 non-negative numbers"),
        ({"order": 2, "max_iter": 0}, r"max_iter = 0"),
    ],
)
def test_bad_fit_parameters_are_named(kwargs: dict, message: str) -> None:
    data, _ = measured("stage", 0.0)
    with pytest.raises(rb.InvalidParameterError, match=message):
        rb.fit(data, **kwargs)


def test_a_model_is_not_data() -> None:
    with pytest.raises(rb.InvalidParameterError, match="must be frequency-response data"):
        rb.fit(rb.examples.stage().plant, 2)


def test_plot_shows_data_fit_and_error() -> None:
    import matplotlib.pyplot as plt

    data, _ = measured("stage", NOISE)
    result = rb.fit(data, 2)
    cp = result.plot()
    assert isinstance(cp, ControlPlot)
    assert cp.axes.size == 4
    np.testing.assert_allclose(cp.lines["error"][0].get_ydata(), result.error_db)
    np.testing.assert_allclose(cp.lines["data"][0].get_ydata(), data.magnitude_db)
    assert "max error" in cp.axes[0].get_title()
    assert "order 2" in str(result)
    plt.close(cp.figure)


# --- the reset band from data and from the fit --------------------------------------------------------------------
EXAMPLES = {
    "stage": (rb.examples.stage(), "stage", rb.Sine(30e-6, 2 * np.pi * 7.9)),
    "mass": (rb.examples.mass(), "free_mass", rb.Sine(5e-3, 50.0)),
}


@pytest.mark.parametrize("example", list(EXAMPLES))
def test_tune_delta_on_the_fit_of_noisy_data_is_within_3_percent_of_the_true_model(example: str) -> None:
    """The full default tune_delta (three start conditions, verification window), on the true plant and on the
    model fitted to its FRD with 2 % noise; Lemma 2 on the noise-free data within 0.5 % as well."""
    ex, plant, ref = EXAMPLES[example]
    data, _ = measured(plant, NOISE, seed=1)
    fitted = rb.fit(data, 2).system
    on_true = search.tune_delta(ex.loop(), ref)
    on_fit = search.tune_delta(ex.loop().with_(plant=fitted), ref)
    assert on_true.verified
    assert on_fit.verified
    assert on_fit.delta == pytest.approx(on_true.delta, rel=0.03)
    exact, _ = measured(plant, 0.0)
    q = ex.quantizer.q
    lemma_true = rb.delta_lemma2(ex.plant, ex.controller, ref.amplitude, ref.omega, q)
    lemma_data = rb.delta_lemma2(exact, ex.controller, ref.amplitude, ref.omega, q)
    assert lemma_data.delta == pytest.approx(lemma_true.delta, rel=5e-3)


def assert_warned(record: pytest.WarningsRecorder, pattern: str) -> None:
    messages = [str(w.message) for w in record]
    assert any(re.search(pattern, m) for m in messages), messages


# --- fits that say when they are wrong --------------------------------------------------------------------------
@pytest.mark.parametrize("sign", [1.0, -1.0], ids=["lhp_zero", "rhp_zero"])
def test_a_relative_degree_raised_to_the_integrator_count_warns(sign: float) -> None:
    w = np.geomspace(10.0, 1e5, 300)
    true = control.tf([sign / 2000.0, 1.0], [1.0, 0.0, 0.0])  # (1 +- s/2000)/s^2: relative degree 1
    data = rb.frd(w, np.asarray(true(1j * w), complex))
    with pytest.warns(rb.FitWarning) as record:  # and unconverged: no 3-pole model of that form fits
        result = rb.fit(data, 3)
    assert_warned(record, r"relative degree 1, below the 2 integrator\(s\): it was raised to 2")
    assert result.relative_degree == 2
    assert result.max_error_db > 20  # G = s^2 P is improper: the model cannot follow the top of the data


def test_an_unconverged_relocation_warns_and_says_so() -> None:
    data, _ = measured("stage", NOISE)
    with pytest.warns(rb.FitWarning) as record:  # and an error far above the noise
        result = rb.fit(data, 4, max_iter=1)
    assert_warned(record, r"did not converge in 1 iterations")
    assert not result.converged


def test_poles_the_data_cannot_support_warn() -> None:
    data, _ = measured("stage", NOISE)
    with pytest.warns(rb.FitWarning) as record:
        rb.fit(data, 12)
    assert_warned(record, r"pole\(s\) inside the data more lightly damped than the data resolve")


def test_auto_order_is_the_lowest_within_the_noise_and_reports_each_order_tried() -> None:
    data, true = measured("two_mass", NOISE)
    result = rb.fit(data, "auto")
    assert result.system.order == 4
    assert result.noise == pytest.approx(NOISE, rel=0.15)  # the data's scatter gives the noise back
    assert result.order_errors is not None
    assert list(result.order_errors) == [2, 3, 4]
    assert result.order_errors[4] <= 1.25 * result.noise < min(result.order_errors[2], result.order_errors[3])
    assert result.order_errors[4] == pytest.approx(result.rms_log_error, rel=1e-6)
    assert_roots_match(result.poles, np.roots(true.den[0][0]), 0.02)


def test_auto_order_that_never_reaches_the_noise_warns_with_the_errors() -> None:
    data, _ = measured("two_mass", NOISE)
    with pytest.warns(rb.FitWarning) as record:  # and the order-3 fit's own: far above the noise
        result = rb.fit(data, "auto", max_order=3)
    assert_warned(record, r"no order up to 3 fits within the noise .*2: [\d.]+, 3: [\d.]+")
    assert result.system.order in (2, 3)


def test_an_order_whose_model_is_zero_is_a_named_error_and_auto_skips_it() -> None:
    # 1/s^2 data and one integrator at order 1: the model g/s is imaginary where the data are real and negative,
    # so the least-squares gain is exactly g = 0 and the error would be -inf dB at every point.
    w = np.geomspace(10.0, 1e4, 60)
    data = rb.frd(w, 1.0 / (1j * w) ** 2)
    with pytest.raises(rb.InvalidParameterError, match=r"invalid order = 1: gives a model that is zero"):
        rb.fit(data, 1)
    with pytest.raises(rb.InvalidParameterError, match=r"invalid max_order = 1: gives a model that is zero .* every"):
        rb.fit(data, "auto", integrators=1, max_order=1)
    with pytest.warns(rb.FitWarning, match=r"no order up to 2 fits within the noise \(0 rms.*1: inf, 2: "):
        result = rb.fit(data, "auto", integrators=1, max_order=2)  # noiseless data: nothing is within 0
    assert result.order_errors is not None
    assert result.order_errors[1] == np.inf
    assert result.order_errors[2] < 1e-12
    assert result.system.order == 2
    assert np.all(np.isfinite(result.error_db))


def test_a_fit_far_above_the_noise_warns_and_suggests_the_delay() -> None:
    w = np.geomspace(2 * np.pi * 1.0, 2 * np.pi * 2000.0, 300)
    g = np.asarray(control.tf([3.038e4], [1.0, 0.7413, 243.3])(1j * w), complex) * np.exp(-1j * w * 3e-4)
    with pytest.warns(rb.FitWarning, match=r"well above the data's noise .*try delay='estimate'"):
        result = rb.fit(rb.frd(w, g), 2)
    assert result.max_error_deg > 90  # 3 samples of delay at 10 kHz: 216 deg at 2 kHz
    rb.fit(rb.frd(w, g), 2, delay=3e-4)  # with the delay: exact, no warning (filterwarnings=error)


def test_the_rms_log_error_combines_magnitude_and_phase() -> None:
    data, _ = measured("stage", NOISE)
    result = rb.fit(data, 2)
    ratio = result.response() / data.response
    assert result.rms_log_error == pytest.approx(float(np.sqrt(np.mean(np.abs(np.log(ratio)) ** 2))), rel=1e-9)
