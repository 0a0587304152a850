"""``murkit identify`` marks its result folder as written by ``identify`` (it said ``murkit`` before)."""

from __future__ import annotations

import json
from pathlib import Path

from cli_helpers import murkit

from murkit.results import MARKER_NAME
from murkit.sysid import synthetic as S

TABLE = Path(S.__file__).parent / "data" / "t200_bluerobotics_2019.csv"


def test_identify_folder_marker_names_the_command(tmp_path: Path) -> None:
    out = tmp_path / "thr"
    proc = murkit("identify", "thruster", str(TABLE), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    marker = json.loads((out / MARKER_NAME).read_text(encoding="utf-8"))
    assert marker["command"] == "identify"
