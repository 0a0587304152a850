"""The figures' PNG files hold the drawn raster exactly (lossless) at the declared resolution.

Reference: the Agg canvas' own buffer, and the file decoded by Pillow; the raster is a drawn figure (flat
areas, anti-aliased lines, text). An opaque raster is stored as RGB (its alpha is 255 everywhere), one with
transparency as RGBA.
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


@pytest.mark.parametrize("transparent", [False, True])
def test_png_bytes_decode_to_the_drawn_pixels(transparent: bool) -> None:
    fig = Figure(figsize=(3.0, 2.0), dpi=FIGURE_DPI)
    if transparent:
        fig.patch.set_alpha(0.0)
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
    assert image.mode == ("RGBA" if transparent else "RGB") and image.size == (rgba.shape[1], rgba.shape[0])
    assert (rgba[..., 3].min() < 255) == transparent
    np.testing.assert_array_equal(np.asarray(image.convert("RGBA")), rgba)
    assert image.info["dpi"] == pytest.approx((FIGURE_DPI, FIGURE_DPI), abs=DPI_ROUNDING)
