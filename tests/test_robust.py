"""Analyses over a plant set: every worst-case value equals the extreme of the per-plant calls, the member is
named, warnings and errors carry its label; sweeps, S_sigma and law comparisons over a set equal the single runs
of each plant bit for bit; and the flexible stage whose resonance moves +-10 % over 9 positions."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import resetband as rb
from resetband.robust import LoopSet, SetMargins, SetRule

MASS = rb.examples.mass()
STAGE = rb.examples.stage()


def stage_gain(k: float) -> rb.StateSpace:
    return rb.tf([3.038e4 * k], [1.0, 0.7413, 243.3])


def flexible(f_res_hz: float, m: float = 1.0, zeta: float = 0.02) -> rb.StateSpace:
    """A moving mass ``1 / (m s^2)`` with a non-collocated resonance ``w_r^2 / (s^2 + 2 zeta w_r s + w_r^2)``
    above the mass example's 150 Hz crossover."""
    wr = 2 * math.pi * f_res_hz
    return rb.tf([wr**2], np.polymul([m, 0.0, 0.0], [1.0, 2 * zeta * wr, wr**2]))


GAINS = rb.PlantSet([stage_gain(k) for k in (0.8, 1.0, 1.25)], labels=["soft", "mid", "stiff"])
POSITIONS = rb.PlantSet([flexible(1500.0 * (1 + x)) for x in np.linspace(-0.1, 0.1, 9)])


def test_margins_over_a_set_are_the_extremes_of_the_per_plant_margins() -> None:
    res = rb.margins(GAINS, STAGE.controller)
    assert isinstance(res, SetMargins)
    single = [rb.margins(p, STAGE.controller) for p in (stage_gain(0.8), stage_gain(1.0), stage_gain(1.25))]
    for got, want in zip(res, single, strict=True):
        np.testing.assert_array_equal(got.crossovers, want.crossovers)
        assert got.peak_sensitivity == want.peak_sensitivity
    pms = [m.phase_margin for m in single]
    assert res.phase_margin == min(pms)
    assert res.phase_margin_plant == GAINS.labels[int(np.argmin(pms))]
    gms = [m.gain_margin for m in single]
    assert res.gain_margin == gms[int(np.argmin(np.abs(gms)))]
    assert res.modulus_margin == min(m.modulus_margin for m in single)
    assert res.peak_sensitivity == max(m.peak_sensitivity for m in single)
    assert res["mid"].crossover == single[1].crossover
    assert "worst phase margin" in str(res)


def test_the_set_is_stable_only_if_every_member_is_and_the_failing_ones_are_named() -> None:
    assert rb.margins(GAINS, STAGE.controller, "bls").stable is True
    # negative gain: positive feedback, a real closed-loop pole in the right half-plane
    mixed = rb.PlantSet({"ok": stage_gain(1.0), "flipped": stage_gain(-1.0), "ok2": stage_gain(1.25)})
    res = rb.margins(mixed, STAGE.controller, "bls")
    single = [rb.margins(p, STAGE.controller, "bls").stable for p in mixed]
    assert single == [True, False, True]
    assert res.stable is False
    assert res.unstable == ["flipped"]
    assert res.worst_plant == "flipped"
    assert res.verdict.startswith("unstable on 1 of 3 plants ['flipped']")


def test_sampled_and_hbeta_verdicts_over_a_set_name_the_failing_member() -> None:
    mixed = rb.PlantSet({"ok": stage_gain(1.0), "flipped": stage_gain(-1.0)})
    sampled = rb.sampled_stability(mixed, STAGE.controller, 1e4)
    assert [v.stable for v in sampled] == [rb.sampled_stability(p, STAGE.controller, 1e4).stable for p in mixed]
    assert sampled.unstable == ["flipped"]
    assert sampled.verdict.startswith("unstable on 1 of 2 plants ['flipped']: Sampled BLS loop")
    proof = rb.hbeta(mixed, STAGE.controller)
    assert proof.stable is False
    assert proof.unstable == ["flipped"]
    assert proof["ok"].stable == rb.hbeta(stage_gain(1.0), STAGE.controller).stable


def test_the_band_over_a_set_is_the_largest_per_plant_band() -> None:
    args = (30e-6, 50.0, 10e-9)
    res = rb.delta_lemma2(GAINS, STAGE.controller, *args, k=2.0)
    assert isinstance(res, SetRule)
    single = [rb.delta_lemma2(p, STAGE.controller, *args, k=2.0).delta for p in GAINS]
    assert res.delta == max(single)
    assert float(res) == max(single)
    assert res.plant == GAINS.labels[int(np.argmax(single))]


def test_a_member_error_names_the_member() -> None:
    bad = rb.PlantSet({"ok": stage_gain(1.0), "unstable": stage_gain(-1.0)})
    with pytest.raises(rb.UnstableLoopError, match="plant 'unstable' of the set"):
        rb.delta_lemma2(bad, STAGE.controller, 30e-6, 50.0, 10e-9)


def test_a_member_warning_is_re_emitted_with_its_label() -> None:
    # a band asked to keep the loop linear up to the crossover: the rule warns of a limit cycle on each member
    with pytest.warns(rb.LimitCycleWarning) as caught:
        rb.delta_lemma2(GAINS, STAGE.controller, 30e-6, 900.0, 10e-9)
    assert [str(w.message).split(":")[0] for w in caught] == ["plant 'soft'", "plant 'mid'", "plant 'stiff'"]


