"""The ``resetband tune`` config file: the shipped TOML set-ups equal ``examples.mass()`` / ``examples.stage()``,
every controller type equals its constructor, multi-sine and CSV references load and round-trip, the closed-form
band equals the tuning functions called by hand (and python-control's sensitivity), and each bad config gives one
ConfigError naming the file, the section and the key."""

from __future__ import annotations

import json
import math
from pathlib import Path

import control
import numpy as np
import pytest

import resetband as rb
from resetband import bands, elements, search
from resetband.config import BLOCK_TYPES, CONTROLLER_TYPES, ConfigError, TuneConfig, load_config, parse_config
from resetband.loop import TustinWarpingWarning

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
OMEGA = np.logspace(-1, 5, 61)
MASS_CONTROLLER = """type = "cglp_pid"
K = 6.0954e5
wi = 94.0
wd = 530.0
wt = 1680.0
wra = 160.0
wr = 172.0
wf = 9420.0
gamma = 0.5"""
BASE = {
    "plant": "num = [1.0]\nden = [1.0, 0.0, 0.0]",
    "controller": MASS_CONTROLLER,
    "sampling": "fs = 10e3",
    "encoder": "range = 5e-3\nbits = 9",
    "reference": "amplitude = 5e-3\nfrequency_hz = 6.4",
}


def toml(top: str = "", **sections: str | None) -> str:
    """The mass config with some sections replaced (None: removed); ``top`` goes before the first table."""
    body = {**BASE, **sections}
    return top + "\n" + "".join(f"\n[{name}]\n{text}\n" for name, text in body.items() if text is not None)


def load_text(tmp_path: Path, text: str, name: str = "bad.toml") -> TuneConfig:
    path = tmp_path / name
    path.write_text(text)
    return load_config(path)


def assert_same_system(a: rb.StateSpace, b: rb.StateSpace) -> None:
    """Equal frequency responses to 1e-12 (relative) and, for reset systems, the same A_rho."""
    np.testing.assert_allclose(a.frequency_response(OMEGA), b.frequency_response(OMEGA), rtol=1e-12, atol=0)
    if isinstance(a, rb.ResetSystem) or isinstance(b, rb.ResetSystem):
        np.testing.assert_array_equal(a.A_rho, b.A_rho)  # type: ignore[union-attr]


def assert_same_matrices(a: rb.ResetSystem, b: rb.ResetSystem) -> None:
    for name in ("A", "B", "C", "D", "A_rho"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


# --- the shipped set-ups ------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("file", "example", "frequency_hz"),
    [("mass.toml", rb.examples.mass(), 6.4), ("stage.toml", rb.examples.stage(), 7.9)],
)
def test_shipped_toml_reproduces_the_examples_module(file: str, example: rb.examples.Example, frequency_hz) -> None:
    cfg = load_config(EXAMPLES / file)
    assert_same_system(cfg.loop.plant, example.plant)
    assert_same_system(cfg.loop.controller, example.controller)
    assert cfg.fs == example.fs
    assert cfg.q == pytest.approx(example.quantizer.q, rel=1e-12)
    assert cfg.loop.quantizer == example.quantizer
    assert cfg.amplitude == example.amplitude
    assert cfg.reference == rb.Sine(example.amplitude, 2 * math.pi * frequency_hz)
    assert cfg.name == example.name


def test_mass_toml_simulates_exactly_as_examples_mass() -> None:
    loop = load_config(EXAMPLES / "mass.toml").loop
    ref = rb.Sine(5e-3, 2 * math.pi * 6.4)
    a = loop.simulate(ref, 0.3)
    b = rb.examples.mass().loop().simulate(ref, 0.3)
    np.testing.assert_array_equal(a.y, b.y)
    np.testing.assert_array_equal(a.reset, b.reset)


def test_mass_encoder_is_5_mm_over_2_to_the_9() -> None:
    assert load_config(EXAMPLES / "mass.toml").q == 5e-3 / 512


