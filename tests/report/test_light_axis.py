"""LightAxis draws what matplotlib's own axis draws, pixel for pixel (issue 17, session 6).

Reference: matplotlib's ``Axis`` (its ``Tick`` artists, grid and label placement) on the same figure, an
independent implementation of the same drawing. Cases cover what murkit's figures meet: positive and negative
ranges, values small enough for an offset text (``1e-7``), a large constant (``+1e3`` offset), a column of
panels sharing x with inner labels hidden, an equal-aspect map (limits changed at draw time), and a panel
with a title and a legend.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from murkit.report.light_axis import light_axes

GRID_WIDTH = 0.3  # points, as murkit's figures
DPI = 150

T = np.linspace(0.0, 120.0, 400)


def _raster(fill: Callable[[Figure], list[Axes]], light: bool) -> np.ndarray:
    fig = Figure(figsize=(5.0, 4.0), dpi=DPI)
    fig.subplots_adjust(left=0.2, right=0.95, bottom=0.15, top=0.85)
    axes = fill(fig)
    for ax in axes:
        if light:
            outer = ax.get_subplotspec() is None or ax.get_subplotspec().is_last_row()
            light_axes(ax, x_labels=outer, grid_linewidth=GRID_WIDTH)
        else:
            ax.grid(True, linewidth=GRID_WIDTH)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba()).copy()


def _signs(fig: Figure) -> list[Axes]:
    ax = fig.subplots()
    ax.plot(T, 3.0 * np.sin(T / 9.0) - 1.0, label="A")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("N [m]")
    ax.legend(loc="best", fontsize="small")
    ax.set_title("Position (NED)")
    return [ax]


def _tiny(fig: Figure) -> list[Axes]:
    ax = fig.subplots()
    ax.plot(T, 4e-7 * np.cos(T / 5.0))
    ax.set_ylabel("w [m/s]")
    return [ax]


def _offset(fig: Figure) -> list[Axes]:
    ax = fig.subplots()
    ax.plot(T, 1000.0 + 1e-3 * np.sin(T))
    ax.set_ylabel("D [m]")
    return [ax]


def _shared(fig: Figure) -> list[Axes]:
    axes = list(fig.subplots(3, 1, sharex=True, squeeze=False)[:, 0])
    for k, ax in enumerate(axes):
        ax.plot(T, np.sin(T / (k + 2.0)) * 10.0**k)
        ax.axvline(60.0, color="tab:green", linestyle="--", linewidth=0.8)
        ax.set_ylabel(f"row {k}")
    axes[-1].set_xlabel("t [s]")
    return axes


def _map(fig: Figure) -> list[Axes]:
    ax = fig.subplots()
    ax.plot(np.cos(T / 20.0) * 3.0, np.sin(T / 20.0) * 1.5)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("East [m]")
    ax.set_ylabel("North [m]")
    return [ax]


@pytest.mark.parametrize("fill", [_signs, _tiny, _offset, _shared, _map], ids=lambda f: f.__name__[1:])
def test_light_axis_draws_matplotlibs_pixels(fill: Callable[[Figure], list[Axes]]) -> None:
    reference = _raster(fill, light=False)
    light = _raster(fill, light=True)
    assert reference.shape == light.shape
    differing = np.count_nonzero(np.any(reference != light, axis=-1))
    assert differing == 0, f"{differing} pixels differ"
