"""The pure delay in measured data (resetband.frd delay, resetband.delay): the stated delay against the data
multiplied by exp(+-j omega tau) in numpy, its interpolation against the true delayed response, and
estimate_delay on data built from python-control's response times a known delay (0, 0.5, 1.5 and 3 samples at 10
and 20 kHz, exact and with 2 % complex noise): within 5 % of a sample, and inside its stated uncertainty."""

from __future__ import annotations

import control
import numpy as np
import pytest

import resetband as rb
from resetband.delay import delay_split, physical_order
from resetband.plant import as_plant

STAGE_TF = control.tf([3.038e4], [1.0, 0.7413, 243.3])


def delayed(tau: float, noise: float = 0.0, top_hz: float = 2000.0, seed: int = 0) -> rb.FrequencyResponse:
    """The stage's response (python-control) times ``exp(-j omega tau)``, with relative complex noise."""
    w = np.geomspace(2 * np.pi * 1.0, 2 * np.pi * top_hz, 300)
    g = np.asarray(STAGE_TF(1j * w), complex) * np.exp(-1j * w * tau)
    rng = np.random.default_rng(seed)
    g = g * (1 + noise * (rng.standard_normal(w.size) + 1j * rng.standard_normal(w.size)) / np.sqrt(2))
    return rb.frd(w, g, "stage")


# --- the stated delay ---------------------------------------------------------------------------------------------
def test_without_delay_multiplies_by_exp_plus_j_omega_tau_and_with_delay_undoes_it() -> None:
    tau = 75e-6
    d = rb.frd(delayed(tau).omega, delayed(tau).response, "x", delay=tau)
    assert d.delay == tau
    clean = d.without_delay()
    np.testing.assert_allclose(clean.response, d.response * np.exp(1j * d.omega * tau), rtol=1e-15)
    assert clean.delay == 0.0
    back = clean.with_delay(tau)
    np.testing.assert_allclose(back.response, d.response, rtol=1e-12)
    assert back.delay == pytest.approx(tau, rel=1e-15)


def test_data_without_a_stated_delay_cannot_remove_it() -> None:
    with pytest.raises(rb.InvalidParameterError, match=r"states no delay to remove.*estimate_delay"):
        delayed(0.0).without_delay()


@pytest.mark.parametrize("bad", [-1e-6, float("nan"), "75us"])
def test_a_bad_delay_is_named(bad: object) -> None:
    with pytest.raises(rb.InvalidParameterError, match="invalid delay"):
        rb.frd([1.0, 2.0], [1.0, 1.0], delay=bad)  # type: ignore[arg-type]


def test_a_stated_delay_makes_the_interpolation_exact_for_delay_times_a_power_of_omega() -> None:
    tau = 300e-6
    w = np.geomspace(10.0, 2e4, 60)
    truth = np.exp(-1j * w * tau) / (1j * w) ** 2
    mid = np.sqrt(w[:-1] * w[1:])
    expected = np.exp(-1j * mid * tau) / (1j * mid) ** 2
    stated = rb.frd(w, truth, delay=tau)
    np.testing.assert_allclose(stated(mid), expected, rtol=1e-9)
    unstated = rb.frd(w, truth)
    assert np.max(np.abs(unstated(mid) / expected - 1)) > 1e-3  # the delay's phase is not linear in log omega


def test_data_as_measured_keep_their_delay_in_the_plant_value() -> None:
    tau = 150e-6
    d = rb.frd(delayed(tau).omega, delayed(tau).response, delay=tau)
    p = as_plant(d)
    assert p.delay == tau
    np.testing.assert_allclose(p.response(d.omega), d.response, rtol=1e-12)


def test_from_csv_reads_the_delay_it_is_given(tmp_path: object) -> None:
    from pathlib import Path

    path = Path(str(tmp_path)) / "frf.csv"
    path.write_text("freq_hz,re,im\n1,1,0\n2,0.5,-0.1\n")
    assert rb.FrequencyResponse.from_csv(path, delay=50e-6).delay == 50e-6
    assert rb.FrequencyResponse.from_csv(path).delay is None


# --- estimate_delay -----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("noise", [0.0, 0.02], ids=["exact", "noise2pct"])
@pytest.mark.parametrize("samples", [0.0, 0.5, 1.5, 3.0])
@pytest.mark.parametrize("fs", [10e3, 20e3])
def test_estimate_delay_is_within_5_percent_of_a_sample(fs: float, samples: float, noise: float) -> None:
    est = rb.estimate_delay(delayed(samples / fs, noise))
    assert est.samples(fs) == pytest.approx(samples, abs=0.05)
    assert abs(est.delay - samples / fs) <= 4 * est.uncertainty + 1e-9 / fs
    assert est.order == 2
    assert (est.residual_deg < 1e-5) if noise == 0 else (0.3 < est.residual_deg < 1.5)


def test_estimate_delay_on_a_range_uses_only_those_points() -> None:
    d = delayed(1.5 / 20e3)
    est = rb.estimate_delay(d, omega_range=(50.0, 5000.0))
    assert est.omega_range[0] >= 50.0
    assert est.omega_range[1] <= 5000.0
    assert est.samples(20e3) == pytest.approx(1.5, abs=0.05)
    with pytest.raises(rb.InvalidParameterError, match="omega_range"):
        rb.estimate_delay(d, omega_range=(5000.0, 50.0))


def test_physical_order_counts_integrators_and_two_poles_per_resonance() -> None:
    assert physical_order(delayed(0.0)) == 2
    w = np.geomspace(1.0, 1e4, 400)
    two_mass = control.tf([0.2, 2.0, 2e5], np.polymul([1.0, 0.0, 0.0], [0.1, 1.4, 1.4e5]))
    assert physical_order(rb.frd(w, np.asarray(two_mass(1j * w), complex))) == 4


def test_delay_split_counts_the_zoh_the_computation_delay_and_the_remainder() -> None:
    split = delay_split(75e-6, 20e3, 1)
    assert split.total == pytest.approx(1.5, rel=1e-12)
    assert split.zoh == 0.5
    assert split.computation == 1
    assert split.remainder == pytest.approx(0.0, abs=1e-12)
    assert "ZOH" in str(split)


# --- fit with a delay ---------------------------------------------------------------------------------------------
def test_a_fit_with_a_given_delay_fits_the_delay_free_data_and_answers_as_measured() -> None:
    tau = 1.5 / 10e3
    d = delayed(tau)
    result = rb.fit(d, 2, delay=tau)
    assert result.delay == tau
    assert result.delay_source == "given"
    np.testing.assert_allclose(result.system.frequency_response(d.omega), STAGE_TF(1j * d.omega), rtol=1e-8)
    np.testing.assert_allclose(result.response(), d.response, rtol=1e-8)
    assert result.max_error_db < 1e-6
    p = as_plant(result)
    assert p.delay == tau
    np.testing.assert_allclose(p.response(d.omega), d.response, rtol=1e-8)


def test_a_fit_uses_the_data_stated_delay_or_estimates_it() -> None:
    tau = 1.5 / 10e3
    d = delayed(tau)
    stated = rb.fit(rb.frd(d.omega, d.response, delay=tau), 2)
    assert stated.delay_source == "stated"
    assert stated.delay == tau
    estimated = rb.fit(d, 2, delay="estimate")
    assert estimated.delay_source == "estimated"
    assert estimated.delay * 10e3 == pytest.approx(1.5, abs=0.05)
