"""Loop-shaping filters against their closed forms."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

import resetband as rb

W = np.geomspace(1.0, 1e5, 301)
S = 1j * W


def test_notch_response_equals_the_closed_form_to_1e_12():
    w, zz, zp = 2 * math.pi * 420, 0.02, 0.3
    got = rb.notch(w, zz, zp).frequency_response(W)
    want = (S**2 + 2 * zz * w * S + w**2) / (S**2 + 2 * zp * w * S + w**2)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=0)


def test_skewed_notch_has_unit_dc_gain_and_gain_ratio_above():
    w, wp, zz, zp = 2000.0, 2500.0, 0.05, 0.5
    got = rb.notch(w, zz, zp, omega_pole=wp).frequency_response(W)
    want = (wp / w) ** 2 * (S**2 + 2 * zz * w * S + w**2) / (S**2 + 2 * zp * wp * S + wp**2)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=0)
    assert abs(rb.notch(w, zz, zp, omega_pole=wp).frequency_response([0.0])[0] - 1) < 1e-12


def test_notch_depth_at_its_frequency_is_zeta_zero_over_zeta_pole():
    n = rb.notch(300.0, 0.01, 0.4)
    assert abs(n.frequency_response([300.0])[0]) == pytest.approx(0.01 / 0.4, rel=1e-12)


def test_hz_true_equals_rad_per_s():
    a = rb.notch(420.0, 0.02, 0.3, hz=True)
    b = rb.notch(2 * math.pi * 420.0, 0.02, 0.3)
    np.testing.assert_allclose(a.frequency_response(W), b.frequency_response(W), rtol=1e-12)
    np.testing.assert_allclose(
        rb.lowpass2(2000.0, 0.7, hz=True).frequency_response(W),
        rb.lowpass2(2 * math.pi * 2000.0, 0.7).frequency_response(W),
        rtol=1e-12,
    )


def test_lowpass_and_lowpass2_equal_their_closed_forms_to_1e_12():
    w, z = 5000.0, 0.6
    np.testing.assert_allclose(rb.lowpass(w).frequency_response(W), w / (S + w), rtol=1e-12, atol=0)
    np.testing.assert_allclose(
        rb.lowpass2(w, z).frequency_response(W), w**2 / (S**2 + 2 * z * w * S + w**2), rtol=1e-12, atol=0
    )


def test_filters_have_no_resetting_state():
    for f in (rb.notch(100.0, 0.1, 0.5), rb.lowpass(10.0), rb.lowpass2(10.0, 0.5), rb.lti_filter(rb.tf([1], [1, 1]))):
        assert not f.resetting.any()
        assert isinstance(f, rb.ResetSystem)


def test_lti_filter_keeps_a_python_control_block():
    g = control.tf([2.0, 300.0], [1.0, 40.0, 900.0])
    got = rb.lti_filter(g).frequency_response(W)
    want = np.asarray(g(S), dtype=complex)
    np.testing.assert_allclose(got, want, rtol=1e-12)


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: rb.notch(0.0, 0.1, 0.5), "omega"),
        (lambda: rb.notch(-5.0, 0.1, 0.5), "omega"),
        (lambda: rb.notch(100.0, -0.1, 0.5), "zeta_zero"),
        (lambda: rb.notch(100.0, 0.1, 0.0), "zeta_pole"),
        (lambda: rb.notch(100.0, 0.1, 0.5, omega_pole=0.0), "omega_pole"),
        (lambda: rb.lowpass(0.0), "omega"),
        (lambda: rb.lowpass2(100.0, -0.5), "zeta"),
        (lambda: rb.lti_filter(rb.tf([1.0], [1.0, -1.0])), "system"),
        (lambda: rb.lti_filter(rb.tf([1.0], [1.0, 0.0])), "system"),
        (lambda: rb.lti_filter(control.tf([1.0, 0.0, 1.0], [1.0, 1.0])), "system"),
        (lambda: rb.lti_filter(rb.clegg()), "system"),
    ],
)
def test_invalid_filter_values_name_the_parameter(call, name):
    with pytest.raises(rb.InvalidParameterError, match=f"invalid {name} ="):
        call()


def test_filter_above_nyquist_is_refused():
    from resetband.filters import check_nyquist

    check_nyquist([rb.lowpass2(4000.0, 0.7, hz=True)], 10e3)
    with pytest.raises(rb.InvalidParameterError, match=r"filters\[1\].*Nyquist"):
        check_nyquist([rb.lowpass(10.0), rb.notch(6000.0, 0.02, 0.3, hz=True)], 10e3)
