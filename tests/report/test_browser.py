"""The report in a real browser: Debian's headless Chromium opens report.html from disk (file://).

Checks: no console errors, no page errors and no network requests beyond the file itself; the replay canvas is
not blank; moving the slider redraws a different frame; the replay's own geometry (box corners, active
connections) agrees with an independent NumPy computation from the CSV.

Without Chromium (or Playwright) the tests skip, saying what to install; under ``MURKIT_REQUIRE_BROWSER=1``
(set by ``.ci/run``) a missing browser is a failure, so CI cannot pass without running them.
"""

from __future__ import annotations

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
from report_fixtures import T_CONNECT, T_DISCONNECT, write_circle_result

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


@pytest.fixture(scope="module")
def browser_page(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Any, list[str], Path]]:
    chromium = _chromium()
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _missing("playwright not installed: pip install -e '.[test]'")

    folder = write_circle_result(tmp_path_factory.mktemp("browser") / "run")
    result = subprocess.run(
        [*MURKIT, "report", str(folder), "--no-figures"],
        capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    report = folder / "report.html"
    problems: list[str] = []
    with sync_playwright() as pw, tempfile.TemporaryDirectory() as user_data:
        context = pw.chromium.launch_persistent_context(
            user_data, executable_path=str(chromium), headless=True, args=CHROMIUM_FLAGS,
            viewport={"width": 1200, "height": 900},
        )  # fmt: skip
        page = context.new_page()
        page.on(
            "console", lambda m: problems.append(f"console {m.type}: {m.text}") if m.type == "error" else None
        )
        page.on("pageerror", lambda e: problems.append(f"page error: {e}"))
        page.on("requestfailed", lambda r: problems.append(f"failed request: {r.url}"))
        page.on(
            "request",
            lambda r: (
                None if r.url == report.as_uri() or r.url.startswith("data:") else problems.append(r.url)
            ),
        )
        page.goto(report.as_uri(), wait_until="load")
        _wait_until(page, "window.murkitReplay !== undefined")
        yield page, problems, folder
        context.close()


def test_page_loads_offline_without_errors(browser_page: tuple[Any, list[str], Path]) -> None:
    """No console error, page error or request other than the file itself; every Plotly plot drew an SVG."""
    page, problems, _ = browser_page
    plots = page.eval_on_selector_all(
        ".plot", "els => els.map(e => e.querySelectorAll('svg.main-svg').length)"
    )
    assert len(plots) == 6 and all(n > 0 for n in plots), plots
    assert problems == []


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
