"""Describing functions of the shaped reset: the closed form (resets led by ``angle C_s + asin(delta/(|C_s| E))``)
against the describing function measured on the simulated element, and against the published closed form of the
shaped Clegg integrator (Zhang and HosseinNia, arXiv 2503.15020)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import resetband as rb

LOWPASS = rb.tf([300.0], [1.0, 300.0])
LEAD = rb.tf([1 / 200.0, 1.0], [1 / 2000.0, 1.0])
CGLP = rb.cglp(wra=160.0, wr=172.0, wf=9420.0, gamma=0.5)
OMEGA = np.array([60.0, 300.0, 1500.0])


@pytest.mark.parametrize("filt", [LOWPASS, LEAD], ids=["lowpass", "lead"])
@pytest.mark.parametrize(("law", "delta"), [(rb.ZeroCrossing(), None), (rb.ResetBand(0.2), 0.2)], ids=["zc", "band"])
def test_shaped_sidf_and_hosidf_equal_the_simulated_element(filt, law, delta) -> None:
    measured = rb.numeric_hosidf(CGLP, OMEGA, 1.0, rb.Shaped(law, filt), harmonics=(1, 3))
    g1 = rb.sidf(CGLP, OMEGA, delta, 1.0 if delta else None, shaping=filt)
    g3 = rb.hosidf(CGLP, OMEGA, 3, delta, 1.0 if delta else None, shaping=filt)
    np.testing.assert_allclose(g1, measured[:, 0], rtol=1e-6)
    np.testing.assert_allclose(g3, measured[:, 1], rtol=1e-6, atol=1e-6 * np.max(np.abs(g1)))


@pytest.mark.parametrize("phi_deg", [-30.0, 0.0, 20.0, 40.0])
@pytest.mark.parametrize("gamma", [0.0, 0.5])
def test_shaped_clegg_angle_equals_the_published_closed_form(phi_deg, gamma) -> None:
    # A pure delay-free phase shift phi_s at one frequency: a first-order lead/lag with that angle at omega.
    omega = 100.0
    phi = math.radians(phi_deg)
    filt = 1 if phi_deg == 0 else _filter_with_angle(phi, omega)
    g = rb.sidf(rb.clegg(gamma=gamma), [omega], shaping=filt)[0]
    want = math.atan((math.cos(2 * phi) + 1) / ((1 + gamma) * math.pi / (2 * (1 - gamma)) - math.sin(2 * phi)))
    assert math.degrees(np.angle(g)) == pytest.approx(math.degrees(want - math.pi / 2), abs=1e-9)


def _filter_with_angle(phi: float, omega: float) -> rb.StateSpace:
    """``(s/z + 1)/(s/p + 1)`` with angle ``phi`` at ``omega`` (a lead for phi > 0, a lag for phi < 0)."""
    if phi > 0:
        p = 1e6 * omega
        z = omega / math.tan(phi + math.atan(omega / p))
    else:
        z = 1e6 * omega
        p = omega / math.tan(-phi + math.atan(omega / z))
    return rb.tf([1 / z, 1.0], [1 / p, 1.0])


def test_unit_shaping_is_the_plain_describing_function() -> None:
    np.testing.assert_array_equal(rb.sidf(CGLP, OMEGA, shaping=1), rb.sidf(CGLP, OMEGA))
    np.testing.assert_array_equal(rb.sidf(CGLP, OMEGA, 0.3, 1.0, shaping=1.0), rb.sidf(CGLP, OMEGA, 0.3, 1.0))


def test_band_wider_than_the_shaped_error_gives_the_base_linear_system_there() -> None:
    w = np.array([10.0, 5000.0])  # the low-pass passes 10 rad/s, attenuates 5000 rad/s below the band
    g = rb.sidf(CGLP, w, 0.5, 1.0, shaping=LOWPASS)
    assert g[1] == pytest.approx(CGLP.base.frequency_response([5000.0])[0], rel=1e-12)
    assert g[0] != pytest.approx(CGLP.base.frequency_response([10.0])[0], rel=1e-3)


def test_unstable_shaping_filter_is_refused() -> None:
    with pytest.raises(rb.InvalidParameterError, match="filter"):
        rb.sidf(CGLP, OMEGA, shaping=rb.tf([1.0], [1.0, -5.0]))
