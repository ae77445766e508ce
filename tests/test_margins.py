"""Loop margins against python-control: every gain and phase crossover, the margins at each, the smallest ones and
the peak sensitivity (python-control's stability_margins and |S| of control.feedback) on linear loops, including a
two-mass stage with three crossings and a resonance narrower than any fixed grid."""

from __future__ import annotations

import importlib
import json
import math
import warnings
from pathlib import Path
from unittest import mock

import control
import numpy as np
import pytest

import resetband as rb
from resetband.describing import loop_df, sidf
from resetband.elements import cglp_pid
from resetband.errors import InvalidParameterError
from resetband.margins import Margins, MultipleCrossoverWarning, default_omega_range, margins
from resetband.systems import ResetSystem, StateSpace

MASS = rb.examples.mass()
STAGE = rb.examples.stage()


def two_mass_stage() -> tuple[StateSpace, ResetSystem]:
    """x1/F = (m2 s^2 + c s + k) / (s^2 (m1 m2 s^2 + (m1 + m2)(c s + k))), m1 = 0.5 kg, m2 = 0.2 kg, k = 2e5 N/m,
    c = 2 N s/m, with the mass example's CgLp-PID scaled to 100 Hz and its gain calibrated on the DF loop."""
    m1, m2, k, c = 0.5, 0.2, 2e5, 2.0
    plant = rb.tf([m2, c, k], np.polymul([1.0, 0.0, 0.0], [m1 * m2, (m1 + m2) * c, (m1 + m2) * k]))
    s = 100.0 / 150.0
    unit = cglp_pid(K=1.0, wi=94 * s, wd=530 * s, wt=1680 * s, wra=160 * s, wr=172 * s, wf=9420 * s, gamma=0.5)
    gain = rb.calibrate_gain(plant, unit, 2 * math.pi * 100.0)
    return plant, ResetSystem(unit.A, unit.B, gain * unit.C, gain * unit.D, unit.A_rho)


TWO_MASS = two_mass_stage()


def _control(sys: StateSpace) -> control.StateSpace:
    return control.ss(sys.A, sys.B[:, None], sys.C[None, :], [[sys.D]])


def _control_loop(plant: StateSpace, controller: ResetSystem) -> control.TransferFunction:
    return control.tf(_control(plant)) * control.tf(_control(controller.base))


LINEAR_CASES = {
    "mass": (MASS.plant, MASS.controller),
    "stage": (STAGE.plant, STAGE.controller),
    "two-mass": TWO_MASS,
}


@pytest.mark.parametrize("case", LINEAR_CASES)
def test_every_crossing_and_margin_matches_python_control(case: str) -> None:
    plant, controller = LINEAR_CASES[case]
    gm, pm, sm, w180, wc, _ = control.stability_margins(_control_loop(plant, controller), returnall=True)
    m = margins(plant, controller, "bls")
    np.testing.assert_allclose(m.crossovers, np.sort(wc), rtol=1e-9)
    np.testing.assert_allclose(m.phase_margins, np.asarray(pm)[np.argsort(wc)], atol=1e-7)
    np.testing.assert_allclose(m.phase_crossovers, np.sort(w180), rtol=1e-9)
    np.testing.assert_allclose(m.gain_margins, 20 * np.log10(np.asarray(gm)[np.argsort(w180)]), atol=1e-7)
    assert m.modulus_margin == pytest.approx(np.min(sm), rel=1e-9)


@pytest.mark.parametrize("case", LINEAR_CASES)
def test_smallest_margins_are_python_controls(case: str) -> None:
    plant, controller = LINEAR_CASES[case]
    gm, pm, _, _, _, _ = control.stability_margins(_control_loop(plant, controller))
    m = margins(plant, controller, "bls")
    assert m.phase_margin == pytest.approx(pm, abs=1e-7)
    assert m.gain_margin == pytest.approx(20 * math.log10(gm), abs=1e-7)
    assert rb.phase_margin(plant, controller, "bls") == pytest.approx(pm, abs=1e-7)


