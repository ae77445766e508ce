"""Honest failures instead of NaN: an unstable base linear loop raises UnstableLoopError naming the pole (and
``resetband tune`` prints that one line and exits 2), a controller with nothing to reset warns, diverged batch runs
warn once, unit slips warn, and an infeasible H_beta says how far from positive real it is (checked against a
scan over beta written out here from the loop's transfer functions)."""

from __future__ import annotations

import math
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

import resetband as rb
from resetband.bands import NoResetWarning, delta_lemma2, delta_multisine
from resetband.cli import main
from resetband.errors import DivergenceWarning, UnstableLoopError
from resetband.search import delta_sensitivity, linear_range, tune_delta
from resetband.units import UnitsWarning

MASS = rb.examples.mass()
STAGE = rb.examples.stage()
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
#: the mass loop's CgLp-PID with 10 times its gain: the continuous base linear loop is unstable (the reset loop
#: itself is not: reset removes the excess phase lag)
HOT = rb.cglp_pid(K=6.0954e6, wi=94.0, wd=530.0, wt=1680.0, wra=160.0, wr=172.0, wf=9420.0, gamma=0.5)
#: a negative gain: the reset loop diverges too
NEGATIVE = rb.cglp_pid(K=-6e5, wi=94.0, wd=530.0, wt=1680.0, wra=160.0, wr=172.0, wf=9420.0, gamma=0.5)


# --- an unstable base linear loop ----------------------------------------------------------------------------------
def test_three_samples_of_delay_make_the_sampled_mass_loop_unstable_and_tune_delta_says_so() -> None:
    # the continuous loop is stable (BLS phase margin 19 deg); 3 samples of delay at 10 kHz cost about 18 deg
    loop = MASS.loop(delay=3)
    assert not loop.sampled_stability().stable
    assert MASS.loop(delay=2).sampled_stability().stable
    with pytest.raises(UnstableLoopError, match=r"sampled at fs = 10000 Hz with a delay of 3 sample") as err:
        tune_delta(loop, rb.Sine(5e-3, 50.0))
    msg = str(err.value)
    st = loop.sampled_stability()
    assert f"|z| = {abs(st.slowest_pole):.6g}" in msg
    assert "continuous-time loop is stable" in msg
    assert "reduce the delay" in msg
    assert "tune_delta needs a stable base linear loop" in msg


@pytest.mark.parametrize(
    "call",
    [
        lambda lp: delta_sensitivity(lp, rb.Sine(5e-3, 50.0), [1e-5, 2e-5]),
        lambda lp: linear_range(lp, 2e-5, 5e-3, [10.0, 50.0]),
        lambda lp: tune_delta(lp, rb.Sine(5e-3, 50.0)),
    ],
    ids=["delta_sensitivity", "linear_range", "tune_delta"],
)
def test_searches_refuse_an_unstable_loop_before_simulating(call) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(UnstableLoopError, match=r"closed-loop pole z = .*continuous-time loop is unstable too"):
        call(rb.Loop(MASS.plant, HOT, MASS.fs, quantizer=MASS.quantizer))


def test_lemma2_checks_the_continuous_loop_without_fs_and_the_sampled_one_with_it() -> None:
    with pytest.raises(UnstableLoopError, match=r"closed-loop pole s = .* rad/s \(Re s >= 0") as err:
        delta_lemma2(MASS.plant, HOT, 5e-3, 50.0, MASS.quantizer.q)
    poles = np.linalg.eigvals(rb.hbeta(MASS.plant, HOT).A_cl)
    worst = poles[np.argmax(poles.real)]
    assert f"{worst:.5g}" in str(err.value)
    assert "delta_lemma2 needs a stable base linear loop" in str(err.value)
    with pytest.raises(UnstableLoopError, match="sampled at fs = 10000 Hz"):
        delta_lemma2(MASS.plant, HOT, 5e-3, 50.0, MASS.quantizer.q, fs=MASS.fs)
    with pytest.raises(UnstableLoopError, match="delta_multisine"):
        delta_multisine(MASS.plant, HOT, rb.Sine(5e-3, 50.0), MASS.quantizer.q)


