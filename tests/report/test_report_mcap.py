"""MCAP export read back with the mcap reader: counts, times, values against the CSV and Foxglove's schema."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from report_fixtures import GAP, OMEGA, RADIUS_A, T_CONNECT, T_DISCONNECT, write_circle_result

from murkit.errors import DataError
from murkit.report import export_mcap
from murkit.results import read_csv

CSV_TOL = 1e-9  # the fixture writes 12 significant digits
FOXGLOVE_FRAME_TRANSFORM_KEYS = {"timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"}
"""Properties of foxglove.FrameTransform in Foxglove's published JSON schema (foxglove-sdk, jsonschema)."""


def _conforms(value: Any, schema: dict[str, Any]) -> bool:
    """Minimal JSON-schema check: object keys are declared properties, and declared types match."""
    kind = schema.get("type")
    kinds = kind if isinstance(kind, list) else [kind] if kind else []
    checks = {
        "object": lambda v: isinstance(v, dict),
        "array": lambda v: isinstance(v, list),
        "number": lambda v: isinstance(v, (int, float)) and not isinstance(v, bool),
        "integer": lambda v: isinstance(v, int) and not isinstance(v, bool),
        "string": lambda v: isinstance(v, str),
        "null": lambda v: v is None,
    }
    if kinds and not any(checks[k](value) for k in kinds):
        return False
    if isinstance(value, dict) and "properties" in schema:
        props = schema["properties"]
        return all(k in props and _conforms(v, props[k]) for k, v in value.items())
    if isinstance(value, list) and "items" in schema:
        return all(_conforms(v, schema["items"]) for v in value)
    return True


@pytest.fixture(scope="module")
def exported(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, list[Any]], Any]:
    folder = write_circle_result(tmp_path_factory.mktemp("mcap") / "run")
    path = export_mcap(folder)
    by_topic: dict[str, list[Any]] = {}
    with path.open("rb") as fh:
        reader = make_reader(fh)
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            by_topic.setdefault(channel.topic, []).append((schema, channel, message))
        fh.seek(0)
        summary = make_reader(fh).get_summary()
    return folder, by_topic, summary


def test_topics_and_message_counts(exported: tuple[Path, dict[str, list[Any]], Any]) -> None:
    """One message per CSV row on every per-sample topic, one per summary event on /events."""
    folder, by_topic, summary = exported
    n = read_csv(folder / "trajectory.csv")["t"].size
    expected = {"/tf": n, "/A/front/bearing": n, "/events": 3}
    for m in ("A", "B"):
        expected.update({f"/{m}/velocity": n, f"/{m}/attitude": n, f"/{m}/thrusters": n})
    assert {topic: len(msgs) for topic, msgs in by_topic.items()} == expected
    assert summary.statistics.message_count == sum(expected.values())


def test_tf_uses_foxglove_schema_and_csv_values(exported: tuple[Path, dict[str, list[Any]], Any]) -> None:
    """/tf: foxglove.FrameTransforms (jsonschema/json), times = CSV t in ns, translation, rotation = CSV."""
    folder, by_topic, _ = exported
    csv = read_csv(folder / "trajectory.csv")
    schema, channel, _ = by_topic["/tf"][0]
    assert (schema.name, schema.encoding, channel.message_encoding) == (
        "foxglove.FrameTransforms",
        "jsonschema",
        "json",
    )
    schema_json = json.loads(schema.data)
    assert (
        set(schema_json["properties"]["transforms"]["items"]["properties"]) == FOXGLOVE_FRAME_TRANSFORM_KEYS
    )
    times = [m.log_time for _, _, m in by_topic["/tf"]]
    assert times == [round(t * 1e9) for t in csv["t"]]
    for k in (0, 123, len(times) - 1):
        msg = json.loads(by_topic["/tf"][k][2].data)
        assert _conforms(msg, schema_json)
        assert msg["transforms"][0]["timestamp"] == {"sec": times[k] // 10**9, "nsec": times[k] % 10**9}
        for tf in msg["transforms"]:
            m = tf["child_frame_id"]
            assert tf["parent_frame_id"] == "world"
            xyz = [tf["translation"][a] for a in "xyz"]
            np.testing.assert_allclose(xyz, [csv[f"{m}.{a}"][k] for a in "xyz"], atol=CSV_TOL)
            quat = [tf["rotation"][a] for a in "wxyz"]
            np.testing.assert_allclose(quat, [csv[f"{m}.q{a}"][k] for a in "wxyz"], atol=CSV_TOL)


def test_scalar_channels_decode_to_the_analytic_motion(
    exported: tuple[Path, dict[str, list[Any]], Any],
) -> None:
    """Velocities u = radius * OMEGA (analytic fixture), bearing 0 (B dead ahead), events as foxglove.Log."""
    _, by_topic, _ = exported
    for name, radius in (("A", RADIUS_A), ("B", RADIUS_A + GAP)):
        schema, _, message = by_topic[f"/{name}/velocity"][50]
        msg = json.loads(message.data)
        assert _conforms(msg, json.loads(schema.data))
        assert msg["u"] == pytest.approx(radius * OMEGA, abs=CSV_TOL)
        assert msg["v"] == pytest.approx(0.0, abs=CSV_TOL)
        assert msg["r"] == pytest.approx(
            OMEGA * np.cos(0.3 * np.sin(0.5)) if name == "B" else OMEGA, abs=CSV_TOL
        )
    bearing = [json.loads(m.data)["bearing"] for _, _, m in by_topic["/A/front/bearing"]]
    np.testing.assert_allclose(bearing, 0.0, atol=CSV_TOL)
    events = [(m.log_time, json.loads(m.data)["message"]) for _, _, m in by_topic["/events"]]
    assert events == [
        (round(T_CONNECT * 1e9), "connect A B"),
        (round(T_CONNECT * 1e9), "docked A B"),
        (round(T_DISCONNECT * 1e9), "disconnect A B"),
    ]
    assert by_topic["/events"][0][0].name == "foxglove.Log"


def test_summary_stored_as_metadata(exported: tuple[Path, dict[str, list[Any]], Any]) -> None:
    """summary.json is the metadata record murkit.summary, values JSON-encoded."""
    folder, _, _ = exported
    with (folder / "run.mcap").open("rb") as fh:
        records = {m.name: m.metadata for m in make_reader(fh).iter_metadata()}
    assert json.loads(records["murkit.summary"]["name"]) == "two-circles"


def test_negative_times_are_refused(tmp_path: Path) -> None:
    """MCAP log times are unsigned: a run starting before t = 0 is bad input naming the column."""
    folder = write_circle_result(tmp_path / "run", duration=0.1)
    path = folder / "trajectory.csv"
    lines = path.read_text().splitlines()
    lines[1] = "-0.5" + lines[1][lines[1].index(",") :]
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(DataError) as info:
        export_mcap(folder)
    assert info.value.key == "t"
