"""The report in a real browser: Debian's headless Chromium opens report.html from disk (file://).

Checks: no console errors, no page errors and no network requests beyond the file itself; the replay canvas is
not blank; moving the slider redraws a different frame; the replay's own geometry (box corners, active
connections) agrees with an independent NumPy computation from the CSV.

Without Chromium (or Playwright) the tests skip, saying what to install; under ``MURKIT_REQUIRE_BROWSER=1``
(set by ``.ci/run``) a missing browser is a failure, so CI cannot pass without running them.
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from io import BytesIO
from pathlib import Path
from typing import Any, NoReturn

import numpy as np
import pytest
from PIL import Image
from report_fixtures import (
    T_CONNECT,
    T_DISCONNECT,
    write_circle_result,
    write_formation_result,
    write_transit_result,
)
from scipy.spatial.transform import Rotation

from murkit.report import load_result
from murkit.report.geometry import box_corners_n

pytestmark = pytest.mark.browser

MURKIT = [str(Path(sys.executable).with_name("murkit"))]  # the installed console script

REQUIRE_BROWSER = "MURKIT_REQUIRE_BROWSER"
"""Environment variable: ``1`` makes a missing browser a failure instead of a skip (``.ci/run`` sets it)."""
CHROMIUM_FLAGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
]  # fmt: skip
BLANK_STD = 5.0  # grey levels: a drawn scene (grid, boxes, text) varies far more; a blank canvas is 0
FRAME_CHANGE = 0.5  # mean absolute grey-level change between two frames (boxes moved a metre, text changed)
GEOMETRY_TOL = 2e-4  # m: the page rounds positions to 1e-5 m and quaternions to 1e-6 on 0.3 m half-sizes


WAIT_S = 120.0
"""s: hang timeout for the page to reach a state (idle: well under a second); not a timing assertion."""


def _wait_until(page: Any, expression: str) -> None:
    """Poll a JS expression via page.evaluate (wait_for_function needs eval, which the page's CSP forbids)."""
    deadline = time.monotonic() + WAIT_S
    while not page.evaluate(expression):
        assert time.monotonic() < deadline, f"page never reached: {expression}"
        page.wait_for_timeout(50)


def _grey(png: bytes) -> np.ndarray:
    return np.asarray(Image.open(BytesIO(png)).convert("L"), dtype=float)


def _missing(reason: str) -> NoReturn:
    """Skip (a developer's machine without the browser), or fail where CI requires the browser tests."""
    if os.environ.get(REQUIRE_BROWSER) == "1":
        pytest.fail(f"{reason} ({REQUIRE_BROWSER}=1: the browser tests are required here)")
    pytest.skip(reason)


def _chromium() -> Path:
    """Debian's headless Chromium on PATH, or a skip (a failure under ``MURKIT_REQUIRE_BROWSER=1``)."""
    found = shutil.which("chromium")
    if found is None:
        _missing("chromium not found: apt-get install chromium")
    return Path(found)


def _report(folder: Path) -> Path:
    """``murkit report FOLDER --no-figures`` through the installed command; the page it wrote."""
    result = subprocess.run(
        [*MURKIT, "report", str(folder), "--no-figures"],
        capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    return folder / "report.html"


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    """One headless Chromium for the module's pages."""
    chromium = _chromium()
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _missing("playwright not installed: pip install -e '.[test]'")
    with sync_playwright() as pw, tempfile.TemporaryDirectory() as user_data:
        context = pw.chromium.launch_persistent_context(
            user_data, executable_path=str(chromium), headless=True, args=CHROMIUM_FLAGS,
            viewport={"width": 1200, "height": 900},
        )  # fmt: skip
        yield context
        context.close()


def _open(context: Any, report: Path) -> tuple[Any, list[str]]:
    """A page on ``report`` that records console errors, page errors and every request but the file's."""
    problems: list[str] = []
    page = context.new_page()
    page.on(
        "console", lambda m: problems.append(f"console {m.type}: {m.text}") if m.type == "error" else None
    )
    page.on("pageerror", lambda e: problems.append(f"page error: {e}"))
    page.on("requestfailed", lambda r: problems.append(f"failed request: {r.url}"))
    page.on(
        "request",
        lambda r: None if r.url == report.as_uri() or r.url.startswith("data:") else problems.append(r.url),
    )
    page.goto(report.as_uri(), wait_until="load")
    _wait_until(page, "window.murkitReplay !== undefined")
    return page, problems


@pytest.fixture(scope="module")
def browser_page(
    browser: Any, tmp_path_factory: pytest.TempPathFactory
) -> Iterator[tuple[Any, list[str], Path]]:
    folder = write_circle_result(tmp_path_factory.mktemp("browser") / "run")
    page, problems = _open(browser, _report(folder))
    yield page, problems, folder
    page.close()


def test_page_loads_offline_without_errors(browser_page: tuple[Any, list[str], Path]) -> None:
    """No console error, page error or request other than the file itself; every Plotly plot drew an SVG."""
    page, problems, _ = browser_page
    plots = page.eval_on_selector_all(
        ".plot", "els => els.map(e => e.querySelectorAll('svg.main-svg').length)"
    )
    assert len(plots) == 6 and all(n > 0 for n in plots), plots
    assert problems == []


def test_formation_timeline_draws_in_chromium(browser: Any, tmp_path: Path) -> None:
    """A docking folder with a target morphology (report_fixtures' 2x2 block): the formation plot draws every
    trace the page carries (four pair distances, three capture marks, one bar per vehicle and interval: 16),
    as SVG, with no console error."""
    page, problems = _open(browser, _report(write_formation_result(tmp_path / "block")))
    _wait_until(page, "document.querySelector('#fig-formation svg.main-svg') !== null")
    drawn = page.evaluate("document.getElementById('fig-formation')._fullData.length")
    assert drawn == 4 + 3 + 16
    assert page.locator("#formation-table tr").count() == 1 + 4  # header and one row per pair
    assert problems == []
    page.close()


def test_replay_canvas_is_drawn_and_slider_changes_it(browser_page: tuple[Any, list[str], Path]) -> None:
    """The canvas is not blank, and moving the slider (keyboard End) draws a different frame."""
    page, problems, _ = browser_page
    canvas = page.locator("#replay-canvas")
    first = _grey(canvas.screenshot())
    assert first.std() > BLANK_STD
    slider = page.locator("#replay-slider")
    slider.focus()
    page.keyboard.press("End")
    assert page.evaluate("window.murkitReplay.frame()") == page.evaluate("window.murkitReplay.frameCount") - 1
    assert page.locator("#replay-time").inner_text().startswith("8.00 s")
    last = _grey(canvas.screenshot())
    assert last.std() > BLANK_STD
    assert np.mean(np.abs(last - first)) > FRAME_CHANGE
    assert problems == []


def test_play_button_advances_frames(browser_page: tuple[Any, list[str], Path]) -> None:
    """Play from the start moves the frame forward; Pause stops it."""
    page, problems, _ = browser_page
    # the slowest speed: the replay lasts 32 s, so it cannot reach its end (and stop by itself, making the second
    # click a Play) between the frame check and the click, even on a busy machine
    page.select_option("#replay-speed", "0.25")
    page.evaluate("window.murkitReplay.setFrame(0)")
    page.click("#replay-play")
    _wait_until(page, "window.murkitReplay.frame() > 10")
    page.click("#replay-play")
    assert page.evaluate("window.murkitReplay.isPlaying()") is False
    assert page.locator("#replay-play").inner_text() == "Play"
    assert problems == []


def test_replay_geometry_matches_numpy(browser_page: tuple[Any, list[str], Path]) -> None:
    """Box corners from replay.js equal p + R(q) c_b computed in NumPy from the CSV; connections show only
    between the connect and disconnect events."""
    page, _, folder = browser_page
    data = load_result(folder)
    for k in (0, 250, 800):
        for i, track in enumerate(data.modules):
            js = np.asarray(page.evaluate(f"window.murkitReplay.boxCornersWorld({k}, {i})"))
            ref = box_corners_n(track.p_nb_n[k], track.q_nb[k], track.size)
            np.testing.assert_allclose(js, ref, atol=GEOMETRY_TOL)
    active = {
        t: page.evaluate(f"window.murkitReplay.activeConnections({t}).map(c => c.between.join('-'))")
        for t in (T_CONNECT - 0.5, T_CONNECT + 0.5, T_DISCONNECT - 0.5, T_DISCONNECT + 0.5)
    }
    assert active == {
        T_CONNECT - 0.5: [], T_CONNECT + 0.5: ["A-B"], T_DISCONNECT - 0.5: ["A-B"], T_DISCONNECT + 0.5: [],
    }  # fmt: skip


# ---- framing: expected screen positions computed here from the CSV (SciPy rotations, own projection) ----------

FAR_ORIGIN = (
    50.0,
    -30.0,
    10.0,
)  # m, NED: the circles' centre, some 58 m from the origin (the buoy stays there)
FILL_MIN = 0.3  # the hulls span at least this fraction of the canvas width or height at the first frame
PIXEL_TOL = 0.05  # px: the page rounds positions to 1e-5 m, at under 300 px/m
CENTRE_TOL = 1e-4  # m: the centroid from positions rounded to 1e-5 m
BAR_TOL = 3.0  # px: the bar's end ticks and antialiasing at its ends


def _corners_enu(track: Any, k: int) -> np.ndarray:
    """Hull corners of one module at sample k, ENU display coordinates (E, N, -D), m: p + R(q) c_b with SciPy."""
    q = track.q_nb[k]
    R_nb = Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_matrix()
    half = np.asarray(track.size) / 2.0
    c_b = np.array([[sx, sy, sz] for sz in (-1, 1) for sy in (-1, 1) for sx in (-1, 1)]) * half
    ned = track.p_nb_n[k] + c_b @ R_nb.T
    return np.column_stack([ned[:, 1], ned[:, 0], -ned[:, 2]])


def _centroid_enu(data: Any, k: int) -> np.ndarray:
    c = np.mean([m.p_nb_n[k] for m in data.modules], axis=0)
    return np.array([c[1], c[0], -c[2]])


def _project(cam: dict[str, Any], centre: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Orthographic view: azimuth ``az`` about Up, then elevation ``el``; screen y points down. (M, 2) px."""
    x, y, z = (np.atleast_2d(d) - centre).T
    ca, sa, ce, se = math.cos(cam["az"]), math.sin(cam["az"]), math.cos(cam["el"]), math.sin(cam["el"])
    right = ca * x + sa * y
    up = (-sa * x + ca * y) * se + z * ce
    return np.column_stack([cam["width"] / 2 + cam["scale"] * right, cam["height"] / 2 - cam["scale"] * up])


@pytest.fixture(scope="module")
def framed_pages(browser: Any, tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, Any]]:
    """Reports of modules circling 58 m from the origin and of two modules on a 200 m transit."""
    root = tmp_path_factory.mktemp("framing")
    folders = {
        "far": write_circle_result(root / "far", origin=FAR_ORIGIN),
        "transit": write_transit_result(root / "transit"),
    }
    pages = {}
    for name, folder in folders.items():
        page, problems = _open(browser, _report(folder))
        opened = page.evaluate("window.murkitReplay.camera()")  # the view as the page opens, at frame 0
        pages[name] = (page, problems, load_result(folder), opened)
    yield pages
    for page, *_ in pages.values():
        page.close()


def _at(page: Any, k: int, mode: str = "follow") -> dict[str, Any]:
    page.evaluate(f"window.murkitReplay.setView('{mode}'); window.murkitReplay.setFrame({k})")
    cam: dict[str, Any] = page.evaluate("window.murkitReplay.camera()")
    return cam


@pytest.mark.parametrize("case", ["far", "transit"])
def test_first_frame_frames_the_hulls(framed_pages: dict[str, Any], case: str) -> None:
    """At the first frame (the default follow view) the view centre is the centroid of the module origins from
    the CSV; every projected hull corner lies inside the canvas, where the page draws it, and the hulls span
    at least FILL_MIN of the canvas. (A view framing the whole run, or the origin, shrinks the transit's
    0.46 m hulls to about a pixel, the far circles' to a few.)"""
    page, problems, data, opened = framed_pages[case]
    cam = _at(page, 0)
    assert opened == cam  # the page opens in this view (follow)
    assert cam["mode"] == "follow"
    centre = _centroid_enu(data, 0)
    np.testing.assert_allclose(cam["centre"], centre, atol=CENTRE_TOL)
    corners = np.vstack([_corners_enu(m, 0) for m in data.modules])
    px = _project(cam, centre, corners)
    ned = corners[:, [1, 0, 2]] * [1.0, 1.0, -1.0]
    drawn = np.array(page.evaluate("ps => ps.map(p => window.murkitReplay.projectNed(p))", ned.tolist()))[
        :, :2
    ]
    np.testing.assert_allclose(drawn, px, atol=PIXEL_TOL)
    assert np.all(px > 0.0) and np.all(px[:, 0] < cam["width"]) and np.all(px[:, 1] < cam["height"])
    span = px.max(axis=0) - px.min(axis=0)
    assert max(span[0] / cam["width"], span[1] / cam["height"]) >= FILL_MIN, span
    assert problems == []


@pytest.mark.parametrize("case", ["far", "transit"])
def test_follow_mode_keeps_the_centroid_centred_and_the_hulls_inside(
    framed_pages: dict[str, Any], case: str
) -> None:
    """Follow mode at the middle and last frames: the CSV centroid projects to the canvas centre and every
    hull corner stays inside the canvas (the framed radius holds the hulls of the whole run)."""
    page, problems, data, _ = framed_pages[case]
    n = data.t.size
    for k in (n // 2, n - 1):
        cam = _at(page, k)
        centre = _centroid_enu(data, k)
        mean_ned = np.mean([m.p_nb_n[k] for m in data.modules], axis=0).tolist()
        drawn = page.evaluate("p => window.murkitReplay.projectNed(p)", mean_ned)
        np.testing.assert_allclose(drawn[:2], [cam["width"] / 2, cam["height"] / 2], atol=PIXEL_TOL)
        px = _project(cam, centre, np.vstack([_corners_enu(m, k) for m in data.modules]))
        assert np.all(px > 0.0) and np.all(px[:, 0] < cam["width"]) and np.all(px[:, 1] < cam["height"])
    assert problems == []


def test_whole_run_view_holds_every_hull_of_the_run(framed_pages: dict[str, Any]) -> None:
    """'whole run' centres the bounding box of all hull corners of the run (computed here) and keeps every
    corner of every frame inside the canvas; the transit's hulls are then small, as they must be."""
    page, problems, data, _ = framed_pages["transit"]
    cam = _at(page, 0, "run")
    every = np.vstack([_corners_enu(m, k) for m in data.modules for k in range(0, data.t.size, 10)])
    every = np.vstack([every, *(_corners_enu(m, data.t.size - 1) for m in data.modules)])
    centre = (every.min(axis=0) + every.max(axis=0)) / 2.0
    np.testing.assert_allclose(cam["centre"], centre, atol=CENTRE_TOL)
    px = _project(cam, centre, every)
    assert np.all(px > 0.0) and np.all(px[:, 0] < cam["width"]) and np.all(px[:, 1] < cam["height"])
    _at(page, 0, "follow")
    assert problems == []


def test_scale_bar_and_grid_follow_the_zoom(framed_pages: dict[str, Any]) -> None:
    """The grid spacing is a round 1/2/5 x 10^n m giving 4 to 16 cells across the canvas height, shrinks ten
    times when the zoom grows ten times, and the white bar drawn at the lower left (read from the screenshot)
    is one spacing long at the view's scale: two points one spacing apart along the screen's x axis
    (the direction (cos az, sin az, 0) in ENU) project that far apart."""
    page, problems, _, _ = framed_pages["far"]
    lengths = {}
    for zoom in (1.0, 10.0):
        page.evaluate(f"window.murkitReplay.setZoom({zoom})")
        cam = _at(page, 0)
        step = page.evaluate("window.murkitReplay.gridStep()")
        mantissa = step / 10 ** math.floor(math.log10(step) + 1e-12)
        assert min(abs(mantissa - f) for f in (1.0, 2.0, 5.0)) < 1e-9, step
        cells = cam["height"] / (step * cam["scale"])
        assert 4.0 <= cells <= 16.0, cells
        c = np.asarray(cam["centre"])
        along = np.array([math.cos(cam["az"]), math.sin(cam["az"]), 0.0]) * step
        expected = float(np.linalg.norm(np.diff(_project(cam, c, np.vstack([c, c + along])), axis=0)))
        row = _grey(page.locator("#replay-canvas").screenshot())[cam["height"] - 16]
        white = np.flatnonzero(row > 200.0)
        bar = white[white < 12 + expected + 10]
        assert abs((bar.max() - bar.min()) - expected) <= BAR_TOL, (bar.min(), bar.max(), expected)
        lengths[zoom] = step
    page.evaluate("window.murkitReplay.setZoom(1)")
    assert 5.0 <= lengths[1.0] / lengths[10.0] <= 20.0, lengths
    assert problems == []


def test_thrust_readout_is_numbered_as_in_the_csv(browser_page: tuple[Any, list[str], Path]) -> None:
    """The replay's thrust lines name the CSV's own thruster numbers (the fixture's thrust0, thrust1) with
    the CSV values at that frame, to 0.1 N."""
    page, problems, folder = browser_page
    data = load_result(folder)
    k = 157  # t = 1.57 s: thrust0 = 5 sin t = +5.0 N
    lines = page.evaluate(f"window.murkitReplay.thrustLines({k})")
    expected = [
        f"{m.name}  "
        + "  ".join(f"thrust{i} {v:+.1f}" for i, v in zip(m.thrust_ids, m.thrust[k], strict=True))
        + " N"
        for m in data.modules
    ]
    assert lines == expected
    assert problems == []


@pytest.mark.parametrize("required", [False, True], ids=["developer", "ci"])
def test_missing_browser_skips_or_fails(monkeypatch: pytest.MonkeyPatch, required: bool) -> None:
    """No Chromium on PATH: a skip naming the package to install, or a failure where CI requires the browser."""
    monkeypatch.setattr(shutil, "which", lambda name: None)
    if required:
        monkeypatch.setenv(REQUIRE_BROWSER, "1")
    else:
        monkeypatch.delenv(REQUIRE_BROWSER, raising=False)
    outcome = pytest.fail.Exception if required else pytest.skip.Exception
    with pytest.raises(outcome, match="chromium not found: apt-get install chromium"):
        _chromium()
