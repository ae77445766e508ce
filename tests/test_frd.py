"""Measured plants (resetband.frd): the data's interpolation against the true transfer function and its own
definition (geometric mean of the magnitudes, mean of the unwrapped phases), the frequency-domain functions on an
FRD against the same functions on the model (python-control for the model's response), model-only functions
refusing data, and CSV files: every column form, and each malformed file naming its file, line and column."""

from __future__ import annotations

import math
import re
from pathlib import Path

import control
import numpy as np
import pytest

import resetband as rb
from resetband import search
from resetband.bands import NoResetWarning
from resetband.frd import as_frd, is_frd, measured_range, plant_response
from resetband.plotting import ControlPlot, bode_plot, open_loop_plot

STAGE = rb.examples.stage()
MASS = rb.examples.mass()
#: the stage's model by python-control, the independent evaluation of P(j omega)
STAGE_TF = control.tf([3.038e4], [1.0, 0.7413, 243.3])
W = np.geomspace(2 * np.pi * 1.0, 2 * np.pi * 2000.0, 300)


def true_stage(w: np.ndarray) -> np.ndarray:
    return np.asarray(STAGE_TF(1j * np.asarray(w)), dtype=complex)


STAGE_FRD = rb.frd(W, true_stage(W), "stage")


# --- construction -------------------------------------------------------------------------------------------------
def test_frd_keeps_its_data_and_from_hz_converts_to_rad_per_s() -> None:
    f = np.array([1.0, 10.0, 100.0])
    g = np.array([1 + 1j, 2.0, -3j])
    d = rb.FrequencyResponse.from_hz(f, g, name="x")
    np.testing.assert_array_equal(d.omega, 2 * np.pi * f)
    np.testing.assert_array_equal(d.response, g)
    np.testing.assert_allclose(d.freq_hz, f, rtol=1e-15)
    assert d.omega_range == (2 * np.pi, 200 * np.pi)
    assert len(d) == 3
    assert d.name == "x"
    assert "3 points" in repr(d)


@pytest.mark.parametrize(
    ("omega", "response", "message"),
    [
        ([1.0], [1.0], "at least 2"),
        ([1.0, -2.0], [1.0, 1.0], "> 0 rad/s"),
        ([2.0, 1.0], [1.0, 1.0], "strictly ascending"),
        ([1.0, 1.0], [1.0, 1.0], "strictly ascending"),
        ([1.0, 2.0], [1.0], "one value per frequency"),
        ([1.0, 2.0], [1.0, np.nan], "finite"),
        ([1.0, 2.0], [1.0, 0.0], "nonzero"),
        ([1.0, np.inf], [1.0, 1.0], "finite"),
    ],
)
def test_bad_data_is_refused_naming_the_parameter(omega: list[float], response: list[float], message: str) -> None:
    with pytest.raises(rb.InvalidParameterError, match=message) as info:
        rb.frd(omega, response)
    assert re.match(r"invalid (omega|response) = ", str(info.value))


# --- interpolation ------------------------------------------------------------------------------------------------
def test_at_the_measured_points_the_data_is_returned() -> None:
    np.testing.assert_allclose(STAGE_FRD(W), true_stage(W), rtol=1e-12)


def test_at_a_geometric_midpoint_magnitude_and_phase_are_the_means_in_log_frequency() -> None:
    mid = np.sqrt(W[:-1] * W[1:])
    g = STAGE_FRD.frequency_response(mid)
    h = true_stage(W)
    phase = np.unwrap(np.angle(h))
    np.testing.assert_allclose(np.abs(g), np.sqrt(np.abs(h[:-1]) * np.abs(h[1:])), rtol=1e-12)
    np.testing.assert_allclose(np.unwrap(np.angle(g)), 0.5 * (phase[:-1] + phase[1:]), atol=1e-12)


def test_a_power_law_is_interpolated_exactly() -> None:
    w = np.geomspace(1.0, 1e4, 7)
    data = rb.frd(w, 3.0 / (1j * w) ** 2)
    x = np.geomspace(1.0, 1e4, 101)
    np.testing.assert_allclose(data(x), 3.0 / (1j * x) ** 2, rtol=1e-12)


