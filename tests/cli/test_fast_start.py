"""``murkit --version`` and ``murkit --help`` start without the simulator stack (issue 17, item 1).

Structural, not timed: a fresh interpreter runs ``murkit.cli.main`` and then lists what it imported. Building
the parser imports every command module, so each must keep its heavy imports inside the functions that run.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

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


CONTROLLER_STACK = (
    "murkit.assembly.controller",
    "murkit.assembly.lqr",
    "murkit.assembly.allocation",
    "murkit.assembly.thruster_faults",
    "murkit.control",
    "scipy.optimize",
    "scipy.integrate",
    "matplotlib",
)
"""What an open-loop run does not use: the assembly controller, its solvers and the adaptive reference integrator
(SciPy's optimisers and integrators take ~0.7 s to import), and, with ``--no-figures``, the plotting stack."""


def test_open_loop_run_imports_no_controller_stack(tmp_path: Path) -> None:
    """A one-step open-loop ``murkit simulate`` (no ``controller:`` section) loads none of CONTROLLER_STACK, and
    it does run: the simulator itself is loaded and the folder is written."""
    scenario = tmp_path / "pair.yaml"
    text = (EXAMPLES / "bluerov-pair-straight.yaml").read_text()
    assert "duration: 12.0," in text
    scenario.write_text(text.replace("duration: 12.0,", "duration: 0.01,"))
    out = tmp_path / "out"
    modules = loaded_after(["simulate", str(scenario), "--out", str(out), "--no-figures"])
    assert "murkit.sim.simulation" in modules and "casadi" in modules
    assert json.loads((out / "summary.json").read_text())["status"] == "completed"
    heavy = [m for m in modules if any(m == h or m.startswith(h + ".") for h in CONTROLLER_STACK)]
    assert heavy == []
