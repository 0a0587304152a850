"""``murkit export urdf|sdf SOURCE -o FILE [--force]``: the API's model through the command line.

The file the command writes is byte for byte the one :func:`murkit.export.write_urdf` / ``write_sdf`` write
for the same source (the API's own tests check its content); a file that exists is refused unless --force.
"""

from __future__ import annotations

from pathlib import Path
from xml.etree import ElementTree as ET

import pytest
from cli_helpers import EXAMPLES, murkit

from murkit.export import write_sdf, write_urdf

WRITERS = {"urdf": write_urdf, "sdf": write_sdf}
ROOT_TAG = {"urdf": "robot", "sdf": "sdf"}


@pytest.mark.parametrize("fmt", sorted(WRITERS))
@pytest.mark.parametrize("source", ["bluerov-tank", str(EXAMPLES / "case-a.yaml")])
def test_export_writes_what_the_api_writes(tmp_path: Path, fmt: str, source: str) -> None:
    out = tmp_path / f"model.{fmt}"
    proc = murkit("export", fmt, source, "-o", str(out))
    assert proc.returncode == 0, proc.stderr
    assert str(out) in proc.stdout
    assert ET.parse(out).getroot().tag == ROOT_TAG[fmt]
    reference = WRITERS[fmt](source, tmp_path / f"api.{fmt}")
    assert out.read_bytes() == reference.read_bytes()


def test_existing_file_refused_then_replaced_with_force(tmp_path: Path) -> None:
    out = tmp_path / "mine.urdf"
    out.write_text("my own notes\n")
    proc = murkit("export", "urdf", "bluerov-tank", "-o", str(out))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "mine.urdf" in proc.stderr and "--force" in proc.stderr, proc.stderr
    assert out.read_text() == "my own notes\n"
    proc = murkit("export", "urdf", "bluerov-tank", "-o", str(out), "--force")
    assert proc.returncode == 0, proc.stderr
    assert ET.parse(out).getroot().tag == "robot"


def test_unknown_preset_and_missing_folder_exit_2(tmp_path: Path) -> None:
    proc = murkit("export", "sdf", "no-such-vehicle", "-o", str(tmp_path / "m.sdf"))
    assert proc.returncode == 2 and "no-such-vehicle" in proc.stderr and "Traceback" not in proc.stderr
    proc = murkit("export", "sdf", "bluerov-tank", "-o", str(tmp_path / "nope" / "m.sdf"))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
