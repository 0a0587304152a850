"""Overlay figures of a comparison (PNG, matplotlib's Agg canvas; no pyplot global state).

Long series are drawn from at most :data:`OVERLAY_MAX_POINTS` points per line, reduced to min/max pairs
(:func:`murkit.results.decimate.decimate_columns`), so a peak of a 40,000-sample run stays in the figure and
drawing it costs what a short one costs.
"""

from __future__ import annotations

import io
import re

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from murkit.results.decimate import decimate_columns
from murkit.validation.compare import Comparison, SignalComparison

OVERLAY_MAX_POINTS: int = 2000
"""Most points per line of an overlay figure (1,000 min/max pairs for an axis of about 800 pixels)."""


def overlay_png(comparison: Comparison, signal: SignalComparison, *, dpi: int = 110) -> bytes:
    """PNG of one signal: simulated and measured series on the common grid, and their difference.

    Parameters
    ----------
    comparison : Comparison
        The comparison (for the time grid).
    signal : SignalComparison
        The signal to draw.
    dpi : int
        Resolution.

    Returns
    -------
    bytes
        The PNG file's content.
    """
    fig = Figure(figsize=(8.0, 5.0), layout="constrained")
    FigureCanvasAgg(fig)
    top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=[3, 1])
    unit = f" [{signal.unit}]" if signal.unit else ""
    drawn = decimate_columns(
        {
            "t": comparison.t,
            "sim": signal.sim,
            "measured": signal.measured,
            "diff": signal.sim - signal.measured,
        },
        OVERLAY_MAX_POINTS,
    )
    top.plot(drawn["t"], drawn["sim"], label="simulated", lw=1.5)
    top.plot(drawn["t"], drawn["measured"], label="measured", lw=1.2, ls="--")
    top.set_ylabel(f"{signal.signal}{unit}")
    top.legend(loc="best")
    top.grid(alpha=0.3)
    top.set_title(
        f"{signal.signal}: DTW mu = {signal.dtw.mean_distance:.4g}{unit}, Pearson R = {signal.pearson}, "
        f"MSE = {signal.mse:.4g}",
        fontsize=10,
    )
    bottom.plot(drawn["t"], drawn["diff"], color="tab:red", lw=1.0)
    bottom.set_ylabel(f"sim - meas{unit}")
    bottom.set_xlabel("t [s]")
    bottom.grid(alpha=0.3)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def figure_name(signal: str) -> str:
    """File name of a signal's overlay figure, ``overlay_<signal>.png`` with unsafe characters replaced."""
    return "overlay_" + re.sub(r"[^A-Za-z0-9_.-]", "_", signal) + ".png"
