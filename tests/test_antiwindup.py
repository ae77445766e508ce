"""Anti-windup (resetband.antiwindup): the kernel's clamp and back-calculation equal a brute-force per-sample loop
written here (plant ZOH by scipy's expm, the controller's trapezoidal rule and jump as DESIGN.md states them, the
two laws written out) to 1e-9 with the same reset instants; on a saturating voice-coil stage they reduce the
windup after a step into the force limit (overshoot and recovery time); sweeps, batches, the steppable Controller
and the exported C controller reproduce single runs bit for bit; without anti-windup nothing moves."""

from __future__ import annotations

import math
import pickle
import shutil
import subprocess

import numpy as np
import pytest
from scipy.linalg import expm

import resetband as rb
from resetband.errors import InvalidParameterError

# --- a saturating example: a voice-coil stage with a current (force) limit --------------------------------------
MASS_KG = 2.0
FORCE_LIMIT = 10.0  # N
FS = 10e3
Q = 5e-9  # a 5 nm encoder (not 10 nm: 2.5 k^2 steps at the limit would hit rounding ties)
STEP = 1e-3  # a 1 mm step: the linear controller asks for hundreds of N


PLANT = rb.tf([1.0], [MASS_KG, 0.0, 0.0])
#: A CgLp-PID (full reset, gamma = 0) crossing over at 100 Hz with 45 deg on the DF loop.
DESIGN = rb.design_cglp_pid(PLANT, omega_c=2 * math.pi * 100.0, pm=45.0, gamma=0.0)


def voice_coil(anti_windup=None, reset=None, u_limit=FORCE_LIMIT) -> rb.Loop:
    """A 2 kg mass (force in N, position in m) with the CgLp-PID at 100 Hz, 10 kHz, a 5 nm encoder and a +-10 N
    force limit."""
    # Windup is the subject: the requested u of the loop without anti-windup passes 1e3 times the limit (1.4e6 N),
    # which Loop's default divergence bound (divergence_factor = 1e3) would call divergence; it stays bounded.
    return rb.Loop(PLANT, DESIGN.controller, FS, rb.Quantizer(Q), reset=reset, u_limit=u_limit,
                   anti_windup=anti_windup, divergence_factor=1e9)  # fmt: skip


def step(duration: float = 1.0) -> np.ndarray:
    n = round(duration * FS)
    r = np.full(n, STEP)
    r[0] = 0.0
    return r


def windup_numbers(run: rb.SimulationResult) -> tuple[float, float]:
    """(overshoot in % of the step, recovery time: the last time |r - y| exceeds 2 % of the step, s)."""
    overshoot = 100 * (np.max(run.y) - STEP) / STEP
    outside = np.flatnonzero(np.abs(run.r - run.y) > 0.02 * STEP)
    return overshoot, float(run.t[outside[-1]]) if outside.size else 0.0


