"""Controller design: the CgLp hits unit gain and its lead on the SIDF (checked on a closed form written here and on
the simulated describing function), the CgLp-PID meets its crossover and phase margin on the DF loop (crossovers
found here by bracketing), reproduces the paper's stage table, and its linear parts equal python-control's."""

from __future__ import annotations

import json
import math
from pathlib import Path

import control
import matplotlib.pyplot as plt
import numpy as np
import pytest
import scipy.optimize

import resetband as rb
from resetband.cli import main
from resetband.config import ConfigError, load_config, parse_config
from resetband.design import CgLpDesign

STAGE = rb.tf([3.038e4], [1.0, 0.7413, 243.3])
STAGE_TABLE = {"K": 16.41, "wi": 94.25, "wd": 529.2, "wt": 1679.0, "wra": 697.6, "wr": 812.1, "wf": 9420.0}
MASS_TABLE = {"K": 6.0954e5, "wi": 94.0, "wd": 530.0, "wt": 1680.0, "wra": 160.0, "wr": 172.0, "wf": 9420.0}
M1, M2, K_SPRING, C_DAMP = 0.5, 0.2, 2e5, 2.0
TWO_MASS_NUM = [M2, C_DAMP, K_SPRING]
TWO_MASS_DEN = np.polymul([1.0, 0.0, 0.0], [M1 * M2, (M1 + M2) * C_DAMP, (M1 + M2) * K_SPRING])
TWO_MASS = rb.tf(TWO_MASS_NUM, TWO_MASS_DEN)


def gfore_cglp_sidf(w: float, wra: float, wr: float, wf: float, gamma: float) -> complex:
    """First harmonic of GFORE(wra, gamma) + lead, the scalar eq. (G): ``wra/(j w + wra) (1 + j Theta)`` with
    ``Theta = (2/pi) (1 + e^(-pi wra/w)) (1 - gamma) / ((1 + gamma e^(-pi wra/w)) ((wra/w)^2 + 1))``."""
    e = math.exp(-math.pi * wra / w)
    theta = (2 / math.pi) * (1 + e) * (1 - gamma) / ((1 + gamma * e) * ((wra / w) ** 2 + 1))
    return wra / (1j * w + wra) * (1 + 1j * theta) * (1j * w / wr + 1) / (1j * w / wf + 1)


def df_crossings(plant: object, controller: rb.ResetSystem, lo: float, hi: float) -> list[tuple[float, float]]:
    """Every ``|L_DF| = 1`` in [lo, hi] (dense grid, brentq) with ``PM = 180 + arg L`` wrapped into (-180, 180]."""
    grid = np.geomspace(lo, hi, 4001) * 1.0000123  # off any round frequency

    def logmag(lw: float) -> float:
        return float(np.log(np.abs(rb.loop_df(plant, controller, [math.exp(lw)])[0])))

    mag = np.log(np.abs(rb.loop_df(plant, controller, grid)))
    out = []
    for k in np.nonzero(np.sign(mag[:-1]) != np.sign(mag[1:]))[0]:
        w = math.exp(scipy.optimize.brentq(logmag, math.log(grid[k]), math.log(grid[k + 1]), xtol=1e-13))
        pm = 180.0 + math.degrees(float(np.angle(rb.loop_df(plant, controller, [w])[0])))
        out.append((w, (pm + 180.0) % 360.0 - 180.0))
    return out


# --- CgLp ---------------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("omega_c", "phase", "gamma", "wf"),
    [(942.0, 14.365, 0.5, None), (942.5, 14.343, 0.0, 9420.0), (100.0, 30.0, 0.0, None), (5e3, 45.0, -0.5, 2e4),
     (1.0, 3.0, 0.7, 100.0), (300.0, 17.0, 0.5, None)],
)  # fmt: skip
def test_design_cglp_has_unit_gain_and_the_phase_on_the_sidf(omega_c, phase, gamma, wf) -> None:
    d = rb.design_cglp(omega_c, phase, gamma, wf)
    assert d.wf == (10 * omega_c if wf is None else wf)
    assert d.gamma == gamma
    h = gfore_cglp_sidf(omega_c, d.wra, d.wr, d.wf, gamma)
    assert abs(abs(h) - 1.0) < 1e-6
    assert abs(math.degrees(np.angle(h)) - phase) < 1e-4
    np.testing.assert_allclose(rb.sidf(d.element, [omega_c])[0], h, rtol=1e-12)
    ref = rb.cglp(d.wra, d.wr, d.wf, gamma)
    np.testing.assert_array_equal(d.element.A, ref.A)
    assert d.params == {"wra": d.wra, "wr": d.wr, "wf": d.wf, "gamma": gamma}