@pytest.mark.parametrize("case", LINEAR_CASES)
def test_peak_sensitivity_is_the_maximum_of_the_closed_loop_s(case: str) -> None:
    plant, controller = LINEAR_CASES[case]
    m = margins(plant, controller, "bls")
    s = control.feedback(1, _control_loop(plant, controller))
    w = m.peak_sensitivity_omega * np.linspace(0.9, 1.1, 20001)
    mag = np.abs(control.frequency_response(s, w).complex)
    assert m.peak_sensitivity == pytest.approx(np.max(mag), rel=1e-9)
    assert m.peak_sensitivity >= np.max(mag) * (1 - 1e-12)
    assert m.peak_sensitivity_omega == pytest.approx(w[np.argmax(mag)], rel=1e-4)
    assert m.modulus_margin == pytest.approx(1 / m.peak_sensitivity)


def test_two_mass_stage_has_three_bls_crossings_near_607_1116_1329_rad_s() -> None:
    m = margins(*TWO_MASS, method="bls")
    np.testing.assert_allclose(m.crossovers, [607.0, 1116.0, 1329.0], rtol=1e-3)
    np.testing.assert_allclose(np.abs(rb.loop_bls(*TWO_MASS, m.crossovers)), 1.0, rtol=1e-12)
    assert m.crossover == m.crossovers[0]


def test_crossover_is_the_lowest_and_warns_when_there_are_several() -> None:
    with pytest.warns(MultipleCrossoverWarning, match=r"3 times .*607\.4 rad/s \(96\.67 Hz\)"):
        wc = rb.crossover(*TWO_MASS, "bls")
    assert wc == pytest.approx(607.418, rel=1e-5)
    with pytest.warns(MultipleCrossoverWarning):
        assert rb.crossover(*TWO_MASS) == pytest.approx(2 * math.pi * 100.0, rel=1e-9)  # calibrated on the DF loop


def test_phase_margin_is_the_smallest_over_all_crossovers() -> None:
    m = margins(*TWO_MASS, method="df")
    assert m.crossovers.size == 3
    pm = [rb.phase_margin(*TWO_MASS, omega_c=float(w)) for w in m.crossovers]
    np.testing.assert_allclose(m.phase_margins, pm, atol=1e-9)
    assert rb.phase_margin(*TWO_MASS) == pytest.approx(min(pm, key=abs))
    assert abs(rb.phase_margin(*TWO_MASS)) < abs(pm[0])  # the first crossover alone would overstate it


def test_single_crossover_loops_do_not_warn() -> None:
    assert rb.crossover(MASS.plant, MASS.controller) == pytest.approx(margins(MASS.plant, MASS.controller).crossover)


def test_a_resonance_narrower_than_any_fixed_grid_is_found() -> None:
    # |L| = 1.4 at the resonance and above 1 only within about +-0.1 rad/s of 1000 rad/s: 4e-5 decades
    zeta, wn = 1e-4, 1000.0
    plant = rb.tf([1.0], [1.0, 2 * zeta * wn, wn**2])
    controller = rb.tf([1.4 * 2 * zeta * wn**2], [1.0])
    _, pm, _, _, wc, _ = control.stability_margins(
        control.tf(_control(plant)) * control.tf(_control(controller)), returnall=True
    )
    assert len(wc) == 2
    # closed form: (wn^2 - u)^2 + (2 zeta wn)^2 u = (1.4 * 2 zeta wn^2)^2 with u = omega^2
    b, c = 1 - 2 * zeta**2, 1 - (2.8 * zeta) ** 2
    exact = wn * np.sqrt(b + np.array([-1.0, 1.0]) * math.sqrt(b**2 - c))
    m = margins(plant, controller, "bls")
    np.testing.assert_allclose(m.crossovers, exact, rtol=1e-12)
    np.testing.assert_allclose(m.crossovers, np.sort(wc), rtol=1e-11)
    np.testing.assert_allclose(m.phase_margins, np.asarray(pm)[np.argsort(wc)], atol=1e-6)
    assert m.crossovers[1] - m.crossovers[0] < 0.25


def test_reset_band_sidf_loop_crosses_where_its_own_loop_does() -> None:
    plant, controller = MASS.plant, MASS.controller
    m = margins(plant, controller, "df", delta=0.3, amplitude=1.0)
    assert abs(loop_df(plant, controller, m.crossover, 0.3, 1.0)[0]) == pytest.approx(1.0, rel=1e-12)
    plain = margins(plant, controller, "df")
    assert m.crossover != pytest.approx(plain.crossover, rel=1e-3)
    arg = np.degrees(np.angle(loop_df(plant, controller, m.crossover, 0.3, 1.0)[0]))
    assert m.phase_margin == pytest.approx(arg + 180.0, abs=1e-9)
    assert "delta/E = 0.3" in m.label


