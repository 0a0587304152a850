"""The report's first screen in headless Chromium: results with units and rounding, no raw JSON, no errors.

The folder is the analytic two-circle run with a summary as ``murkit simulate`` writes it (status, wall time,
real-time factor, residuals, the energy balance, a thruster fault) and its thruster columns renumbered
1-based as murkit's CSV files are. Expected texts are worked out here from the summary's numbers.
"""

from __future__ import annotations

import json
import re
import tempfile
from pathlib import Path
from typing import Any

import pytest
from report_fixtures import T_CONNECT, write_circle_result

from murkit.report import write_report

pytestmark = pytest.mark.browser

CHROMIUM = Path("/usr/bin/chromium")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-background-networking"]
SUMMARY_EXTRA: dict[str, Any] = {
    "status": "completed",
    "wall_time": 109.64367259800002,
    "real_time_factor": 0.07296379838,
    "max_constraint_residuals": {"position_m": 4.3606984169090117e-13, "angle_rad": 7.4e-20},
    "energy": {
        "initial_J": -20.601,
        "final_J": -20.60077280992023,
        "thruster_work_J": -0.08168668124937478,
        "external_work_J": 1.25,
        "dissipated_J": 8.089742547991431,
        "projections_J": 0.0,
        "error_J": 8.171656419320575,
        "relative_error": 1.0101256462542783,
    },
}
EXPECTED = {
    "status": "completed",
    "wall time": "110 s",
    "real-time factor": "0.0730× (simulated s per wall s)",
    "docked at": f"{T_CONNECT:.2f} s (A and B)",
    "largest weld residual": "position 4.4e-13 m, angle 7.4e-20 rad",
    "fault": "thruster 2 of A dead at 3.00 s",
}
ENERGY_PARTS = ["initial -20.6 J", "thruster work -0.0817 J", "work of external wrenches 1.25 J",
                "dissipated by damping 8.09 J", "removed by weld projections 0 J", "balance error 8.17 J"]  # fmt: skip


def _folder(root: Path) -> Path:
    folder = write_circle_result(root / "run")
    path = folder / "trajectory.csv"
    lines = path.read_text().splitlines()
    header = re.sub(r"\.(pwm|thrust)(\d)", lambda m: f".{m[1]}{int(m[2]) + 1}", lines[0])
    path.write_text("\n".join([header, *lines[1:]]) + "\n")
    summary = json.loads((folder / "summary.json").read_text())
    summary.update(SUMMARY_EXTRA)
    summary["events"].append({"t": 3.0, "type": "fault", "module": "A", "thruster": 2, "kind": "dead"})
    (folder / "summary.json").write_text(json.dumps(summary))
    return folder


def test_thruster_traces_are_numbered_as_in_the_csv(tmp_path: Path) -> None:
    """Legend names are the CSV columns (pwm1, pwm2, thrust1, thrust2), not 0-based indices."""
    text = write_report(_folder(tmp_path)).read_text()
    data = json.loads(re.search(r'id="murkit-data">(.*?)</script>', text, re.S)[1])  # type: ignore[index]
    fig = next(f for f in data["figures"] if f["id"] == "fig-thrusters")["figure"]
    assert {tr["name"] for tr in fig["data"]} == {
        f"{m}.{k}{i}" for m in "AB" for k in ("pwm", "thrust") for i in (1, 2)
    }


def test_first_screen_in_chromium(tmp_path: Path) -> None:
    if not CHROMIUM.exists():
        pytest.skip(
            f"{CHROMIUM} is missing (Debian package chromium): the first screen is checked in a browser"
        )
    from playwright.sync_api import sync_playwright

    report = write_report(_folder(tmp_path))
    problems: list[str] = []
    with sync_playwright() as pw, tempfile.TemporaryDirectory() as user_data:
        context = pw.chromium.launch_persistent_context(
            user_data,
            executable_path=str(CHROMIUM),
            headless=True,
            args=FLAGS,
            viewport={"width": 1200, "height": 900},
        )
        page = context.new_page()
        page.on("console", lambda m: problems.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: problems.append(str(e)))
        page.goto(report.as_uri(), wait_until="load")
        first = page.locator("main section").first
        assert first.locator("h2").inner_text() == "Results"
        assert first.bounding_box()["y"] < 900  # type: ignore[index]  # on the first screen
        rows = dict(
            zip(first.locator("th").all_inner_texts(), first.locator("td").all_inner_texts(), strict=True)
        )
        full = page.locator("#full-summary")
        assert full.evaluate("d => d.open") is False and not page.locator("#full-summary table").is_visible()
        context.close()
    for label, value in EXPECTED.items():
        assert rows[label] == value, label
    for part in ENERGY_PARTS:
        assert part in rows["energy balance"]
    assert "101 %" in rows["why it does not close"]
    shown = " ".join(rows) + " ".join(rows.values())
    assert not re.search(r'[{}\[\]"]|\d{6,}', shown), shown  # no raw JSON, no unrounded numbers
    assert problems == []
