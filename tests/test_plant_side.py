"""Computation delay and actuator saturation: the delayed linear loop against python-control's sampled loop,
saturation and delay against the brute-force per-sample reference, sweep axes, validation."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from dt_reference import simulate_dt

import resetband as rb
from resetband.errors import InvalidParameterError

MASS = rb.examples.mass()


def _sampled_linear_error(delay: int, omega: float, amp: float, n: int) -> np.ndarray:
    """e = r - y of the sampled BLS loop built with python-control: ZOH plant, Tustin controller, z^-delay."""
    ts = 1 / MASS.fs
    p = control.ss(MASS.plant.A, MASS.plant.B[:, None], MASS.plant.C[None, :], [[0.0]])
    c = MASS.controller.base
    cd = control.sample_system(control.ss(c.A, c.B[:, None], c.C[None, :], [[c.D]]), ts, "tustin")
    pd = control.sample_system(p, ts, "zoh")
    z = control.tf([1, 0], [1], ts)
    lag = control.tf([1], [1], ts) if delay == 0 else 1 / z**delay
    sens = control.feedback(control.tf([1], [1], ts), pd * cd * lag)
    t = np.arange(n) * ts
    return control.forced_response(sens, t, amp * np.sin(omega * t)).outputs


@pytest.mark.parametrize("delay", [0, 1, 2])
def test_delayed_linear_loop_equals_python_control_sampled_loop(delay: int) -> None:
    omega, amp = 1000.0, 5e-3
    loop = MASS.loop(quantized=False, reset=rb.NoReset(), delay=delay)
    got = loop.s_sigma([omega], amp).s[0]
    start, end = rb.loop.steady_state_window(omega)
    e = _sampled_linear_error(delay, omega, amp, math.ceil(end * MASS.fs - 1e-9))
    want = np.max(np.abs(e[math.ceil(start * MASS.fs - 1e-9) :])) / amp
    assert got == pytest.approx(want, rel=1e-9)


def test_delay_lowers_the_phase_margin_so_s_sigma_grows_near_crossover() -> None:
    values = [MASS.loop(quantized=False, reset=rb.NoReset(), delay=d).s_sigma([1000.0], 5e-3).s[0] for d in (0, 1, 2)]
    assert values[0] < values[1] < values[2]


@pytest.mark.parametrize(("delay", "u_limit", "law", "q"), [
    (0, (-400.0, 400.0), "zero_crossing", 9.765625e-6),
    (2, (-300.0, 500.0), "band", 9.765625e-6),
    (1, None, "zero_crossing", None),
    (3, (-800.0, 800.0), "zero_crossing", None),
])
def test_delay_and_saturation_equal_the_brute_force_reference(delay, u_limit, law, q) -> None:
    fs, n, delta = MASS.fs, 3000, 20e-6
    r = 5e-3 * np.sin(50.0 * np.arange(n) / fs)
    reset = rb.ResetBand(delta) if law == "band" else rb.ZeroCrossing()
    quant = None if q is None else rb.Quantizer(q)
    loop = rb.Loop(MASS.plant, MASS.controller, fs, quantizer=quant, reset=reset, delay=delay, u_limit=u_limit)
    got = loop.simulate(r, n / fs)
    ref = simulate_dt(MASS.plant, MASS.controller, fs, r, law=law, delta=delta, q=q, delay=delay, u_limit=u_limit)
    np.testing.assert_array_equal(got.reset, ref["reset"])
    np.testing.assert_allclose(got.u, ref["u"], rtol=1e-9, atol=1e-9 * np.max(np.abs(ref["u"])))
    if u_limit is not None:
        assert np.max(got.u) > u_limit[1]  # the limit is active: the controller's u exceeds what is applied


def test_a_limit_above_the_peak_input_changes_nothing() -> None:
    loop = MASS.loop(reset=rb.ResetBand(20e-6))
    free = loop.simulate(rb.Sine(5e-3, 50.0), 0.5)
    limited = loop.with_(u_limit=2 * np.max(np.abs(free.u))).simulate(rb.Sine(5e-3, 50.0), 0.5)
    np.testing.assert_array_equal(free.u, limited.u)
    np.testing.assert_array_equal(free.reset, limited.reset)


def test_sweep_axes_equal_single_runs() -> None:
    loop = MASS.loop(reset=rb.ResetBand(20e-6))
    res = rb.sweep(loop, omega=50.0, amplitude=5e-3, delay=[0, 1, 2], u_limit=[None, 300.0, (-200.0, 400.0)],
                   progress=False)
    assert res.dims == ("delay", "u_limit")
    for i, d in enumerate([0, 1, 2]):
        for j, ul in enumerate([None, 300.0, (-200.0, 400.0)]):
            single = loop.with_(delay=d, u_limit=ul).s_sigma([50.0], 5e-3)
            assert res["s"][i, j] == single.s[0]
            assert res["resets_per_period"][i, j] == single.resets_per_period[0]


def test_sweep_scenarios_take_delay_and_u_limit() -> None:
    loop = MASS.loop()
    res = rb.sweep_scenarios(loop, [{"omega": 50.0, "amplitude": 5e-3, "delay": 1, "u_limit": 300.0}], progress=False)
    single = loop.with_(delay=1, u_limit=300.0).s_sigma([50.0], 5e-3)
    assert res["s"][0] == single.s[0]


@pytest.mark.parametrize(("kwargs", "name"), [
    ({"delay": -1}, "delay"),
    ({"delay": 1.5}, "delay"),
    ({"delay": 65}, "delay"),
    ({"u_limit": 0.0}, "u_limit"),
    ({"u_limit": (1.0, -1.0)}, "u_limit"),
    ({"u_limit": (0.0, math.inf)}, "u_limit"),
    ({"u_limit": (1.0, 2.0, 3.0)}, "u_limit"),
])
def test_bad_delay_or_limit_is_refused_naming_it(kwargs, name) -> None:
    with pytest.raises(InvalidParameterError, match=name):
        MASS.loop(**kwargs)


def test_toml_reads_delay_and_actuator_limit(tmp_path) -> None:
    from test_config import load_text, toml

    cfg = load_text(tmp_path, toml(sampling="fs = 10e3\ndelay = 2", actuator="u_limit = [-200.0, 400.0]"), "ok.toml")
    assert cfg.loop.delay == 2
    assert cfg.loop.u_limit == (-200.0, 400.0)
    cfg = load_text(tmp_path, toml(actuator="u_limit = 300"), "ok.toml")
    assert cfg.loop.u_limit == (-300.0, 300.0)
    assert load_text(tmp_path, toml(), "ok.toml").loop.delay == 0


@pytest.mark.parametrize(("section", "body", "key"), [
    ("sampling", "fs = 10e3\ndelay = -1", "delay"),
    ("sampling", "fs = 10e3\ndelay = 1.5", "delay"),
    ("actuator", "u_limit = [3.0, 1.0]", "u_limit"),
    ("actuator", "u_limit = -3.0", "u_limit"),
    ("actuator", "limit = 3.0", "unknown key .limit"),
])
def test_toml_bad_delay_or_limit_names_the_key(tmp_path, section, body, key) -> None:
    from test_config import load_text, toml

    from resetband.config import ConfigError

    with pytest.raises(ConfigError, match=rf"\[{section}\] {key}"):
        load_text(tmp_path, toml(**{section: body}))
