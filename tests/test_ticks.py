"""The log axes' ticks (resetband._ticks): the unlabelled minor ticks drawn as three lines give the pixels of
matplotlib's own ticks (every resetband figure, and plain figures with shared, log-y, styled, zoomed and re-scaled
axes), at the values matplotlib gives them, while matplotlib makes one minor Tick per axis instead of dozens."""

from __future__ import annotations

from collections.abc import Callable

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from resetband import _layout, _ticks, examples, plotting
from resetband._layout import GridLayout

pytestmark = pytest.mark.usefixtures("close_figures")

MASS = examples.mass()
W = np.geomspace(1.0, 1e5, 200)


def _pixels(fig: Figure) -> np.ndarray:
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba()).copy()


def _matplotlibs(make: Callable[[], Figure], mp: pytest.MonkeyPatch) -> np.ndarray:
    """The pixels with matplotlib's own ticks: the layout without :func:`resetband._ticks.log_ticks`."""
    with mp.context() as m:
        m.setattr(_layout, "log_ticks", lambda axis: None)
        return _pixels(make())


def _bode_shared() -> Figure:
    fig, (a, b) = plt.subplots(2, 1, sharex=True, layout=GridLayout())
    a.loglog(W, 1e4 / W**2, label="|P|")
    b.semilogx(W, -180 + 30 * np.sin(np.log(W)))
    for ax in (a, b):
        ax.grid(True, which="both", alpha=0.3)
    a.legend()
    return fig


def _styled() -> Figure:
    fig, ax = plt.subplots(layout=GridLayout())
    ax.semilogy(np.linspace(0, 1, 50), np.geomspace(1e-9, 1e-3, 50))
    ax.tick_params(which="minor", direction="in", top=True, right=True, length=4, width=1.5, color="C3")
    ax.grid(True, which="minor", color="C2", linestyle=":", alpha=0.5)
    return fig


def _no_grid() -> Figure:
    fig, ax = plt.subplots(layout=GridLayout())
    ax.loglog(W, W)
    return fig


def _few_decades() -> Figure:  # minor ticks labelled: matplotlib's ticks stay
    fig, ax = plt.subplots(layout=GridLayout())
    ax.semilogx(np.geomspace(2.0, 30.0, 20), np.arange(20.0))
    ax.grid(True, which="both")
    return fig


FIGURES: dict[str, Callable[[], Figure]] = {
    "open loop": lambda: plotting.open_loop_plot(MASS.plant, MASS.controller, W).figure,
    "S_sigma": lambda: (
        plotting.s_sigma_plot(
            [MASS.loop().s_sigma(np.geomspace(20.0, 2000.0, 5), MASS.amplitude, label="mass")], resets=True
        ).figure
    ),
    "shared Bode axes": _bode_shared,
    "log y, styled minor ticks on four sides": _styled,
    "no grid": _no_grid,
    "under a decade in view": _few_decades,
}


@pytest.mark.parametrize("name", FIGURES)
def test_the_minor_ticks_draw_the_pixels_of_matplotlibs_own(name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    make = FIGURES[name]
    ours, theirs = _pixels(make()), _matplotlibs(make, monkeypatch)
    if name.startswith("log y, styled"):
        # Translucent minor lines meeting the major ticks: matplotlib draws the minor ticks after the major ones,
        # these are drawn before them, and 8-bit blending in the other order rounds by one in a few pixels.
        diff = np.abs(ours.astype(int) - theirs.astype(int)).max(axis=2)
        assert diff.max() <= 1
        assert np.count_nonzero(diff) < 1e-4 * diff.size
    else:
        assert np.array_equal(ours, theirs)


def test_a_log_axis_makes_one_minor_tick_and_draws_one_line_vertex_per_value() -> None:
    fig = _bode_shared()
    reference = _bode_shared()
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(_layout, "log_ticks", lambda axis: None)
        FigureCanvasAgg(reference).draw()
    _pixels(fig)
    for ax, ref in zip(fig.axes, reference.axes, strict=True):
        lo, hi = ref.get_xlim()
        expected = ref.xaxis.get_minorticklocs()  # matplotlib's values (those in view are drawn), its ticks made
        expected = expected[(expected >= lo * (1 - 1e-9)) & (expected <= hi * (1 + 1e-9))]
        assert len(ref.xaxis.minorTicks) >= expected.size > 20
        assert len(ax.xaxis.minorTicks) == 1
        (drawn,) = [a for a in ax.artists if isinstance(a, _ticks.MinorTicks) and a.axis is ax.xaxis]
        grid, tick1 = drawn.lines[0], drawn.lines[1]  # the top ticks are off
        assert len(drawn.lines) == 2
        np.testing.assert_array_equal(tick1.get_xdata(), expected)
        np.testing.assert_array_equal(grid.get_xdata()[0::3], expected)
        np.testing.assert_array_equal(grid.get_ydata()[:3], [0.0, 1.0, np.nan])


def test_labelled_minor_ticks_are_matplotlibs() -> None:
    fig = _few_decades()
    _pixels(fig)
    ax = fig.axes[0]
    assert not [a for a in ax.artists if isinstance(a, _ticks.MinorTicks)]
    assert any(t.get_text() for t in ax.xaxis.get_ticklabels(minor=True))


def test_zooming_in_and_changing_the_scale_give_matplotlibs_ticks(monkeypatch: pytest.MonkeyPatch) -> None:
    def zoomed() -> Figure:
        fig = _bode_shared()
        _pixels(fig)  # drawn once with many decades in view
        fig.axes[0].set_xlim(3.0, 20.0)  # then under a decade: labelled minor ticks
        return fig

    def linear() -> Figure:
        fig = _bode_shared()
        _pixels(fig)
        for ax in fig.axes:
            ax.set_xscale("linear")
        return fig

    for make in (zoomed, linear):
        fig = make()
        assert np.array_equal(_pixels(fig), _matplotlibs(make, monkeypatch))
        assert not [a for ax in fig.axes for a in ax.artists if isinstance(a, _ticks.MinorTicks) and a.axis is ax.xaxis]


def test_log_ticks_twice_changes_nothing_and_keeps_the_default_flags() -> None:
    _, ax = plt.subplots()
    ax.loglog(W, W)
    _ticks.log_ticks(ax.xaxis)
    locator = ax.xaxis.get_minor_locator()
    _ticks.log_ticks(ax.xaxis)
    assert ax.xaxis.get_minor_locator() is locator
    assert len([a for a in ax.artists if isinstance(a, _ticks.MinorTicks)]) == 1
    assert ax.xaxis.isDefault_majloc
    assert ax.xaxis.isDefault_minloc
    ax.set_xscale("linear")  # a new scale replaces the locators, as it would replace matplotlib's defaults
    assert not isinstance(ax.xaxis.get_minor_locator(), type(locator))
