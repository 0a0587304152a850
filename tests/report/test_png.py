"""The figures' PNG files hold the drawn raster exactly (lossless RGBA) at the declared resolution.

Reference: the Agg canvas' own buffer, and the file decoded by Pillow; the raster is a drawn figure (flat
areas, anti-aliased lines, text).
"""

from __future__ import annotations

import io

import numpy as np
import pytest
from matplotlib.figure import Figure
from PIL import Image

from murkit.report.figures import FIGURE_DPI, png_bytes, render

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
DPI_ROUNDING = 0.0254 / 2  # dpi: pHYs stores whole pixels per metre


def test_png_bytes_decode_to_the_drawn_pixels() -> None:
    fig = Figure(figsize=(3.0, 2.0), dpi=FIGURE_DPI)
    ax = fig.subplots()
    t = np.linspace(0.0, 10.0, 200)
    ax.plot(t, np.sin(t), label="sin")
    ax.legend()
    ax.set_title("a figure")
    canvas = render(fig)
    rgba = np.asarray(canvas.buffer_rgba()).copy()
    data = png_bytes(canvas)
    assert data[:8] == PNG_SIGNATURE
    image = Image.open(io.BytesIO(data))
    assert image.mode == "RGBA" and image.size == (rgba.shape[1], rgba.shape[0])
    np.testing.assert_array_equal(np.asarray(image), rgba)
    assert image.info["dpi"] == pytest.approx((FIGURE_DPI, FIGURE_DPI), abs=DPI_ROUNDING)