def test_interpolation_error_between_points_is_within_the_second_order_bound() -> None:
    """Linear interpolation of ln P in ln omega errs by at most h^2/8 max|d^2 ln P / d(ln omega)^2| on each
    interval (h: the interval in ln omega); the second derivative is taken from the true TF by finite differences."""
    x = np.log(W)
    fine = np.exp(np.linspace(x[0], x[-1], 30 * (W.size - 1) + 1))
    err = np.abs(np.log(STAGE_FRD(fine) / true_stage(fine)))
    lf = np.log(fine)
    eps = 1e-4
    up, down = np.log(true_stage(fine * math.exp(eps))), np.log(true_stage(fine / math.exp(eps)))
    d2 = np.abs((up - 2 * np.log(true_stage(fine)) + down) / eps**2)
    k = np.clip(np.searchsorted(x, lf, side="right") - 1, 0, W.size - 2)
    h = x[1] - x[0]
    bound = np.array([h**2 / 8 * d2[k == i].max() for i in range(W.size - 1)])[k]
    assert np.all(err <= 1.05 * bound + 1e-12)
    # and the interpolation is accurate (< 0.003 dB, 0.02 deg) away from the lightly damped resonance (2.48 Hz)
    away = (fine > 2 * np.pi * 10) | (fine < 2 * np.pi * 1.2)
    assert np.max(err[away]) < 3e-4


@pytest.mark.parametrize("omega", [W[0] * 0.999, W[-1] * 1.001, 1e-9, 1e6])
def test_outside_the_measured_range_is_an_error_naming_the_range(omega: float) -> None:
    with pytest.raises(rb.InvalidParameterError, match=r"outside the measured range 6\.28319 \.\. 12566\.4 rad/s "
                                                        r"\(1 \.\. 2000 Hz\) of FRD 'stage'"):  # fmt: skip
        STAGE_FRD([W[10], omega])


def test_the_ends_of_the_range_are_inside() -> None:
    np.testing.assert_allclose(STAGE_FRD([W[0], W[-1]]), true_stage([W[0], W[-1]]), rtol=1e-12)


# --- plant_response and python-control data -----------------------------------------------------------------------
def test_plant_response_of_models_and_data() -> None:
    w = W[::7]
    expected = true_stage(w)
    cfrd = control.frd(STAGE_TF, W)
    for plant in (STAGE.plant, STAGE_TF, control.ss(STAGE_TF), STAGE_FRD, cfrd):
        np.testing.assert_allclose(plant_response(plant, w), expected, rtol=1e-10)
    assert [is_frd(p) for p in (STAGE_FRD, cfrd, STAGE.plant, STAGE_TF)] == [True, True, False, False]
    assert measured_range(cfrd) == pytest.approx(STAGE_FRD.omega_range, rel=1e-15)
    assert measured_range(STAGE.plant) is None


def test_python_control_frd_converts_with_its_name() -> None:
    d = as_frd(control.frd(STAGE_TF, W, name="stage"))
    np.testing.assert_allclose(d.response, true_stage(W), rtol=1e-12)
    assert d.name == "stage"


def test_a_mimo_python_control_frd_is_refused() -> None:
    mimo = control.frd(np.ones((2, 1, 3)), [1.0, 2.0, 3.0])
    with pytest.raises(rb.InvalidParameterError, match="one input and one output"):
        plant_response(mimo, [1.5])


# --- the frequency-domain functions on data -----------------------------------------------------------------------
LOOP_FUNCTIONS = [
    rb.loop_bls,
    rb.sensitivity_bls,
    rb.process_sensitivity_bls,
    rb.complementary_sensitivity_bls,
    rb.loop_df,
    rb.sensitivity_df,
    rb.complementary_sensitivity_df,
]


@pytest.mark.parametrize("fn", LOOP_FUNCTIONS, ids=lambda f: f.__name__)
def test_loop_functions_on_data_equal_those_on_the_model(fn: object) -> None:
    w = W[::3]
    np.testing.assert_allclose(fn(STAGE_FRD, STAGE.controller, w), fn(STAGE.plant, STAGE.controller, w), rtol=1e-10)  # type: ignore[operator]


