"""PNG encoding of a rendered figure: the "up" row filter and zlib level 1 (lossless, RGBA, 8 bits).

Pillow's encoder (what matplotlib's ``savefig`` uses) chooses a filter per row by trying them all; on the
flat, mostly white rasters of murkit's figures the "up" filter (each row minus the one above, PNG
specification section 9.2, filter type 2) with zlib level 1 gives files of the same size (within 1 %) in a
third of the time. The image is the Agg canvas' own buffer, byte for byte (tests/report decode it back).
"""

from __future__ import annotations

import struct
import zlib

import numpy as np

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
"""The eight bytes every PNG file starts with (PNG specification, section 5.2)."""

PNG_ZLIB_LEVEL: int = 1
"""zlib level of the image data: level 1 encodes several times faster than the default 6, for files about
a third larger (decision 020)."""

_FILTER_UP = 2
_COLOUR_RGBA = 6
_METRES_PER_INCH = 0.0254


def _chunk(kind: bytes, data: bytes) -> bytes:
    """One chunk: length, type, data and the CRC-32 of type and data (PNG specification, section 5.3)."""
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def encode_png(rgba: np.ndarray, dpi: float) -> bytes:
    """Encode an RGBA raster as a PNG file.

    Parameters
    ----------
    rgba : (H, W, 4) ndarray of uint8
        The pixels, rows top first (the layout of ``FigureCanvasAgg.buffer_rgba()``).
    dpi : float
        Resolution written into the ``pHYs`` chunk (pixels per inch, stored per metre).

    Returns
    -------
    bytes
        The PNG file.
    """
    pixels = np.ascontiguousarray(rgba, dtype=np.uint8)
    height, width, channels = pixels.shape
    if channels != 4:
        raise ValueError(f"expected an (H, W, 4) RGBA raster, got shape {pixels.shape}")
    rows = pixels.reshape(height, width * 4)
    raw = np.empty((height, width * 4 + 1), dtype=np.uint8)
    raw[:, 0] = _FILTER_UP
    raw[0, 1:] = rows[0]  # the row above the first is taken as zeros
    np.subtract(rows[1:], rows[:-1], out=raw[1:, 1:])  # modulo 256, as the filter is defined
    header = struct.pack(">IIBBBBB", width, height, 8, _COLOUR_RGBA, 0, 0, 0)
    per_metre = round(dpi / _METRES_PER_INCH)
    return b"".join(
        [
            PNG_SIGNATURE,
            _chunk(b"IHDR", header),
            _chunk(b"pHYs", struct.pack(">IIB", per_metre, per_metre, 1)),
            _chunk(b"IDAT", zlib.compress(raw.tobytes(), PNG_ZLIB_LEVEL)),
            _chunk(b"IEND", b""),
        ]
    )