def test_designed_cglp_first_harmonic_measured_in_simulation() -> None:
    d = rb.design_cglp(942.5, 20.0, 0.2)
    h = rb.numeric_hosidf(d.element, [942.5], harmonics=(1,))[0, 0]
    assert abs(abs(h) - 1.0) < 1e-6
    assert abs(math.degrees(np.angle(h)) - 20.0) < 1e-4


@pytest.mark.parametrize(
    ("omega_c", "phase", "gamma", "table"),
    [(942.0, 14.365, 0.5, MASS_TABLE), (942.5, 14.343, 0.0, STAGE_TABLE)],
)
def test_paper_cglp_phases_give_elements_close_to_the_tables(omega_c, phase, gamma, table) -> None:
    paper = rb.cglp(table["wra"], table["wr"], table["wf"], gamma)
    h_paper = rb.sidf(paper, [omega_c])[0]
    # the tables' elements: the phase asked for, gain 0.992 / 0.995
    assert math.degrees(np.angle(h_paper)) == pytest.approx(phase, abs=1e-3)
    assert 0.99 < abs(h_paper) < 1.0
    d = rb.design_cglp(omega_c, phase, gamma, wf=table["wf"])
    h = rb.sidf(d.element, [omega_c])[0]
    assert math.degrees(np.angle(h)) == pytest.approx(math.degrees(np.angle(h_paper)), abs=1e-3)
    assert abs(h) == pytest.approx(abs(h_paper), rel=0.01)
    # unit gain instead of 0.992 / 0.995 moves the corners up by a few per cent
    assert d.wra == pytest.approx(table["wra"], rel=0.03)
    assert d.wr == pytest.approx(table["wr"], rel=0.03)
    assert d.wra > table["wra"]
    assert d.wr > table["wr"]


@pytest.mark.parametrize("gamma", [-0.5, 0.0, 0.3, 0.5])
def test_cglp_max_phase_is_the_gci_lead_less_the_lead_pole(gamma: float) -> None:
    expected = math.degrees(math.atan(4 / math.pi * (1 - gamma) / (1 + gamma)) - math.atan(0.1))
    assert rb.cglp_max_phase(gamma) == pytest.approx(expected, abs=1e-9)
    # approached from below by the unit-gain element with wra -> 0 (closed form above, wr from |H_1| = 1)
    wc, wra = 1.0, 1e-6
    g = gfore_cglp_sidf(wc, wra, 1e300, 1e300, gamma)
    wr = wc / math.sqrt((1 + 0.01) / abs(g) ** 2 - 1)
    near = math.degrees(np.angle(gfore_cglp_sidf(wc, wra, wr, 10 * wc, gamma)))
    assert expected - 1e-3 < near < expected


def test_phase_beyond_the_maximum_names_the_maximum() -> None:
    with pytest.raises(rb.InvalidParameterError, match=r"phase = 20.*at most 17\.2864 deg"):
        rb.design_cglp(942.0, 20.0, gamma=0.5)
    with pytest.raises(rb.InvalidParameterError, match=r"phase = 0.*must be in \(0, 46\.1434\)"):
        rb.design_cglp(942.0, 0.0)
    with pytest.raises(rb.InvalidParameterError, match=r"phase = 1.0: no lead is possible with gamma = 1 "):
        rb.design_cglp(942.0, 1.0, gamma=1.0)
    with pytest.raises(rb.InvalidParameterError, match="omega_c"):
        rb.design_cglp(-1.0, 10.0)
    with pytest.raises(rb.InvalidParameterError, match="wf"):
        rb.design_cglp(1.0, 10.0, wf=0.0)