# --- controllers ----------------------------------------------------------------------------------------------------
ELEMENT_CASES = {
    "clegg": {"gamma": 0.2},
    "fore": {"wr": 160.0, "gamma": 0.5},
    "sore": {"wr": 300.0, "beta": 0.7, "gamma": -0.2},
    "cglp": {"wra": 160.0, "wr": 172.0, "wf": 9420.0, "gamma": 0.5},
    "cglp2": {"wra": 160.0, "beta": 0.8, "wr": 172.0, "wf": 9420.0, "gamma": 0.5, "beta_r": 0.6},
    "cglp_pid": {
        "K": 16.41,
        "wi": 94.25,
        "wd": 529.2,
        "wt": 1679.0,
        "wra": 697.6,
        "wr": 812.1,
        "wf": 9420.0,
        "gamma": 0,
    },
    "lead": {"wd": 530.0, "wt": 1680.0},
    "lead2": {"wr": 300.0, "wf": 3000.0, "beta": 0.5},
    "pi": {"K": 2.0, "wi": 30.0},
    "pi_ci": {"K": 2.0, "wi": 30.0, "p_reset": 0.4},
}


def inline(params: dict[str, float | str]) -> str:
    return ", ".join(f"{k} = {json.dumps(v)}" for k, v in params.items())


def test_every_element_constructor_is_a_controller_and_block_type() -> None:
    assert set(ELEMENT_CASES) == set(elements.__all__)
    assert set(elements.__all__) <= set(BLOCK_TYPES) <= set(CONTROLLER_TYPES)


@pytest.mark.parametrize("kind", sorted(ELEMENT_CASES))
def test_element_controller_equals_its_constructor(tmp_path: Path, kind: str) -> None:
    params = ELEMENT_CASES[kind]
    body = f'type = "{kind}"\n' + "\n".join(f"{k} = {v!r}" for k, v in params.items())
    cfg = load_text(tmp_path, toml(controller=body, sampling="fs = 1e5"), "ok.toml")
    assert_same_matrices(cfg.loop.controller, getattr(rb, kind)(**params))


def test_element_defaults_apply_when_optional_parameters_are_left_out(tmp_path: Path) -> None:
    cfg = load_text(tmp_path, toml(controller='type = "fore"\nwr = 160.0'), "ok.toml")
    assert_same_matrices(cfg.loop.controller, rb.fore(160.0))


def test_chain_of_blocks_equals_cglp_pid(tmp_path: Path) -> None:
    chain = """type = "chain"
blocks = [
    {type = "fore", wr = 160.0, gamma = 0.5},
    {type = "lead", wd = 172.0, wt = 9420.0},
    {type = "lead", wd = 530.0, wt = 1680.0},
    {type = "pi", K = 6.0954e5, wi = 94.0},
]"""
    cfg = load_text(tmp_path, toml(controller=chain), "ok.toml")
    assert_same_matrices(cfg.loop.controller, rb.examples.mass().controller)


def test_chain_as_array_of_tables_with_tf_and_ss_blocks(tmp_path: Path) -> None:
    text = toml(controller=None) + (
        '\n[controller]\ntype = "chain"\n'
        '[[controller.blocks]]\ntype = "clegg"\ngamma = 0.3\n'
        '[[controller.blocks]]\ntype = "tf"\nnum = [1.0, 10.0]\nden = [1.0, 100.0]\n'
        '[[controller.blocks]]\ntype = "ss"\nA = [[-5.0]]\nB = [5.0]\nC = [2.0]\nA_rho = [0.5]\n'
    )
    cfg = load_text(tmp_path, text, "ok.toml")
    expected = rb.series(
        rb.clegg(0.3), rb.tf([1.0, 10.0], [1.0, 100.0]), rb.ResetSystem([[-5.0]], [5.0], [2.0], 0.0, [0.5])
    )
    assert_same_matrices(cfg.loop.controller, expected)


def test_hz_keys_are_2_pi_times_the_rad_per_s_keys(tmp_path: Path) -> None:
    body = 'type = "cglp"\nwra_hz = 25.0\nwr_hz = 30.0\nwf_hz = 1500.0\ngamma = 0.5'
    cfg = load_text(tmp_path, toml(controller=body), "ok.toml")
    two_pi = 2 * math.pi
    assert_same_matrices(cfg.loop.controller, rb.cglp(two_pi * 25.0, two_pi * 30.0, two_pi * 1500.0, 0.5))
    assert cfg.to_dict()["controller"]["wf"] == two_pi * 1500.0


