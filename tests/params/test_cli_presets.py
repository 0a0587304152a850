"""``murkit presets`` as a subprocess (spec 00: list shipped modules and their sources; exit 2 on bad input).

References: spec 06/07 preset names and table values (typed here), the spec-00 exit-status contract.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from murkit.params.preset import SHIPPED_PRESETS, list_presets, load_preset

#: The installed console script (spec 00), next to the interpreter of the test run.
MURKIT = str(Path(sys.executable).parent / "murkit")


def _murkit(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([MURKIT, "presets", *args], capture_output=True, text=True, timeout=120)


def test_list_shows_every_preset_with_configuration_and_sources() -> None:
    """Reference: spec 00 ('list shipped modules and their sources') and the spec 06/07 preset names."""
    result = _murkit()
    assert result.returncode == 0, result.stderr
    out = " ".join(result.stdout.split())
    for summary in list_presets():
        assert summary.name in out
        assert " ".join(summary.description.split())[:60] in out
        for source in summary.sources:
            assert " ".join(source.split())[:60] in out
        assert load_preset(summary.name).configuration in out
    assert [line for line in result.stdout.splitlines() if line in SHIPPED_PRESETS] == list(SHIPPED_PRESETS)


def test_show_one_preset_with_provenance() -> None:
    """Reference: spec 06 table P4 and spec 07 item 1: values with status, rule and source."""
    result = _murkit("bluerov-tank")
    assert result.returncode == 0, result.stderr
    out = result.stdout
    assert "mass = 11.4 kg" in out
    assert "quadratic_damping.sway = 103.25 kg/m" in out
    assert "derived (rule: added-mass-ratio)" in out
    assert "assumed; not in the tank source" in out
    assert "port 'starboard' = position [0, 0.169, 0] m" in out


def test_unknown_name_exits_2_with_the_list(tmp_path: Path) -> None:
    """Reference: spec 00: bad input exits with status 2 and a message, no traceback; the names are listed.
    A broken user file is refused the same way, naming the file and the line."""
    result = _murkit("bluerov3")
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    for name in SHIPPED_PRESETS:
        assert name in result.stderr
    bad = tmp_path / "mine.yaml"
    bad.write_text("murkit: 1\nname: [unclosed\n", encoding="utf-8")
    result = _murkit(str(bad))
    assert result.returncode == 2
    assert str(bad) in result.stderr and "line" in result.stderr and "Traceback" not in result.stderr