# --- CgLp-PID -----------------------------------------------------------------------------------------------------


def test_stage_table_is_reproduced_from_its_cglp() -> None:
    d = rb.design_cglp_pid(STAGE, 942.5, 40.0, gamma=0.0, cglp=rb.cglp(697.6, 812.1, 9420.0, 0.0))
    for key in ("K", "wi", "wd", "wt"):
        assert d.params[key] == pytest.approx(STAGE_TABLE[key], rel=0.01), key
    assert {k: d.params[k] for k in ("wra", "wr", "wf", "gamma")} == {"wra": 697.6, "wr": 812.1, "wf": 9420.0,
                                                                       "gamma": 0.0}  # fmt: skip
    assert list(d.params) == ["K", "wi", "wd", "wt", "wra", "wr", "wf", "gamma"]


def test_controller_linear_parts_and_budget_equal_python_control() -> None:
    d = rb.design_cglp_pid(STAGE, 942.5, 40.0)
    p = d.params
    s = control.tf("s")
    bls = (p["K"] * (1 + p["wi"] / s) * (s / p["wd"] + 1) / (s / p["wt"] + 1) * (s / p["wr"] + 1) / (s / p["wf"] + 1)
           * p["wra"] / (s + p["wra"]))  # fmt: skip
    w = np.geomspace(1.0, 1e5, 50)
    np.testing.assert_allclose(d.controller.base.frequency_response(w), bls(1j * w), rtol=1e-9)
    wc = 942.5
    plant = control.tf([3.038e4], [1.0, 0.7413, 243.3])
    lead = (s / p["wd"] + 1) / (s / p["wt"] + 1)
    b = d.budget
    assert b["plant"] == pytest.approx(math.degrees(np.angle(plant(1j * wc))), abs=1e-9)
    assert b["PI"] == pytest.approx(math.degrees(np.angle(1 + p["wi"] / (1j * wc))), abs=1e-9)
    assert b["tamed lead"] == pytest.approx(math.degrees(np.angle(lead(1j * wc))), abs=1e-9)
    assert b["CgLp"] == pytest.approx(math.degrees(np.angle(gfore_cglp_sidf(wc, p["wra"], p["wr"], p["wf"], 0))))
    assert b["total"] == pytest.approx(-140.0, abs=1e-9)
    # the tamed lead is centred on omega_c (its maximum phase is at sqrt(wd wt))
    assert math.sqrt(p["wd"] * p["wt"]) == pytest.approx(wc, rel=1e-12)
    assert p["wi"] == pytest.approx(0.1 * wc, rel=1e-15)


PLANTS = {
    "stage": (STAGE, 942.5, 1),
    "mass": (rb.examples.mass().plant, 942.0, 1),
    "two-mass": (TWO_MASS, 2 * math.pi * 100, 3),
}


@pytest.mark.parametrize("name", PLANTS)
@pytest.mark.parametrize("gamma", [0.0, 0.5])
def test_design_meets_crossover_and_margin_on_the_df_loop(name: str, gamma: float) -> None:
    plant, wc, count = PLANTS[name]
    d = rb.design_cglp_pid(plant, wc, 40.0, gamma=gamma)
    found = df_crossings(plant, d.controller, wc / 1e3, wc * 1e3)
    assert len(found) == count
    w0, pm0 = found[0]
    assert abs(w0 / wc - 1) < 0.002
    assert abs(pm0 - 40.0) < 0.2
    # the design names every crossover with its margin
    np.testing.assert_allclose(d.crossovers, [w for w, _ in found], rtol=1e-9)
    np.testing.assert_allclose(d.phase_margins, [m for _, m in found], atol=1e-6)
    text = str(d)
    for w, m in found:
        assert f"{w:10.6g} rad/s" in text
        assert f"phase margin {m:8.3f} deg" in text


def test_two_mass_stage_has_three_crossovers_around_its_resonance() -> None:
    d = rb.design_cglp_pid(TWO_MASS, 2 * math.pi * 100, 40.0)
    resonance = math.sqrt(K_SPRING * (M1 + M2) / (M1 * M2))
    assert d.crossovers[0] < resonance < d.crossovers[-1]
    assert d.crossovers[1] < resonance < d.crossovers[2]