# --- plant, encoder, noise, disturbance ----------------------------------------------------------------------------
def test_state_space_plant_equals_the_transfer_function(tmp_path: Path) -> None:
    plant = "A = [[0.0, 1.0], [-243.3, -0.7413]]\nB = [[0.0], [1.0]]\nC = [[3.038e4, 0.0]]\nD = 0.0"
    cfg = load_text(tmp_path, toml(plant=plant), "ok.toml")
    assert_same_system(cfg.loop.plant, rb.tf([3.038e4], [1.0, 0.7413, 243.3]))


@pytest.mark.parametrize(
    ("encoder", "expected"),
    [
        ('resolution = 10e-9\nmode = "rounding"', rb.Quantizer(10e-9, "round")),
        ('resolution = 10e-9\nmode = "truncation"', rb.Quantizer(10e-9, "floor")),
        ('range = 5e-3\nbits = 9\nmode = "ceil"', rb.Quantizer.from_range(5e-3, 9, "ceil")),
        ('resolution = 1e-6\nmode = "trunc"\nsaturation = [-0.01, 0.01]', rb.Quantizer(1e-6, "trunc", (-0.01, 0.01))),
    ],
)
def test_encoder_modes_aliases_and_saturation(tmp_path: Path, encoder: str, expected: rb.Quantizer) -> None:
    assert load_text(tmp_path, toml(encoder=encoder), "ok.toml").loop.quantizer == expected


def test_noise_and_seed_reach_the_loop(tmp_path: Path) -> None:
    cfg = load_text(tmp_path, toml(noise="std = 2e-7\nmax = 1e-6\nseed = 7"), "ok.toml")
    assert (cfg.loop.noise_std, cfg.loop.seed, cfg.noise_max) == (2e-7, 7, 1e-6)


# --- references: sine, multi-sine, CSV ---------------------------------------------------------------------------
def test_multisine_reference_loads_and_round_trips(tmp_path: Path) -> None:
    ref = "components = [{amplitude = 5e-3, frequency_hz = 5.0}, {amplitude = 1.6e-3, omega = 157.0, phase = 0.3}]"
    cfg = load_text(tmp_path, toml(reference=ref), "ok.toml")
    assert cfg.reference == rb.MultiSine([rb.Sine(5e-3, 2 * math.pi * 5.0), rb.Sine(1.6e-3, 157.0, 0.3)])
    assert cfg.omega_s is None
    again = parse_config(json.loads(json.dumps(cfg.to_dict())), tmp_path)
    assert again.reference == cfg.reference
    assert_same_matrices(again.loop.controller, cfg.loop.controller)
    assert again.lemma2().delta == cfg.lemma2().delta


def write_csv(path: Path, columns: list[np.ndarray], header: str | None = None) -> None:
    lines = [header] if header else []
    lines += [",".join(repr(float(v)) for v in row) for row in zip(*columns, strict=True)]
    path.write_text("\n".join(lines) + "\n")


FS = 10e3
#: one period of a 5 Hz sine at 10 kHz: 2000 samples
SINE_5HZ = 5e-3 * np.sin(2 * np.pi * 5.0 * np.arange(2000) / FS)


def test_one_column_csv_reference_round_trips_exactly(tmp_path: Path) -> None:
    write_csv(tmp_path / "ref.csv", [SINE_5HZ])
    cfg = load_text(tmp_path, toml(reference='csv = "ref.csv"'), "ok.toml")
    assert isinstance(cfg.reference, rb.Sampled)
    np.testing.assert_array_equal(cfg.reference.values, SINE_5HZ)
    assert cfg.period == 2000 / FS
    again = parse_config(cfg.to_dict(), "/")
    np.testing.assert_array_equal(again.reference.values, SINE_5HZ)  # type: ignore[union-attr]


def test_two_column_csv_with_header_gives_the_same_samples(tmp_path: Path) -> None:
    t = 0.5 + np.arange(2000) / FS
    write_csv(tmp_path / "ref.csv", [t, SINE_5HZ], header="t,r")
    cfg = load_text(tmp_path, toml(reference='csv = "ref.csv"'), "ok.toml")
    np.testing.assert_array_equal(cfg.reference.values, SINE_5HZ)  # type: ignore[union-attr]