def test_python_control_data_works_as_well() -> None:
    cfrd = control.frd(STAGE_TF, W)
    w = W[::5]
    np.testing.assert_allclose(
        rb.loop_df(cfrd, STAGE.controller, w), rb.loop_df(STAGE.plant, STAGE.controller, w), rtol=1e-10
    )


def test_reset_band_loop_df_on_data_equals_the_model() -> None:
    w = W[100:110]
    a = rb.loop_df(STAGE_FRD, STAGE.controller, w, delta=1e-6, amplitude=3e-6)
    b = rb.loop_df(STAGE.plant, STAGE.controller, w, delta=1e-6, amplitude=3e-6)
    np.testing.assert_allclose(a, b, rtol=1e-10)


@pytest.mark.parametrize("method", ["df", "bls"])
def test_crossover_and_phase_margin_on_data_search_the_measured_range(method: str) -> None:
    """The default search range 1e-2 .. 1e6 rad/s is wider than the data: with an FRD it is the data's range."""
    wc_model = rb.crossover(STAGE.plant, STAGE.controller, method)
    wc_data = rb.crossover(STAGE_FRD, STAGE.controller, method)
    assert wc_data == pytest.approx(wc_model, rel=1e-4)
    assert rb.phase_margin(STAGE_FRD, STAGE.controller, method) == pytest.approx(
        rb.phase_margin(STAGE.plant, STAGE.controller, method), abs=0.01
    )
    assert rb.calibrate_gain(STAGE_FRD, STAGE.controller, 942.5, method) == pytest.approx(
        rb.calibrate_gain(STAGE.plant, STAGE.controller, 942.5, method), rel=1e-4
    )


def test_crossover_outside_the_data_is_nan_and_a_disjoint_range_an_error() -> None:
    low = rb.frd(W[:50], true_stage(W[:50]))  # 1 .. 10 Hz: |L| > 1 throughout
    assert math.isnan(rb.crossover(low, STAGE.controller))
    with pytest.raises(rb.InvalidParameterError, match="does not overlap the measured plant data"):
        rb.crossover(low, STAGE.controller, omega_range=(1e4, 1e5))


def test_pseudo_sensitivity_on_data_equals_the_model_and_needs_the_harmonics_measured() -> None:
    w = np.geomspace(10.0, 200.0, 5)
    orders = np.arange(1, 10, 2)
    grid = np.unique(np.concatenate([np.outer(orders, w).ravel(), [5.0, 5e3]]))
    data = rb.frd(grid, true_stage(grid))  # every harmonic n omega is a measured point
    a = rb.pseudo_sensitivity(data, STAGE.controller, w, n_harmonics=5)
    b = rb.pseudo_sensitivity(STAGE.plant, STAGE.controller, w, n_harmonics=5)
    np.testing.assert_allclose(a.S, b.S, rtol=1e-9)
    np.testing.assert_allclose(a.peak, b.peak, rtol=1e-9)
    band = {"n_harmonics": 5, "delta": 1.5e-9, "amplitude": STAGE.amplitude}  # A |S_BLS| 0.9 nm at 10 rad/s, 2.7 at 21
    a = rb.pseudo_sensitivity(data, STAGE.controller, w, **band)
    b = rb.pseudo_sensitivity(STAGE.plant, STAGE.controller, w, **band)
    assert np.isnan(a.psi[0])
    assert np.all(a.psi[1:] > 0)
    np.testing.assert_allclose(a.psi, b.psi, rtol=1e-9)
    np.testing.assert_allclose(a.peak, b.peak, rtol=1e-9)
    with pytest.raises(rb.InvalidParameterError, match=r"harmonic 49 of omega = 300 rad/s lies above"):
        rb.pseudo_sensitivity(STAGE_FRD, STAGE.controller, [20.0, 300.0], n_harmonics=25)


