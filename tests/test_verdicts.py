"""Stability verdicts of Margins: on models equal to python-control's closed-loop poles; on FRD data of the same
models (Nyquist count) equal to the model's; the DF loop's count on a model equal to the one on its data."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

import resetband as rb
from resetband.systems import ResetSystem, StateSpace

MASS = rb.examples.mass()
STAGE = rb.examples.stage()


def _scaled(c: ResetSystem, g: float) -> ResetSystem:
    return ResetSystem(c.A, c.B, g * c.C, g * c.D, c.A_rho)


def _control(s: StateSpace) -> control.StateSpace:
    return control.ss(s.A, s.B[:, None], s.C[None, :], [[s.D]])


def _stable_by_python_control(plant: StateSpace, controller: ResetSystem) -> bool:
    poles = control.feedback(_control(plant) * _control(controller.base), 1).poles()
    return bool(np.all(poles.real < 0))


def _resonant_double_integrator() -> tuple[StateSpace, ResetSystem]:
    """1 / s^2 with a non-collocated mode at 500 Hz (damping 0.02), CgLp-PID at 50 Hz."""
    wr, z = 2 * math.pi * 500, 0.02
    plant = rb.tf([wr**2], np.polymul([1, 0, 0], [1, 2 * z * wr, wr**2]))
    return plant, rb.design_cglp_pid(plant, 2 * math.pi * 50, 40, 0.0).controller


RESONANT = _resonant_double_integrator()
CASES = {
    **{f"mass x{g:g}": (MASS.plant, _scaled(MASS.controller, g)) for g in (0.01, 1.0, 10.0)},
    "stage": (STAGE.plant, STAGE.controller),
    **{f"resonant x{g:g}": (RESONANT[0], _scaled(RESONANT[1], g)) for g in (1.0, 5.0, 10.0, 30.0)},
    "unstable plant, gain 2": (rb.tf([1.0], [1.0, -1.0]), rb.series(rb.lead(10.0, 100.0), rb.tf([2.0], [1.0]))),
}


def _frd(plant: StateSpace) -> rb.FrequencyResponse:
    w = np.geomspace(0.5, 2e5, 4000)
    return rb.frd(w, plant.frequency_response(w))


def test_cases_cover_stable_and_unstable_loops() -> None:
    verdicts = {_stable_by_python_control(*CASES[c]) for c in CASES}
    assert verdicts == {True, False}
    assert not _stable_by_python_control(*CASES["resonant x30"])
    assert _stable_by_python_control(*CASES["resonant x1"])


@pytest.mark.parametrize("case", CASES)
def test_model_verdict_equals_python_control_closed_loop_poles(case: str) -> None:
    plant, controller = CASES[case]
    m = rb.margins(plant, controller, "bls")
    assert m.stable is _stable_by_python_control(plant, controller)
    assert ("UNSTABLE" in m.verdict) is (not m.stable)


@pytest.mark.parametrize("case", [c for c in CASES if not c.startswith("unstable")])
def test_frd_verdict_by_nyquist_equals_the_model_verdict(case: str) -> None:
    plant, controller = CASES[case]
    m = rb.margins(_frd(plant), controller, "bls")
    assert "Nyquist" in m.verdict
    assert m.stable is _stable_by_python_control(plant, controller)


def test_frd_of_an_unstable_plant_needs_its_unstable_pole_count() -> None:
    plant, controller = CASES["unstable plant, gain 2"]
    w = np.geomspace(1e-3, 1e4, 2000)
    data = rb.frd(w, plant.frequency_response(w))
    assert rb.margins(data, controller, "bls", open_loop_unstable=1).stable is True
    wrong = rb.margins(data, controller, "bls")  # the unstable pole not given: the count is negative
    assert wrong.stable is None
    assert "open_loop_unstable" in wrong.verdict


@pytest.mark.parametrize("case", ["mass x1", "stage", "resonant x1", "resonant x30"])
def test_df_verdict_on_frd_equals_the_df_verdict_on_the_model(case: str) -> None:
    plant, controller = CASES[case]
    model = rb.margins(plant, controller, "df")
    data = rb.margins(_frd(plant), controller, "df")
    assert model.stable is not None
    assert data.stable is model.stable
    assert "prediction, not a proof" in data.verdict


def test_no_verdict_when_the_data_ends_above_unit_loop_gain() -> None:
    plant, controller = CASES["mass x1"]
    w = np.geomspace(1.0, 800.0, 500)  # ends below the asymptotic crossover region: |L| > 1 at the top
    data = rb.frd(w, plant.frequency_response(w))
    assert abs(rb.loop_bls(data, controller, [w[-1]])[0]) >= 1
    m = rb.margins(data, controller, "bls")
    assert m.stable is None
    assert "no verdict" in m.verdict


def test_open_loop_unstable_is_validated() -> None:
    with pytest.raises(rb.InvalidParameterError, match="open_loop_unstable"):
        rb.margins(MASS.plant, MASS.controller, open_loop_unstable=-1)
    with pytest.raises(rb.InvalidParameterError, match="open_loop_unstable"):
        rb.margins(MASS.plant, MASS.controller, open_loop_unstable=1)


def test_a_crossover_on_a_grid_point_is_found_for_every_design() -> None:
    for wc in np.geomspace(300.0, 3000.0, 60):
        d = rb.design_cglp_pid(MASS.plant, wc, 40.0, 0.5)
        m = rb.margins(MASS.plant, d.controller, omega_range=(wc / 10, 10 * wc))
        assert m.crossover == pytest.approx(wc, rel=1e-9)


@pytest.mark.parametrize("rng", [(1e-320, 1.0), (1.0, 1e300), (1e-200, 1e200)])
def test_omega_range_beyond_float_range_is_refused(rng) -> None:
    with pytest.raises(rb.InvalidParameterError, match="omega_range"):
        rb.margins(MASS.plant, MASS.controller, omega_range=rng)


def test_noisy_phase_crossover_cluster_is_merged_with_a_note() -> None:
    plant, controller = CASES["mass x1"]
    w = np.geomspace(1.0, 1e6, 6000)
    g = plant.frequency_response(w)
    m0 = rb.margins(rb.frd(w, g), controller, "bls")
    assert m0.phase_crossovers.size == 2
    wp = m0.phase_crossovers[1]
    near = np.abs(np.log(w / wp)) < 0.01
    rng = np.random.default_rng(3)
    noisy = g * np.exp(1j * np.where(near, 0.02 * rng.standard_normal(w.size), 0.0))
    raw = rb.loop_bls(rb.frd(w, noisy), controller, w[near])
    assert np.sum(np.diff(np.sign(raw.imag)) != 0) >= 3  # the noise makes Im L change sign several times
    m = rb.margins(rb.frd(w, noisy), controller, "bls")
    assert m.phase_crossovers.size == 2
    assert m.phase_crossovers[1] == pytest.approx(wp, rel=0.02)
    assert any("merged into one" in n for n in m.notes)
    assert "merged into one" in str(m)


def test_delta_lemma2_on_frd_data_refuses_an_unstable_loop_by_the_nyquist_count() -> None:
    plant, controller = CASES["resonant x30"]
    with pytest.raises(rb.UnstableLoopError, match=r"Nyquist.*delta_lemma2"):
        rb.delta_lemma2(_frd(plant), controller, 1e-3, 10.0, 1e-6)
    stable = rb.delta_lemma2(_frd(plant), CASES["resonant x1"][1], 1e-3, 10.0, 1e-6)
    model = rb.delta_lemma2(plant, CASES["resonant x1"][1], 1e-3, 10.0, 1e-6)
    assert stable.delta == pytest.approx(model.delta, rel=1e-6)
