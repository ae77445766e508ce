"""design_cglp_pid with loop-shaping filters: the loop with the filters meets omega_c and the DF phase margin
(checked on loop_df, independently of the design's own budget), on models and measured data; the verdicts and
the warning of an unstable design."""

from __future__ import annotations

import math

import numpy as np
import pytest

import resetband as rb
from resetband.elements import cglp_pid

MASS = rb.examples.mass()
STAGE = rb.examples.stage()
WC = 2 * math.pi * 150


def _filters() -> list[rb.Filter]:
    return [rb.notch(2 * math.pi * 900, 0.05, 0.4), rb.lowpass2(2 * math.pi * 1500, 0.7)]


def _stage_frd() -> rb.FrequencyResponse:
    w = np.geomspace(2 * math.pi, 2 * math.pi * 4000, 1500)
    return rb.frd(w, STAGE.plant.frequency_response(w))


PLANTS = {"mass model": MASS.plant, "stage model": STAGE.plant, "stage FRD": _stage_frd()}


@pytest.mark.parametrize("name", PLANTS)
def test_design_with_filters_meets_omega_c_and_the_df_phase_margin(name: str) -> None:
    plant = PLANTS[name]
    d = rb.design_cglp_pid(plant, WC, 40.0, gamma=0.0, filters=_filters())
    l_wc = complex(rb.loop_df(plant, d.controller, [WC])[0])
    assert abs(l_wc) == pytest.approx(1.0, abs=1e-9)
    assert 180.0 + math.degrees(math.atan2(l_wc.imag, l_wc.real)) == pytest.approx(40.0, abs=0.1)


def test_the_filters_phase_enters_the_budget_and_the_controller_includes_them() -> None:
    f = _filters()
    d = rb.design_cglp_pid(MASS.plant, WC, 40.0, gamma=0.5, filters=f)
    s = 1j * WC
    w1, z1, z2 = 2 * math.pi * 900, 0.05, 0.4
    notch = (s**2 + 2 * z1 * w1 * s + w1**2) / (s**2 + 2 * z2 * w1 * s + w1**2)
    w2 = 2 * math.pi * 1500
    low = w2**2 / (s**2 + 1.4 * w2 * s + w2**2)
    assert d.budget["filters"] == pytest.approx(math.degrees(np.angle(notch) + np.angle(low)), abs=1e-9)
    assert d.budget["total"] == pytest.approx(40.0 - 180.0, abs=1e-6)
    base = {k: v for k, v in d.params.items() if k != "filters"}
    w = np.geomspace(10.0, 1e5, 200)
    want = cglp_pid(**base).frequency_response(w) * notch_lp(f, w)
    np.testing.assert_allclose(d.controller.base.frequency_response(w), want, rtol=1e-9)
    assert d.params["filters"] == [
        {"notch": {"omega": w1, "zeta_zero": z1, "zeta_pole": z2, "omega_pole": w1}},
        {"lowpass2": {"omega": w2, "zeta": 0.7}},
    ]
    assert d.controller.order == 4 + 2 + 2
    assert "filters" in str(d)


def notch_lp(filters: list[rb.Filter], w: np.ndarray) -> np.ndarray:
    out = np.ones(w.size, complex)
    for f in filters:
        out *= f.frequency_response(w)
    return out


def test_a_stable_design_carries_its_verdicts() -> None:
    d = rb.design_cglp_pid(MASS.plant, MASS.omega_c, 40.0, gamma=0.5, fs=MASS.fs, delay=0)
    assert d.stable is True
    assert d.df_stable is True
    assert d.sampled_stable is True
    assert d.sampled.max_abs_pole == pytest.approx(rb.sampled_stability(MASS.plant, d.controller, MASS.fs).max_abs_pole)
    assert len(d.verdicts) == 3
    data = rb.design_cglp_pid(_stage_frd(), WC, 40.0, fs=10e3)
    assert data.sampled is None
    assert data.stable is True


def test_a_filter_above_nyquist_is_refused_when_fs_is_given() -> None:
    with pytest.raises(rb.InvalidParameterError, match=r"filters\[0\].*Nyquist"):
        rb.design_cglp_pid(MASS.plant, WC, 40.0, filters=[rb.lowpass(2 * math.pi * 6000)], fs=10e3)


def _resonant_frd() -> tuple[rb.StateSpace, rb.FrequencyResponse]:
    """A 2 kg mass with a collocated pair 300/420 Hz and a mode at 1.1 kHz (damping 0.01), measured with 1.5
    samples of delay at 10 kHz."""
    wa, wr, wn = (2 * math.pi * f for f in (300.0, 420.0, 1100.0))
    z = 0.01
    num = np.polymul([1 / wa**2, 2 * z / wa, 1], [wn**2])
    den = np.polymul(np.polymul([2.0, 0, 0], [1 / wr**2, 2 * z / wr, 1]), [1, 2 * z * wn, wn**2])
    plant = rb.tf(num, den)
    w = 2 * math.pi * np.geomspace(1.0, 4500.0, 3000)
    return plant, rb.frd(w, plant.frequency_response(w) * np.exp(-1.5j * w / 10e3))


def test_an_unstable_design_warns_with_the_resonance_and_a_notch() -> None:
    plant, data = _resonant_frd()
    with pytest.warns(rb.UnstableDesignWarning, match=r"resonance at .*Hz.*notch.*shape_loop"):
        d = rb.design_cglp_pid(data, 2 * math.pi * 100, 40.0)
    assert d.stable is False
    assert "UNSTABLE" in str(d)
    with pytest.warns(rb.UnstableDesignWarning, match="Sampled BLS loop.*UNSTABLE"):
        m = rb.design_cglp_pid(plant, 2 * math.pi * 100, 40.0, fs=10e3, delay=1)
    assert m.sampled_stable is False
