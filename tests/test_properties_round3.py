"""Hypothesis properties over the surfaces added in the third round (issue 31's standard): a named resetband error
or a correct result, never a raw error, a NaN or a wrong number. The expected values are closed forms written
here, or the per-member calls of a plant set."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import resetband as rb
from resetband.errors import InvalidParameterError

FAST = settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
MASS = rb.examples.mass()


def _notch_closed_form(s: complex, w: float, zz: float, zp: float, wp: float) -> complex:
    return (wp**2 / w**2) * (s**2 + 2 * zz * w * s + w**2) / (s**2 + 2 * zp * wp * s + wp**2)


@FAST
@given(
    w=st.floats(1.0, 1e5),
    zz=st.floats(0.0, 0.5),
    zp=st.floats(1e-3, 2.0),
    skew=st.floats(0.5, 2.0),
    probe=st.floats(1e-2, 1e2),
)
def test_a_valid_notch_is_its_closed_form_with_unit_dc_gain(w, zz, zp, skew, probe) -> None:
    n = rb.notch(w, zz, zp, omega_pole=w * skew)
    om = np.array([1e-9 * w, probe * w])
    got = n.frequency_response(om)
    want = [_notch_closed_form(1j * x, w, zz, zp, w * skew) for x in om]
    # atol: at the notch frequency of an undamped notch (zz = 0) the closed form is 0 and the response a rounding
    # error of the O(1) terms that cancel
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)
    assert abs(got[0] - 1.0) < 1e-6


@FAST
@given(
    w=st.one_of(st.floats(-1e6, 0.0), st.just(math.nan), st.just(math.inf)),
    zeta=st.floats(0.0, 1.0),
)
def test_a_notch_at_a_frequency_that_is_not_positive_and_finite_is_refused_by_name(w, zeta) -> None:
    with pytest.raises(InvalidParameterError, match="omega"):
        rb.notch(w, 0.01, zeta + 0.01)


@FAST
@given(zeta=st.floats(-10.0, -1e-6))
def test_a_negative_damping_is_refused_by_name(zeta) -> None:
    with pytest.raises(InvalidParameterError, match="zeta"):
        rb.lowpass2(100.0, zeta)


@FAST
@given(w=st.floats(1.0, 1e5), zeta=st.floats(0.05, 2.0), probe=st.floats(1e-2, 1e2))
def test_a_second_order_lowpass_is_its_closed_form(w, zeta, probe) -> None:
    s = 1j * probe * w
    got = rb.lowpass2(w, zeta).frequency_response([probe * w])[0]
    assert got == pytest.approx(w**2 / (s**2 + 2 * zeta * w * s + w**2), rel=1e-9)


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(samples=st.floats(0.0, 3.0), fs=st.sampled_from([10e3, 20e3]))
def test_the_delay_of_exact_data_is_estimated_within_five_percent_of_a_sample(samples, fs) -> None:
    m, wr, zr = 0.8, 2 * np.pi * 180.0, 0.02  # a mass with one resonance
    w = np.geomspace(2 * np.pi * 5, 2 * np.pi * 0.25 * fs, 300)
    s = 1j * w
    p = (wr**2 / (s**2 + 2 * zr * wr * s + wr**2)) / (m * s**2) * np.exp(-s * samples / fs)
    est = rb.estimate_delay(rb.frd(w, p))
    assert math.isfinite(est.delay)
    assert abs(est.samples(fs) - samples) < 0.05


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(masses=st.lists(st.floats(0.5, 2.0), min_size=2, max_size=4))
def test_the_worst_margins_of_a_plant_set_are_the_extremes_of_the_members(masses) -> None:
    plants = [rb.tf([1.0 / (m * 1.0)], [1.0, 0.0, 0.0]) for m in masses]
    got = rb.margins(rb.PlantSet(plants), MASS.controller)
    each = [rb.margins(p, MASS.controller) for p in plants]
    assert got.phase_margin == min(e.phase_margin for e in each)
    assert got.modulus_margin == min(e.modulus_margin for e in each)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    law=st.sampled_from(["clamp", "back"]),
    gain=st.one_of(st.floats(-1e3, 3e4), st.just(math.nan), st.just(math.inf)),
    states=st.one_of(st.none(), st.lists(st.integers(-2, 8), min_size=1, max_size=3)),
    limit=st.floats(50.0, 1e4),
)
def test_anti_windup_gives_a_named_error_or_a_finite_run(law, gain, states, limit) -> None:
    try:
        aw = rb.Clamp(states) if law == "clamp" else rb.BackCalculation(gain, states)
        lp = MASS.loop().with_(u_limit=limit, anti_windup=aw)
    except InvalidParameterError:
        return
    try:
        run = lp.simulate(rb.Sine(5e-3, 50.0), 0.2)
    except rb.DivergenceError:  # a limit too low for the reference: named, with the run and the quantity
        return
    assert np.all(np.isfinite(run.u))
    assert np.all(np.isfinite(run.y))
