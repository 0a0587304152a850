"""``--mcap-flavour ros2|json`` and ``--start-time`` on simulate and report (wired to ``write_mcap``).

Read back with the mcap reader: the default flavour carries ROS 2 message schemas (``ros2msg``), ``json`` the
JSON schemas; the first message's log time is the start time given (ISO 8601 or Unix seconds). A bad start
time, or an MCAP option without --mcap, is refused before anything is run or written.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from cli_helpers import murkit, short_case_a
from mcap.reader import make_reader

START_ISO = "2025-06-01T10:00:00Z"
START_UNIX = 1748772000  # the same instant
NS = 1_000_000_000


def mcap_facts(path: Path) -> tuple[set[str], int]:
    """Schema encodings and the first log time (ns) of an MCAP file."""
    with path.open("rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        assert summary is not None
        encodings = {s.encoding for s in summary.schemas.values()}
        first = min(m.log_time for _, _, m in reader.iter_messages())
    return encodings, first


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A short simulate run with the default MCAP: ROS 2 flavour, started at START_ISO."""
    base = tmp_path_factory.mktemp("mcap")
    out = base / "run"
    proc = murkit(
        "simulate", str(short_case_a(base)), "--out", str(out), "--no-figures", "--mcap",
        "--start-time", START_ISO,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    return out


def test_simulate_default_is_ros2_at_the_start_time(run_folder: Path) -> None:
    encodings, first = mcap_facts(run_folder / "run.mcap")
    assert "ros2msg" in encodings
    assert first == START_UNIX * NS


def test_report_json_flavour_with_unix_seconds(run_folder: Path) -> None:
    proc = murkit(
        "report", str(run_folder), "--no-figures", "--mcap", "--mcap-flavour", "json",
        "--start-time", str(START_UNIX + 5),
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    encodings, first = mcap_facts(run_folder / "run.mcap")
    assert encodings == {"jsonschema"}
    assert first == (START_UNIX + 5) * NS


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--mcap", "--start-time", "yesterday"], "--start-time"),
        (["--mcap", "--start-time", "1960-01-01T00:00:00Z"], "--start-time"),
        (["--start-time", START_ISO], "--mcap"),
        (["--mcap-flavour", "json"], "--mcap"),
    ],
)
def test_bad_mcap_options_refused_before_the_run(tmp_path: Path, args: list[str], needle: str) -> None:
    out = tmp_path / "run"
    proc = murkit("simulate", str(short_case_a(tmp_path)), "--out", str(out), "--no-figures", *args)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert needle in proc.stderr, proc.stderr
    assert not out.exists()


def test_unknown_flavour_is_a_usage_error(tmp_path: Path) -> None:
    proc = murkit("report", str(tmp_path), "--mcap", "--mcap-flavour", "ros1")
    assert proc.returncode == 2 and "ros1" in proc.stderr and "ros2" in proc.stderr
