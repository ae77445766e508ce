"""Figures: the right data on labelled axes, drawn headless (Agg), into given axes or new figures."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import pytest

from resetband import examples
from resetband.describing import hosidf, sidf
from resetband.elements import cglp
from resetband.errors import InvalidParameterError
from resetband.loop import SSigmaResult
from resetband.plotting import ControlPlot, bode_plot, open_loop_plot, s_sigma_plot, time_response_plot
from resetband.pseudo import pseudo_sensitivity
from resetband.reset import ResetBand
from resetband.signals import Sine

MASS = examples.mass()


pytestmark = pytest.mark.usefixtures("close_figures")


def test_bode_plot_draws_bls_sidf_and_hosidf_in_db_and_degrees() -> None:
    sys = cglp(160.0, 172.0, 9420.0, 0.5)
    w = np.geomspace(10.0, 1e5, 200)
    cp = bode_plot(sys, w, harmonics=(3, 5))
    assert isinstance(cp, ControlPlot)
    assert cp.axes.shape == (2,)
    assert set(cp.lines) == {"BLS", "SIDF", "HOSIDF n=3", "HOSIDF n=5"}
    mag, phase = cp.lines["SIDF"]
    np.testing.assert_allclose(mag.get_ydata(), 20 * np.log10(np.abs(sidf(sys, w))))
    np.testing.assert_allclose(np.asarray(phase.get_ydata())[0], np.degrees(np.angle(sidf(sys, w[0]))[0]))
    np.testing.assert_allclose(cp.lines["HOSIDF n=3"][0].get_ydata(), 20 * np.log10(np.abs(hosidf(sys, w, 3))))
    assert cp.axes[0].get_xscale() == "log"
    assert "dB" in cp.axes[0].get_ylabel()
    assert "deg" in cp.axes[1].get_ylabel()
    assert "rad/s" in cp.axes[1].get_xlabel()
    assert cp.axes[0].get_legend() is not None


def test_bode_plot_of_a_reset_band_into_given_axes() -> None:
    fig, axes = plt.subplots(2, 1)
    w = np.geomspace(10.0, 1e4, 50)
    cp = bode_plot(MASS.controller, w, harmonics=(), delta=0.3, amplitude=1.0, bls=False, ax=axes, label="band")
    assert cp.figure is fig
    assert set(cp.lines) == {"band SIDF"}
    np.testing.assert_allclose(
        cp.lines["band SIDF"][0].get_ydata(), 20 * np.log10(np.abs(sidf(MASS.controller, w, 0.3, 1.0)))
    )


def test_s_sigma_plot_puts_simulation_and_hosidf_prediction_side_by_side() -> None:
    w = np.array([30.0, 100.0, 300.0])
    stage = examples.stage()
    sim = stage.loop(quantized=False).s_sigma(w, stage.amplitude, label="simulated")
    pred = pseudo_sensitivity(stage.plant, stage.controller, np.geomspace(10.0, 1e3, 40), label="HOSIDF")
    cp = s_sigma_plot([sim], predicted=pred, measured=True)
    assert set(cp.lines) == {"simulated", "simulated (measured error)", "HOSIDF"}
    np.testing.assert_allclose(cp.lines["simulated"][0].get_ydata(), sim.s_db)
    np.testing.assert_allclose(cp.lines["HOSIDF"][0].get_ydata(), pred.peak_db)
    ax = cp.axes[0]
    assert ax.get_xscale() == "log"
    assert "dB" in ax.get_ylabel()
    assert "rad/s" in ax.get_xlabel()


def test_s_sigma_plot_accepts_an_omega_s_pair_and_a_given_axes() -> None:
    res = SSigmaResult(
        omega=np.array([10.0, 100.0]),
        s=np.array([1e-3, 1e-1]),
        s_q=np.array([2e-3, 1e-1]),
        resets_per_period=np.array([2.0, 2.0]),
        amplitude=1.0,
    )
    fig, ax = plt.subplots()
    cp = res.plot(ax=ax, predicted=(np.array([10.0, 100.0]), np.array([1e-3, 1e-1])))
    assert cp.figure is fig
    np.testing.assert_allclose(cp.lines["prediction"][0].get_ydata(), [-60.0, -20.0])
    np.testing.assert_allclose(cp.lines["simulated 1"][0].get_ydata(), [-60.0, -20.0])


def test_time_response_plot_shows_error_in_um_and_marks_resets_decimated_to_what_can_be_seen() -> None:
    from resetband.plotting import MAX_RESET_MARKERS

    res = MASS.loop().simulate(Sine(5e-3, 50.0), 0.3)
    assert res.n_resets > MAX_RESET_MARKERS
    cp = res.plot()
    ax = cp.axes[0]
    assert "µm" in ax.get_ylabel()
    assert "s" in ax.get_xlabel()
    np.testing.assert_allclose(cp.lines["error"][0].get_ydata(), res.e * 1e6)
    marked = cp.lines["resets"][0].get_xdata()
    assert len(marked) == MAX_RESET_MARKERS
    assert set(marked) <= set(res.t[res.reset]), "only reset instants are marked"
    assert marked[0] == res.t[res.reset][0]
    assert marked[-1] == res.t[res.reset][-1]
    assert f"resets ({res.n_resets}, {MAX_RESET_MARKERS} marked)" in cp.lines["resets"][0].get_label()
    short = MASS.loop().simulate(Sine(5e-3, 50.0), 0.03)
    assert len(short.plot().lines["resets"][0].get_xdata()) == short.n_resets  # few: every one marked
    legend = ax.get_legend()
    assert legend is not None
    assert legend.get_bbox_to_anchor().x0 >= ax.get_window_extent().x1 - 1, "the legend is outside the data"


def test_time_response_plot_window_and_unit() -> None:
    res = MASS.loop(reset=ResetBand(20e-6)).simulate(Sine(5e-3, 50.0), 0.5)
    cp = time_response_plot(res, unit="nm", window=True, measured=False)
    x = np.asarray(cp.lines["error"][0].get_xdata())
    assert x.min() >= res.window_start
    assert "nm" in cp.axes[0].get_ylabel()
    assert "measured error" not in cp.lines


def test_pseudo_sensitivity_has_its_own_plot() -> None:
    pred = pseudo_sensitivity(MASS.plant, MASS.controller, np.geomspace(10.0, 1e3, 20))
    cp = pred.plot()
    np.testing.assert_allclose(cp.lines["HOSIDF prediction"][0].get_ydata(), pred.peak_db)


# --- open loop, margins and Hz axes --------------------------------------------------------------------------------


def _two_mass_stage() -> tuple[Any, Any]:
    from test_margins import two_mass_stage

    return two_mass_stage()


def test_open_loop_phase_is_continuous_and_starts_at_minus_270_deg_on_a_two_mass_stage() -> None:
    import control

    plant, ctrl = _two_mass_stage()
    w = np.geomspace(1.0, 1e5, 300)  # 60 points per decade: the resonance (7 rad/s wide at 1183 rad/s) falls between
    cp = open_loop_plot(plant, ctrl, w)
    phase = np.asarray(cp.lines["BLS loop P C_BLS"][1].get_ydata())
    # independent: python-control's polynomial loop on a grid dense enough to unwrap, anchored by removing the three
    # integrators (exactly -270 deg) from the phase at 1 rad/s
    loop = control.tf(control.ss(plant.A, plant.B[:, None], plant.C[None, :], plant.D)) * control.tf(
        control.ss(ctrl.A, ctrl.B[:, None], ctrl.C[None, :], ctrl.D)
    )
    dense = np.unique(np.concatenate([np.geomspace(1.0, 1e5, 2_000_001), w]))
    g = control.frequency_response(loop, dense).complex
    ref = np.degrees(np.unwrap(np.angle(g)))
    ref += np.degrees(np.angle(g[0] * 1j**3)) - 270.0 - ref[0]
    np.testing.assert_allclose(phase, ref[np.searchsorted(dense, w)], atol=1e-6)
    assert phase[0] == pytest.approx(-270.0, abs=3.0)
    assert np.max(phase) > 0.0  # between the anti-resonance and the resonance the phase rises above 0 deg ...
    assert phase[-1] == pytest.approx(ref[-1], abs=1e-6)  # ... and the curve is not shifted for it
    assert -360.0 < phase.min()
    np.testing.assert_allclose(
        np.asarray(cp.lines["DF loop P G (SIDF)"][1].get_ydata())[0], phase[0], atol=5.0
    )  # the reset adds little phase at 1 rad/s


def test_open_loop_plot_marks_every_crossing_of_both_loops() -> None:
    plant, ctrl = _two_mass_stage()
    cp = open_loop_plot(plant, ctrl, np.geomspace(1.0, 1e5, 300))
    gain = cp.lines["BLS loop P C_BLS: gain crossovers"][0]
    np.testing.assert_allclose(gain.get_xdata(), [607.418, 1115.489, 1328.944], rtol=1e-5)
    np.testing.assert_allclose(gain.get_ydata(), 0.0)
    np.testing.assert_allclose(cp.lines["BLS loop P C_BLS: phase crossovers"][0].get_xdata(), [210.945, 1985.049],
                               rtol=1e-5)  # fmt: skip
    phase_marks = np.asarray(cp.lines["BLS loop P C_BLS: phase crossovers"][1].get_ydata())
    np.testing.assert_allclose(np.cos(np.radians(phase_marks)), -1.0, atol=1e-12)  # on -180 deg (mod 360)
    assert len(cp.lines["DF loop P G (SIDF): gain crossovers"][0].get_xdata()) == 3


def test_open_loop_plot_with_the_callers_margins_marks_the_same_crossings_without_computing_them() -> None:
    import importlib
    from unittest import mock

    margins_module = importlib.import_module("resetband.margins")  # the module: resetband.margins is the function
    plant, ctrl = _two_mass_stage()
    w = np.geomspace(1.0, 1e5, 300)
    loops = {m: margins_module.margins(plant, ctrl, m) for m in ("bls", "df")}
    computed = open_loop_plot(plant, ctrl, w)
    with mock.patch.object(margins_module, "margins", side_effect=AssertionError("computed again")):
        given = open_loop_plot(plant, ctrl, w, margins=loops)
    for name, artists in computed.lines.items():
        for a, b in zip(artists, given.lines[name], strict=True):
            np.testing.assert_array_equal(a.get_xydata(), b.get_xydata())


def test_margins_plot_marks_crossings_on_the_curve_in_hz() -> None:
    from resetband.margins import margins

    plant, ctrl = _two_mass_stage()
    m = margins(plant, ctrl, "df")
    cp = m.plot(hz=True)
    x = np.asarray(cp.lines["gain crossovers"][0].get_xdata())
    np.testing.assert_allclose(x, m.crossovers / (2 * np.pi))
    assert "Hz" in cp.axes[1].get_xlabel()
    curve_x, curve_db = (np.asarray(v) for v in cp.lines["L"][0].get_data())
    for xc in x:
        assert np.interp(xc, curve_x, curve_db) == pytest.approx(0.0, abs=1e-6)
    assert "PM" in cp.lines["gain crossovers"][0].get_label()


def test_hz_option_divides_the_frequency_axis_by_2_pi() -> None:
    w = np.array([30.0, 100.0, 300.0])
    res = SSigmaResult(omega=w, s=np.ones(3), s_q=np.ones(3), resets_per_period=np.zeros(3), amplitude=1.0)
    np.testing.assert_allclose(s_sigma_plot([res], hz=True).lines["simulated 1"][0].get_xdata(), w / (2 * np.pi))
    cp = bode_plot(cglp(160.0, 172.0, 9420.0, 0.5), w, harmonics=(), hz=True)
    np.testing.assert_allclose(cp.lines["SIDF"][0].get_xdata(), w / (2 * np.pi))
    assert "Hz" in cp.axes[1].get_xlabel()
    from resetband.search import LinearRangeResult

    lr = LinearRangeResult(w, np.ones(3), np.ones(3), np.zeros(3), np.ones(3, bool), 300.0, 200.0, 1e-5, 1.0)
    fig = lr.plot(hz=True)
    np.testing.assert_allclose(fig.axes[0].lines[0].get_xdata(), w / (2 * np.pi))
    assert "Hz" in fig.axes[0].get_xlabel()


def test_sine_from_hz_is_the_sine_at_2_pi_f() -> None:
    s = Sine.from_hz(1e-3, 6.4, phase=0.5)
    assert s == Sine(1e-3, 2 * np.pi * 6.4, 0.5)
    assert s.freq_hz == pytest.approx(6.4)
    with pytest.raises(InvalidParameterError, match="freq_hz"):
        Sine.from_hz(1e-3, -1.0)


def test_laws_get_distinct_colours_and_shapes_so_that_identical_curves_stay_visible() -> None:
    import matplotlib.colors as mcolors

    from resetband.loop import SSigmaResult
    from resetband.plotting import s_sigma_plot

    w = np.array([10.0, 100.0])
    same = {"s": np.array([1e-3, 1e-1]), "s_q": np.array([1e-3, 1e-1]), "resets_per_period": np.zeros(2)}
    curves = [SSigmaResult(omega=w, amplitude=1e-3, label=f"law {k}", **same) for k in range(9)]  # one curve
    cp = s_sigma_plot(curves, resets=True)
    lines = [cp.lines[f"law {k}"][0] for k in range(9)]
    colours = {mcolors.to_hex(ln.get_color()) for ln in lines}
    assert len(colours) == 9, "no two laws share a colour"
    assert mcolors.to_hex("C7") not in colours, "grey is the reference curves' colour"
    assert len({ln.get_marker() for ln in lines}) == 9
    assert all(ln.get_markerfacecolor() == "none" for ln in lines), "hollow markers show the curves below"
    sizes = [ln.get_markersize() for ln in lines]
    assert sizes == sorted(sizes, reverse=True), "earlier curves drawn larger, so a later one does not hide them"
    assert sizes[0] > sizes[-1]
    a = cp.axes[0]
    assert a.get_legend().get_bbox_to_anchor().x0 >= a.get_window_extent().x1 - 1, "the legend is outside the data"
