"""An axis drawn in a few calls: ticks, tick labels, grid, offset text and label without ``Tick`` objects.

Matplotlib draws each tick of an axis as five artists (two marks, a grid line, two labels) created and
styled one by one; in murkit's figures (13 panels of lines) that was 70 % of drawing a figure (decision 020,
session 6). :class:`LightAxis` draws the same marks for one axis of an ``Axes`` at draw time from the axis'
own locator and formatter (so the tick positions, the labels, the offset text such as ``1e-6`` and the
autoscaled limits are matplotlib's): all tick marks as one marker line, all grid lines as one line broken
by NaN, one text per visible tick label, and the axis' own label and offset text placed where matplotlib
places them (tick size, pads and fonts from ``rcParams``). :func:`light_axes` puts two of them on an
``Axes`` in place of its ``xaxis`` and ``yaxis`` drawing.
"""

from __future__ import annotations

from typing import Any

import matplotlib as mpl
import numpy as np
from matplotlib import lines as mlines
from matplotlib import transforms as mtransforms
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.axis import Axis, XAxis
from matplotlib.markers import MarkerStyle
from matplotlib.text import Text

_POINTS = 1.0 / 72.0  # inch per point
_TICKDOWN, _TICKLEFT = 3, 0  # matplotlib.markers.TICKDOWN, TICKLEFT: the marks of ticks pointing out
_IN_VIEW_RTOL = 1e-10  # a tick this close to the view's ends (relative to its span) is drawn, as matplotlib's


