"""Fixtures of the preset tests."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from preset_cases import PresetWriter
from ruamel.yaml import YAML


@pytest.fixture
def write_preset(tmp_path: Path) -> PresetWriter:
    """Write a preset dict as YAML into ``tmp_path`` and return the file's path."""
    counter = iter(range(1_000_000))

    def write(data: dict[str, Any]) -> Path:
        path = tmp_path / f"preset-{next(counter)}.yaml"
        yaml = YAML(typ="safe", pure=True)
        yaml.default_flow_style = None
        with path.open("w", encoding="utf-8") as fh:
            yaml.dump(data, fh)
        return path

    return write