# --- the brute-force reference loop ---------------------------------------------------------------------------
def brute_force(loop: rb.Loop, r: np.ndarray, law: str | None, states=(), gain: float = 0.0):
    """(u, resets) of ``loop`` on the samples ``r`` by the DESIGN.md semantics, written independently of the core:
    zero-crossing law on e = r - round(y / q) q, trapezoidal flow, jump with the non-resetting states re-solved
    from the post-reset values, u_k = C x_k + D e_k, the anti-windup law, plant x+ = Ad x + Bd clip(u)."""
    p, c = loop.plant, loop.controller
    ts, h = 1 / loop.fs, 0.5 / loop.fs
    n_p, n_c = p.order, c.order
    big = expm(np.block([[p.A, p.B.reshape(-1, 1)], [np.zeros((1, n_p + 1))]]) * ts)
    ad, bd = big[:n_p, :n_p], big[:n_p, n_p]
    A, B, C, D = c.A, c.B.reshape(-1), c.C.reshape(-1), float(np.asarray(c.D).reshape(-1)[0])
    eye = np.eye(n_c)
    rst = np.flatnonzero(c.A_rho != 1)
    keep = np.flatnonzero(c.A_rho == 1)
    lo, hi = loop.u_limit
    q = loop.quantizer.q
    xp, x = np.zeros(n_p), np.zeros(n_c)
    e_prev, excess = 0.0, 0.0
    u_out, resets = np.zeros(r.size), np.zeros(r.size, bool)
    for k in range(r.size):
        y = p.C.reshape(-1) @ xp
        e = r[k] - q * np.round(y / q)
        fire = e_prev * e < 0 or e == 0
        s = e_prev + e
        x_new = np.linalg.solve(eye - h * A, (eye + h * A) @ x + h * B * s)
        if fire:
            x_new[rst] = c.A_rho[rst] * x_new[rst]
            a_nn = A[np.ix_(keep, keep)]
            rhs = (np.eye(keep.size) + h * a_nn) @ x[keep] + h * A[np.ix_(keep, rst)] @ (x[rst] + x_new[rst])
            x_new[keep] = np.linalg.solve(np.eye(keep.size) - h * a_nn, rhs + h * B[keep] * s)
        u = C @ x_new + D * e
        if law == "clamp" and (u > hi or u < lo):
            for i in states:
                du = C[i] * (x_new[i] - x[i])
                if (u > hi and du > 0) or (u < lo and du < 0):
                    x_new[i] = x[i]
            u = C @ x_new + D * e
        elif law == "back":
            for i in states:
                x_new[i] += gain * ts / C[i] * excess
            u = C @ x_new + D * e
            excess = min(max(u, lo), hi) - u
        v = min(max(u, lo), hi)
        xp = ad @ xp + bd * v
        x, e_prev = x_new, e
        u_out[k], resets[k] = u, fire
    return u_out, resets


@pytest.fixture(scope="module")
def plain() -> rb.Loop:
    return voice_coil()


def test_the_default_states_are_the_integrators_that_feed_u_and_do_not_reset(plain) -> None:
    # CgLp-PID: GFORE (resets), lead, lead, PI; only the PI's state has a zero eigenvalue.
    assert rb.integrating_states(plain.controller) == (3,)
    assert np.isclose(plain.controller.A[3, 3], 0.0)
    assert plain.controller.C.reshape(-1)[3] != 0
    # A Clegg integrator has a zero eigenvalue but resets: not an anti-windup state.
    assert rb.integrating_states(rb.clegg()) == ()
    # A PI alone.
    assert rb.integrating_states(rb.pi(K=2.0, wi=10.0)) == (0,)


@pytest.mark.parametrize("law", ["clamp", "back"])
def test_kernel_equals_a_brute_force_loop_with_the_law_written_out(plain, law) -> None:
    gain = 150.0
    aw = "clamp" if law == "clamp" else rb.BackCalculation(gain)
    loop = voice_coil(aw)
    r = step(0.15)
    run = loop.simulate(r, r.size / FS)
    u, resets = brute_force(loop, r, law, states=(3,), gain=gain)
    assert np.any(np.abs(run.u) > FORCE_LIMIT), "the step saturates the actuator"
    np.testing.assert_array_equal(run.reset, resets)
    assert run.n_resets > 0
    np.testing.assert_allclose(run.u, u, rtol=0, atol=1e-9 * np.max(np.abs(u)))
    # The law acts: the run without it is far from this one.
    assert np.max(np.abs(plain.simulate(r, r.size / FS).u - run.u)) > 1.0


def test_windup_after_a_step_into_the_force_limit_is_reduced_by_clamp_and_back_calculation() -> None:
    r = step()
    tracking = rb.BackCalculation.from_pid(1 / DESIGN.params["wi"], 1 / DESIGN.params["wd"])
    numbers = {}
    for name, aw in (("none", None), ("clamp", "clamp"), ("back_calculation", tracking)):
        run = voice_coil(aw).simulate(r, r.size / FS)
        numbers[name] = windup_numbers(run)
        assert np.mean(np.abs(run.u) > FORCE_LIMIT) > 0.05, "the step drives the actuator into its limit"
    print("\n1 mm step, 2 kg, +-10 N: (overshoot %, recovery s) =", numbers, "T_t =", 1 / tracking.gain)
    (os_none, t_none), (os_clamp, t_clamp), (os_back, t_back) = numbers.values()
    # Without anti-windup the integrator winds up into a growing oscillation: no recovery within the second.
    assert os_none > 1000
    assert t_none == pytest.approx(1.0, abs=1e-3)
    # Clamp recovers, back-calculation with Astrom and Hagglund's tracking time faster and with less overshoot.
    assert os_none > 10 * os_clamp
    assert os_clamp > os_back
    assert t_none > 1.5 * t_clamp > 1.5 * t_back


