"""Designs over a plant set: the CgLp-PID designed on the nominal member and judged on every member (worst margins
equal to the per-plant calls, unstable members named in a warning); shape_loop's notches widened to cover a
resonance moving +-10 % over 9 positions of the flexible stage, stable on all of them."""

from __future__ import annotations

import math

import numpy as np
import pytest

import resetband as rb
from resetband import examples
from resetband.errors import UnstableDesignWarning
from resetband.robust_design import SetDesign, widen_notch

STAGE = rb.examples.stage()
FLEX = examples.flexible()


def stage_gain(k: float) -> rb.StateSpace:
    return rb.tf([3.038e4 * k], [1.0, 0.7413, 243.3])


def flexible_at(x: float) -> tuple[np.ndarray, np.ndarray]:
    """``(num, den)`` of the flexible stage with its collocated antiresonance/resonance pair moved by the factor
    ``1 + x``: 2 kg, 300/420 Hz, a 1.1 kHz mode, damping 0.01 (written out here from examples.FLEXIBLE's
    description)."""
    m, z = 2.0, 0.01
    wa, wr, wn = 2 * math.pi * 300.0 * (1 + x), 2 * math.pi * 420.0 * (1 + x), 2 * math.pi * 1100.0
    num = np.polymul([1 / wa**2, 2 * z / wa, 1.0], [wn**2])
    den = np.polymul(np.polymul([m, 0.0, 0.0], [1 / wr**2, 2 * z / wr, 1.0]), [1.0, 2 * z * wn, wn**2])
    return num, den


SHIFTS = np.linspace(-0.1, 0.1, 9)
POSITIONS = rb.PlantSet([rb.tf(*flexible_at(x)) for x in SHIFTS])


def test_a_set_design_is_the_nominal_design_judged_on_every_member() -> None:
    plants = rb.PlantSet({"soft": stage_gain(0.8), "mid": stage_gain(1.0), "stiff": stage_gain(1.25)})
    d = rb.design_cglp_pid(plants, 2 * math.pi * 150, 45.0)
    assert isinstance(d, SetDesign)
    nominal = rb.design_cglp_pid(stage_gain(1.0), 2 * math.pi * 150, 45.0)
    assert d.params == nominal.params
    assert d.budget == nominal.budget
    per_plant = [rb.margins(p, d.controller) for p in plants]
    assert d.df_margins.phase_margin == min(m.phase_margin for m in per_plant)
    assert d.df_margins.modulus_margin == min(m.modulus_margin for m in per_plant)
    assert d.stable is True
    assert "worst DF phase margin" in str(d)


def test_a_design_unstable_on_some_members_warns_naming_them() -> None:
    plants = rb.PlantSet({"ok": stage_gain(1.0), "flipped": stage_gain(-1.0)}, nominal="ok")
    with pytest.warns(UnstableDesignWarning, match=r"unstable on 1 of 2 plants \['flipped'\]"):
        d = rb.design_cglp_pid(plants, 2 * math.pi * 150, 45.0)
    assert d.unstable == ["flipped"]
    assert d.stable is False


def _depth(omega: float, zz: float, zp: float, w: np.ndarray) -> np.ndarray:
    x = w / omega
    return np.sqrt(((1 - x**2) ** 2 + (2 * zz * x) ** 2) / ((1 - x**2) ** 2 + (2 * zp * x) ** 2))


def test_widened_notches_cover_the_spread_as_deeply_as_the_nominal_notch_with_the_fewest_copies() -> None:
    nominal = rb.notch(2639.0, 0.01, 0.23)
    lo, hi = 2375.0, 2903.0
    wide = widen_notch(nominal, (lo, hi))
    w = np.geomspace(lo, hi, 2001)
    depth = np.prod([_depth(f.params["omega"], 0.01, 0.23, w) for f in wide], axis=0)
    assert depth.max() <= 0.01 / 0.23
    fewer = np.geomspace(lo, hi, len(wide) - 1)
    assert np.prod([_depth(c, 0.01, 0.23, w) for c in fewer], axis=0).max() > 0.01 / 0.23
    assert wide[0].params["omega"] == pytest.approx(lo)
    assert widen_notch(nominal, (2639.0, 2639.0)) == [nominal]


def test_shape_loop_on_a_moving_resonance_widens_its_notch_and_is_stable_on_every_position() -> None:
    d = rb.shape_loop(POSITIONS, FLEX.omega_c, 60.0, 0.5, fs=FLEX.fs, delay=FLEX.delay)
    # the notches shaped on the nominal position alone leave the low positions unstable
    on_nominal_only = rb.shape_loop(POSITIONS.nominal, FLEX.omega_c, 60.0, 0.5, fs=FLEX.fs, delay=FLEX.delay)
    assert rb.margins(POSITIONS, on_nominal_only.controller, "bls").unstable == [0, 1, 2]
    assert isinstance(d, SetDesign)
    assert d.stable is True
    assert d.bls_margins.verdict == "stable on all 9 plants"
    (moved,) = d.widened
    centres = [f.params["omega"] for f in moved.widened]
    # each position's resonance: the pole pair near 2 pi 420 Hz of its model, found independently
    resonances = [
        min(abs(r) for r in np.roots(flexible_at(x)[1]) if abs(abs(r) / (2 * math.pi * 420 * (1 + x)) - 1) < 0.05)
        for x in SHIFTS
    ]
    assert min(centres) <= min(resonances) * 1.01
    assert max(centres) >= max(resonances) * 0.99
    assert d.design.budget["total"] + 180 == pytest.approx(60.0, abs=1e-6)
