"""docs/api-quickstart.md runs as written, and what it shows is the physics (issue 14, API quick-start).

Every ``python`` block of the page is executed in order, in one namespace, in a fresh folder. The result is then
checked against what murkit did not compute: the analytic terminal heave speed of a body whose net buoyancy
``rho g V - m g`` is balanced by its heave drag ``d_l w + d_q w |w|`` (the welded pair is two such bodies side
by side, so it rises at the speed of one), the mirror symmetry of the pair (both hulls at the same depth), and
the welds holding.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from murkit.params.preset import load_preset
from murkit.params.vehicle import Environment

PAGE = Path(__file__).resolve().parents[1] / "docs" / "api-quickstart.md"

#: The run lasts 20 s; the heave time constant (m + Z_wdot) / (2 d_q w) is about 1.5 s, so the speed has
#: converged to well under this relative error.
TERMINAL_SPEED_RTOL = 1e-4
#: Welds are held by projection to round-off (spec 02: residuals below 1e-9 m).
WELD_TOL_M = 1e-9


def _blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", PAGE.read_text(encoding="utf-8"), flags=re.S)


@pytest.fixture(scope="module")
def page_namespace(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    folder = tmp_path_factory.mktemp("quickstart")
    namespace: dict[str, Any] = {"__name__": "quickstart"}
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(folder)
        for block in _blocks():
            exec(compile(block, str(PAGE), "exec"), namespace)
    namespace["_folder"] = folder
    return namespace


def test_the_page_has_code_to_run() -> None:
    assert len(_blocks()) >= 3


def test_pair_rises_at_the_analytic_terminal_speed(page_namespace: dict[str, Any]) -> None:
    p = load_preset("bluerov-tank").params
    env = Environment()
    net = env.rho * env.g * p.volume - p.mass * env.g  # N, upwards
    d_l, d_q = p.linear_damping[2], p.quadratic_damping[2]
    w_t = (-d_l + np.sqrt(d_l**2 + 4 * d_q * net)) / (2 * d_q)  # m/s, positive root
    traj = page_namespace["traj"]
    assert net > 0
    for v in ("v1", "v2"):
        assert traj.column(f"{v}.w")[-1] == pytest.approx(-w_t, rel=TERMINAL_SPEED_RTOL)


def test_pair_stays_mirror_symmetric_and_welded(page_namespace: dict[str, Any]) -> None:
    traj = page_namespace["traj"]
    np.testing.assert_allclose(traj.column("v1.z"), traj.column("v2.z"), atol=WELD_TOL_M)
    np.testing.assert_allclose(traj.column("v2.y") - traj.column("v1.y"), 0.338, atol=WELD_TOL_M)
    assert traj.max_residuals[0] < WELD_TOL_M


def test_pushes_and_files(page_namespace: dict[str, Any]) -> None:
    driven = page_namespace["driven"]
    assert driven.column("v1.u")[-1] > 0  # 10 N forward on v1 and 1600 us on every thruster of v2
    folder = page_namespace["_folder"]
    assert (folder / "pair.png").stat().st_size > 0
    assert "trajectory.csv" in {p.name for p in page_namespace["written"]}