def test_lemma2_on_data_equals_the_true_transfer_function_to_half_a_percent() -> None:
    """Between measured points (7.9 Hz is not a grid point), with the noise and disturbance terms."""
    omega_s = 2 * np.pi * 7.9
    assert np.min(np.abs(W / omega_s - 1)) > 1e-3
    d = rb.Sine(0.05, 2 * np.pi * 30.0)
    kwargs = {"noise_peak": 3e-9, "disturbance": d}
    on_data = rb.delta_lemma2(STAGE_FRD, STAGE.controller, 30e-6, omega_s, 10e-9, 1.5, **kwargs)
    s_true = abs(1 / (1 + true_stage([omega_s])[0] * STAGE.controller.base.frequency_response([omega_s])[0]))
    cd = STAGE.controller.base.frequency_response([d.omega])[0]
    ps_true = abs(true_stage([d.omega])[0] / (1 + true_stage([d.omega])[0] * cd))
    expected = 1.5 * (s_true * 30e-6 + 5e-9 + 3e-9 + ps_true * 0.05)
    assert on_data.delta == pytest.approx(expected, rel=5e-3)
    assert on_data.tracking == pytest.approx(s_true * 30e-6, rel=5e-3)
    assert on_data.disturbance == pytest.approx(ps_true * 0.05, rel=5e-3)
    on_model = rb.delta_lemma2(STAGE.plant, STAGE.controller, 30e-6, omega_s, 10e-9, 1.5, **kwargs)
    assert on_data.delta == pytest.approx(on_model.delta, rel=5e-3)
    assert on_data.omega_c == pytest.approx(on_model.omega_c, rel=1e-3)


def test_multisine_rule_on_data_equals_the_model() -> None:
    ref = rb.MultiSine([rb.Sine(20e-6, 2 * np.pi * 5.0), rb.Sine(5e-6, 2 * np.pi * 25.0)])
    a = rb.delta_multisine(STAGE_FRD, STAGE.controller, ref, 10e-9)
    b = rb.delta_multisine(STAGE.plant, STAGE.controller, ref, 10e-9)
    assert a.delta == pytest.approx(b.delta, rel=5e-3)


def test_a_mean_of_the_reference_needs_integral_action_with_data() -> None:
    fs = 10e3
    t = np.arange(2000) / fs
    samples = 1e-5 + 2e-5 * np.sin(2 * np.pi * 5.0 * t)
    a = rb.delta_multisine(STAGE_FRD, STAGE.controller, samples, 10e-9, fs=fs, period=0.2)
    b = rb.delta_multisine(STAGE.plant, STAGE.controller, samples, 10e-9, fs=fs, period=0.2)
    assert a.offset_sensitivity == 0.0  # the controller integrates: S_BLS(0) = 0
    assert a.delta == pytest.approx(b.delta, rel=5e-3)
    no_integrator = rb.lead(wd=100.0, wt=1000.0)  # nothing to reset either: NoResetWarning
    with pytest.warns(NoResetWarning), pytest.raises(rb.InvalidParameterError, match="measured plant data does not"):
        rb.delta_multisine(STAGE_FRD, no_integrator, samples, 10e-9, fs=fs, period=0.2)


def test_a_disturbance_mean_on_data_with_integral_action_adds_nothing() -> None:
    fs = 10e3
    t = np.arange(2000) / fs
    d = 0.1 + 0.05 * np.sin(2 * np.pi * 5.0 * t)
    rule = rb.delta_lemma2(STAGE_FRD, STAGE.controller, 30e-6, 49.6, 10e-9, disturbance=d, fs=fs)
    model = rb.delta_lemma2(STAGE.plant, STAGE.controller, 30e-6, 49.6, 10e-9, disturbance=d, fs=fs)
    assert rule.process_sensitivity[-1] == 0.0  # the mean: PS_BLS(0) = 0 with the controller's integrator
    assert model.process_sensitivity[-1] < 1e-12
    assert rule.disturbance == pytest.approx(model.disturbance, rel=5e-3)
    above = d + 0.02 * (-1.0) ** np.arange(2000)  # a component at fs / 2 = 5 kHz, above the data
    with pytest.raises(rb.InvalidParameterError, match="outside the measured range"):
        rb.delta_lemma2(STAGE_FRD, STAGE.controller, 30e-6, 49.6, 10e-9, disturbance=above, fs=fs)


