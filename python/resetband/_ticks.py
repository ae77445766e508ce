"""The ticks of resetband's log axes: what matplotlib draws, made for less (:func:`log_ticks`, applied by
:class:`~resetband._layout.GridLayout` before each draw).

matplotlib makes a ``Tick`` for every value a locator returns: two marker lines, a grid line and two texts, each
set up from rcParams and the first tick's properties (a deep copy of the marker path per line). A log axis over
four decades has about 40 minor ticks, each unlabelled; making them was a quarter of the time of a Bode figure.

- :class:`InView`: only the ticks inside the axis's view. A log locator returns a decade beyond each end of the
  view, which are never drawn: about half of a log axis's ticks.
- :class:`MinorTicks`: the unlabelled minor ticks of a log axis drawn as three lines (the grid lines, the ticks
  on each side), each a copy of the axis's first minor tick's line with one vertex per tick, in place of one
  ``Tick`` per value. The same pixels (tests/test_ticks.py compares them with matplotlib's own ticks).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.artist import Artist
from matplotlib.lines import Line2D
from matplotlib.ticker import Locator, LogLocator, NullLocator

if TYPE_CHECKING:
    from matplotlib.axis import Axis
    from matplotlib.backend_bases import RendererBase

__all__ = ["InView", "MinorTicks", "log_ticks"]


class InView(Locator):
    """The ticks of ``base`` that lie in the axis's view (as matplotlib draws them: in the axis's scale, with a
    margin of 1e-9 of the view, ten times matplotlib's), ``base`` for everything else."""

    def __init__(self, base: Locator) -> None:
        self.base = base

    def set_axis(self, axis: Axis) -> None:
        super().set_axis(axis)
        self.base.set_axis(axis)

    def __call__(self) -> np.ndarray:
        locs = np.asarray(self.base())
        scale, lo, hi = _view(self.axis)
        at = scale.transform(locs)
        margin = 1e-9 * (hi - lo)
        return locs[(at >= lo - margin) & (at <= hi + margin)]

    def tick_values(self, vmin: float, vmax: float) -> Any:
        return self.base.tick_values(vmin, vmax)

    def view_limits(self, vmin: float, vmax: float) -> Any:
        return self.base.view_limits(vmin, vmax)

    def nonsingular(self, v0: float, v1: float) -> Any:
        return self.base.nonsingular(v0, v1)

    def set_params(self, **kwargs: Any) -> None:
        self.base.set_params(**kwargs)


def _view(axis: Axis) -> tuple[Any, float, float]:
    """The transform of ``axis``'s scale and its view's ends in that scale, lowest first."""
    scale = axis.get_transform()
    lo, hi = np.sort(scale.transform(np.asarray(axis.get_view_interval(), dtype=float)))
    return scale, float(lo), float(hi)


class _Drawn(NullLocator):
    """The minor locator of an axis whose minor ticks :class:`MinorTicks` draw: none for matplotlib. Shared axes
    share it (matplotlib shares their locators); each axis has its own :class:`MinorTicks`."""

    def __init__(self, base: InView) -> None:
        self.base = base


