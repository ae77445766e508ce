"""Sampled-data stability of the base linear loop against python-control (ZOH plant, Tustin controller, z^-d,
feedback, poles, damp), closed forms of a sampled integrator loop, and the core's own simulation."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

import resetband as rb
from resetband.errors import InvalidParameterError
from resetband.sampled import SampledStability, closed_loop_matrix, sampled_stability
from resetband.systems import StateSpace

MASS = rb.examples.mass()
STAGE = rb.examples.stage()


def _control(sys: StateSpace) -> control.StateSpace:
    return control.ss(sys.A, sys.B[:, None], sys.C[None, :], [[sys.D]])


def _control_poles(plant: StateSpace, controller: rb.ResetSystem, fs: float, delay: int) -> np.ndarray:
    ts = 1 / fs
    loop = control.sample_system(_control(plant), ts, "zoh") * control.sample_system(
        _control(controller.base), ts, "tustin"
    )
    if delay:
        loop = loop * control.ss(control.tf([1.0], [1.0] + [0.0] * delay, ts))
    return control.feedback(loop, 1).poles()


def _match(a: np.ndarray, b: np.ndarray) -> float:
    assert a.size == b.size
    dist = np.abs(a[:, None] - b[None, :])
    rows, cols = linear_sum_assignment(dist)
    return float(dist[rows, cols].max())


@pytest.mark.parametrize("delay", [0, 1, 2])
@pytest.mark.parametrize("example", [MASS, STAGE], ids=["mass", "stage"])
def test_poles_are_python_controls_sampled_loop(example: rb.examples.Example, delay: int) -> None:
    st = sampled_stability(example.plant, example.controller, example.fs, delay)
    ref = _control_poles(example.plant, example.controller, example.fs, delay)
    assert _match(st.poles, ref) < 1e-10
    assert st.max_abs_pole == pytest.approx(np.max(np.abs(ref)), abs=1e-12)
    assert st.stable == bool(np.max(np.abs(ref)) < 1)


@pytest.mark.parametrize("delay", [0, 1, 2])
def test_slowest_pole_damping_is_python_controls_damp(delay: int) -> None:
    st = MASS.loop(delay=delay).sampled_stability()
    ts = 1 / MASS.fs
    loop = control.sample_system(_control(MASS.plant), ts, "zoh") * control.sample_system(
        _control(MASS.controller.base), ts, "tustin"
    )
    if delay:
        loop = loop * control.ss(control.tf([1.0], [1.0] + [0.0] * delay, ts))
    wn, zeta, poles = control.damp(control.feedback(loop, 1), doprint=False)
    i = int(np.argmin(np.abs(poles - st.slowest_pole)))
    assert st.natural_frequency == pytest.approx(wn[i], rel=1e-9)
    assert st.damping == pytest.approx(zeta[i], rel=1e-9, abs=1e-12)
    assert st.slowest_pole.imag >= 0
    assert abs(st.slowest_pole) == st.max_abs_pole


def test_loop_method_delegates_with_the_loops_delay() -> None:
    loop = MASS.loop(delay=2)
    st = loop.sampled_stability()
    assert isinstance(st, SampledStability)
    assert st.delay == 2
    np.testing.assert_array_equal(st.poles, sampled_stability(MASS.plant, MASS.controller, MASS.fs, 2).poles)
    assert closed_loop_matrix(MASS.plant, MASS.controller, MASS.fs, 2).shape == (8, 8)


# --- a sampled integrator under proportional control: u = -K y, P = 1/s -------------------------------------------
FS = 1e4
INTEGRATOR = rb.tf([1.0], [1.0, 0.0])


@pytest.mark.parametrize(("kt", "stable"), [(1.9, True), (2.1, False)])
def test_integrator_without_delay_is_stable_below_kt_2(kt: float, stable: bool) -> None:
    st = sampled_stability(INTEGRATOR, rb.tf([kt * FS], [1.0]), FS)
    assert st.poles == pytest.approx([1 - kt])  # z = 1 - K Ts
    assert st.stable is stable


@pytest.mark.parametrize(("kt", "stable"), [(0.9, True), (1.1, False)])
def test_integrator_with_one_sample_delay_is_stable_below_kt_1(kt: float, stable: bool) -> None:
    st = sampled_stability(INTEGRATOR, rb.tf([kt * FS], [1.0]), FS, delay=1)
    np.testing.assert_allclose(np.sort_complex(st.poles), np.sort_complex(np.roots([1.0, -1.0, kt])), atol=1e-14)
    assert st.stable is stable
    # z^2 - z + K Ts: |z| = sqrt(K Ts), angle acos(1 / (2 sqrt(K Ts))); s = fs (ln|z| + j angle)
    r, theta = math.sqrt(kt), math.acos(1 / (2 * math.sqrt(kt)))
    assert st.max_abs_pole == pytest.approx(r, rel=1e-12)
    assert st.damping == pytest.approx(-math.log(r) / math.hypot(math.log(r), theta), rel=1e-9, abs=1e-12)
    assert st.natural_frequency == pytest.approx(FS * math.hypot(math.log(r), theta), rel=1e-12)


def test_integrator_with_two_sample_delay_poles() -> None:
    st = sampled_stability(INTEGRATOR, rb.tf([0.5 * FS], [1.0]), FS, delay=2)
    np.testing.assert_allclose(np.sort_complex(st.poles), np.sort_complex(np.roots([1.0, -1.0, 0.0, 0.5])), atol=1e-14)
    assert st.stable is bool(np.max(np.abs(np.roots([1.0, -1.0, 0.0, 0.5]))) < 1)


@pytest.mark.parametrize(("kt", "diverges"), [(1.9, False), (2.1, True)])
def test_the_core_simulation_diverges_exactly_when_the_poles_say_so(kt: float, diverges: bool) -> None:
    loop = rb.Loop(INTEGRATOR, rb.tf([kt * FS], [1.0]), FS, reset=rb.NoReset())
    assert loop.sampled_stability().stable is not diverges
    if diverges:
        with pytest.raises(rb.DivergenceError):
            loop.simulate(rb.Sine(1e-3, 10.0), 0.1)
    else:
        assert loop.simulate(rb.Sine(1e-3, 10.0), 0.1).metrics["max_abs_e"] < 1e-5


def test_report_names_the_verdict_and_the_slowest_pole() -> None:
    text = str(sampled_stability(INTEGRATOR, rb.tf([2.1 * FS], [1.0]), FS))
    assert "UNSTABLE" in text
    assert "max |z| = 1.1" in text


def test_bad_arguments_name_the_parameter() -> None:
    with pytest.raises(InvalidParameterError, match="delay"):
        sampled_stability(MASS.plant, MASS.controller, MASS.fs, delay=-1)
    with pytest.raises(InvalidParameterError, match="fs"):
        sampled_stability(MASS.plant, MASS.controller, 0.0)
    with pytest.raises(InvalidParameterError, match="plant"):
        sampled_stability(rb.tf([1.0, 1.0], [1.0, 2.0]), MASS.controller, MASS.fs)
