"""The layout of resetband's figures: a grid of axes placed in one pass, with room for what sits outside each axes
(tick labels, axis labels, its title, a legend to its right).

matplotlib's constrained layout measures every axes twice before the figure is drawn, and each measure of an axis
updates its ticks (locators, formatters, text extents; on a log axis dozens of minor ticks): a quarter to a half
of the time spent drawing a figure. :class:`GridLayout` measures once, and only what can lie outside: the y axes,
the x axes with tick labels or a label (an inner axes of a shared x axis has neither), titles and legends; the
figure is drawn with the ticks the measure made. It starts each time from the same subplot parameters, so that a
figure drawn twice (``savefig``) is laid out the same both times.

It also gives each log axis the cheaper ticks of :mod:`resetband._ticks`: only those in view, and the unlabelled
minor ones drawn as three lines instead of one ``Tick`` each.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.layout_engine import ConstrainedLayoutEngine, LayoutEngine
from matplotlib.transforms import Bbox

from ._ticks import log_ticks

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["PAD", "GridLayout"]

#: Space (inches) kept between the decorations and the figure's edges, and between neighbouring axes.
PAD = 0.08
#: The subplot parameters the measure starts from (matplotlib's defaults).
_START = {"left": 0.125, "right": 0.9, "bottom": 0.11, "top": 0.88, "wspace": 0.2, "hspace": 0.2}


def _decorations(a: Axes) -> list[Bbox]:
    """The boxes (display units) of what ``a`` draws outside its frame: the y axis, the x axis where it has tick
    labels or a label, the title, the legend and texts."""
    boxes = [a.yaxis.get_tightbbox(for_layout_only=True)]
    shown = a.xaxis.get_tick_params()
    if shown.get("labelbottom") or shown.get("labeltop") or a.xaxis.label.get_text():
        boxes.append(a.xaxis.get_tightbbox(for_layout_only=True))
    boxes += [t.get_window_extent() for t in (a.title, *a.texts) if t.get_visible() and t.get_text()]
    legend = a.get_legend()
    if legend is not None and legend.get_visible():
        boxes.append(legend.get_window_extent())
    return [b for b in boxes if b is not None and b.width > 0 and b.height > 0]


class GridLayout(LayoutEngine):
    """Places the axes of one grid (``plt.subplots``) with room around each for its decorations, measured once
    (see the module); a figure whose axes are not one grid gets matplotlib's constrained layout."""

    _adjust_compatible = True
    _colorbar_gridspec = True

    def execute(self, fig: Figure) -> None:
        """Lays out ``fig``: the outer margins fit the outermost decorations, the gaps between rows and columns the
        largest decorations that meet there, plus :data:`PAD`."""
        axes = [a for a in fig.axes if a.get_visible() and a.get_subplotspec() is not None]
        grids = {id(a.get_subplotspec().get_gridspec()) for a in axes}
        if len(grids) != 1:
            ConstrainedLayoutEngine().execute(fig)
            return
        nrows, ncols = axes[0].get_subplotspec().get_gridspec().get_geometry()
        for a in axes:
            log_ticks(a.xaxis)
            log_ticks(a.yaxis)
        fig.subplots_adjust(**_START)
        left, right, top, bottom = np.zeros(ncols), np.zeros(ncols), np.zeros(nrows), np.zeros(nrows)
        for a in axes:
            spec, frame = a.get_subplotspec(), a.get_window_extent()
            outer = Bbox.union([frame, *_decorations(a)])
            c0, c1, r0, r1 = spec.colspan.start, spec.colspan.stop - 1, spec.rowspan.start, spec.rowspan.stop - 1
            left[c0] = max(left[c0], frame.x0 - outer.x0)
            right[c1] = max(right[c1], outer.x1 - frame.x1)
            top[r0] = max(top[r0], outer.y1 - frame.y1)
            bottom[r1] = max(bottom[r1], frame.y0 - outer.y0)
        suptitle: Any = getattr(fig, "_suptitle", None)  # as constrained layout finds it: no public accessor
        if suptitle is not None and suptitle.get_visible() and suptitle.get_text():
            top[0] += fig.bbox.y1 - suptitle.get_window_extent().y0  # from the figure's top edge to its bottom
        pad = PAD * fig.dpi
        width, height = fig.bbox.width, fig.bbox.height
        wgap = (right[:-1] + left[1:]).max(initial=0.0) + pad
        hgap = (bottom[:-1] + top[1:]).max(initial=0.0) + pad
        x0, x1 = (left[0] + pad) / width, 1.0 - (right[-1] + pad) / width
        y0, y1 = (bottom[-1] + pad) / height, 1.0 - (top[0] + pad) / height
        axes_width = ((x1 - x0) * width - (ncols - 1) * wgap) / ncols
        axes_height = ((y1 - y0) * height - (nrows - 1) * hgap) / nrows
        if axes_width <= 0 or axes_height <= 0:  # no room left for the data: keep the start
            return
        fig.subplots_adjust(left=x0, right=x1, bottom=y0, top=y1, wspace=wgap / axes_width,
                            hspace=hgap / axes_height)  # fmt: skip
