"""PNG figures: the expected files, real images of the declared size, camera cones only with cameras."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from PIL import Image

from murkit.report import write_figures
from murkit.report.figures import FIGURE_DPI

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
BLANK_STD = 5.0  # grey levels: a plot with axes, text and lines varies far more than this; a blank page is 0
SIZE_TOL_PX = 2  # constrained layout may round the canvas by a pixel


CONE_FILL_RGB = (255, 245, 191)  # 'gold' (255, 215, 0) at alpha 0.25 over white: 255 - 0.25 * (0, 40, 255)
COLOUR_TOL = 2  # grey levels of rounding in the blend


def _gold_pixels(path: Path) -> int:
    """Pixels of the cone fill colour."""
    rgb = np.asarray(Image.open(path).convert("RGB")).astype(int)
    return int(np.sum(np.all(np.abs(rgb - np.array(CONE_FILL_RGB)) <= COLOUR_TOL, axis=-1)))


def test_dock_folder_figures(circle_result: Path) -> None:
    """A docking folder with thrusters and bearings gives the six documented figures, each a real PNG."""
    written = write_figures(circle_result)
    names = [p.name for p in written]
    assert names == [
        "positions.png", "attitude.png", "velocities.png", "north_east.png", "bearings.png", "thrusters.png",
    ]  # fmt: skip
    for path in written:
        assert path.parent == circle_result / "figures"
        assert path.read_bytes()[:8] == PNG_SIGNATURE
        image = np.asarray(Image.open(path).convert("L"), dtype=float)
        assert image.std() > BLANK_STD
    width, height = Image.open(circle_result / "figures" / "north_east.png").size
    assert abs(width - 6.5 * FIGURE_DPI) <= SIZE_TOL_PX and abs(height - 6.0 * FIGURE_DPI) <= SIZE_TOL_PX


def test_camera_cones_drawn_only_with_cameras(circle_result: Path) -> None:
    """The North–East figure shows the gold cone fill when summary.json lists a camera, and none without."""
    (path,) = write_figures(circle_result, only=["north_east"])
    with_cones = _gold_pixels(path)
    summary = json.loads((circle_result / "summary.json").read_text())
    summary["cameras"] = []
    (circle_result / "summary.json").write_text(json.dumps(summary))
    write_figures(circle_result, only=["north_east"])
    without = _gold_pixels(circle_result / "figures" / "north_east.png")
    assert without == 0
    assert with_cones > 500


def test_sweep_folder_figures(sweep_result: Path) -> None:
    """A sweep folder with only bands.csv and metrics.csv gives the band and metric figures."""
    assert [p.name for p in write_figures(sweep_result)] == ["bands.png", "metrics.png"]