def test_anti_windup_acts_only_while_the_actuator_is_at_its_limit(plain) -> None:
    r = step(0.1)
    # A limit the run never reaches: clamp and back-calculation give the plain loop's numbers exactly.
    wide = voice_coil(u_limit=1e9).simulate(r, 0.1)
    for aw in ("clamp", rb.BackCalculation(300.0)):
        run = voice_coil(aw, u_limit=1e9).simulate(r, 0.1)
        np.testing.assert_array_equal(run.u, wide.u)
        np.testing.assert_array_equal(run.reset, wide.reset)
    np.testing.assert_array_equal(plain.with_(anti_windup=None).simulate(r, 0.1).u, plain.simulate(r, 0.1).u)
    # In a sweep over u_limit, a scenario without a limit has no anti-windup to act.
    with pytest.warns(rb.SaturationWarning, match="saturated 98 %: u_limit=10"):  # the 1 mm step at 10 N
        res = rb.sweep(voice_coil("clamp"), reference=r, duration=0.1, u_limit=[None, 10.0])
    free = voice_coil(u_limit=None).simulate(r, 0.1)
    assert res["max_abs_e"][0] == free.metrics["max_abs_e"]
    assert res["max_abs_e"][1] == voice_coil("clamp").simulate(r, 0.1).metrics["max_abs_e"]


def test_sweep_batches_and_single_runs_agree_bit_for_bit() -> None:
    r = step(0.1)
    laws = {"none": None, "clamp": "clamp", "back": rb.BackCalculation(200.0)}
    with pytest.warns(rb.SaturationWarning):  # the low limits saturate the step: the sweep says so
        res = rb.sweep(voice_coil(), reference=r, duration=0.1, anti_windup=laws, u_limit=[5.0, 10.0, 20.0, 40.0])
    assert res.dims == ("u_limit", "anti_windup")
    for i, ul in enumerate([5.0, 10.0, 20.0, 40.0]):
        for j, aw in enumerate(laws.values()):
            single = voice_coil(aw, u_limit=ul).simulate(r, 0.1)
            for key, metric in (("max_abs_e", "max_abs_e"), ("rms", "rms_e"), ("resets_total", "resets_total")):
                assert res[key][i, j] == single.metrics[metric], (ul, aw, key)
    assert len(set(res["max_abs_e"][1].tolist())) == 3, "the three laws give three runs"


def test_the_stepped_controller_reproduces_the_simulated_u_bit_for_bit() -> None:
    r = step(0.1)
    for aw in ("clamp", rb.BackCalculation(300.0)):
        loop = voice_coil(aw)
        run = loop.simulate(r, 0.1)
        ctrl = rb.Controller(loop)
        np.testing.assert_array_equal(ctrl.steps(run.r[:600], run.y_q[:600]), run.u[:600])
        # The excess of back-calculation travels with the state (pickling a controller mid-run).
        resumed = pickle.loads(pickle.dumps(ctrl))
        np.testing.assert_array_equal(resumed.steps(run.r[600:], run.y_q[600:]), run.u[600:])


@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
@pytest.mark.parametrize("aw", ["clamp", "back"])
def test_the_exported_c_controller_with_anti_windup_returns_the_simulated_u_bit_for_bit(aw, tmp_path) -> None:
    loop = voice_coil("clamp" if aw == "clamp" else rb.BackCalculation(300.0))
    r = step(0.2)
    with pytest.warns(rb.DivergenceWarning, match="saturate the actuator"):
        rb.export_c(loop, tmp_path, reference=rb.Sampled(r), duration=0.2)
    flags = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-ffp-contract=off", "-O2"]
    out = subprocess.run(["cc", *flags, "rb_controller.c", "rb_controller_test.c", "-o", "t"], cwd=tmp_path,
                         capture_output=True, text=True)  # fmt: skip
    assert out.returncode == 0, out.stderr
    out = subprocess.run(["./t", "rb_controller_vectors.csv", "u.txt", "0"], cwd=tmp_path, capture_output=True,
                         text=True)  # fmt: skip
    assert out.returncode == 0, out.stdout
    u = np.loadtxt(tmp_path / "u.txt")
    run = loop.simulate(r, 0.2)
    np.testing.assert_array_equal(u, run.u)
    assert "Anti-windup" in (tmp_path / "rb_controller.h").read_text()


