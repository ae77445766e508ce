"""One plant value (resetband.plant): each form a plant argument takes (resetband model, python-control model,
measured data, a fit) becomes one Plant whose P(j omega) equals python-control's evaluation of the same system and
whose rational model is the one simulated; the functions that need a model refuse data with one message; a
python-control model is converted once per public call."""

from __future__ import annotations

import control
import numpy as np
import pytest

import resetband as rb
from resetband import plant as plant_mod
from resetband.plant import Plant, as_plant
from resetband.sampled import closed_loop_matrix

STAGE = rb.examples.stage()
STAGE_TF = control.tf([3.038e4], [1.0, 0.7413, 243.3])
W = np.geomspace(2 * np.pi * 1.0, 2 * np.pi * 2000.0, 300)
STAGE_FRD = rb.frd(W, np.asarray(STAGE_TF(1j * W), dtype=complex), "stage")


def test_a_model_is_evaluable_everywhere_and_is_its_own_rational_part() -> None:
    p = as_plant(STAGE_TF)
    w = np.array([0.1, 10.0, 1e5])
    np.testing.assert_allclose(p.response(w), STAGE_TF(1j * w), rtol=1e-12)
    assert p.omega_range is None
    assert p.measured_range is None
    assert not p.is_data
    assert p.delay == 0.0
    assert p.rational().order == 2
    assert p.source is STAGE_TF


def test_measured_data_answer_as_measured_and_refuse_simulation_pointing_at_fit() -> None:
    p = as_plant(control.frd(STAGE_TF, W))
    np.testing.assert_allclose(p.response(W[10:20]), STAGE_TF(1j * W[10:20]), rtol=1e-12)
    assert p.is_data
    assert p.omega_range == pytest.approx((W[0], W[-1]), rel=1e-15)
    with pytest.raises(rb.InvalidParameterError, match=r"measured frequency-response data.*resetband\.fit"):
        p.rational()
    with pytest.raises(rb.InvalidParameterError, match="outside the measured range"):
        p.response([W[-1] * 2])


def test_a_fit_keeps_its_model_for_simulation_and_its_data_range() -> None:
    result = rb.fit(STAGE_FRD, 2)
    p = as_plant(result)
    assert p.rational() is result.system
    assert p.data is result.data
    assert p.omega_range is None  # the model is evaluable beyond the data
    assert p.measured_range == STAGE_FRD.omega_range
    np.testing.assert_allclose(p.response(W), STAGE_TF(1j * W), rtol=1e-6)


def test_a_plant_value_is_returned_as_it_is() -> None:
    p = as_plant(STAGE.plant)
    assert as_plant(p) is p


def test_every_model_only_function_refuses_data_with_the_same_message() -> None:
    messages = set()
    calls = [
        lambda: rb.Loop(STAGE_FRD, STAGE.controller, 10e3),
        lambda: rb.hbeta(STAGE_FRD, STAGE.controller),
        lambda: closed_loop_matrix(STAGE_FRD, STAGE.controller, 10e3),
        lambda: rb.sampled_stability(STAGE_FRD, STAGE.controller, 10e3),
        lambda: rb.observer(STAGE_FRD, 10e3, [0.1, 0.1]),
        lambda: rb.as_statespace(STAGE_FRD, "plant"),
    ]
    for call in calls:
        with pytest.raises(rb.InvalidParameterError) as info:
            call()
        messages.add(str(info.value))
    assert len(messages) == 1
    assert "resetband.fit" in messages.pop()


def test_a_python_control_plant_is_converted_once_per_margins_call(monkeypatch: pytest.MonkeyPatch) -> None:
    calls = []
    original = plant_mod.as_statespace

    def counting(system: object, name: str = "system") -> rb.StateSpace:
        if not isinstance(system, rb.StateSpace):  # a resetband model is used as it is
            calls.append(name)
        return original(system, name)

    monkeypatch.setattr(plant_mod, "as_statespace", counting)
    on_tf = rb.margins(STAGE_TF, STAGE.controller)
    assert len(calls) == 1
    on_model = rb.margins(STAGE.plant, STAGE.controller)
    assert on_tf.plant is STAGE_TF
    np.testing.assert_allclose(on_tf.crossovers, on_model.crossovers, rtol=1e-9)
    np.testing.assert_allclose(on_tf.phase_margins, on_model.phase_margins, rtol=1e-9, atol=1e-9)


def test_the_plant_type_is_a_frozen_value() -> None:
    p = as_plant(STAGE.plant)
    assert isinstance(p, Plant)
    with pytest.raises(AttributeError):
        p.delay = 1.0  # type: ignore[misc]