def test_mass_example_procedure_puts_the_df_crossover_at_150_hz() -> None:
    ex = rb.examples.mass()
    d = rb.design_cglp_pid(ex.plant, ex.omega_c, 40.0, cglp={"wra": 160.0, "wr": 172.0, "wf": 9420.0, "gamma": 0.5})
    assert d.params["wd"] == pytest.approx(MASS_TABLE["wd"], rel=0.01)
    assert d.params["wt"] == pytest.approx(MASS_TABLE["wt"], rel=0.01)
    # the tabled K puts the DF crossover at 171 Hz: the designed K is about 0.82 of it
    assert rb.crossover(ex.plant, ex.controller) / (2 * math.pi) == pytest.approx(171, abs=1)
    assert d.params["K"] / MASS_TABLE["K"] == pytest.approx(0.82, abs=0.005)
    assert d.crossovers[0] == pytest.approx(ex.omega_c, rel=1e-9)


def test_default_split_gives_the_cglp_a_third_capped_at_80_percent_of_its_maximum() -> None:
    d0 = rb.design_cglp_pid(STAGE, 942.5, 40.0)
    needed = d0.budget["CgLp"] + d0.budget["tamed lead"]
    assert d0.budget["CgLp"] == pytest.approx(needed / 3, abs=1e-9)
    d5 = rb.design_cglp_pid(STAGE, 942.5, 40.0, gamma=0.5)
    assert d5.budget["CgLp"] == pytest.approx(0.8 * rb.cglp_max_phase(0.5), abs=1e-9)
    d = rb.design_cglp_pid(STAGE, 942.5, 40.0, cglp_phase=20.0)
    assert d.cglp.phase == 20.0
    assert d.budget["tamed lead"] == pytest.approx(needed - 20.0, abs=1e-9)


def test_a_given_cglp_in_any_form_gives_the_same_design() -> None:
    cglp = rb.design_cglp(942.5, 12.0, 0.3)
    forms = [cglp, cglp.element, cglp.params]
    designs = [rb.design_cglp_pid(STAGE, 942.5, 45.0, gamma=0.3, cglp=f) for f in forms]
    designs.append(rb.design_cglp_pid(STAGE, 942.5, 45.0, cglp=cglp))  # gamma taken from the cglp
    designs.append(rb.design_cglp_pid(STAGE, 942.5, 45.0, gamma=0.3, cglp_phase=12.0))
    for d in designs[1:]:
        for k, v in designs[0].params.items():
            assert d.params[k] == pytest.approx(v, rel=1e-12), k
    assert isinstance(designs[0].cglp, CgLpDesign)
    assert designs[0].cglp.phase == pytest.approx(12.0, abs=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"pm": 10.0, "cglp_phase": 40.0}, r"pm = 10.*negative lead"),
        ({"pm": 150.0}, r"pm = 150.*less than 90 deg"),
        ({"pm": 0.0}, r"pm = 0.*\(0, 180\)"),
        ({"cglp_phase": 50.0}, r"cglp_phase = 50.*at most 46\.14"),
        ({"cglp_phase": 10.0, "cglp": {"wra": 1.0, "wr": 2.0, "wf": 3.0, "gamma": 0.0}}, "not both"),
        ({"gamma": 0.5, "cglp": rb.cglp(697.6, 812.1, 9420.0, 0.0)}, r"gamma = 0.5: contradicts the cglp"),
        ({"wf_ratio": 5.0, "cglp": rb.cglp(697.6, 812.1, 9420.0, 0.0)}, r"wf_ratio = 5.0: contradicts"),
        ({"cglp": rb.fore(10.0)}, r"cglp = .*must be a first-order CgLp"),
        ({"cglp": rb.lead2(10.0, 20.0)}, r"cglp = .*not those of resetband.cglp"),
        ({"cglp": {"wra": 1.0}}, "exactly the keys"),
        ({"cglp": {"wra": "x", "wr": 2.0, "wf": 3.0, "gamma": 0.0}}, r"wra = 'x': must be a real number"),
        ({"cglp": 3.0}, r"cglp = 'float'"),
        ({"gamma": 2.0}, r"gamma = 2.0: must be in \[-1, 1\]"),
        ({"wi_ratio": -1.0}, "wi_ratio"),
        ({"omega_c": math.nan}, "omega_c"),
    ],
)
def test_bad_design_requests_name_the_parameter(kwargs: dict, match: str) -> None:
    args = {"omega_c": 942.5, "pm": 40.0, **kwargs}
    with pytest.raises(rb.InvalidParameterError, match=match):
        rb.design_cglp_pid(STAGE, **args)