def test_a_plant_set_sweep_equals_the_single_runs_of_each_plant_bit_for_bit() -> None:
    # mixed size classes: the 2nd-order stage plants and a 4th-order flexible one
    plants = rb.PlantSet({"a": stage_gain(0.8), "b": stage_gain(1.25), "flex": flexible(1500.0, m=1 / 3.038e4)})
    w = np.array([50.0, 200.0])
    lp = STAGE.loop()
    res = rb.sweep(lp, omega=w, amplitude=30e-6, delta=[0.0, 60e-9], plant=plants)
    assert res.dims == ("omega", "delta", "plant")
    assert res.coords["plant"].tolist() == ["a", "b", "flex"]
    for j, (label, p) in enumerate(plants.items()):
        for i, d in enumerate((0.0, 60e-9)):
            single = lp.with_(plant=p.source, reset=rb.ResetBand(d)).s_sigma(w, 30e-6)
            np.testing.assert_array_equal(res["s"][:, i, j], single.s)
            np.testing.assert_array_equal(res["resets_per_period"][:, i, j], single.resets_per_period)
        np.testing.assert_array_equal(res.sel(plant=label)["s"], res["s"][:, :, j])
    np.testing.assert_array_equal(res.reduce("plant", "max")["s"], np.max(res["s"], axis=2))


def test_loop_with_a_plant_set_is_a_set_of_loops_run_in_one_sweep() -> None:
    lp = STAGE.loop()
    loops = lp.with_(plant=GAINS)
    assert isinstance(loops, LoopSet)
    assert loops.base.plant is loops["mid"].plant
    w = np.array([50.0, 120.0])
    res = loops.s_sigma(w, 30e-6)
    assert res.dims == ("omega", "plant")
    for j, label in enumerate(GAINS.labels):
        np.testing.assert_array_equal(res["s"][:, j], loops[label].s_sigma(w, 30e-6).s)
    assert rb.sweep(loops, omega=w, amplitude=30e-6)["s"].tobytes() == res["s"].tobytes()
    runs = loops.simulate(rb.Sine(30e-6, 50.0), 0.5)
    for label in GAINS.labels:
        one = lp.with_(plant=GAINS[label]).simulate(rb.Sine(30e-6, 50.0), 0.5)
        np.testing.assert_array_equal(runs[label].e, one.e)
    assert runs.worst(lambda r: r.metrics["max_abs_e"])[1] == max(r.metrics["max_abs_e"] for r in runs)
    assert loops.with_(reset=rb.NoReset())["soft"].reset.segments[0][1] == rb.NoReset()


def test_measured_data_in_a_loop_set_is_refused_naming_the_member() -> None:
    w = np.geomspace(1.0, 1e4, 100)
    data = rb.FrequencyResponse(w, stage_gain(1.0).frequency_response(w))
    with pytest.raises(rb.InvalidParameterError, match=r"plant 'measured' of the set.*resetband\.fit"):
        STAGE.loop().with_(plant=rb.PlantSet({"model": stage_gain(1.0), "measured": data}))


def test_compare_laws_over_a_set_has_a_plant_dimension_equal_to_each_plant() -> None:
    laws = {"band": rb.ResetBand(60e-9)}
    w = [50.0, 150.0]
    res = rb.compare_laws(STAGE.loop().with_(plant=GAINS), w, 30e-6, laws)
    assert res.dims == ("omega", "law", "plant")
    for j, label in enumerate(GAINS.labels):
        one = rb.compare_laws(STAGE.loop().with_(plant=GAINS[label]), w, 30e-6, laws)
        np.testing.assert_array_equal(res["s"][:, :, j], one["s"])
    assert res.sel(plant="stiff", law="band")["s"].shape == (2,)
    import matplotlib

    matplotlib.use("Agg")
    drawn = res.plot().lines["band"][0].get_ydata()  # the worst plant at each frequency
    np.testing.assert_allclose(drawn, 20 * np.log10(np.max(res["s"][:, 2, :], axis=1)))
    matplotlib.pyplot.close("all")


def test_the_plot_draws_every_member_and_highlights_the_worst() -> None:
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    res = rb.margins(GAINS, STAGE.controller)
    cp = res.plot()
    assert set(cp.lines) == {"soft", "mid", "stiff"}
    assert matplotlib.colors.same_color(cp.lines[str(res.worst_plant)][0].get_color(), "C3")
    cp2 = rb.plotting.plant_set_plot(GAINS)
    assert cp2.lines["mid"][0].get_linestyle() == "--"
    matplotlib.pyplot.close("all")


def test_flexible_stage_margins_per_position_and_a_band_verified_on_all() -> None:
    res = rb.margins(POSITIONS, MASS.controller)
    assert POSITIONS.nominal_label == 4  # the median of a resonance moving monotonically is the middle position
    pm = res.values("phase_margin")
    assert pm.shape == (9,)
    assert res.phase_margin == pm.min()
    assert res.gain_margin == res[res.gain_margin_plant].gain_margin
    # the lowest resonance is the closest to the crossover: it sets the worst gain margin
    assert res.gain_margin_plant == 0
    rule = rb.delta_lemma2(POSITIONS, MASS.controller, MASS.amplitude, 50.0, MASS.quantizer.q, k=2.0)
    loops = MASS.loop().with_(plant=POSITIONS)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check = loops.sweep(omega=50.0, amplitude=MASS.amplitude, delta=rule.delta)
    assert check.dims == ("plant",)
    assert np.all(check["resets_per_period"] == 0)
    assert not np.any(check["diverged"])
