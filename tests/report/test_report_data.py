"""Reading result folders: the connection timeline from events, and bad input named by file and key."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from report_fixtures import POINT_A, POINT_B, T_CONNECT, T_DISCONNECT, analytic_states

from murkit.errors import DataError, MurkitInputError
from murkit.report import load_result

CSV_TOL = 1e-9  # the fixture writes 12 significant digits; values are O(1)


def _edit_summary(folder: Path, **changes: object) -> None:
    path = folder / "summary.json"
    summary = json.loads(path.read_text())
    summary.update(changes)
    path.write_text(json.dumps(summary))


def test_modules_and_states_match_the_analytic_motion(circle_result: Path) -> None:
    """Columns are split per module in MODULE_FIELDS order (reference: the analytic fixture states)."""
    data = load_result(circle_result)
    assert data.module_names == ("A", "B")
    assert data.kind == "dock"
    ref = analytic_states(data.t)
    for name in ("A", "B"):
        track = data.module(name)
        np.testing.assert_allclose(track.p_nb_n, ref[name][:, 0:3], atol=CSV_TOL)
        np.testing.assert_allclose(track.q_nb, ref[name][:, 3:7], atol=CSV_TOL)
        np.testing.assert_allclose(track.nu, ref[name][:, 10:16], atol=CSV_TOL)
        assert track.pwm.shape == (data.t.size, 2)
        assert track.thrust.shape == (data.t.size, 2)
        assert track.size == (0.6, 0.4, 0.3)


def test_connection_span_from_connect_and_disconnect_events(circle_result: Path) -> None:
    """One connect at T_CONNECT and one disconnect at T_DISCONNECT give one span with the event's points."""
    data = load_result(circle_result)
    assert [e.t for e in data.events] == sorted(e.t for e in data.events)
    assert len(data.connections) == 1
    span = data.connections[0]
    assert span.between == ("A", "B")
    assert (span.t_on, span.t_off) == (T_CONNECT, T_DISCONNECT)
    assert (span.point_a, span.point_b) == (POINT_A, POINT_B)


def test_connection_at_start_runs_until_disconnect_and_takes_points_by_name(circle_result: Path) -> None:
    """A t=0 connection listed as [B, A] with point_<name> keys, broken at 6 s, remade at 7 s without points.

    Hand-built timeline: spans [0, 6] and [7, end]; the remade connection reuses the listed points, swapped
    into the event's (A, B) order.
    """
    _edit_summary(
        circle_result,
        connections=[{"between": ["B", "A"], "point_B": [0.0, 0.25, 0.0], "point_A": [0.0, -0.25, 0.0]}],
        events=[
            {"t": 6.0, "type": "disconnect", "between": ["A", "B"]},
            {"t": 7.0, "type": "connect", "between": ["A", "B"]},
        ],
    )
    data = load_result(circle_result)
    spans = [(s.between, s.t_on, s.t_off, s.point_a, s.point_b) for s in data.connections]
    assert spans == [
        (("B", "A"), 0.0, 6.0, (0.0, 0.25, 0.0), (0.0, -0.25, 0.0)),
        (("A", "B"), 7.0, float(data.t[-1]), (0.0, -0.25, 0.0), (0.0, 0.25, 0.0)),
    ]


def _drop_column(folder: Path, column: str) -> None:
    path = folder / "trajectory.csv"
    lines = path.read_text().splitlines()
    idx = lines[0].split(",").index(column)
    path.write_text(
        "\n".join(",".join(v for i, v in enumerate(line.split(",")) if i != idx) for line in lines)
    )


def _set_cell(folder: Path, row: int, column: str, value: str) -> None:
    path = folder / "trajectory.csv"
    lines = path.read_text().splitlines()
    idx = lines[0].split(",").index(column)
    cells = lines[row].split(",")
    cells[idx] = value
    lines[row] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")


BAD_INPUTS = {
    "missing column": (lambda f: _drop_column(f, "B.qw"), "trajectory.csv", "B.qw"),
    "time goes back": (lambda f: _set_cell(f, 5, "t", "-1"), "trajectory.csv", "t"),
    "non-numeric value": (lambda f: _set_cell(f, 3, "A.x", "abc"), "trajectory.csv", "A.x"),
    "summary not JSON": (lambda f: (f / "summary.json").write_text("{oops"), "summary.json", None),
    "unknown module in event": (
        lambda f: _edit_summary(f, events=[{"t": 1.0, "type": "connect", "between": ["A", "Z"]}]),
        "summary.json",
        "events[0].between",
    ),
    "bad half angle": (
        lambda f: _edit_summary(
            f, cameras=[{"vehicle": "A", "name": "c", "mounting_angle": 0, "half_angle": -1}]
        ),
        "summary.json",
        "cameras[0].half_angle",
    ),
    "negative size": (
        lambda f: _edit_summary(f, modules={"A": {"size": [0.5, -0.1, 0.2]}}),
        "summary.json",
        "modules.A.size",
    ),
    "event time not a number": (
        lambda f: _edit_summary(f, events=[{"t": "soon", "type": "docked"}]),
        "summary.json",
        "events[0].t",
    ),
}


@pytest.mark.parametrize("case", list(BAD_INPUTS))
def test_bad_input_names_file_and_key(circle_result: Path, case: str) -> None:
    """Each malformed file gives a DataError naming the file and the column/key (spec 00: exit 2, both)."""
    corrupt, file, key = BAD_INPUTS[case]
    corrupt(circle_result)
    with pytest.raises(DataError) as info:
        load_result(circle_result)
    assert info.value.file is not None and info.value.file.endswith(file)
    assert info.value.key == key


def test_missing_or_empty_folder_is_refused(tmp_path: Path) -> None:
    """No folder, or a folder with no trajectory and no sweep table, is bad input, not a traceback."""
    with pytest.raises(MurkitInputError, match="does not exist"):
        load_result(tmp_path / "nope")
    (tmp_path / "only").mkdir()
    (tmp_path / "only" / "summary.json").write_text("{}")
    with pytest.raises(MurkitInputError, match=r"trajectory\.csv"):
        load_result(tmp_path / "only")