def test_two_column_csv_on_a_coarser_grid_is_resampled_linearly(tmp_path: Path) -> None:
    t = np.arange(11) * 4 / FS
    r = t**2
    write_csv(tmp_path / "ref.csv", [t, r])
    cfg = load_text(tmp_path, toml(reference='csv = "ref.csv"\nresample = true'), "ok.toml")
    grid = np.arange(41) / FS
    np.testing.assert_allclose(cfg.reference.values, np.interp(grid, t, r), rtol=1e-15)  # type: ignore[union-attr]


def test_inline_samples_with_a_period_repeat_that_period(tmp_path: Path) -> None:
    samples = [0.0, 1e-3, 2e-3, 1e-3, 0.0, -1e-3]
    cfg = load_text(tmp_path, toml(reference=f"samples = {samples}\nperiod = 4e-4"), "ok.toml")
    assert cfg.period == 4e-4
    tiled = cfg.simulation_reference(20 / FS)
    expected = np.concatenate([samples, np.tile(samples[2:], 5)])[:21]
    np.testing.assert_array_equal(tiled.values, expected)  # type: ignore[union-attr]


# --- closed-form band -------------------------------------------------------------------------------------------------
def test_lemma2_equals_delta_lemma2_called_by_hand() -> None:
    cfg = load_config(EXAMPLES / "mass.toml")
    mass = rb.examples.mass()
    q = 5e-3 / 2**9
    by_hand = bands.delta_lemma2(mass.plant, mass.controller, 5e-3, 2 * math.pi * 6.4, q)
    assert cfg.lemma2().delta == pytest.approx(by_hand.delta, rel=1e-12)
    # independently: python-control's |S_BLS| of eq. (CgLp-PID) written out, times |r|, plus q/2 (Lemma 1)
    s = control.tf("s")
    c = 6.0954e5 * (1 + 94 / s) * (s / 530 + 1) / (s / 1680 + 1) / (s / 160 + 1) * (s / 172 + 1) / (s / 9420 + 1)
    sens = abs(1 / (1 + c(2j * math.pi * 6.4) / (2j * math.pi * 6.4) ** 2))
    assert cfg.lemma2().delta == pytest.approx(sens * 5e-3 + q / 2, rel=1e-9)


def test_lemma2_with_omega_s_safety_factor_noise_and_disturbance(tmp_path: Path) -> None:
    text = toml(
        noise="std = 1e-7\nmax = 5e-7",
        disturbance="amplitude = 0.5\nfrequency_hz = 50.0",
        tuning="safety_factor = 1.5\nomega_s = 60.0",
    )
    cfg = load_text(tmp_path, text, "ok.toml")
    mass = rb.examples.mass()
    by_hand = bands.delta_lemma2(
        mass.plant,
        mass.controller,
        5e-3,
        60.0,
        5e-3 / 2**9,
        1.5,
        noise_peak=5e-7,
        disturbance=rb.Sine(0.5, 2 * math.pi * 50.0),
    )
    assert cfg.lemma2().delta == pytest.approx(by_hand.delta, rel=1e-12)
    assert cfg.loop.disturbance == rb.Sine(0.5, 2 * math.pi * 50.0)


def test_lemma2_counts_three_sigma_of_the_noise_std_without_a_max(tmp_path: Path) -> None:
    cfg = load_text(tmp_path, toml(noise="std = 1e-7"), "ok.toml")
    assert cfg.lemma2().noise == pytest.approx(3e-7, rel=1e-12)


def test_lemma2_of_a_csv_sine_equals_lemma2_of_the_sine(tmp_path: Path) -> None:
    write_csv(tmp_path / "ref.csv", [SINE_5HZ])
    cfg = load_text(tmp_path, toml(reference='csv = "ref.csv"'), "ok.toml")
    mass = rb.examples.mass()
    by_hand = bands.delta_multisine(mass.plant, mass.controller, SINE_5HZ, 5e-3 / 2**9, fs=FS, period=0.2)
    assert cfg.lemma2().delta == pytest.approx(by_hand.delta, rel=1e-12)
    sine = bands.delta_lemma2(mass.plant, mass.controller, 5e-3, 2 * math.pi * 5.0, 5e-3 / 2**9)
    assert cfg.lemma2().delta == pytest.approx(sine.delta, rel=1e-9)


