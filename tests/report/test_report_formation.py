"""The formation timeline of a target morphology in the HTML report (issue 18: "the report draws it").

The folder is written from a known motion (``report_fixtures.write_formation_result``): four vehicles (yaw
0) slide on straight lines at constant speed from scattered starts to the corners of a 2x2 block of 0.4 m
sides and stop there. Its summary says v1-v2 captured at 2 s, v3-v4 at 3 s, v1-v3 at 4 s and v2-v4 still
open.
Checked against that construction: the plotted distances of each pair equal the analytic ones, the capture
marks sit at the capture times, and the parts are the connected components of the captured pairs worked out
by hand (v1+v2 from 2 s; v1+v2 and v3+v4 from 3 s; one part of four from 4 s).
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from report_fixtures import CAPTURES, FINAL, write_formation_result
from report_fixtures import FORMATION_DT as DT
from report_fixtures import FORMATION_DURATION as DURATION
from report_fixtures import formation_positions as positions

from murkit.report import write_report
from murkit.report.formation import PART_COLOURS
from murkit.report.overview import overview_rows
from murkit.report.result_data import load_result


def _payload(report: Path) -> dict[str, Any]:
    text = report.read_text(encoding="utf-8")
    block = re.search(r'<script type="application/json" id="murkit-data">(.*?)</script>', text, re.S)
    assert block is not None
    data: dict[str, Any] = json.loads(block.group(1))
    return data


def _figure(report: Path) -> dict[str, Any]:
    figures = {f["id"]: f["figure"] for f in _payload(report)["figures"]}
    fig: dict[str, Any] = figures["fig-formation"]
    return fig


def _values(value: Any) -> np.ndarray:
    if isinstance(value, dict):  # plotly.py's typed arrays
        import base64

        return np.frombuffer(base64.b64decode(value["bdata"]), dtype=value["dtype"])
    return np.asarray(value, dtype=float)


@pytest.fixture
def report(tmp_path: Path) -> Path:
    return write_report(write_formation_result(tmp_path / "block"))


def test_pair_distances_and_capture_marks_follow_the_motion(report: Path) -> None:
    traces = _figure(report)["data"]
    t = np.arange(0.0, DURATION + DT / 2, DT)
    for label, (a, b), tc in CAPTURES:
        line = next(tr for tr in traces if tr.get("name") == label)
        np.testing.assert_allclose(_values(line["x"]), t, atol=1e-9)
        d = np.hypot(*(positions(a, t) - positions(b, t)).T)
        np.testing.assert_allclose(_values(line["y"]), d, atol=1e-9)
        marks = [tr for tr in traces if tr.get("legendgroup") == label and tr.get("mode") == "markers"]
        if tc is None:
            assert marks == []  # an open pair has no capture mark
        else:
            (mark,) = marks
            assert _values(mark["x"]).tolist() == [tc]
            np.testing.assert_allclose(_values(mark["y"]), np.hypot(*(positions(a, np.array([tc])) -
                                       positions(b, np.array([tc]))).T), atol=1e-9)  # fmt: skip


def test_parts_are_the_components_of_the_captured_pairs(report: Path) -> None:
    """Each vehicle's bar over each interval has the colour of its part's first vehicle (by hand)."""
    colour = dict(zip(FINAL, PART_COLOURS, strict=False))
    expected = {  # interval start -> vehicle -> the first vehicle of its part
        0.0: {"v1": "v1", "v2": "v2", "v3": "v3", "v4": "v4"},
        2.0: {"v1": "v1", "v2": "v1", "v3": "v3", "v4": "v4"},
        3.0: {"v1": "v1", "v2": "v1", "v3": "v3", "v4": "v3"},
        4.0: {"v1": "v1", "v2": "v1", "v3": "v1", "v4": "v1"},
    }
    bars = [tr for tr in _figure(report)["data"] if tr.get("yaxis") == "y2"]
    got: dict[float, dict[str, str]] = {}
    for bar in bars:
        x, (v, _) = _values(bar["x"]), bar["y"]
        got.setdefault(float(x[0]), {})[v] = bar["line"]["color"]
        assert float(x[1]) in (2.0, 3.0, 4.0, DURATION)
    assert got == {t0: {v: colour[first] for v, first in parts.items()} for t0, parts in expected.items()}
    text = report.read_text(encoding="utf-8")
    table = text[text.index('<table id="formation-table">') :]
    table = table[: table.index("</table>")]
    cells = re.findall(r"<tr><td>(.*?)</td><td>(.*?)</td><td>(.*?)</td><td>(.*?)</td></tr>", table)
    assert cells == [
        ("2.00 s", "v1.starboard-v2.port", "welded", "v1+v2, v3, v4"),
        ("3.00 s", "v3.starboard-v4.port", "welded", "v1+v2, v3+v4"),
        ("4.00 s", "v1.back-v3.front", "welded", "v1+v2+v3+v4"),
        ("open", "v2.back-v4.front", "not captured", ""),
    ]


def test_first_screen_says_pairs_captured_and_smallest_clearance(report: Path) -> None:
    rows = dict(overview_rows(load_result(report.parent)))
    assert rows["formation"] == "3 of 4 pairs captured, the first at 2.00 s, the last at 4.00 s"
    assert (
        rows["smallest clearance"] == "0.170 m between hulls of vehicles that are not pairs (required 0.05 m)"
    )
    assert rows["docked"] == "not every pair of the target"
    text = report.read_text(encoding="utf-8")
    assert '<table id="hull-gaps">' in text and "<td>v1~v4</td><td>not a pair</td><td>0.1700 m</td>" in text


def test_a_run_without_a_target_has_no_formation(circle_result: Path) -> None:
    ids = [f["id"] for f in _payload(write_report(circle_result))["figures"]]
    assert "fig-formation" not in ids


def test_malformed_formation_is_refused_naming_the_key(tmp_path: Path) -> None:
    rows = [
        {"t": 2.0, "pair": "a", "between": ["v1", "v2"]},
        {"t": "soon", "pair": "b", "between": ["v3", "v4"]},
    ]
    folder = write_formation_result(tmp_path / "bad", rows)
    r = subprocess.run([sys.executable, "-m", "murkit.cli", "report", str(folder)], capture_output=True,
                       text=True, timeout=300)  # fmt: skip
    assert r.returncode == 2, r.stderr
    assert "formation[1].t" in r.stderr and "summary.json" in r.stderr and "Traceback" not in r.stderr