# --- functions that need a model ----------------------------------------------------------------------------------
def test_model_only_functions_refuse_data_pointing_at_fit() -> None:
    hint = r"invalid plant = FrequencyResponse\('stage', 300 points.*measured frequency-response data.*resetband\.fit"
    with pytest.raises(rb.InvalidParameterError, match=hint):
        rb.Loop(STAGE_FRD, STAGE.controller, 10e3)
    with pytest.raises(rb.InvalidParameterError, match=hint):
        rb.hbeta(STAGE_FRD, STAGE.controller)
    with pytest.raises(rb.InvalidParameterError, match=r"resetband\.fit"):
        rb.sweep(STAGE.loop(), plant=[STAGE_FRD], omega=[50.0], amplitude=[30e-6])
    with pytest.raises(rb.InvalidParameterError, match=r"resetband\.fit"):
        rb.as_statespace(control.frd(STAGE_TF, W))
    with pytest.raises(rb.InvalidParameterError, match=r"resetband\.fit"):
        search.tune_delta(STAGE.loop().with_(plant=STAGE_FRD), rb.Sine(30e-6, 49.6))


# --- plots --------------------------------------------------------------------------------------------------------
def test_open_loop_and_bode_plots_draw_data() -> None:
    import matplotlib.pyplot as plt

    cp = open_loop_plot(STAGE_FRD, STAGE.controller, W)
    assert isinstance(cp, ControlPlot)
    y = cp.lines["BLS loop P C_BLS"][0].get_ydata()
    expected = 20 * np.log10(np.abs(rb.loop_bls(STAGE.plant, STAGE.controller, W)))
    np.testing.assert_allclose(y, expected, rtol=1e-9)
    plt.close(cp.figure)
    cp = bode_plot(STAGE_FRD, W[::2], label="stage")
    np.testing.assert_allclose(cp.lines["stage data"][0].get_ydata(), 20 * np.log10(np.abs(true_stage(W[::2]))))
    plt.close(cp.figure)
    cp = STAGE_FRD.plot()
    np.testing.assert_allclose(cp.lines["data"][1].get_ydata(), STAGE_FRD.phase_deg)
    plt.close(cp.figure)


# --- CSV ------------------------------------------------------------------------------------------------------------
F_HZ = np.array([1.0, 2.0, 5.0, 10.0])
G = true_stage(2 * np.pi * F_HZ)


def write(path: Path, text: str, encoding: str = "utf-8") -> Path:
    path.write_text(text, encoding=encoding)
    return path


def rows(*columns: np.ndarray) -> str:
    return "\n".join(",".join(repr(float(v)) for v in r) for r in zip(*columns, strict=True))


@pytest.mark.parametrize(
    ("header", "columns"),
    [
        ("freq_hz,re,im", lambda: (F_HZ, G.real, G.imag)),
        ("omega,mag,phase_deg", lambda: (2 * np.pi * F_HZ, np.abs(G), np.degrees(np.angle(G)))),
        ("freq_hz,mag_db,phase_deg", lambda: (F_HZ, 20 * np.log10(np.abs(G)), np.degrees(np.angle(G)))),
        (
            "Phase_deg, Mag_dB, coherence, Freq_Hz",
            lambda: (np.degrees(np.angle(G)), 20 * np.log10(np.abs(G)), np.ones(4), F_HZ),
        ),
    ],
    ids=["re-im", "omega-mag", "mag-db", "any-order-and-case"],
)
def test_csv_forms_read_the_same_response(tmp_path: Path, header: str, columns: object) -> None:
    path = write(tmp_path / "frf.csv", f"# measured\n\n{header}\n{rows(*columns())}\n")  # type: ignore[operator]
    d = rb.FrequencyResponse.from_csv(path)
    np.testing.assert_allclose(d.omega, 2 * np.pi * F_HZ, rtol=1e-14)
    np.testing.assert_allclose(d.response, G, rtol=1e-12)
    assert d.name == "frf"