def test_tune_of_a_csv_reference_equals_tune_delta_on_the_repeated_samples(tmp_path: Path) -> None:
    write_csv(tmp_path / "ref.csv", [SINE_5HZ])
    cfg = load_text(tmp_path, toml(reference='csv = "ref.csv"'), "ok.toml")
    kwargs = {"periods": 5, "starts": ("cold",)}
    n = math.ceil(cfg.tune_duration(**kwargs) * FS) + 1
    by_hand = search.tune_delta(cfg.loop, np.tile(SINE_5HZ, n // 2000 + 1)[:n], period=0.2, **kwargs)
    assert cfg.tune(**kwargs).delta == by_hand.delta
    assert math.isfinite(by_hand.delta)


# --- errors -----------------------------------------------------------------------------------------------------------
CHAIN_BAD_BLOCK = 'type = "chain"\nblocks = [{type = "fore", wr = 160.0}, {type = "notch", w = 1.0}]'
ERROR_CASES = [
    pytest.param(
        toml(encoder="range = 5e-3\nbits = -3"),
        "[encoder] bits = -3: must be an integer in [0, 62]",
        id="bits negative",
    ),
    pytest.param(
        toml(encoder="range = 5e-3\nbits = 9.0"), "[encoder] bits = 9.0: must be an integer in [0, 62]", id="bits float"
    ),
    pytest.param(
        toml(controller=MASS_CONTROLLER + "\nwx = 3.0"),
        "[controller] unknown key 'wx' (allowed: type, K, wi, wd, wt, wra, wr, wf, gamma",
        id="unknown controller key",
    ),
    pytest.param(
        toml(reference=""),
        "[reference] needs amplitude and frequency_hz (or omega), components, or csv",
        id="empty reference",
    ),
    pytest.param(
        toml(reference="amplitude = 5e-3"),
        "[reference] missing key 'frequency_hz' (or omega in rad/s",
        id="amplitude only",
    ),
    pytest.param(toml(reference="frequency_hz = 5.0"), "[reference] missing key 'amplitude'", id="frequency only"),
    pytest.param(
        toml(reference='amplitude = 1.0\nomega = 3.0\ncsv = "r.csv"'),
        "[reference] give one of",
        id="two reference forms",
    ),
    pytest.param(toml(plant=None), "bad.toml: missing section [plant]", id="missing plant"),
    pytest.param(
        toml(encoder=None), "missing section [encoder] (resolution (m), or range (m) and bits)", id="missing encoder"
    ),
    pytest.param(
        toml(controller=MASS_CONTROLLER.replace("wr = 172.0", 'wr = "172"')),
        '[controller] wr = "172": must be a number (rad/s), got a string',
        id="string for number",
    ),
    pytest.param(
        toml(sampling="fs = true"),
        "[sampling] fs = true: must be a number (Hz), got a boolean",
        id="boolean for number",
    ),
    pytest.param(toml(sampling="fs = inf"), "[sampling] fs = inf: must be a finite number (Hz)", id="infinite fs"),
    pytest.param(toml(sampling="fs = -1"), "[sampling] fs = -1: must be a number > 0 (Hz)", id="negative fs"),
    pytest.param(toml(sampling=""), "[sampling] missing key 'fs' (the sampling rate in Hz)", id="missing fs"),
    pytest.param(
        toml(controller='type = "pidd"'),
        '[controller] type = "pidd": unknown controller type '
        "(allowed: cglp, cglp2, cglp_pid, clegg, fore, lead, lead2, pi, pi_ci, sore, tf, ss, chain)",
        id="unknown controller type",
    ),
    pytest.param(
        toml(controller="K = 1.0"), "[controller] missing key 'type' (one of cglp", id="missing controller type"
    ),
    pytest.param(
        toml(controller=CHAIN_BAD_BLOCK),
        '[controller.blocks[1]] type = "notch": unknown block type (allowed: cglp',
        id="unknown block type",
    ),
    pytest.param(
        toml(controller='type = "cglp_pid"\nK = 1.0\nwi = 2.0\nwd = 3.0'),
        "[controller] missing keys 'wt', 'wra', 'wr', 'wf', 'gamma'",
        id="missing parameters",
    ),
    pytest.param(
        toml(controller='type = "pi"\nK = 1.0\nwi = 2.0\nwi_hz = 0.3'),
        "[controller] give wi or wi_hz, not wi and wi_hz",
        id="rad/s and hz",
    ),
    pytest.param(
        toml(controller='type = "pi"\nK = 1.0\nwi_hz = -1'),
        "[controller] wi_hz = -1: must be a number > 0 (Hz)",
        id="negative hz",
    ),
    pytest.param(
        toml(controller=MASS_CONTROLLER.replace("gamma = 0.5", "gamma = 1.5")),
        "[controller] gamma = 1.5: must be in [-1, 1]",
        id="gamma out of range",
    ),
    pytest.param(
        toml(controller='type = "pi"\nK = 0\nwi = 2.0'), "[controller] K = 0: the gain must be non-zero", id="zero gain"
    ),
    pytest.param(
        toml() + "\n[simulation]\nduration = 3.0\n",
        "bad.toml: unknown section [simulation] (allowed: sections [plant], [controller]",
        id="unknown section",
    ),
    pytest.param(toml(top='title = "x"'), "unknown top-level key 'title'", id="unknown top-level key"),
    pytest.param(toml(top="name = 3"), "name = 3: must be a string", id="name not a string"),
    pytest.param(
        toml(top="plant = 3", plant=None), "[plant] must be a table, got a number 3", id="section not a table"
    ),
    pytest.param(toml(sampling="fs = [1.0,"), "bad.toml: TOML syntax error: ", id="syntax error"),
    pytest.param(
        toml(reference='csv = "missing.csv"'), '[reference] csv = "missing.csv": file not found', id="missing csv"
    ),
    pytest.param(
        toml(plant="num = [1, 0, 0]\nden = [1, 0, 0]"),
        "[plant] num = [1, 0, 0]: the plant must be strictly proper for the loop: deg num = 2 must be < deg den = 2",
        id="not strictly proper",
    ),
    pytest.param(
        toml(plant="num = [1, 0, 0, 0]\nden = [1, 0, 0]"),
        "[plant] num = [1, 0, 0, 0]: the plant must be strictly proper",
        id="improper",
    ),
    pytest.param(
        toml(plant="A = [[-1.0]]\nB = [1.0]\nC = [1.0]\nD = 1"),
        "[plant] D = 1: the plant must be strictly proper for the loop (D = 0)",
        id="state space with D",
    ),
    pytest.param(
        toml(plant="num = [1.0]\nden = [1.0, 0.0]\nA = [[0.0]]"),
        "[plant] give a transfer function (num, den) or a state space (A, B, C, D), not num and A",
        id="tf and ss mixed",
    ),
    pytest.param(
        toml(plant="A = [[0.0, 1.0], [0.0]]\nB = [0.0, 1.0]\nC = [1.0, 0.0]"),
        "[plant] A = [[0.0, 1.0], [0.0]]: must be a rectangular array",
        id="ragged matrix",
    ),
    pytest.param(
        toml(tuning="safety_factor = 0.5"),
        "[tuning] safety_factor = 0.5: must be a number >= 1",
        id="safety factor below 1",
    ),
    pytest.param(
        toml(tuning="resets_per_period = -1"),
        "[tuning] resets_per_period = -1: must be a number >= 0",
        id="negative budget",
    ),
    pytest.param(
        toml(reference="components = [{amplitude = 1e-3, omega = 30.0}]", tuning="omega_s = 10.0"),
        "[tuning] omega_s = 10.0: applies to a sine reference",
        id="omega_s of a multi-sine",
    ),
    pytest.param(
        toml(encoder='resolution = 1e-6\nmode = "nearest"'),
        '[encoder] mode = "nearest": unknown encoder mode (allowed: round, floor, ceil, trunc, rounding, truncation)',
        id="unknown mode",
    ),
    pytest.param(
        toml(encoder="resolution = 1e-6\nrange = 5e-3\nbits = 9"),
        "[encoder] give resolution (m), or range (m) and bits, not both",
        id="resolution and range",
    ),
    pytest.param(
        toml(encoder="range = 5e-3"), "[encoder] missing key 'bits' (q = range / 2**bits)", id="range without bits"
    ),
    pytest.param(
        toml(encoder="resolution = 1e-6\nsaturation = [1.0, -1.0]"),
        "[encoder] saturation = [1.0, -1.0]: must be [lo, hi] with finite lo < hi",
        id="bad saturation",
    ),
    pytest.param(
        toml(noise="seed = -1"), "[noise] seed = -1: must be an integer in [0, 9223372036854775807]", id="negative seed"
    ),
    pytest.param(toml(noise="std = -1e-9"), "[noise] std = -1e-09: must be a number >= 0 (m)", id="negative noise"),
    pytest.param(
        toml(disturbance='csv = "d.csv"'),
        "[disturbance] unknown key 'csv' (allowed: amplitude, frequency_hz, omega, phase, components)",
        id="csv for disturbance",
    ),
    pytest.param(
        toml(reference="components = [1.0, 2.0]"),
        "[reference] components[0] = 1.0: must be a table",
        id="components not tables",
    ),
    pytest.param(
        toml(reference="components = [{amplitude = 1e-3, omega = 30.0}, {amplitude = -1.0, omega = 3.0}]"),
        "[reference.components[1]] amplitude = -1.0: must be a number > 0 (m)",
        id="bad component",
    ),
    pytest.param(
        toml(reference="amplitude = 1e-3\nomega = 30.0\nperiod = 2.0"),
        "[reference] period = 2.0: applies to a csv or samples reference only",
        id="period of a sine",
    ),
    pytest.param(
        toml(reference="samples = [0.0, 1.0, 0.0]\nperiod = 1.5e-4"),
        "[reference] period = 0.00015: must be a whole number of samples 1/fs",
        id="period not whole samples",
    ),
]


@pytest.mark.parametrize(("text", "expected"), ERROR_CASES)
def test_bad_config_gives_one_config_error_naming_the_key(tmp_path: Path, text: str, expected: str) -> None:
    with pytest.raises(ConfigError) as info:
        load_text(tmp_path, text)
    message = str(info.value)
    assert message.startswith(str(tmp_path / "bad.toml") + ": ")
    assert expected in message
    assert isinstance(info.value, rb.InvalidParameterError)
    assert isinstance(info.value, ValueError)


def test_syntax_error_gives_the_line_and_column(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"TOML syntax error: .*\(at line \d+, column \d+\)"):
        load_text(tmp_path, toml(sampling="fs = [1.0,"))


def test_error_records_section_and_key(tmp_path: Path) -> None:
    with pytest.raises(ConfigError) as info:
        load_text(tmp_path, toml(encoder="range = 5e-3\nbits = -3"))
    assert (info.value.section, info.value.key) == ("encoder", "bits")


def test_unknown_key_suggests_the_closest_allowed_key(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="did you mean 'frequency_hz'"):
        load_text(tmp_path, toml(reference="amplitude = 1e-3\nfrequncy_hz = 5.0"))


@pytest.mark.parametrize(
    ("rows", "expected"),
    [
        (["0.0,1.0", "1e-4,abc"], "line 2 of ref.csv is not a row of numbers"),
        (["0.0,1.0", "1e-3,2.0", "2e-3,3.0"], "are not spaced by 1/fs = 0.0001 s ([sampling] fs = 10000 Hz)"),
        (["0.0,1.0", "0.0,2.0"], "the times (first column) must increase strictly: line 2"),
        (["1.0,2.0,3.0"], "must have one column (samples at fs) or two (t, r), found 3"),
        (["1.0", "2.0,3.0"], "line 2 of ref.csv has 2 columns, the first data row 1"),
        (["t,r"], "ref.csv has no rows of numbers"),
    ],
)
def test_bad_csv_names_the_line_and_the_problem(tmp_path: Path, rows: list[str], expected: str) -> None:
    (tmp_path / "ref.csv").write_text("\n".join(rows) + "\n")
    with pytest.raises(ConfigError, match=r"\[reference\] csv = \"ref.csv\": ") as info:
        load_text(tmp_path, toml(reference='csv = "ref.csv"'))
    assert expected in str(info.value)


def test_missing_config_file_is_a_config_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="no such config file"):
        load_config(tmp_path / "nothing.toml")


def test_parse_config_without_a_source_has_no_file_prefix() -> None:
    with pytest.raises(ConfigError) as info:
        parse_config({"plant": {"num": [1.0], "den": [1.0, 0.0]}}, ".")
    assert str(info.value).startswith("missing sections [controller]")


def test_controller_above_nyquist_warns_with_the_file_name(tmp_path: Path) -> None:
    with pytest.warns(TustinWarpingWarning, match=r"warn\.toml: \[controller\] .*Nyquist"):
        load_text(tmp_path, toml(sampling="fs = 1e3"), "warn.toml")
