"""Saturation and divergence reported honestly: the per-run metrics ``saturation``, ``saturation_total`` and
``u_peak`` against counts on the recorded trajectory, the divergence bounds relative to the reference and the
actuator limit, and the flags of a saturating case (the mass example with a current limit) in results, tables,
warnings, ``compare_laws``' best law and plots."""

from __future__ import annotations

import matplotlib
import numpy as np
import pytest

import resetband as rb
from resetband.errors import DivergenceWarning, InvalidParameterError, SaturationWarning

matplotlib.use("Agg")

MASS = rb.examples.mass()
#: A current limit of 1 kN: tracking 5 mm at 3000 rad/s needs m omega^2 A = 4.5e4 N, so zero crossing sits at the
#: limit over most of the window there; at 1500 rad/s its states wind up until the requested u leaves 1e3 x 1 kN.
LIMIT, HIGH, WINDUP = 1000.0, 3000.0, 1500.0


def _counted(res: rb.SimulationResult, lo: float, hi: float, delay: int = 0) -> tuple[float, float, float]:
    """``(saturation, saturation_total, u_peak)`` counted on the trajectory: the plant receives
    ``clip(u[k - delay], lo, hi)`` (zero before), at the limit where that equals ``lo`` or ``hi``."""
    applied = np.concatenate([np.zeros(delay), res.u[: res.u.size - delay]])
    at = (np.clip(applied, lo, hi) <= lo) | (np.clip(applied, lo, hi) >= hi)
    k0 = int(np.searchsorted(res.t, res.window_start - 1e-12))
    return float(np.mean(at[k0:])), float(np.mean(at)), float(np.max(np.abs(res.u)))


@pytest.mark.parametrize(("delay", "u_limit"), [(0, (-1e4, 1e4)), (2, (-1.5e4, 1.2e4))])
def test_saturation_and_peak_u_equal_the_counts_on_the_trajectory(delay: int, u_limit: tuple[float, float]) -> None:
    loop = MASS.loop(u_limit=u_limit, delay=delay)
    res = loop.simulate(rb.Sine(5e-3, WINDUP), 0.3)
    sat, total, peak = _counted(res, *u_limit, delay)
    assert 0 < sat < 1
    assert 0 < total < 1
    assert res.saturation == pytest.approx(sat, abs=1e-15)
    assert res.saturation_total == pytest.approx(total, abs=1e-15)
    assert res.u_peak == peak


def test_without_a_limit_saturation_is_zero_and_the_peak_is_the_largest_requested_u() -> None:
    res = MASS.loop().simulate(rb.Sine(5e-3, 600.0), 0.3)
    assert (res.saturation, res.saturation_total, res.flag) == (0.0, 0.0, "")
    assert res.u_peak == np.max(np.abs(res.u))
    assert set(res.to_pandas().columns) >= {"saturation", "saturation_total", "u_peak", "diverged", "flag"}


def test_the_divergence_bound_is_relative_to_the_reference() -> None:
    # Positive feedback (the plant's sign flipped) leaves 1e3 A long before the old bound of 5 m.
    loop = rb.Loop(rb.tf([-1.0], [1.0, 0.0, 0.0]), MASS.controller, MASS.fs)
    with pytest.raises(rb.DivergenceError, match=r"\|y\| = .* exceeds 5e-3"):
        loop.simulate(rb.Sine(5e-6, 50.0), 0.5)
    with pytest.raises(rb.DivergenceError, match=r"exceeds 5e-1"):
        loop.with_(divergence_factor=1e5).simulate(rb.Sine(5e-6, 50.0), 0.5)
    with pytest.raises(rb.DivergenceError, match=r"exceeds 2e0"):
        loop.with_(divergence_bound=2.0).simulate(rb.Sine(5e-6, 50.0), 0.5)
    with pytest.raises(InvalidParameterError, match="divergence_factor"):
        loop.with_(divergence_factor=0.0)


def test_a_requested_u_far_above_the_limit_is_a_divergence_naming_u() -> None:
    loop = MASS.loop(u_limit=LIMIT)
    with pytest.raises(rb.DivergenceError, match=r"\|u\| = .* exceeds 1e6"):
        loop.simulate(rb.Sine(5e-3, WINDUP), 1.0)