class MinorTicks(Artist):
    """The minor ticks of ``axis`` at the values of ``locator``: its grid lines and its tick lines on both sides,
    drawn as matplotlib draws them (see the module), none of them labelled.

    Parameters
    ----------
    axis
        A log x or y axis.
    locator
        The axis's minor locator (an :class:`InView` of its ``LogLocator``).
    """

    def __init__(self, axis: Axis, locator: Locator) -> None:
        super().__init__()
        self.axis = axis
        self.locator = locator
        self.lines: list[Line2D] = []
        self.set_in_layout(False)  # tick lines lie outside the axes, as matplotlib's, which are not laid out either
        self.set_zorder(axis.get_zorder())  # drawn among the artists where the axis is

    def refresh(self) -> None:
        """Copies the lines of the axis's first minor tick (its style now: grid, tick parameters) with one vertex per
        value in view (two per grid line, ``nan`` between them); the zorder is the axis's."""
        axis, first = self.axis, self.axis.minorTicks[0]
        locs = _minor_locs(axis, self.locator)
        self.lines = []
        for proto, across in ((first.gridline, None), (first.tick1line, 0.0), (first.tick2line, 1.0)):
            if not proto.get_visible() or not locs.size:
                continue
            if across is None:  # from 0 to 1 across the axes at each value
                pos = np.column_stack([locs, locs, np.full_like(locs, np.nan)]).ravel()
                cross = np.tile([0.0, 1.0, np.nan], locs.size)
            else:
                pos, cross = locs, np.full_like(locs, across)
            line = Line2D([], [])
            line.update_from(proto)  # style, transform and clipping, as matplotlib copies the first tick's
            line.set_figure(proto.get_figure(root=False))
            line.set_data(*((pos, cross) if axis.axis_name == "x" else (cross, pos)))
            self.lines.append(line)
        self.set_zorder(axis.get_zorder())

    def draw(self, renderer: RendererBase) -> None:
        """Updates the lines (:meth:`refresh`: the view and the axes' size are final now, as for matplotlib's
        ticks) and draws them."""
        if not self.get_visible() or not self.axis.get_visible():
            return
        self.refresh()
        renderer.open_group("minor ticks", gid=self.get_gid())
        for line in self.lines:
            line.draw(renderer)
        renderer.close_group("minor ticks")
        self.stale = False


def _minor_locs(axis: Axis, locator: Locator) -> np.ndarray:
    """The values of ``locator`` that ``axis`` gives minor ticks: with ``remove_overlapping_locs``, none within
    1e-5 of the view (in the axis's scale) of a major tick, as ``Axis.get_minorticklocs`` leaves them."""
    locs = np.asarray(locator(), dtype=float)
    if axis.remove_overlapping_locs and locs.size:
        scale, lo, hi = _view(axis)
        major = scale.transform(np.asarray(axis.get_major_locator()(), dtype=float))
        near = np.abs(scale.transform(locs)[:, None] - major[None, :]) <= 1e-5 * (hi - lo)
        locs = locs[~near.any(axis=1)]
    return locs


def _unlabelled(axis: Axis, locator: Locator) -> bool:
    """Whether the minor formatter of ``axis`` labels none of the minor ticks at ``locator``'s values."""
    return not any(axis.get_minor_formatter().format_ticks(_minor_locs(axis, locator)))


def log_ticks(axis: Axis) -> None:
    """Gives a log ``axis`` :class:`InView` locators and, while its minor ticks are unlabelled (more than a decade
    in view), a :class:`MinorTicks` in their place. The default-locator flags stay: a new scale replaces the
    locators as it would matplotlib's, and the :class:`MinorTicks` goes with them. Applied again, it changes
    nothing."""
    defaults = axis.isDefault_majloc, axis.isDefault_minloc
    if isinstance(axis.get_major_locator(), LogLocator):
        axis.set_major_locator(InView(axis.get_major_locator()))
    minor = axis.get_minor_locator()
    if isinstance(minor, LogLocator):
        minor = InView(minor)
        axis.set_minor_locator(minor)
    if isinstance(minor, _Drawn) and not _unlabelled(axis, minor.base):  # zoomed in to labelled minor ticks
        minor = minor.base
        axis.set_minor_locator(minor)
    elif isinstance(minor, InView) and axis.get_scale() == "log" and _unlabelled(axis, minor):
        minor = _Drawn(minor)
        axis.set_minor_locator(minor)
    mine = [a for a in axis.axes.artists if isinstance(a, MinorTicks) and a.axis is axis]
    for artist in mine:
        if not isinstance(minor, _Drawn) or artist.locator is not minor.base:
            artist.remove()  # matplotlib's ticks again, or a new locator (a new scale, set_minor_locator)
    if isinstance(minor, _Drawn) and not any(a.locator is minor.base for a in mine):
        drawn = MinorTicks(axis, minor.base)
        axis.axes.add_artist(drawn)
        drawn.set_clip_path(None)  # add_artist clips to the axes; its lines keep the ticks' own clipping
    axis.isDefault_majloc, axis.isDefault_minloc = defaults
