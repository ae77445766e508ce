"""shape_loop on the flexible stage: from its measured FRF (delay, 1 % noise) a notched CgLp-PID whose loop is
stable with one crossover and the modulus margin, checked by python-control on the true model, continuous and
sampled with the delay."""

from __future__ import annotations

import math
from pathlib import Path

import control
import numpy as np
import pytest

import resetband as rb
from resetband.systems import StateSpace

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
FLEX = rb.examples.flexible()
DATA = rb.FrequencyResponse.from_csv(EXAMPLES / "flexible_frf.csv")
WC, PM, GAMMA = FLEX.omega_c, 60.0, 0.5


def _control(s: StateSpace) -> control.StateSpace:
    return control.ss(s.A, s.B[:, None], s.C[None, :], [[s.D]])


def _sampled_poles(plant: StateSpace, controller: rb.ResetSystem, fs: float, delay: int) -> np.ndarray:
    """Closed-loop poles of ZOH(P) z^-delay Tustin(C) in negative feedback, by python-control."""
    dt = 1 / fs
    p = control.c2d(_control(plant), dt, "zoh")
    c = control.c2d(_control(controller.base), dt, "tustin")
    z = control.ss(control.tf([1.0], [1.0] + [0.0] * delay, dt))
    return control.feedback(p * z * c, 1).poles()


@pytest.fixture(scope="module")
def shaped() -> rb.ShapedDesign:
    return rb.shape_loop(DATA, WC, PM, gamma=GAMMA, fs=FLEX.fs, delay=FLEX.delay)


def test_the_unshaped_design_is_unstable_at_the_resonance() -> None:
    with pytest.warns(rb.UnstableDesignWarning, match=r"420.*Hz.*notch"):
        d = rb.design_cglp_pid(DATA, WC, PM, gamma=GAMMA)
    assert d.stable is False
    poles = _sampled_poles(FLEX.plant, d.controller, FLEX.fs, FLEX.delay)
    worst = poles[np.argmax(np.abs(poles))]
    assert abs(worst) > 1
    assert abs(np.log(worst)) * FLEX.fs / (2 * math.pi) == pytest.approx(420.0, rel=0.1)


def test_shaped_loop_is_stable_with_one_crossover_on_the_true_model(shaped: rb.ShapedDesign) -> None:
    c = shaped.controller
    cl = control.feedback(_control(FLEX.plant) * _control(c.base), 1).poles()
    assert np.all(cl.real < 0)
    assert np.max(np.abs(_sampled_poles(FLEX.plant, c, FLEX.fs, FLEX.delay))) < 1
    w = np.geomspace(1.0, 1e6, 40000)
    mag = np.squeeze((_control(FLEX.plant) * _control(c.base)).frequency_response(w).magnitude)
    assert np.count_nonzero(np.diff(np.sign(mag - 1.0))) == 1  # one gain crossover


def test_shaped_loop_meets_its_requirements_on_the_data(shaped: rb.ShapedDesign) -> None:
    assert shaped.stable is True
    assert shaped.df_stable is True
    for m in (shaped.bls_margins, shaped.df_margins):
        assert m.crossovers.size == 1
        assert m.modulus_margin >= 0.5
    l_wc = complex(rb.loop_df(DATA, shaped.controller, [WC])[0])
    assert abs(l_wc) == pytest.approx(1.0, abs=1e-9)
    assert 180 + math.degrees(math.atan2(l_wc.imag, l_wc.real)) == pytest.approx(PM, abs=0.1)


def test_each_filter_is_reported_with_its_resonance_and_margins(shaped: rb.ShapedDesign) -> None:
    assert [s.filter.kind for s in shaped.steps] == ["notch", "notch"]
    found = sorted(s.resonance.omega / (2 * math.pi) for s in shaped.steps)
    assert found == pytest.approx([420.0, 1100.0], rel=0.02)
    first = shaped.steps[0]
    assert first.before["stable"] is False
    assert first.after["stable"] is True
    assert "resonance at" in first.reason
    assert shaped.steps[-1].after["bls_crossovers"] == 1
    assert shaped.params["filters"] == [s.filter.spec for s in shaped.steps]
    assert "loop shaping: 2 filter(s) added" in str(shaped)
    assert shaped.unshaped.stable is False


def test_shape_loop_on_the_model_gives_a_stable_sampled_loop() -> None:
    d = rb.shape_loop(FLEX.plant, WC, PM, gamma=GAMMA, fs=FLEX.fs, delay=FLEX.delay)
    assert d.sampled_stable is True
    assert np.max(np.abs(_sampled_poles(FLEX.plant, d.controller, FLEX.fs, FLEX.delay))) < 1


def test_too_few_notches_is_a_design_error_naming_the_requirement() -> None:
    with pytest.raises(rb.DesignError, match=r"max_notches = 0.*(crosses 0 dB|UNSTABLE)"):
        rb.shape_loop(DATA, WC, PM, gamma=GAMMA, max_notches=0)


def test_a_crossover_that_misses_the_modulus_margin_is_not_a_filter_problem() -> None:
    with pytest.raises(rb.DesignError, match=r"at the crossover.*raise pm"):
        rb.shape_loop(DATA, WC, 40.0, gamma=0.0)


@pytest.mark.parametrize(("kwargs", "name"), [({"modulus_margin": 1.2}, "modulus_margin"),
                                              ({"max_notches": -1}, "max_notches"),
                                              ({"lowpass_ratio": 0.5}, "lowpass_ratio")])  # fmt: skip
def test_invalid_requirements_name_the_parameter(kwargs, name) -> None:
    with pytest.raises(rb.InvalidParameterError, match=name):
        rb.shape_loop(DATA, WC, PM, **kwargs)


def test_the_example_controller_is_the_shaped_design_rounded(shaped: rb.ShapedDesign) -> None:
    w = np.geomspace(10.0, 2e4, 300)
    np.testing.assert_allclose(
        FLEX.controller.frequency_response(w), shaped.controller.frequency_response(w), rtol=5e-3
    )
