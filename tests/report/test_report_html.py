"""The HTML report: self-contained (nothing fetched), and the data it embeds are the folder's data."""

from __future__ import annotations

import base64
import json
import re
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from report_fixtures import GAP, T_CONNECT, T_DISCONNECT, analytic_states, write_circle_result

from murkit.report import HTML_MAX_SAMPLES, write_report
from murkit.report.geometry import CONE_TARGET_MARGIN
from murkit.results import read_csv

POSITION_TOL = 1e-5  # the page rounds positions to 5 decimals (10 µm)
QUAT_TOL = 1e-6  # and quaternions to 6


class _Tags(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.tags: list[tuple[str, dict[str, str | None]]] = []
        self.data_block: list[str] = []
        self._in_data = False

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags.append((tag, dict(attrs)))
        self._in_data = tag == "script" and dict(attrs).get("id") == "murkit-data"

    def handle_endtag(self, tag: str) -> None:
        self._in_data = False

    def handle_data(self, data: str) -> None:
        if self._in_data:
            self.data_block.append(data)


def _array(value: Any) -> np.ndarray:
    """A Plotly data array: a plain list, or plotly.py's typed-array form {"dtype", "bdata" (base64)}."""
    if isinstance(value, dict):
        return np.frombuffer(base64.b64decode(value["bdata"]), dtype=value["dtype"])
    return np.asarray(value, dtype=float)


def _parse(path: Path) -> _Tags:
    parser = _Tags()
    parser.feed(path.read_text(encoding="utf-8"))
    return parser


@pytest.fixture(scope="module")
def dock_report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = write_circle_result(tmp_path_factory.mktemp("html") / "run")
    return write_report(folder)


def test_report_is_self_contained(dock_report: Path) -> None:
    """No <script src>, <link href> or src/href to http(s); a CSP forbids fetches; plotly.js is inline."""
    parsed = _parse(dock_report)
    for tag, attrs in parsed.tags:
        if tag == "script":
            assert "src" not in attrs, attrs
        assert tag != "link", attrs
        for name in ("src", "href", "data", "action", "poster"):
            value = attrs.get(name) or ""
            assert not re.match(r"\s*(https?:)?//", value), (tag, attrs)
    csp = [
        a["content"]
        for t, a in parsed.tags
        if t == "meta" and a.get("http-equiv") == "Content-Security-Policy"
    ]
    assert csp and "default-src 'none'" in (csp[0] or "")
    text = dock_report.read_text(encoding="utf-8")
    assert "plotly.js v" in text  # the bundled library's banner
    assert sum(1 for t, _ in parsed.tags if t == "script") == 4  # data, plotly.js, plots, replay


def test_embedded_replay_data_match_the_folder(dock_report: Path) -> None:
    """Replay frames equal the CSV (every sample: 801 < cap), the connection span equals the events, and the
    camera cone reaches CONE_TARGET_MARGIN * GAP (B stays GAP from A; analytic)."""
    payload = json.loads("".join(_parse(dock_report).data_block))
    replay = payload["replay"]
    csv = read_csv(dock_report.parent / "trajectory.csv")
    t = csv["t"]
    np.testing.assert_allclose(replay["t"], t, atol=1e-9)
    ref = analytic_states(t)
    for module in replay["modules"]:
        name = module["name"]
        np.testing.assert_allclose(module["p"], ref[name][:, 0:3], atol=POSITION_TOL)
        np.testing.assert_allclose(module["q"], ref[name][:, 3:7], atol=QUAT_TOL)
    assert replay["connections"] == [
        {"between": ["A", "B"], "point_a": [0.0, -0.25, 0.0], "point_b": [0.0, 0.25, 0.0],
         "t_on": T_CONNECT, "t_off": T_DISCONNECT},
    ]  # fmt: skip
    assert [(e["t"], e["type"]) for e in replay["events"]] == [
        (T_CONNECT, "connect"),
        (T_CONNECT, "docked"),
        (T_DISCONNECT, "disconnect"),
    ]
    np.testing.assert_allclose(replay["cameras"][0]["length"], CONE_TARGET_MARGIN * GAP, atol=1e-4)
    ids = [f["id"] for f in payload["figures"]]
    assert ids == [
        "fig-positions", "fig-attitude", "fig-velocity", "fig-north-east", "fig-thrusters", "fig-bearings",
    ]  # fmt: skip


def test_long_run_is_thinned_to_the_cap(tmp_path: Path) -> None:
    """6001 samples -> HTML_MAX_SAMPLES frames, first and last kept, evenly spread; the page says so."""
    folder = write_circle_result(tmp_path / "long", duration=30.0, dt=0.005, thrusters=False)
    path = write_report(folder)
    payload = json.loads("".join(_parse(path).data_block))
    frames = np.asarray(payload["replay"]["t"])
    assert frames.size == HTML_MAX_SAMPLES
    assert frames[0] == 0.0 and frames[-1] == pytest.approx(30.0)
    nominal = 30.0 / (HTML_MAX_SAMPLES - 1)
    assert np.max(np.diff(frames)) <= nominal + 0.005 + 1e-9  # at most one source step beyond even spacing
    position = payload["figures"][0]["figure"]["data"][0]
    assert _array(position["x"]).size == HTML_MAX_SAMPLES
    assert f"{HTML_MAX_SAMPLES} of 6001 samples shown" in path.read_text(encoding="utf-8")


def test_sweep_report_shows_bands_and_metrics(sweep_result: Path) -> None:
    """Band traces carry the p05/p95 columns of bands.csv; the metric table states the CSV's own mean."""
    path = write_report(sweep_result)
    payload = json.loads("".join(_parse(path).data_block))
    assert payload["replay"] is None
    bands = read_csv(sweep_result / "bands.csv")
    fig = next(f for f in payload["figures"] if f["id"] == "fig-bands")["figure"]
    np.testing.assert_allclose(_array(fig["data"][0]["y"]), bands["A.x.p05"], atol=1e-12)
    np.testing.assert_allclose(_array(fig["data"][1]["y"]), bands["A.x.p95"], atol=1e-12)
    text = path.read_text(encoding="utf-8")
    assert "nothing to replay" in text
    mean = float(np.mean(read_csv(sweep_result / "metrics.csv")["docking_time"]))
    assert f"<td>docking_time</td><td>40</td><td>{mean:.4g}</td>" in text


def test_hostile_names_are_escaped(circle_result: Path) -> None:
    """A scenario name holding markup cannot add elements: it is escaped in the text and in the JSON block."""
    summary = json.loads((circle_result / "summary.json").read_text())
    summary["name"] = "x</script><script>alert(1)</script>"
    (circle_result / "summary.json").write_text(json.dumps(summary))
    parsed = _parse(write_report(circle_result))
    assert sum(1 for t, _ in parsed.tags if t == "script") == 4


def test_control_log_is_plotted_with_fault_markers(circle_result: Path) -> None:
    """A control.csv (the assembly controller's log; here hand-written: an error decaying as e^-t, a yaw error
    of 0.1 rad, commanded and achieved surge force) gives a Control figure whose traces are the file's columns
    in the axis units (yaw in degrees), and a ``fault`` event in summary.json is drawn as an orange line."""
    t = np.arange(0.0, 5.0 + 1e-9, 0.05)
    cols = {"t": t, "position_error": np.exp(-t), "yaw_error": np.full_like(t, 0.1),
            "tau_X": 10.0 * np.cos(t), "achieved_X": 9.0 * np.cos(t)}  # fmt: skip
    header = list(cols)
    rows = np.column_stack([cols[c] for c in header])
    (circle_result / "control.csv").write_text(
        ",".join(header) + "\n" + "\n".join(",".join(f"{v:.12g}" for v in r) for r in rows) + "\n"
    )
    summary = json.loads((circle_result / "summary.json").read_text())
    summary["events"].append({"t": 2.5, "type": "fault", "module": "A", "thruster": 1, "kind": "dead"})
    (circle_result / "summary.json").write_text(json.dumps(summary))
    path = write_report(circle_result)
    payload = json.loads("".join(_parse(path).data_block))
    fig = next(f for f in payload["figures"] if f["id"] == "fig-control")["figure"]
    traces = {d["name"]: d for d in fig["data"]}
    assert set(traces) == {"position_error", "yaw_error", "tau_X", "achieved_X"}
    np.testing.assert_allclose(_array(traces["position_error"]["y"]), np.exp(-t), rtol=1e-10)
    np.testing.assert_allclose(_array(traces["yaw_error"]["y"]), np.degrees(0.1), rtol=1e-10)
    np.testing.assert_allclose(_array(traces["achieved_X"]["y"]), 9.0 * np.cos(t), atol=1e-10)
    lines = [s for s in fig["layout"]["shapes"] if s.get("x0") == 2.5]
    assert lines and all(s["line"]["color"] == "#ff7f0e" for s in lines)