def test_a_band_wider_than_the_error_gives_the_bls_margins() -> None:
    wide = margins(MASS.plant, MASS.controller, "df", delta=2.0, amplitude=1.0)
    bls = margins(MASS.plant, MASS.controller, "bls")
    np.testing.assert_allclose(wide.crossovers, bls.crossovers, rtol=1e-12)
    np.testing.assert_allclose(wide.gain_margins, bls.gain_margins, atol=1e-9)
    bls_response = MASS.controller.base.frequency_response([100.0])
    np.testing.assert_allclose(sidf(MASS.controller, [100.0], 2.0, 1.0), bls_response)


def test_no_crossing_gives_nan_phase_margin_and_infinite_gain_margin() -> None:
    m = margins(rb.tf([1e-3], [1.0, 1.0]), rb.fore(10.0))
    assert m.crossovers.size == 0
    assert m.phase_crossovers.size == 0
    assert math.isnan(m.crossover)
    assert math.isnan(m.phase_margin)
    assert m.gain_margin == math.inf
    assert "no gain crossover" in str(m)


def test_default_range_spans_three_decades_beyond_the_poles_and_zeros() -> None:
    lo, hi = default_omega_range(MASS.plant, MASS.controller)
    closed = np.abs(control.feedback(_control_loop(MASS.plant, MASS.controller), 1).poles())
    features = np.concatenate([[94.0, 160.0, 172.0, 530.0, 1680.0, 9420.0], closed])
    assert lo == pytest.approx(features.min() / 1e3, rel=1e-9)
    assert hi == pytest.approx(features.max() * 1e3, rel=1e-9)


def test_default_range_reaches_an_asymptotic_crossover() -> None:
    # L = 1e-4 (s + 1e6) / s: the only root is the zero at 1e6 rad/s (D != 0: no closed loop is formed), so the
    # span of the roots starts at 1e3 rad/s; the crossover |1e-4 + 100/(j omega)| = 1 lies a decade below
    plant = rb.tf([1.0, 1e6], [1.0, 0.0])
    controller = rb.tf([1e-4], [1.0])
    lo, _ = default_omega_range(plant, controller)
    assert lo < 100.0 < 1e3
    assert margins(plant, controller, "bls").crossover == pytest.approx(100 / math.sqrt(1 - 1e-8), rel=1e-12)


def test_report_lists_every_crossing_in_both_units() -> None:
    text = str(margins(*TWO_MASS, method="bls"))
    for w in ("607.4 rad/s (96.67 Hz)", "1115 rad/s (177.5 Hz)", "1329 rad/s (211.5 Hz)", "phase crossover"):
        assert w in text
    assert "peak sensitivity" in text
    assert "modulus margin" in text


def test_bad_arguments_name_the_parameter() -> None:
    with pytest.raises(InvalidParameterError, match="method"):
        margins(MASS.plant, MASS.controller, "nyquist")  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match="omega_range"):
        margins(MASS.plant, MASS.controller, omega_range=(10.0, 1.0))
    with pytest.raises(InvalidParameterError, match="omega_range"):
        margins(MASS.plant, MASS.controller, omega_range=(0.0, 1.0))
    with pytest.raises(InvalidParameterError, match="amplitude"):
        margins(MASS.plant, MASS.controller, delta=0.1)
    with pytest.raises(InvalidParameterError, match="delta"):
        margins(MASS.plant, MASS.controller, amplitude=0.1)
    with pytest.raises(InvalidParameterError, match="delta"):
        margins(MASS.plant, MASS.controller, "bls", delta=0.1, amplitude=1.0)


def test_margins_is_a_result_with_a_plot() -> None:
    m = rb.margins(*TWO_MASS, method="bls")
    assert isinstance(m, Margins)
    cp = m.plot()
    assert len(cp.lines["gain crossovers"][0].get_xdata()) == 3
    assert len(cp.lines["phase crossovers"][0].get_xdata()) == 2