def test_csv_with_a_byte_order_mark_and_unwrapped_phase(tmp_path: Path) -> None:
    phase = np.degrees(np.angle(G)) - 720.0
    path = write(tmp_path / "frf.csv", "freq_hz,mag,phase_deg\n" + rows(F_HZ, np.abs(G), phase), "utf-8-sig")
    assert path.read_bytes().startswith(b"\xef\xbb\xbf")
    np.testing.assert_allclose(rb.FrequencyResponse.from_csv(path, name="m").response, G, rtol=1e-12)


GOOD = "freq_hz,re,im\n1,1,0\n2,0.5,-0.5\n"


@pytest.mark.parametrize(
    ("text", "where"),
    [
        ("freq_hz,re,im\n1,1,0\n2,abc,1\n", r"line 3, column 2 \(re\): 'abc' is not a number"),
        ("freq_hz,re,im\n1,1,0\n2,1\n", r"line 3, column 3 \(im\): missing value"),
        ("freq_hz,re,im\n1,1,0\n2,nan,1\n", r"line 3, column 2 \(re\): 'nan' is not finite"),
        ("# c\nfreq_hz,re,im\n2,1,0\n1,1,1\n", r"line 4, column 1 \(freq_hz\): frequencies must be strictly ascending"),
        ("freq_hz,re,im\n-1,1,0\n2,1,1\n", r"line 2, column 1 \(freq_hz\): frequency must be > 0"),
        ("freq_hz,mag,phase_deg\n1,1,0\n2,-1,0\n", r"line 3, column 2 \(mag\): the magnitude must be > 0"),
        ("freq_hz,re,im\n1,1,0\n2,0,0\n", r"line 3, column 2 \(re\): the response must be nonzero"),
        ("f,re,im\n1,1,0\n", r"line 1: the header needs exactly one frequency column.*found neither"),
        ("freq_hz,omega,re,im\n1,1,1,0\n", r"line 1: the header needs exactly one frequency column.*found both"),
        ("freq_hz,re,mag\n1,1,1\n", r"line 1: the header needs one response pair.*found none"),
        ("freq_hz,mag,mag_db,phase_deg\n1,1,0,0\n", r"line 1, column 3: give mag or mag_db, not both"),
        ("freq_hz,re,re,im\n1,1,1,0\n", r"line 1, column 3: duplicate column 're'"),
        ("freq_hz,re,im\n1,1,0\n", r"needs at least 2 data rows"),
        ("# only a comment\n\n", r"no header row"),
    ],
)
def test_malformed_csv_names_file_line_and_column(tmp_path: Path, text: str, where: str) -> None:
    path = write(tmp_path / "bad.csv", text)
    with pytest.raises(rb.InvalidParameterError, match=re.escape(str(path)) + ": " + where):
        rb.FrequencyResponse.from_csv(path)


def test_csv_errors_show_no_more_of_the_file_than_the_offending_field(tmp_path: Path) -> None:
    secret = "SECRET" * 20
    path = write(tmp_path / "bad.csv", f"freq_hz,re,im,note\n1,1,0,{secret}\n2,{'x' * 60},0,{secret}\n")
    with pytest.raises(rb.InvalidParameterError) as info:
        rb.FrequencyResponse.from_csv(path)
    message = str(info.value)
    assert "SECRET" not in message
    assert "'xxxxxxxxxxxxxxxxx...' is not a number" in message


def test_csv_file_problems(tmp_path: Path) -> None:
    with pytest.raises(rb.InvalidParameterError, match="no such FRD file"):
        rb.FrequencyResponse.from_csv(tmp_path / "missing.csv")
    path = tmp_path / "latin1.csv"
    path.write_bytes(GOOD.encode() + b"3,\xff,0\n")
    with pytest.raises(rb.InvalidParameterError, match=r"latin1\.csv: not UTF-8 text"):
        rb.FrequencyResponse.from_csv(path)