def test_export_vectors_default_to_a_sine_derived_from_the_loop(tmp_path) -> None:
    mass = rb.examples.mass()
    loop = mass.loop()
    exp = rb.export_c(loop, tmp_path)
    header = (tmp_path / "rb_controller.h").read_text()
    wc = rb.crossover(loop.plant, loop.controller, method="bls")
    vectors = np.loadtxt(tmp_path / "rb_controller_vectors.csv", delimiter=",", comments=["#", "r"])
    r = vectors[:, 0]
    t = np.arange(r.size) / loop.fs
    expected = 1000 * loop.quantizer.q * np.sin(0.1 * wc * t)
    np.testing.assert_allclose(r, expected, rtol=0, atol=1e-9 * np.max(np.abs(r)))
    assert "Test vectors: Sine(" in header
    assert "1000 quantization steps" in header
    assert exp.files


def test_export_warns_when_the_vectors_saturate(tmp_path) -> None:
    loop = voice_coil()
    with pytest.warns(rb.DivergenceWarning, match="saturate the actuator"):
        rb.export_c(loop, tmp_path, reference=rb.Sine(1e-3, 50.0), duration=0.1)
    # The default vectors keep the actuator in its linear range: no warning.
    rb.export_c(loop, tmp_path / "default")


def test_export_names_the_vectors_when_their_run_diverges(tmp_path) -> None:
    c = DESIGN.controller
    positive_feedback = rb.ResetSystem(c.A, c.B, -c.C, -c.D, c.A_rho)
    loop = rb.Loop(PLANT, positive_feedback, FS, rb.Quantizer(Q))
    with pytest.raises(rb.DivergenceError, match=r"the test vectors' run \(Sine\("):
        rb.export_c(loop, tmp_path)
    assert not (tmp_path / "rb_controller.c").exists()


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"anti_windup": "clamp", "u_limit": None}, "give u_limit"),
        ({"anti_windup": "integrate less"}, "must be None, 'clamp'"),
        ({"anti_windup": rb.Clamp(states=[7])}, "below the order"),
        ({"anti_windup": rb.Clamp(states=[0])}, "resets"),
        ({"anti_windup": rb.BackCalculation(1e6)}, "at most fs"),
    ],
)
def test_bad_anti_windup_is_refused_by_name(kwargs, match) -> None:
    with pytest.raises(InvalidParameterError, match=match):
        voice_coil(**kwargs)


def test_bad_law_arguments_are_refused() -> None:
    with pytest.raises(InvalidParameterError, match="gain"):
        rb.BackCalculation(-1.0)
    with pytest.raises(InvalidParameterError, match="states"):
        rb.Clamp(states=[1, 1])
    assert rb.BackCalculation.from_pid(0.04, 0.01).gain == pytest.approx(1 / math.sqrt(0.04 * 0.01))


def test_toml_actuator_anti_windup() -> None:
    import tomllib

    from resetband.config import parse_config

    base = """
[plant]
num = [1.0]
den = [2.0, 0.0, 0.0]
[controller]
design = {omega_c_hz = 100, pm = 45}
[sampling]
fs = 10e3
[encoder]
resolution = 10e-9
[reference]
amplitude = 1e-4
frequency_hz = 10
[actuator]
u_limit = 10.0
"""
    def parse(extra: str):
        return parse_config(tomllib.loads(base + extra))

    clamp = parse('anti_windup = "clamp"\n')
    assert isinstance(clamp.loop.anti_windup, rb.Clamp)
    back = parse("anti_windup = {back_calculation = {gain = 50.0, states = [3]}}\n")
    assert back.loop.anti_windup == rb.BackCalculation(50.0, (3,))
    for bad in ('anti_windup = "brake"\n', "anti_windup = {back_calculation = {states = [3]}}\n"):
        with pytest.raises(rb.ResetbandError, match="anti_windup"):
            parse(bad)
