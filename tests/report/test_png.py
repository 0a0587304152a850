"""murkit's PNG encoder against an independent decoder (Pillow): the same pixels, the declared resolution.

Reference: the PNG specification's filter 2 ("up") and zlib stream, decoded by Pillow, which shares no code
with the encoder; the raster is a drawn figure (flat areas, anti-aliased lines, text) plus random noise (every
byte value, so the filter's wrap-around modulo 256 is exercised).
"""

from __future__ import annotations

import io

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

from murkit.report.png import PNG_SIGNATURE, encode_png

DPI = 150
DPI_ROUNDING = 0.0254 / 2  # dpi: pHYs stores whole pixels per metre (150 dpi: 5906 px/m, 150.0124 dpi)


def _figure_raster() -> np.ndarray:
    fig = Figure(figsize=(3.0, 2.0), dpi=DPI)
    ax = fig.subplots()
    t = np.linspace(0.0, 10.0, 200)
    ax.plot(t, np.sin(t), label="sin")
    ax.legend()
    ax.set_title("a figure")
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba()).copy()


@pytest.mark.parametrize("kind", ["figure", "noise"])
def test_encoded_png_decodes_to_the_same_pixels(kind: str) -> None:
    rng = np.random.default_rng(7)
    rgba = _figure_raster() if kind == "figure" else rng.integers(0, 256, (37, 53, 4), dtype=np.uint8)
    data = encode_png(rgba, DPI)
    assert data[:8] == PNG_SIGNATURE
    image = Image.open(io.BytesIO(data))
    assert image.mode == "RGBA" and image.size == (rgba.shape[1], rgba.shape[0])
    np.testing.assert_array_equal(np.asarray(image), rgba)
    assert image.info["dpi"] == pytest.approx((DPI, DPI), abs=DPI_ROUNDING)


def test_a_raster_without_alpha_is_refused() -> None:
    with pytest.raises(ValueError, match="RGBA"):
        encode_png(np.zeros((4, 4, 3), dtype=np.uint8), DPI)