def test_resetband_tune_prints_and_stores_every_crossover_in_both_units(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from resetband.cli import main

    examples = Path(__file__).resolve().parents[1] / "examples"
    assert main(["tune", str(examples / "stage.toml"), "--quick", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    bls, df = margins(STAGE.plant, STAGE.controller, "bls"), margins(STAGE.plant, STAGE.controller, "df")
    assert str(bls) in out
    assert str(df) in out
    assert "gain crossover        942.4 rad/s (150 Hz)   phase margin   40.05 deg" in out
    r = json.loads((tmp_path / "results.json").read_text())
    np.testing.assert_allclose(r["margins"]["df"]["crossovers_rad_s"], df.crossovers)
    np.testing.assert_allclose(r["margins"]["df"]["crossovers_hz"], df.crossovers / (2 * math.pi))
    np.testing.assert_allclose(r["margins"]["bls"]["gain_margins_db"], bls.gain_margins)
    assert r["margins"]["df"]["modulus_margin"] == pytest.approx(df.modulus_margin)
    assert "## Loop margins" in (tmp_path / "report.md").read_text()


def _flexible_fit() -> tuple[object, object]:
    """The flexible stage's fit with its delay (a model times e^(-s tau): the delay's phase turns give it over a
    hundred phase crossovers in the default range) and its shaped controller, from examples/flexible.toml."""
    from resetband.config import load_config

    cfg = load_config(Path(__file__).resolve().parents[1] / "examples" / "flexible.toml")
    return cfg.fit, cfg.loop.controller


@pytest.mark.parametrize("case", ["mass", "two-mass", "stage data", "band", "flexible fit"])
def test_gain_crossovers_are_the_margins_crossovers_bit_for_bit(case: str) -> None:
    """crossover() and phase_margin() take the gain crossovers alone (resetband.margins.gain_crossovers): the
    same values as the full margins, each computed afresh."""
    m_module = importlib.import_module("resetband.margins")
    kwargs: dict[str, float] = {}
    if case == "mass":
        plant, ctrl = MASS.plant, MASS.controller
    elif case == "two-mass":
        plant, ctrl = TWO_MASS
    elif case == "stage data":
        w = np.geomspace(2 * np.pi, 2 * np.pi * 2000, 400)
        plant, ctrl = rb.frd(w, STAGE.plant.frequency_response(w) * (1 + 0.02 * np.sin(7 * w))), STAGE.controller
    elif case == "band":
        plant, ctrl, kwargs = MASS.plant, MASS.controller, {"delta": 1e-7, "amplitude": 3e-7}
    else:
        plant, ctrl = _flexible_fit()
    m_module._GAINS._items.clear()
    m_module._MEMO._items.clear()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MultipleCrossoverWarning)
        g = m_module.gain_crossovers(plant, ctrl, "df", **kwargs)
        m_module._GAINS._items.clear()
        m = margins(plant, ctrl, "df", **kwargs)
    assert np.array_equal(g.crossovers, m.crossovers)
    assert np.array_equal(g.phase_margins, m.phase_margins)
    assert g.crossover == m.crossover
    assert g.phase_margin == m.phase_margin or (math.isnan(g.phase_margin) and math.isnan(m.phase_margin))
    assert g.notes == tuple(n for n in m.notes if "gain crossovers" in n)


def test_the_crossover_and_phase_margin_search_no_phase_crossover() -> None:
    """On the flexible stage's fit (145 phase crossovers, about 1000 evaluations of the SIDF one frequency at a
    time) crossover() and phase_margin() run the gain-crossover search only, once, and margins() reuses it."""
    m_module = importlib.import_module("resetband.margins")
    plant, ctrl = _flexible_fit()
    m_module._GAINS._items.clear()
    m_module._MEMO._items.clear()
    with mock.patch.object(m_module, "_gain", wraps=m_module._gain) as gain, \
            mock.patch.object(m_module, "_margins", wraps=m_module._margins) as full:  # fmt: skip
        wc = rb.crossover(plant, ctrl, "df")
        pm = rb.phase_margin(plant, ctrl, "df")
        assert (gain.call_count, full.call_count) == (1, 0)
        m = margins(plant, ctrl, "df")
        assert (gain.call_count, full.call_count) == (1, 1)
    assert m.phase_crossovers.size > 100
    assert (wc, pm) == (m.crossover, m.phase_margin)