def test_plant_and_pi_with_enough_phase_need_no_lead() -> None:
    integrator = rb.tf([1.0], [1.0, 0.0])  # -90 deg: with the PI, 84 deg of margin already
    with pytest.raises(rb.InvalidParameterError, match=r"pm = 40.*needs -44\.29 deg of lead"):
        rb.design_cglp_pid(integrator, 10.0, 40.0)


def test_str_is_the_phase_budget_table() -> None:
    text = str(rb.design_cglp_pid(STAGE, 942.5, 40.0, cglp=rb.cglp(697.6, 812.1, 9420.0, 0.0)))
    for row in ("plant", "PI", "CgLp", "tamed lead", "total", "margin"):
        assert row in text
    assert "-179.955" in text
    assert "14.343" in text
    assert "-140.000" in text
    assert "K = 16.43" in text


def test_plot_draws_both_loops_and_the_targets() -> None:
    d = rb.design_cglp_pid(STAGE, 942.5, 40.0)
    cp = d.plot()
    assert {"BLS loop P C_BLS", "DF loop P G (SIDF)", "target"} <= set(cp.lines)
    mag, phase = cp.lines["target"]
    assert tuple(mag.get_xdata()) == (942.5,)
    assert tuple(phase.get_ydata()) == (-140.0,)
    plt.close(cp.figure)


def test_bls_margins_of_the_design() -> None:
    d = rb.design_cglp_pid(STAGE, 942.5, 40.0)
    w, pm = d.margins("bls")
    assert w.size == 1
    assert w[0] == pytest.approx(rb.crossover(STAGE, d.controller, "bls"), rel=1e-9)
    assert pm[0] == pytest.approx(rb.phase_margin(STAGE, d.controller, "bls"), abs=1e-6)
    with pytest.raises(rb.InvalidParameterError, match="method"):
        d.margins("hosidf")  # type: ignore[arg-type]


def test_python_control_plant_gives_the_same_design(tmp_path: Path) -> None:
    a = rb.design_cglp_pid(control.tf(TWO_MASS_NUM, TWO_MASS_DEN), 2 * math.pi * 100, 40.0)
    b = rb.design_cglp_pid(TWO_MASS, 2 * math.pi * 100, 40.0)
    for k, v in a.params.items():
        assert b.params[k] == pytest.approx(v, rel=1e-9)


# --- measured plants ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("gamma", [0.0, 0.5])
def test_design_on_frd_sampled_from_the_stage_equals_design_on_the_model(gamma: float) -> None:
    w = np.geomspace(2 * math.pi * 1.0, 2 * math.pi * 5e3, 801)
    data = rb.frd(w, STAGE.frequency_response(w), name="stage")
    on_model = rb.design_cglp_pid(STAGE, 942.5, 40.0, gamma=gamma)
    on_data = rb.design_cglp_pid(data, 942.5, 40.0, gamma=gamma)
    for k, v in on_model.params.items():
        assert on_data.params[k] == pytest.approx(v, rel=1e-3), k
    assert on_data.omega_range == (w[0], w[-1])
    assert on_data.crossovers[0] == pytest.approx(942.5, rel=1e-6)
    assert on_data.phase_margins[0] == pytest.approx(40.0, abs=0.01)
    # the designed controller meets the targets on the true plant too
    (w0, pm0), *_ = df_crossings(STAGE, on_data.controller, 10.0, 1e5)
    assert abs(w0 / 942.5 - 1) < 0.002
    assert abs(pm0 - 40.0) < 0.2