def _saturating_s_sigma() -> rb.SSigmaResult:
    with pytest.warns(SaturationWarning, match=r"saturated 9\d %: omega = 3000 rad/s, amplitude = 0.005 m"):
        return MASS.loop(u_limit=LIMIT).s_sigma([50.0, HIGH], 5e-3)


def test_a_mostly_saturated_run_keeps_its_s_sigma_and_is_flagged() -> None:
    res = _saturating_s_sigma()
    assert res.saturation[1] > 0.9
    assert res.saturation[0] < 0.5
    assert np.isfinite(res.s).all()
    assert list(res.flagged) == [False, True]
    assert res.flags[0] == ""
    assert res.flags[1] == f"saturated {100 * res.saturation[1]:.0f} %"
    df = res.to_pandas()
    assert list(df["flag"]) == list(res.flags)
    assert (df["u_peak"] > LIMIT).all()
    assert (df["saturation"] == res.saturation).all()
    assert rb.loop.SSigmaResult(**{**res.__dict__, "saturation_flag": 0.99}).flags[1] == ""


def test_a_diverged_run_is_flagged_and_the_warning_names_the_run_and_u() -> None:
    pattern = r"omega = 1500 rad/s, amplitude = 0.005 m, reset = .*ZeroCrossing\(.*seed = 0.*\|u\| = .* left its bound"
    with pytest.warns(DivergenceWarning, match=pattern):
        res = MASS.loop(u_limit=LIMIT).s_sigma([50.0, WINDUP], 5e-3)
    assert list(res.diverged) == [False, True]
    assert list(res.flags) == ["", "diverged"]
    assert np.isnan(res.s[1])


def test_sweep_fields_carry_saturation_and_flags_shaped_like_s() -> None:
    laws = [rb.ZeroCrossing(), rb.ResetBand(20e-6)]
    with pytest.warns(SaturationWarning):
        res = rb.sweep(MASS.loop(u_limit=LIMIT), omega=[50.0, HIGH], amplitude=5e-3, reset=laws)
    for name in ("saturation", "saturation_total", "u_peak", "diverged"):
        assert res[name].shape == res["s"].shape
    assert res.flagged[1].all()
    assert not res.flagged[0].any()
    df = res.to_pandas()
    assert {"saturation", "saturation_total", "u_peak", "diverged", "flag"} <= set(df.columns)
    assert df["flag"].str.startswith("saturated").sum() == 2


def test_compare_laws_excludes_a_diverged_law_from_the_best_with_a_note() -> None:
    # At 300 rad/s zero crossing winds up past the bound; the band of 4 mm hardly resets and stays bounded.
    laws = {"zero crossing": rb.ZeroCrossing(), "band": rb.ResetBand(4e-3)}
    named = r"omega=300, amplitude=0.005, seed=0, reset=ZeroCrossing\(\) \(diverged at t = .*: \|u\| = "
    with pytest.warns(DivergenceWarning, match=named):
        cmp = rb.compare_laws(MASS.loop(u_limit=LIMIT), [50.0, 300.0], 5e-3, laws, references=False)
    zc = cmp.laws.index("zero crossing")
    assert cmp.diverged[:, zc].any()
    best, note = cmp.best()
    assert best == "band"
    assert note.startswith("'band': worst S_sigma ")
    assert note.endswith("excluded: 'zero crossing' (diverged at omega = 300 rad/s)")


def test_no_plotted_curve_contains_a_flagged_point() -> None:
    res = _saturating_s_sigma()
    cp = rb.plotting.s_sigma_plot([res], resets=True)
    x_bad = res.omega[res.flagged]
    marked = []
    for ax in cp.axes:
        for line in ax.get_lines():
            x, y = (np.asarray(v, dtype=float) for v in line.get_data())
            drawn = np.isin(x, x_bad) & np.isfinite(y)
            if line.get_linestyle() in ("None", "none", ""):
                marked.append(x[drawn])
                continue
            assert not drawn.any(), f"the curve {line.get_label()!r} passes through a flagged point"
    assert np.concatenate(marked).tolist() == x_bad.tolist(), "the flagged point is marked, apart from the curve"
