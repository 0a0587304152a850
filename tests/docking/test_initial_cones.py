"""Initial poses that put a camera's target outside its cone are refused at load (issue 18, item 5; spec 05).

Reference: Table P7's start has every target inside its 25° cone (``test_cones.test_bearing_of_p7_initial_state``
computes the bearings by hand: 11.5°, -19.5° and 2.2°). Turning v1 by +1 rad puts O_A at -1.0 rad + 0.2 rad =
-45.8° from its front camera, beyond 25°; a margin of 20° leaves a 5° cone, narrower than the front camera's
11.5°, while 5° leaves 20°, wider than every start bearing.
"""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from murkit.docking.cones import initial_cone_violations
from murkit.errors import ScenarioError
from murkit.scenario.docking import load_docking_scenario

P7 = Path("examples/docking-p7.yaml").resolve()


def test_p7_start_is_accepted() -> None:
    """The shipped Table P7 start sees every target: no violation, the file loads."""
    assert initial_cone_violations(load_docking_scenario(P7)) == []


def test_a_target_out_of_view_is_refused_naming_vehicle_camera_bearing_and_limit() -> None:
    """v1 turned to yaw 0.8 rad: O_A at -45.8° from the front camera, whose limit is ±25°."""
    with pytest.raises(ScenarioError) as info:
        load_docking_scenario(P7, ["vehicles.v1.initial.yaw=0.8"])
    err = info.value
    assert err.file == str(P7) and err.key == "vehicles.v1.cameras.front"
    text = str(err)
    assert "v1" in text and "'front'" in text and "O_A" in text
    assert f"{math.degrees(-0.8):+.1f} deg" in text and "25.0 deg" in text


def test_the_violation_values_are_the_bearing_and_the_limit() -> None:
    """The domain check reports the hand-computed bearing of every camera that lost its target."""
    p7 = load_docking_scenario(P7)
    v1 = dataclasses.replace(p7.vehicle("v1"), x0=np.array([4.0, 3.0, 0.0, 0.0, 0.0, 0.0]))
    sc = dataclasses.replace(p7, vehicles=(v1, p7.vehicle("v2")))  # front: O_A at 0°; port: v2 at -31.0°
    found = initial_cone_violations(sc)
    assert [(c.vehicle, c.camera, c.target) for c in found] == [("v1", "port", "v2")]
    np.testing.assert_allclose(found[0].bearing, math.atan2(-5.0, -3.0) + math.pi / 2, atol=1e-12)
    np.testing.assert_allclose(found[0].limit, math.radians(25.0), atol=1e-15)


def test_the_limit_is_the_cone_the_controller_imposes() -> None:
    """With ``cone_margin_deg`` the limit is the half-angle less the margin: 20° refuses the front camera's
    11.5° (and every other camera: the port camera sees v2 at -19.5°), 5° accepts them."""
    load_docking_scenario(P7, ["controller.cone_margin_deg=5"])
    with pytest.raises(ScenarioError) as info:
        load_docking_scenario(P7, ["controller.cone_margin_deg=20"])
    assert info.value.key == "vehicles.v1.cameras.front" and "5.0 deg" in str(info.value)


def test_vehicles_on_top_of_each_other_are_refused() -> None:
    """A target at the camera's own position has no bearing: refused, not silently accepted."""
    with pytest.raises(ScenarioError) as info:
        load_docking_scenario(P7, ["vehicles.v2.initial.position=[4, 3]"])
    assert info.value.key == "vehicles.v1.cameras.port" and "no bearing" in str(info.value)


def test_murkit_dock_exits_2_on_a_file_that_must_be_refused(tmp_path: Path) -> None:
    """A file whose v2 faces away from v1 (yaw +2.56 rad instead of -0.58): exit 2, the camera and the
    bearing named, no traceback, no result folder."""
    text = P7.read_text()
    assert "yaw: -0.58" in text
    bad = tmp_path / "away.yaml"
    bad.write_text(text.replace("yaw: -0.58", "yaw: 2.56", 1))
    out = tmp_path / "o"
    proc = subprocess.run(
        [sys.executable, "-m", "murkit.cli", "dock", str(bad), "--out", str(out)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    assert "away.yaml" in proc.stderr and "vehicles.v2.cameras.starboard" in proc.stderr
    assert "deg from the camera axis" in proc.stderr and "Traceback" not in proc.stderr
    assert not out.exists()
