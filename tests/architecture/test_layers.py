"""The package layering of docs/architecture.md, read from the source's own imports (issue 14).

Every ``murkit`` subpackage (or top-level module) sits on one layer; an import may only reach the same or a
lower layer, and no two packages may import each other, directly or through others. The imports are read with
:mod:`ast` from every file under ``src/murkit`` (module-level and function-level imports alike), so a lazy
import inside a function counts too.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2] / "src" / "murkit"

#: Lowest first. Units on one line share a layer and may not import each other unless listed in SAME_LAYER_OK.
LAYERS: list[tuple[str, ...]] = [
    ("errors",),
    ("backend", "interrupt", "results"),
    ("formats",),
    ("kinematics",),
    ("propulsion",),
    ("params",),
    ("dynamics",),
    ("multibody",),
    ("sim",),
    ("control",),
    ("assembly", "docking"),
    ("scenario",),
    ("sysid", "validation", "report", "export", "gym"),
    ("sweep",),
    ("demo", "demo_four"),
    ("cli", "__init__"),
    ("__main__",),
]
LAYER_OF = {unit: i for i, units in enumerate(LAYERS) for unit in units}

#: The packages of the core, which must load neither pydantic nor the YAML reader.
CORE = ("kinematics", "propulsion", "params", "dynamics", "multibody", "sim", "control")


def _unit(path: Path) -> str:
    rel = path.relative_to(SRC)
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem


def _imports() -> list[tuple[str, str, str]]:
    """(importing unit, imported unit, file:line) for every murkit import in the package."""
    edges = []
    for path in sorted(SRC.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            names: list[str] = []
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            for name in names:
                parts = name.split(".")
                if parts[0] != "murkit" or len(parts) < 2:
                    continue
                target = parts[1]
                if target not in LAYER_OF:
                    continue
                edges.append((_unit(path), target, f"{path.relative_to(SRC)}:{node.lineno}"))
                break
    return edges


def test_every_package_has_a_layer() -> None:
    units = {_unit(p) for p in SRC.rglob("*.py")}
    assert units - set(LAYER_OF) == set(), "add the new package to LAYERS and docs/architecture.md"


def test_no_import_reaches_a_higher_layer() -> None:
    upward = [
        f"{where}: {src} (layer {LAYER_OF[src]}) imports {dst} (layer {LAYER_OF[dst]})"
        for src, dst, where in _imports()
        if src != dst and LAYER_OF[dst] >= LAYER_OF[src]
    ]
    assert upward == []


def test_no_package_level_loop() -> None:
    graph: dict[str, set[str]] = {}
    for src, dst, _ in _imports():
        if src != dst:
            graph.setdefault(src, set()).add(dst)

    def reaches(a: str, b: str, seen: set[str]) -> bool:
        for n in graph.get(a, ()):
            if n == b or (n not in seen and (seen.add(n) or reaches(n, b, seen))):
                return True
        return False

    loops = sorted(u for u in graph if reaches(u, u, set()))
    assert loops == []


@pytest.mark.parametrize("package", CORE)
def test_core_loads_neither_pydantic_nor_the_yaml_reader(package: str) -> None:
    code = f"import sys, murkit.{package}; print('pydantic' in sys.modules, 'ruamel.yaml' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "False"]