def test_design_on_python_control_frd_of_the_two_mass_stage_names_its_crossovers() -> None:
    w = np.geomspace(10.0, 1e5, 2001)
    data = control.frd(control.tf(TWO_MASS_NUM, TWO_MASS_DEN)(1j * w), w)
    on_model = rb.design_cglp_pid(TWO_MASS, 2 * math.pi * 100, 40.0)
    on_data = rb.design_cglp_pid(data, 2 * math.pi * 100, 40.0)
    for k, v in on_model.params.items():
        assert on_data.params[k] == pytest.approx(v, rel=1e-3), k
    np.testing.assert_allclose(on_data.crossovers, on_model.crossovers, rtol=1e-3)
    np.testing.assert_allclose(on_data.phase_margins, on_model.phase_margins, atol=0.05)


def test_design_outside_the_measured_range_names_it() -> None:
    w = np.geomspace(10.0, 500.0, 50)
    data = rb.frd(w, STAGE.frequency_response(w))
    with pytest.raises(rb.InvalidParameterError, match=r"omega_c = 942.5: must lie in the measured range 10 \.\. 500"):
        rb.design_cglp_pid(data, 942.5, 40.0)


# --- config and resetband tune ------------------------------------------------------------------------------------

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def stage_toml(controller: str, name: str = "stage.toml") -> str:
    """examples/stage.toml (or ``name``) with its [controller] section replaced."""
    text = (EXAMPLES / name).read_text()
    start, end = text.index("[controller]"), text.index("[sampling]")
    return text[:start] + "[controller]\n" + controller + "\n\n" + text[end:]


def test_toml_design_equals_design_cglp_pid_and_round_trips(tmp_path: Path) -> None:
    path = tmp_path / "designed.toml"
    path.write_text(stage_toml("design = { omega_c_hz = 150, pm = 40, gamma = 0 }"))
    cfg = load_config(path)
    by_hand = rb.design_cglp_pid(STAGE, 2 * math.pi * 150, 40.0, gamma=0.0)
    assert cfg.design is not None
    assert cfg.design.params == by_hand.params
    for m in ("A", "B", "C", "D", "A_rho"):
        np.testing.assert_array_equal(getattr(cfg.loop.controller, m), getattr(by_hand.controller, m))
    again = parse_config(cfg.to_dict(), ".")
    assert again.design is not None
    assert again.design.params == by_hand.params
    assert cfg.to_dict()["controller"] == {"type": "cglp_pid", "design": {"omega_c": 2 * math.pi * 150, "pm": 40.0,
                                           "gamma": 0, "wi_ratio": 0.1, "wf_ratio": 10.0}}  # fmt: skip
    assert "designed: CgLp-PID for 150 Hz, 40 deg phase margin (DF loop): K = 16.64" in cfg.summary()


def test_toml_design_with_all_options_and_type(tmp_path: Path) -> None:
    path = tmp_path / "designed.toml"
    path.write_text(stage_toml('type = "cglp_pid"\ndesign = { omega_c = 900.0, pm = 45, gamma = 0.3, cglp_phase = 10, '
                               "wi_ratio = 0.2, wf_ratio = 8 }"))  # fmt: skip
    cfg = load_config(path)
    by_hand = rb.design_cglp_pid(STAGE, 900.0, 45.0, gamma=0.3, cglp_phase=10.0, wi_ratio=0.2, wf_ratio=8.0)
    assert cfg.design is not None
    assert cfg.design.params == by_hand.params


def test_toml_design_on_a_measured_plant_designs_on_the_data(tmp_path: Path) -> None:
    (tmp_path / "stage_frf.csv").write_bytes((EXAMPLES / "stage_frf.csv").read_bytes())
    path = tmp_path / "designed.toml"
    path.write_text(stage_toml("design = { omega_c_hz = 150, pm = 40 }", "stage_frd.toml"))
    cfg = load_config(path)
    data = rb.FrequencyResponse.from_csv(tmp_path / "stage_frf.csv")
    by_hand = rb.design_cglp_pid(data, 2 * math.pi * 150, 40.0)
    assert cfg.design is not None
    assert cfg.design.plant is cfg.frd
    assert cfg.design.params == by_hand.params
    np.testing.assert_array_equal(cfg.loop.controller.C, by_hand.controller.C)


