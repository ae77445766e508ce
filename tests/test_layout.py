"""The figures' layout (resetband._layout): every label, title and outside legend inside the figure and clear of
the neighbouring axes, the same layout on every draw, and log axes that make only the major ticks they draw
(the minor ones: tests/test_ticks.py)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import io

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.transforms import Bbox

from resetband import _layout, examples, plotting
from resetband.signals import Sine

MASS = examples.mass()
W = np.geomspace(1.0, 1e5, 200)


pytestmark = pytest.mark.usefixtures("close_figures")


def _two_columns() -> plotting.ControlPlot:
    run = MASS.loop().simulate(Sine(5e-3, 50.0), 0.3, window_start=0.2)
    return plotting.time_responses_plot({"ideal, a long title": run, "quantized": run, "third": run}, ncols=2)


def _s_sigma() -> plotting.ControlPlot:
    lp = MASS.loop()
    curves = [lp.s_sigma(np.geomspace(20.0, 2000.0, 4), MASS.amplitude, label=f"a long legend label {k}")
              for k in range(2)]  # fmt: skip
    return plotting.s_sigma_plot(curves, resets=True)


def _titled() -> plotting.ControlPlot:
    cp = plotting.open_loop_plot(MASS.plant, MASS.controller, W)
    cp.set_title("the open loop, with a figure title")
    return cp


MAKERS = {
    "open loop": lambda: plotting.open_loop_plot(MASS.plant, MASS.controller, W),
    "open loop with a figure title": _titled,
    "S_sigma and resets": _s_sigma,
    "two columns with titles": _two_columns,
}


def _drawn(cp: plotting.ControlPlot) -> FigureCanvasAgg:
    canvas = FigureCanvasAgg(cp.figure)
    canvas.draw()
    return canvas


def _boxes(a: matplotlib.axes.Axes) -> list[Bbox]:
    """What the axes draws outside its frame: each axis (its drawn tick labels and its label), title, legend."""
    boxes = [axis.get_tightbbox() for axis in (a.xaxis, a.yaxis)]
    boxes += [a.title.get_window_extent()] if a.title.get_text() else []
    if a.get_legend() is not None:
        boxes.append(a.get_legend().get_window_extent())
    return [b for b in boxes if b is not None]


@pytest.mark.parametrize("name", MAKERS)
def test_every_label_title_and_outside_legend_lies_inside_the_figure(name: str) -> None:
    cp = MAKERS[name]()
    assert isinstance(cp.figure.get_layout_engine(), _layout.GridLayout)
    fig = _drawn(cp).figure
    for a in (a for a in cp.axes if a.get_visible()):
        for box in _boxes(a):
            assert Bbox.union([box, fig.bbox]).bounds == fig.bbox.bounds


def test_the_figure_title_lies_above_every_axes_and_inside_the_figure() -> None:
    cp = MAKERS["open loop with a figure title"]()
    fig = _drawn(cp).figure
    title = next(t for t in fig.texts if t.get_text() == "the open loop, with a figure title").get_window_extent()
    assert title.y1 <= fig.bbox.y1
    for a in cp.axes:
        assert all(box.y1 <= title.y0 for box in [a.get_window_extent(), *_boxes(a)])


@pytest.mark.parametrize("name", MAKERS)
def test_no_label_title_or_legend_overlaps_another_axes(name: str) -> None:
    cp = MAKERS[name]()
    _drawn(cp)
    shown = [a for a in cp.axes if a.get_visible()]
    for a in shown:
        for other in (o for o in shown if o is not a):
            frame = other.get_window_extent()
            for box in _boxes(a):
                assert not box.overlaps(frame), (a.get_title(), other.get_title())


def test_a_figure_drawn_twice_is_laid_out_the_same() -> None:
    cp = MAKERS["two columns with titles"]()
    first = [a.get_position().bounds for a in cp.axes]
    buf = io.BytesIO()
    cp.figure.savefig(buf, format="png")
    assert [a.get_position().bounds for a in cp.axes] != first  # laid out at the draw
    laid_out = [a.get_position().bounds for a in cp.axes]
    cp.figure.savefig(io.BytesIO(), format="png")
    assert [a.get_position().bounds for a in cp.axes] == laid_out


def test_a_log_axis_makes_only_the_ticks_inside_its_view_and_draws_the_same_pixels() -> None:
    def pixels(in_view: bool) -> tuple[np.ndarray, int]:
        with pytest.MonkeyPatch.context() as mp:
            if not in_view:
                mp.setattr(_layout, "log_ticks", lambda axis: None)
            cp = MAKERS["open loop"]()
            image = np.asarray(_drawn(cp).buffer_rgba()).copy()
            made = sum(len(a.xaxis.majorTicks) for a in cp.axes)
        return image, made

    clipped, made_clipped = pixels(True)
    full, made_full = pixels(False)
    assert np.array_equal(clipped, full)
    assert made_clipped < made_full
    ax = MAKERS["open loop"]().axes[0]
    FigureCanvasAgg(ax.figure).draw()
    locs = ax.xaxis.get_major_locator()()
    low, high = ax.get_xlim()
    assert locs.size
    assert np.all((locs >= low * (1 - 1e-9)) & (locs <= high * (1 + 1e-9)))