class LightAxis(Artist):
    """One axis' marks drawn by a single artist (see the module docstring).

    Parameters
    ----------
    axis : matplotlib.axis.Axis
        ``ax.xaxis`` or ``ax.yaxis``; it is hidden, its locator, formatter, label and offset text are used.
    tick_labels : bool
        Draw the tick labels, the offset text and the axis label (False for the inner panels of a column of
        panels that share the x axis, as ``label_outer`` does).
    grid : bool
        Draw grid lines at the ticks.
    grid_linewidth : float, optional
        Line width of the grid, points (default ``rcParams["grid.linewidth"]``).
    """

    zorder = 1.5  # where matplotlib draws an axis below the lines (axes.axisbelow: "line")

    def __init__(
        self, axis: Axis, *, tick_labels: bool = True, grid: bool = False, grid_linewidth: float | None = None
    ) -> None:
        super().__init__()
        self._axis = axis
        self._x = isinstance(axis, XAxis)
        self._tick_labels = tick_labels
        ax = axis.axes
        fig = ax.get_figure(root=False)
        assert fig is not None  # an Axes made by Figure.subplots
        self.set_figure(fig)
        self.axes = ax
        key = "xtick" if self._x else "ytick"
        rc: Any = mpl.rcParams
        self._size = float(rc[f"{key}.major.size"])
        self._pad = self._size + float(rc[f"{key}.major.pad"])  # ticks "out": the label clears the mark
        colour = rc[f"{key}.labelcolor"]
        self._label_colour = rc[f"{key}.color"] if colour == "inherit" else colour
        self._label_size = rc[f"{key}.labelsize"]
        frame = ax.get_xaxis_transform() if self._x else ax.get_yaxis_transform()
        self._frame = frame
        self._marks = mlines.Line2D(
            [], [], linestyle="None", marker=MarkerStyle(_TICKDOWN if self._x else _TICKLEFT),
            markersize=self._size, markeredgewidth=float(rc[f"{key}.major.width"]), color=rc[f"{key}.color"],
            transform=frame, clip_on=False,
        )  # fmt: skip
        self._grid = None
        if grid:
            self._grid = mlines.Line2D(
                [], [], color=rc["grid.color"], linestyle=rc["grid.linestyle"], alpha=rc["grid.alpha"],
                linewidth=float(rc["grid.linewidth"] if grid_linewidth is None else grid_linewidth),
                transform=frame,
            )  # fmt: skip
            self._grid.set_clip_path(ax.patch)
        for line in (self._marks, self._grid):
            if line is not None:
                line.set_figure(fig)
                line.axes = ax
        axis.set_visible(False)

    def ticks(self) -> tuple[np.ndarray, list[str], str]:
        """The ticks in view (data units), their labels and the offset text, as matplotlib's axis has them."""
        axis = self._axis
        locs = np.asarray(axis.get_major_locator()(), dtype=float)
        formatter = axis.get_major_formatter()
        labels = formatter.format_ticks(list(locs))
        scale = axis.get_transform()
        lo, hi = np.sort(scale.transform(np.asarray(axis.get_view_interval(), dtype=float)))
        where = scale.transform(locs) if locs.size else locs
        slack = (hi - lo) * _IN_VIEW_RTOL
        keep = np.flatnonzero((where >= lo - slack) & (where <= hi + slack))
        return locs[keep], [labels[i] for i in keep], formatter.get_offset()

    def draw(self, renderer: Any) -> None:
        """Draw the marks, the grid, the labels and the axis label (called by the Axes)."""
        if not self.get_visible():
            return
        locs, labels, offset = self.ticks()
        at_edge = np.zeros_like(locs)
        self._marks.set_data((locs, at_edge) if self._x else (at_edge, locs))
        if self._grid is not None:
            ends = np.column_stack([locs, locs, np.full_like(locs, np.nan)]).ravel()
            span = np.tile([0.0, 1.0, np.nan], locs.size)
            self._grid.set_data((ends, span) if self._x else (span, ends))
            self._grid.draw(renderer)
        self._marks.draw(renderer)
        if self._tick_labels:
            self._draw_labels(renderer, locs, labels, offset)

    def _draw_labels(self, renderer: Any, locs: np.ndarray, labels: list[str], offset: str) -> None:
        """Tick labels, then the offset text and the axis label beyond them (matplotlib's placement)."""
        fig = self.get_figure(root=True)
        assert fig is not None
        dpi = fig.dpi
        ax = self._axis.axes
        shift = mtransforms.ScaledTranslation(
            0.0 if self._x else -self._pad * _POINTS, -self._pad * _POINTS if self._x else 0.0, fig.dpi_scale_trans
        )  # fmt: skip
        where = self._frame + shift
        boxes = []
        for loc, text in zip(locs, labels, strict=True):
            x, y = (loc, 0.0) if self._x else (0.0, loc)
            label = Text(
                x, y, text, fontsize=self._label_size,
                color=self._label_colour, transform=where,
                horizontalalignment="center" if self._x else "right",
                verticalalignment="top" if self._x else "center_baseline",
            )  # fmt: skip
            label.set_figure(fig)
            label.draw(renderer)
            boxes.append(label.get_window_extent(renderer))
        spine = ax.spines.get("bottom" if self._x else "left", ax).get_window_extent(renderer)
        box = mtransforms.Bbox.union([*boxes, spine])
        pad = self._axis.OFFSETTEXTPAD * dpi / 72.0
        label_pad = self._axis.labelpad * dpi / 72.0
        offset_text, name = self._axis.offsetText, self._axis.label
        offset_text.set_text(offset)
        if self._x:
            offset_text.set_position((offset_text.get_position()[0], box.y0 - pad))
            name.set_position((name.get_position()[0], box.y0 - label_pad))
        else:
            offset_text.set_position((offset_text.get_position()[0], ax.bbox.ymax + pad))
            name.set_position((box.x0 - label_pad, name.get_position()[1]))
        if offset:
            offset_text.draw(renderer)
        if name.get_text():
            name.draw(renderer)


def light_axes(ax: Axes, *, x_labels: bool = True, grid: bool = True, grid_linewidth: float = 0.3) -> None:
    """Draw both axes of ``ax`` with :class:`LightAxis` (its own ``xaxis``/``yaxis`` are hidden).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Labels set with ``ax.set_xlabel``/``set_ylabel`` are drawn; call this after ``subplots``.
    x_labels : bool
        Draw the x tick labels and label (False for the inner panels of a shared column).
    grid : bool
        Grid lines at the ticks of both axes.
    grid_linewidth : float
        Their width, points.
    """
    ax.add_artist(LightAxis(ax.xaxis, tick_labels=x_labels, grid=grid, grid_linewidth=grid_linewidth))
    ax.add_artist(LightAxis(ax.yaxis, grid=grid, grid_linewidth=grid_linewidth))
