"""The HOSIDF pseudo-sensitivity against independent values: the BLS and DF sensitivities (closed forms), the
reset-band SIDF of the public API, and the simulated S_sigma of the Rust core (ideal sensor)."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from resetband import examples, pseudo
from resetband.describing import sensitivity_bls, sensitivity_df, sidf
from resetband.errors import InvalidParameterError
from resetband.frd import plant_response
from resetband.pseudo import pseudo_sensitivity
from resetband.reset import ResetBand
from resetband.systems import ResetSystem

MASS = examples.mass()
STAGE = examples.stage()


# --- zero crossing ---------------------------------------------------------------------------------------------


def test_pseudo_sensitivity_of_a_linear_controller_is_the_bls_sensitivity() -> None:
    c = MASS.controller
    linear = ResetSystem(c.A, c.B, c.C, c.D, np.ones(c.order))
    w = np.geomspace(5.0, 5e3, 9)
    ps = pseudo_sensitivity(MASS.plant, linear, w, n_harmonics=5)
    s = np.abs(sensitivity_bls(MASS.plant, c, w))
    np.testing.assert_allclose(ps.peak, s, rtol=1e-12)
    assert np.all(ps.S[:, 1:] == 0)


def test_pseudo_sensitivity_first_harmonic_is_the_df_sensitivity() -> None:
    w = np.geomspace(5.0, 5e3, 9)
    ps = pseudo_sensitivity(STAGE.plant, STAGE.controller, w, n_harmonics=3)
    np.testing.assert_allclose(ps.s1, sensitivity_df(STAGE.plant, STAGE.controller, w), rtol=1e-13)
    assert list(ps.harmonics) == [1, 3, 5]
    _t, e = ps.error(0)
    assert np.max(np.abs(e)) == pytest.approx(ps.peak[0], rel=1e-3)


def test_pseudo_sensitivity_predicts_the_simulated_stage_s_sigma_within_half_a_db() -> None:
    w = np.array([30.0, 100.0, 300.0])
    ps = pseudo_sensitivity(STAGE.plant, STAGE.controller, w)
    sim = STAGE.loop(quantized=False).s_sigma(w, STAGE.amplitude)
    np.testing.assert_allclose(ps.peak_db, sim.s_db, atol=0.5)


# --- reset band ------------------------------------------------------------------------------------------------


def test_a_zero_band_is_the_zero_crossing_prediction_bit_for_bit() -> None:
    w = np.geomspace(5.0, 5e3, 9)
    zc = pseudo_sensitivity(STAGE.plant, STAGE.controller, w, n_harmonics=5)
    band = pseudo_sensitivity(STAGE.plant, STAGE.controller, w, n_harmonics=5, delta=0.0, amplitude=STAGE.amplitude)
    assert np.array_equal(zc.S, band.S)
    assert np.array_equal(zc.peak, band.peak)
    assert np.all(zc.psi == 0)
    assert np.all(band.psi == 0)


def test_a_first_harmonic_inside_the_band_is_the_linear_loop_as_simulated() -> None:
    # A |S_BLS| = 12 nm at 30 rad/s, 0.43 um at 100 rad/s: inside bands of 0.2 and 1 um, so nothing resets.
    w, delta = np.array([30.0, 100.0]), 1e-6
    ps = pseudo_sensitivity(STAGE.plant, STAGE.controller, w, delta=delta, amplitude=STAGE.amplitude)
    bls = np.abs(sensitivity_bls(STAGE.plant, STAGE.controller, w))
    np.testing.assert_allclose(ps.peak, bls, rtol=1e-12)
    assert np.all(np.isnan(ps.psi))
    assert np.all(ps.S[:, 1:] == 0)
    sim = STAGE.loop(quantized=False, reset=ResetBand(delta)).s_sigma(w, STAGE.amplitude)
    assert np.all(sim.resets_per_period == 0)
    np.testing.assert_allclose(ps.peak_db, sim.s_db, atol=0.05)


def test_the_first_harmonic_amplitude_is_the_loops_own() -> None:
    # E = A |S_1(omega; E)| with S_1 = 1 / (1 + P sidf(C, omega, delta, E)) through the public reset-band SIDF.
    w, delta, a = np.array([100.0, 200.0, 300.0, 600.0]), 0.2e-6, STAGE.amplitude
    ps = pseudo_sensitivity(STAGE.plant, STAGE.controller, w, n_harmonics=3, delta=delta, amplitude=a)
    e = delta / np.sin(ps.psi)
    np.testing.assert_allclose(e, a * np.abs(ps.s1), rtol=1e-9)
    for k, (wk, ek) in enumerate(zip(w, e, strict=True)):
        g = sidf(STAGE.controller, wk, delta=delta, amplitude=ek)
        s1 = 1 / (1 + plant_response(STAGE.plant, np.array([wk])) * g)
        assert s1[0] == pytest.approx(ps.s1[k], rel=1e-12)


@pytest.mark.parametrize("delta", [0.2e-6, 1e-6])
def test_the_band_prediction_follows_the_simulated_stage_closer_than_zero_crossing(delta: float) -> None:
    # 300 rad/s: 4 resets per period in the simulation, the resets lead the zero crossings by 2 and 10 degrees.
    w = np.array([300.0])
    ps = pseudo_sensitivity(STAGE.plant, STAGE.controller, w, delta=delta, amplitude=STAGE.amplitude)
    zc = pseudo_sensitivity(STAGE.plant, STAGE.controller, w)
    sim = STAGE.loop(quantized=False, reset=ResetBand(delta)).s_sigma(w, STAGE.amplitude)
    assert abs(ps.peak_db[0] - sim.s_db[0]) < 0.3
    assert abs(ps.peak_db[0] - sim.s_db[0]) < abs(zc.peak_db[0] - sim.s_db[0])


def test_the_largest_consistent_amplitude_is_taken() -> None:
    # A mismatch with roots at delta/E = 0.01 and 0.1, negative below the first: the first is the largest E.
    ratios = np.geomspace(pseudo.BAND_RATIO_MIN, 1.0, pseudo.BAND_GRID)[:-1]

    def at(r: float) -> float:
        return -(r - 0.01) * (r - 0.1)

    f = np.array([at(r) for r in ratios])
    assert pseudo._largest_amplitude(f, ratios, at) == pytest.approx(math.asin(0.01), rel=1e-10)
    assert math.isnan(pseudo._largest_amplitude(-np.ones(ratios.size), ratios, at))
    assert pseudo._largest_amplitude(np.ones(ratios.size), ratios, at) == 0.0


def test_no_consistent_amplitude_at_the_band_edge_is_nan_with_a_warning() -> None:
    # A |S_BLS| is 1.006 delta at 58.55 rad/s: the simulated loop chatters there (33 resets per period).
    w = np.array([58.55, 300.0])
    with pytest.warns(RuntimeWarning, match=r"no first-harmonic error amplitude is consistent.*58\.55"):
        ps = pseudo_sensitivity(STAGE.plant, STAGE.controller, w, delta=1e-7, amplitude=STAGE.amplitude)
    assert np.isnan(ps.peak[0])
    assert np.isnan(ps.psi[0])
    assert np.all(np.isnan(ps.S[0]))
    assert np.isfinite(ps.peak[1])
    assert ps.psi[1] > 0


def test_many_frequencies_are_solved_in_blocks(monkeypatch: pytest.MonkeyPatch) -> None:
    w = np.geomspace(50.0, 1e3, 23)
    args = (STAGE.plant, STAGE.controller, w)
    kw = {"n_harmonics": 3, "delta": 0.2e-6, "amplitude": STAGE.amplitude}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        whole = pseudo_sensitivity(*args, **kw)
        monkeypatch.setattr(pseudo, "BAND_BLOCK", pseudo.BAND_GRID * 4)  # blocks of 4 frequencies
        blocks = pseudo_sensitivity(*args, **kw)
    np.testing.assert_array_equal(blocks.psi, whole.psi)
    np.testing.assert_array_equal(blocks.peak, whole.peak)


def test_band_arguments_name_the_parameter() -> None:
    with pytest.raises(InvalidParameterError, match="amplitude"):
        pseudo_sensitivity(STAGE.plant, STAGE.controller, [100.0], delta=1e-7)
    with pytest.raises(InvalidParameterError, match="delta"):
        pseudo_sensitivity(STAGE.plant, STAGE.controller, [100.0], delta=-1e-7, amplitude=1e-5)
    with pytest.raises(InvalidParameterError, match="amplitude"):
        pseudo_sensitivity(STAGE.plant, STAGE.controller, [100.0], delta=1e-7, amplitude=0.0)
    with pytest.raises(InvalidParameterError, match="delta"):
        pseudo_sensitivity(STAGE.plant, STAGE.controller, [100.0], delta=math.nan, amplitude=1e-5)