@pytest.mark.parametrize(
    ("controller", "expected"),
    [
        ("design = { omega_c_hz = 150, pm = 40 }\nK = 3.0", r"\[controller\] K: give the controller's parameters or "
                                                               r"design = \{\.\.\.\}, not both"),
        ('type = "pi"\ndesign = { omega_c_hz = 150, pm = 40 }', r'\[controller\] type = "pi": design = \{\.\.\.\} '
                                                                 "designs a CgLp-PID"),
        ("design = { omega_c_hz = 150, pm = 40, gama = 0.5 }", r"\[controller.design\] unknown key 'gama'.*did you "
                                                                 "mean 'gamma'"),
        ("design = { omega_c_hz = 150 }", r"\[controller.design\] missing key 'pm' \(the target phase margin"),
        ("design = { pm = 40 }", r"\[controller.design\] missing key 'omega_c_hz' \(or omega_c in rad/s"),
        ("design = { omega_c = 900.0, omega_c_hz = 150, pm = 40 }",
         r"\[controller.design\] give omega_c or omega_c_hz, not omega_c and omega_c_hz"),
        ("design = { omega_c_hz = -150, pm = 40 }", r"omega_c_hz = -150: must be a number > 0 \(Hz\)"),
        ("design = { omega_c_hz = 150, pm = 150 }", r"\[controller.design\] pm = 150.0: .*less than 90 deg"),
        ("design = { omega_c_hz = 150, pm = 40, gamma = 2 }", r"\[controller.design\] gamma = 2: must be in \[-1, 1\]"),
        ("design = { omega_c_hz = 150, pm = 40, cglp_phase = 60 }", r"cglp_phase = 60.*at most 46\.14"),
        ("design = 3", r"\[controller.design\] must be a table, got a number 3"),
    ],
)
def test_bad_toml_design_gives_one_config_error_naming_the_key(tmp_path: Path, controller: str, expected: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(stage_toml(controller))
    with pytest.raises(ConfigError, match=expected) as info:
        load_config(path)
    assert str(info.value).startswith(f"{path}: [controller")
    assert "\n" not in str(info.value)


def test_resetband_tune_prints_the_designed_parameters(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "designed.toml"
    path.write_text(stage_toml("design = { omega_c_hz = 150, pm = 40, gamma = 0 }"))
    assert main(["tune", str(path), "--quick", "--out", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    d = rb.design_cglp_pid(STAGE, 2 * math.pi * 150, 40.0)
    params = ", ".join(f"{k} = {v:.6g}" for k, v in d.params.items())
    assert f"designed: CgLp-PID for 150 Hz, 40 deg phase margin (DF loop): {params}" in out
    r = json.loads((tmp_path / "out" / "results.json").read_text())
    assert r["design"]["params"] == pytest.approx(d.params)
    assert r["design"]["crossovers_rad_s"] == pytest.approx([2 * math.pi * 150])
    assert "tamed lead" in (tmp_path / "out" / "report.md").read_text()


@pytest.mark.parametrize("example", ["mass", "stage"])
def test_study_loop_section_sets_the_design_rule_beside_the_table(tmp_path: Path, example: str) -> None:
    from resetband.study import PAPER, Study, loop_section

    ex = getattr(rb.examples, example)()
    st = Study(ex, tmp_path)
    loop_section(st)
    text = "\n".join(st.report)
    d = rb.design_cglp_pid(ex.plant, ex.omega_c, 40.0, cglp=PAPER[example]["cglp"])
    for k, v in PAPER[example]["pid"].items():
        assert f"| {k} | {d.params[k]:.5g} | {v:.5g} | {100 * (d.params[k] / v - 1):+.2f} % |" in text
    assert "gives a DF crossover at 149.9 Hz with 40.0 deg" in text or "at 150.0 Hz with 40.0 deg" in text
    assert st.results["loop"]["design_rule"]["params"] == d.params
    if example == "mass":  # the tabled K: 171 Hz; the rule's K is 18 % lower
        assert "(the tabled controller: 171.2 Hz)" in text
        assert "| K | 4.9995e+05 | 6.0954e+05 | -17.98 % |" in text
