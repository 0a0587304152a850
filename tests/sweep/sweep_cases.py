"""Scenario documents of the sweep tests and the analytic surge response they are checked against.

The base case is one Table-P1 test module (spec 06: m = 20 kg, X_udot = 2.5 kg, X_u = 5 kg/s, no quadratic
damping, neutrally buoyant, CoB on the z axis) pushed by a constant surge force F at its CoM from rest. Surge is
then decoupled (no sway/heave/rotation, so Coriolis and restoring terms vanish) and

    u(t) = F / X_u * (1 - exp(-t / tau)),   x(t) = F / X_u * (t - tau * (1 - exp(-t / tau))),   tau = (m + X_udot) / X_u.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np

MASS_KG = 20.0  # table P1
ADDED_MASS_SURGE_KG = 2.5  # table P1
DAMPING_SURGE_KG_S = 5.0  # table P1
FORCE_N = 1.0

SEED = 31
SAMPLES = 8
MASS_SPREAD = 0.1  # relative, uniform +-10 %
DAMPING_STD = 0.2  # relative, normal


def surge_doc(
    *,
    duration: float = 10.0,
    dt: float = 0.01,
    output_every: int = 10,
    seed: int = SEED,
    parameters: list[dict[str, Any]] | None = None,
    extra: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The base case with uncertain surge damping (normal, relative) and mass (uniform, relative)."""
    if parameters is None:
        parameters = [
            {"key": "linear_damping[0]", "modules": ["A"], "distribution": "normal", "std": DAMPING_STD,
             "relative": True},
            {"key": "mass", "modules": ["A"], "distribution": "uniform", "low": -MASS_SPREAD, "high": MASS_SPREAD,
             "relative": True},
        ]  # fmt: skip
    unc: dict[str, Any] = {"seed": seed, "parameters": parameters, "bands": ["A.x", "A.u", "A.y"]}
    unc["metrics"] = ["final.A.u", "final.A.x", "max.A.u"]
    unc.update(extra or {})
    return {
        "murkit": 1,
        "name": "surge",
        "modules": {"A": {"preset": "test-module"}},
        "inputs": {"A": {"wrench": [FORCE_N, 0, 0, 0, 0, 0]}},
        "simulation": {"duration": duration, "dt": dt, "output_every": output_every},
        "uncertainties": unc,
    }


def write_doc(path: Path, doc: dict[str, Any]) -> Path:
    """Write a scenario document (JSON is YAML 1.2, so the scenario loader reads it as written)."""
    path.write_text(json.dumps(doc, indent=1), encoding="utf-8")
    return path


def surge_u(t: np.ndarray, mass: float, damping: float) -> np.ndarray:
    """Analytic surge speed (m/s) of the base case at times t (s)."""
    tau = (mass + ADDED_MASS_SURGE_KG) / damping
    return np.asarray(FORCE_N / damping * (1.0 - np.exp(-t / tau)))


def surge_x(t: np.ndarray, mass: float, damping: float) -> np.ndarray:
    """Analytic north position (m) of the base case at times t (s)."""
    tau = (mass + ADDED_MASS_SURGE_KG) / damping
    return np.asarray(FORCE_N / damping * (t - tau * (1.0 - np.exp(-t / tau))))


def murkit(*args: str, cwd: Path, timeout: float = 180) -> subprocess.CompletedProcess[str]:
    """Run the installed murkit command line."""
    return subprocess.run(
        [sys.executable, "-m", "murkit.cli", *args], capture_output=True, text=True, cwd=cwd, timeout=timeout
    )
