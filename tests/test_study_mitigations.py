"""The study's new sections on the reduced grid: "Beyond the paper: other mitigations" (mass, every law tuned,
its S_sigma checked against an independent Loop.s_sigma run, the double sine per law) and "The stage experiment
explained" (the fit's noiseless corner against the band-switch section's recorded run, the floor-vibration model's
band and scaling)."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import scipy.signal

import resetband as rb
from resetband.cli import main
from resetband.study_experiment import EXPERIMENT, FLOOR_BAND_HZ, floor_vibration
from resetband.study_mitigations import MITIGATIONS


def _run(tmp: Path, *args: str) -> tuple[dict[str, Any], str]:
    assert main(["study", "--quick", "--out", str(tmp), *args]) == 0
    return json.loads((tmp / "results.json").read_text()), (tmp / "report.md").read_text()


@pytest.fixture(scope="module")
def mass_study(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, Any], str, Path]:
    out = tmp_path_factory.mktemp("mass")
    return (*_run(out), out)


@pytest.fixture(scope="module")
def stage_study(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, Any], str, Path]:
    out = tmp_path_factory.mktemp("stage")
    return (*_run(out, "--example", "stage"), out)


def test_sections_are_numbered_in_reading_order(mass_study: tuple[dict[str, Any], str, Path]) -> None:
    _, report, _ = mass_study
    numbers = [int(n) for n in re.findall(r"^## (\d+)\. ", report, re.M)]
    assert numbers == list(range(1, len(numbers) + 1))
    assert "## 5. Beyond the paper: other mitigations" in report


def test_every_law_is_tuned_and_compared(mass_study: tuple[dict[str, Any], str, Path]) -> None:
    r, report, out = mass_study
    mit = r["mitigations"]
    assert set(mit["laws"]) == {label for _, label in MITIGATIONS}
    assert set(mit["s_sigma_db_at"]) == {"linear", "ideal", "zero crossing", *mit["laws"]}
    assert (out / "mitigations.png").stat().st_size > 10_000
    assert "cost near the bandwidth" in report
    for law in mit["laws"].values():
        assert set(law["s_db_worst_start"]) == {"6.4 Hz", "50 rad/s"}


def test_the_tuned_band_at_50_rad_s_is_an_independent_s_sigma_run(mass_study: tuple[dict[str, Any], str, Path]) -> None:
    r, _, _ = mass_study
    band = r["mitigations"]["laws"]["reset band"]
    single = rb.examples.mass().loop(reset=rb.ResetBand(band["value"])).s_sigma([50.0], 5e-3)
    assert r["mitigations"]["s_sigma_db_at"]["reset band"]["50"] == pytest.approx(single.s_db[0], abs=1e-9)
    linear = rb.examples.mass().loop(reset=rb.NoReset()).s_sigma([1000.0], 5e-3)
    assert r["mitigations"]["s_sigma_db_at"]["linear"]["1000"] == pytest.approx(linear.s_db[0], abs=1e-9)


def test_the_multisine_rules_band_keeps_resetting_on_the_double_sine_from_a_cold_start(
    mass_study: tuple[dict[str, Any], str, Path],
) -> None:
    r, _, _ = mass_study
    ds = r["mitigations"]["double_sine"]
    rule = next(v for k, v in ds.items() if "multi-sine rule" in k)
    verified = next(v for k, v in ds.items() if "verified for the double sine" in k)
    assert rule["resets_per_period"]["cold"] > 10
    assert verified["resets_per_period"]["cold"] == 0
    assert verified["worst_over_linear_estimate"] < 1.2
    assert set(ds) >= {label for _, label in MITIGATIONS}


def test_stage_experiment_fit_reports_levels_and_residuals(stage_study: tuple[dict[str, Any], str, Path]) -> None:
    r, report, out = stage_study
    fit = r["experiment_fit"]
    assert set(fit["residual_db"]) == set(EXPERIMENT)
    for name, value in EXPERIMENT.items():
        assert fit["simulated_db"][name] - value == pytest.approx(fit["residual_db"][name], abs=1e-12)
    assert "## 7. The stage experiment explained" in report
    assert ("No single level reproduces all four" in report) != fit["reproduced"]
    assert fit["best_mitigation"] in {label for _, label in MITIGATIONS}
    assert (out / "experiment_fit.png").stat().st_size > 10_000
    assert r["wall_time_s"] < 60


def test_the_fits_noiseless_corner_is_the_band_switch_sections_run(
    stage_study: tuple[dict[str, Any], str, Path],
) -> None:
    """Noise 0, floor vibration 0: the fit's four numbers are those of section 6's recorded runs (its windows
    are cut from the recorded trajectory; the fit's from the metric window of separate runs)."""
    r, _, out = stage_study
    rows = np.genfromtxt(out / "experiment_fit.csv", delimiter=",", names=True)
    corner = rows[(rows["noise_m"] == 0) & (rows["floor_vibration_m"] == 0)][0]
    exp = r["stage_experiment"]
    ten, eighty = exp["10 nm"]["10 nm, no noise, well tuned"], exp["80 nm"]["80 nm, no noise, well tuned"]
    bad = exp["80 nm"]["80 nm, no noise, badly tuned"]
    assert corner["number_1_db"] == pytest.approx(ten["before_db"], abs=0.05)
    assert corner["number_2_db"] == pytest.approx(ten["after_db"], abs=0.05)
    assert corner["number_3_db"] == pytest.approx(eighty["improvement_db"], abs=0.05)
    assert corner["number_4_db"] == pytest.approx(bad["improvement_db"], abs=0.05)


def test_floor_vibration_is_band_limited_and_scaled_to_a_unit_rms_error() -> None:
    ex = rb.examples.stage()
    n = 120_000
    force = floor_vibration(ex, n, 7)
    f, pxx = scipy.signal.welch(force, fs=ex.fs, nperseg=2**15)
    inside = (f >= FLOOR_BAND_HZ[0]) & (f <= FLOOR_BAND_HZ[1])
    assert pxx[f > 10 * FLOOR_BAND_HZ[1]].max() < 1e-3 * pxx[inside].max()
    assert pxx[(f > 0) & (f < FLOOR_BAND_HZ[0] / 5)].max() < 1e-2 * pxx[inside].max()
    level = 20e-9
    loop = ex.loop(quantized=False, reset=rb.NoReset(), disturbance=force * level)
    res = loop.simulate(rb.Sine(0.0, 1.0), n / ex.fs)
    e = res.e[res.t >= 2.0]
    assert np.sqrt(np.mean(e**2)) == pytest.approx(level, rel=0.1)
