"""Fixtures of the report tests: result folders written from the analytic motion of ``report_fixtures``."""

from __future__ import annotations

from pathlib import Path

import pytest
from report_fixtures import write_circle_result, write_sweep_result


@pytest.fixture
def circle_result(tmp_path: Path) -> Path:
    return write_circle_result(tmp_path / "run")


@pytest.fixture
def sweep_result(tmp_path: Path) -> Path:
    return write_sweep_result(tmp_path / "sweep")