def test_tune_prints_one_line_naming_the_pole_and_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text = (EXAMPLES / "mass.toml").read_text()
    hot = re.sub(r"(?m)^K = 6\.0954e5$", "K = 6.0954e6", text)
    assert hot != text
    cfg = tmp_path / "hot.toml"
    cfg.write_text(hot)
    assert main(["tune", str(cfg), "--out", str(tmp_path / "out")]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1
    assert lines[0].startswith("resetband tune: error: the base linear loop (reset disabled) is unstable")
    assert "closed-loop pole z = " in lines[0]
    assert "nan" not in captured.out + captured.err
    assert not (tmp_path / "out" / "results.json").exists()


# --- nothing to reset ----------------------------------------------------------------------------------------------
def test_a_controller_without_reset_warns_that_the_band_has_no_effect() -> None:
    linear = rb.cglp_pid(K=6.0954e5, wi=94.0, wd=530.0, wt=1680.0, wra=160.0, wr=172.0, wf=9420.0, gamma=1.0)
    assert np.all(linear.A_rho == 1)
    with pytest.warns(NoResetWarning, match=r"delta_lemma2: the controller has nothing to reset"):
        delta_lemma2(MASS.plant, linear, 5e-3, 50.0, MASS.quantizer.q)
    with pytest.warns(NoResetWarning, match=r"tune_delta: .*no effect"):
        tune_delta(MASS.loop().with_(controller=linear), rb.Sine(5e-3, 50.0), starts=("cold",), periods=5)


def test_a_resetting_controller_does_not_warn() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        delta_lemma2(MASS.plant, MASS.controller, 5e-3, 50.0, MASS.quantizer.q, fs=MASS.fs)


# --- diverged batch runs -------------------------------------------------------------------------------------------
def test_s_sigma_keeps_nan_rows_and_warns_once_naming_the_count_and_the_first() -> None:
    # the loop diverges at every frequency; one warning for the whole batch
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = rb.Loop(MASS.plant, NEGATIVE, MASS.fs).s_sigma([20.0, 50.0, 100.0], 5e-3)
    div = [w for w in caught if issubclass(w.category, DivergenceWarning)]
    assert len(div) == 1
    assert "3 of 3 scenarios diverged" in str(div[0].message)
    assert "omega = 20 rad/s" in str(div[0].message)
    assert div[0].filename == __file__
    assert np.isnan(res.s).all()


def test_sweep_warns_once_with_the_first_diverged_scenarios_coordinates() -> None:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = rb.sweep(MASS.loop(), omega=[20.0, 50.0], amplitude=5e-3,
                       controller={"ok": MASS.controller, "negative": NEGATIVE}, duration=0.5)  # fmt: skip
    div = [w for w in caught if issubclass(w.category, DivergenceWarning)]
    assert len(div) == 1
    message = str(div[0].message)
    assert re.search(r"2 of 4 scenarios diverged.*first: omega=20, controller=negative \(diverged at t = ", message)
    assert res["diverged"].tolist() == [[False, True], [False, True]]
    assert np.isfinite(res["s"][:, 0]).all()


# --- unit slips ----------------------------------------------------------------------------------------------------
def test_a_one_metre_quantizer_with_a_one_millimetre_reference_warns() -> None:
    loop = MASS.loop().with_(quantizer=rb.Quantizer(1.0))
    with pytest.warns(UnitsWarning, match=r"quantizer step q = 1 m exceeds a quarter of the reference amplitude 1 mm"):
        loop.s_sigma([50.0], 1e-3)
    with pytest.warns(UnitsWarning, match="quantizer step q"):
        loop.simulate(rb.Sine(1e-3, 50.0), 0.1)


def test_noise_and_band_slips_warn_in_s_sigma_and_sweep() -> None:
    with pytest.warns(UnitsWarning, match=r"noise_std = 1 mm exceeds a quarter of the reference amplitude 1 mm"):
        MASS.loop(noise_std=1e-3).s_sigma([50.0], 1e-3)
    with pytest.warns(UnitsWarning, match=r"reset band delta = 2 mm exceeds the reference amplitude 1 mm"):
        rb.sweep(MASS.loop(), omega=50.0, amplitude=[1e-3, 5e-3], delta=[1e-5, 2e-3], duration=0.2)
    with pytest.warns(UnitsWarning, match=r"quantizer step q = 2 mm .*\(1 scenarios\)"):
        rb.sweep(MASS.loop(), scenarios=[{"omega": 50.0, "amplitude": 5e-3, "q": 1e-5},
                                         {"omega": 50.0, "amplitude": 5e-3, "q": 2e-3}], duration=0.2)  # fmt: skip


def test_the_papers_set_ups_are_not_unit_slips() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        MASS.loop(noise_std=1e-6).s_sigma([50.0], MASS.amplitude)
        STAGE.loop(reset=rb.ResetBand(80e-9)).s_sigma([50.0], STAGE.amplitude)
        rb.sweep(MASS.loop(), omega=50.0, amplitude=5e-3, delta=[0.0, 20e-6], q=[None, 1e-5], duration=0.2)


# --- H_beta ----------------------------------------------------------------------------------------------------------
def _scan_by_transfer_functions(gain: float, s: float) -> tuple[float, float]:
    """max over b of min over omega of Re H / |H|, H / P_rho = b y/v + x_r/v, for the two-mass stage with the mass
    example's CgLp-PID scaled by ``s`` and gain ``gain``: a signal ``v`` injected into the GFORE state equation
    ``x_r' = -wra x_r + wra e + v`` gives ``x_r / v = 1 / (j w + wra + wra P R)``, ``y / v = P R x_r / v``, with
    ``R`` the rest of the chain (lead, lead, PI) and ``e = -y``."""
    m1, m2, k, c = 0.5, 0.2, 2e5, 2.0
    wi, wd, wt, wra, wr, wf = (x * s for x in (94.0, 530.0, 1680.0, 160.0, 172.0, 9420.0))
    w = np.geomspace(1e-1, 1e7, 100_001)
    jw = 1j * w
    plant = (m2 * jw**2 + c * jw + k) / (jw**2 * (m1 * m2 * jw**2 + (m1 + m2) * (c * jw + k)))
    rest = (jw / wr + 1) / (jw / wf + 1) * (jw / wd + 1) / (jw / wt + 1) * gain * (1 + wi / jw)
    x_r = 1 / (jw + wra + wra * plant * rest)
    y = plant * rest * x_r
    best, where = -math.inf, math.nan
    for b in np.linspace(0.0, 0.1, 501):
        h = b * y + x_r
        f = h.real / np.abs(h)
        i = int(np.argmin(f))
        if f[i] > best:
            best, where = float(f[i]), float(w[i])
    return best, where


def test_an_infeasible_hbeta_reports_the_scan_over_beta() -> None:
    from test_margins import two_mass_stage

    plant, ctrl = two_mass_stage()
    res = rb.hbeta(plant, ctrl)
    assert not res.stable
    assert res.scan is not None
    s = 100.0 / 150.0
    unit = rb.cglp_pid(K=1.0, wi=94 * s, wd=530 * s, wt=1680 * s, wra=160 * s, wr=172 * s, wf=9420 * s, gamma=0.5)
    best, where = _scan_by_transfer_functions(rb.calibrate_gain(plant, unit, 2 * math.pi * 100.0), s)
    assert res.scan.value == pytest.approx(best, abs=2e-4)  # the scan: -0.099
    assert res.scan.value < 0
    assert res.scan.omega == pytest.approx(where, rel=0.02)
    assert f"is at best {res.scan.value:.3g}" in res.reason
    assert "no beta makes H_beta positive real" in res.reason


def test_a_feasible_hbeta_has_no_scan_and_its_scan_is_not_negative() -> None:
    res = rb.hbeta(STAGE.plant, STAGE.controller)
    assert res.stable
    assert res.scan is None
    from resetband.stability import hbeta_scan

    assert hbeta_scan(res.A_cl, STAGE.plant.C).value > -1e-9
