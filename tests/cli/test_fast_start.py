"""``murkit --version`` and ``murkit --help`` start without the simulator stack (issue 17, item 1).

Structural, not timed: a fresh interpreter runs ``murkit.cli.main`` and then lists what it imported. Building
the parser imports every command module, so each must keep its heavy imports inside the functions that run.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

HEAVY = ("murkit.sim", "casadi", "matplotlib", "dask", "distributed", "zenoh", "scipy", "numpy", "pydantic")
"""Packages a start-up must not load (the simulator stack and what it stands on)."""

PROBE = """
import json, sys
import murkit.cli
try:
    murkit.cli.main({argv!r})
except SystemExit:
    pass
sys.stdout.flush()
print(json.dumps(sorted(sys.modules)), file=sys.stderr)
"""


def loaded_after(argv: list[str]) -> list[str]:
    proc = subprocess.run(
        [sys.executable, "-c", PROBE.format(argv=argv)], capture_output=True, text=True, timeout=120
    )
    modules: list[str] = json.loads(proc.stderr.strip().splitlines()[-1])
    return modules


@pytest.mark.parametrize(
    "argv", [["--version"], ["--help"], ["simulate", "--help"], ["identify", "drag", "--help"]]
)
def test_start_imports_no_simulator_stack(argv: list[str]) -> None:
    """None of HEAVY (nor a submodule of one) is in sys.modules after the command."""
    modules = loaded_after(argv)
    assert "murkit.cli.simulate" in modules  # the parser was built with every command
    heavy = [m for m in modules if any(m == h or m.startswith(h + ".") for h in HEAVY)]
    assert heavy == []
