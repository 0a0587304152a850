"""Shared helpers of the CLI tests: run murkit in a fresh interpreter, write small scenario files."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
RUN_TIMEOUT_S = 300.0
"""Generous: the machine may be busy; no test asserts a duration."""


def murkit(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    """``python -m murkit.cli ARGS`` in a fresh interpreter."""
    return subprocess.run(
        [sys.executable, "-m", "murkit.cli", *args],
        capture_output=True,
        text=True,
        timeout=RUN_TIMEOUT_S,
        cwd=cwd,
    )


def short_case_a(folder: Path, *, duration: float = 0.2, extra: str = "") -> Path:
    """examples/case-a.yaml cut to ``duration`` seconds (``extra`` replaces the simulation line's tail)."""
    text = (EXAMPLES / "case-a.yaml").read_text(encoding="utf-8")
    text = text.replace("duration: 30.0", f"duration: {duration}")
    path = folder / "case-a-short.yaml"
    path.write_text(text + extra, encoding="utf-8")
    return path
