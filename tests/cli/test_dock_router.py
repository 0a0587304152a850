"""``murkit dock --agents processes --router ADDRESS`` with no router there: bad input, exit 2 (was 1).

The address is what the user wrote; the message names it and says what to do. Port 1 on loopback: nothing
listens there (it is a privileged port no test service uses).
"""

from __future__ import annotations

import json
from pathlib import Path

from cli_helpers import EXAMPLES, murkit

DEAD = "tcp/127.0.0.1:1"


def test_dead_router_is_bad_input(tmp_path: Path) -> None:
    out = tmp_path / "dock"
    proc = murkit(
        "dock", str(EXAMPLES / "docking-p7.yaml"), "--agents", "processes", "--router", DEAD,
        "--samples", "1", "--no-figures", "--out", str(out),
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    assert f"no Zenoh router answers at {DEAD}" in proc.stderr and "--router" in proc.stderr
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert summary["status"] == "failed" and summary["exit_status"] == 2
