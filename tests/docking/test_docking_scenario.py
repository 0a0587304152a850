"""Docking scenario files: Table P7 as shipped, strict validation, YAML 1.2 numbers (spec 00; spec 06 P7)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from murkit.errors import ScenarioError
from murkit.formats.yaml_io import load_yaml
from murkit.scenario.docking import (
    CONFIGURATIONS,
    apply_overrides,
    docking_scenario_from_dict,
    load_docking_scenario,
)

P7 = Path("examples/docking-p7.yaml")


def test_example_is_table_p7() -> None:
    """The shipped example carries every value of Table P7 (spec 06), converted to SI."""
    sc = load_docking_scenario(P7)
    c = sc.controller
    assert (c.kappa, c.gamma, c.rounds, c.horizon, c.dt, sc.samples) == (30.0, 2.0, 15, 30, 0.05, 800)
    assert c.tableau.name == "rk4"
    v1, v2 = sc.vehicle("v1"), sc.vehicle("v2")
    for v in (v1, v2):
        np.testing.assert_array_equal(v.M_diag, [10, 10, 1])
        np.testing.assert_array_equal(v.D_diag, [30, 30, 1])
        np.testing.assert_array_equal(v.u_max, [5, 5, 1.5])
        np.testing.assert_array_equal(v.P, [15, 15, 15])
        np.testing.assert_array_equal(v.W, [10, 10, 10])
        np.testing.assert_array_equal(v.R, [10, 10, 10])
        for cam in v.cameras:
            assert cam.half_angle == pytest.approx(np.radians(25.0))
    np.testing.assert_array_equal(v1.x0, [4, 3, -0.2, 0, 0, 0])
    np.testing.assert_array_equal(v2.x0, [1, -2, -0.58, 0, 0, 0])
    np.testing.assert_array_equal(sc.objects["O_A"], [6.1, 3.0])
    assert v1.distance_limits[0].d_max == 3.0 and v1.distance_limits[0].target == "O_A"
    angles = {(v.name, c.target): np.degrees(c.mounting_angle) for v in (v1, v2) for c in v.cameras}
    assert angles == pytest.approx({("v1", "O_A"): 0.0, ("v1", "v2"): -90.0, ("v2", "v1"): 90.0})
    assert sc.links == (("v1", "v2"),)


def _data() -> dict:
    return load_yaml(P7)


def _error(data: dict) -> ScenarioError:
    with pytest.raises(ScenarioError) as info:
        docking_scenario_from_dict(data, file="s.yaml")
    assert info.value.file == "s.yaml"
    return info.value


def test_yaml12_numbers_are_numbers(tmp_path: Path) -> None:
    """``3e1`` is the number 30.0 under YAML 1.2 (a YAML 1.1 loader would give the string '3e1')."""
    text = P7.read_text().replace("kappa: 30 ", "kappa: 3e1 ")
    assert "kappa: 3e1" in text
    (tmp_path / "s.yaml").write_text(text)
    assert load_docking_scenario(tmp_path / "s.yaml").controller.kappa == 30.0


@pytest.mark.parametrize(
    ("edit", "key"),
    [
        (lambda d: d["controller"].update(kapa=30), "controller.kapa"),
        (lambda d: d["vehicles"]["v1"]["cameras"]["front"].update(half_angle_deg="25"), "half_angle_deg"),
        (lambda d: d["simulation"].update(samples=1e3), "simulation.samples"),
        (lambda d: d["simulation"].update(samples=True), "simulation.samples"),
        (lambda d: d.pop("murkit"), "murkit"),
        (lambda d: d.update(murkit=2), "murkit"),
        (
            lambda d: d["vehicles"]["v2"]["cameras"]["starboard"].update(target="v3"),
            "cameras.starboard.target",
        ),
        (lambda d: d.update(links=[]), "cameras.port.target"),
        (
            lambda d: d["vehicles"]["v1"]["distance_limits"][0].update(object="O_B"),
            "distance_limits[0].object",
        ),
        (lambda d: d["vehicles"]["v1"]["model"].update(M_diag=[10, -10, 1]), "vehicles.v1.model"),
        (lambda d: d["vehicles"]["v1"]["initial"].update(yaw_deg=3.0), "vehicles.v1.initial"),
        (lambda d: d["capture"][0].update(between=["v1", "v1"]), "capture[0].between"),
        (lambda d: d["controller"].update(cone_margin_deg=30), "controller.cone_margin_deg"),
        (lambda d: d["controller"]["solver"].update(name="snopt"), "controller.solver.name"),
        (lambda d: d["controller"].update(multiplier_update="newton"), "controller.multiplier_update"),
        (lambda d: d["controller"].update(time_budget=0), "controller.time_budget"),
        (lambda d: d["simulation"].update(plant="bluerov"), "simulation.plant"),
        (lambda d: d["simulation"].update(bluerov={"depth": 2.0}), "simulation.bluerov"),
        (
            lambda d: d["simulation"].update(plant="bluerov-6dof", bluerov={"dt": 0.03}),
            "simulation.bluerov.dt",
        ),
        (
            lambda d: d["simulation"].update(plant="bluerov-6dof", bluerov={"preset": "no-such-rov"}),
            "simulation.bluerov.preset",
        ),
        (
            lambda d: d["simulation"].update(plant="bluerov-6dof", bluerov={"preset": "bluerov-bracket"}),
            "simulation.bluerov.preset",
        ),
        (
            lambda d: d["controller"]["solver"].update(name="ipopt", options={"no_such_option": 3}),
            "controller.solver.options",
        ),
        (
            lambda d: d["controller"]["solver"].update(name="ipopt", options={"tol": -1.0}),
            "controller.solver.options",
        ),
        (
            lambda d: d["controller"]["solver"].update(name="ipopt", options={"tol": float("nan")}),
            "controller.solver.options",
        ),
        (
            lambda d: d["controller"]["solver"].update(name="ipopt-opti-faithful", options={"tol": 1e-6}),
            "controller.solver.options",
        ),
        (
            lambda d: d["controller"]["solver"].update(name="ipopt", final_max_iter=3),
            "controller.solver.final_max_iter",
        ),
    ],
    ids=[
        "unknown key",
        "string for a number",
        "float for an integer",
        "bool for an integer",
        "missing version",
        "wrong version",
        "unknown camera target",
        "target not linked",
        "unknown object",
        "negative mass",
        "yaw given twice",
        "capture with itself",
        "margin eats the cone",
        "unknown solver",
        "unknown multiplier update",
        "zero time budget",
        "unknown plant",
        "bluerov settings without the 6-DOF plant",
        "plant step does not divide dt",
        "unknown preset",
        "preset without thrusters",
        "unknown solver option",
        "solver option out of range",
        "NaN solver option",
        "options for the faithful configuration",
        "final_max_iter without sqp",
    ],
)
def test_bad_scenarios_name_the_key(edit, key: str) -> None:
    """Every refusal is a ScenarioError naming the file and the dotted key (never a bare exception)."""
    data = _data()
    edit(data)
    err = _error(data)
    assert err.key is not None and key in err.key, (err.key, str(err))


def test_anchors_are_refused(tmp_path: Path) -> None:
    """YAML anchors/aliases (billion-laughs expansion) are refused with the file named."""
    text = P7.read_text().replace("model: {M_diag: [10, 10, 1]", "model: &m {M_diag: [10, 10, 1]", 1)
    (tmp_path / "a.yaml").write_text(text)
    with pytest.raises(ScenarioError) as info:
        load_docking_scenario(tmp_path / "a.yaml")
    assert "a.yaml" in str(info.value)


def test_overrides_are_typed_and_validated() -> None:
    """``--set`` values are YAML 1.2 (typed), and a bad one is refused by the schema naming its key."""
    sc = load_docking_scenario(P7, ["simulation.samples=12", "controller.weights.R=[1, 2, 3e-1]"])
    assert sc.samples == 12
    np.testing.assert_array_equal(sc.vehicle("v2").R, [1.0, 2.0, 0.3])
    with pytest.raises(ScenarioError) as info:
        load_docking_scenario(P7, ["simulation.sample=12"])
    assert info.value.key == "simulation.sample"
    with pytest.raises(ScenarioError):
        apply_overrides({"a": 1}, ["a.b=2"])
    with pytest.raises(ScenarioError):
        apply_overrides({"a": 1}, ["novalue"])


def test_default_configuration_is_the_real_time_one() -> None:
    """The shipped P7 file and a file without solver keys both run the real-time configuration (issue 17,
    item 4): SQP, one iteration per round, the final round converged in at most 4, closed-form consensus,
    Nesterov updates; naming IPOPT without ``max_iter`` gives it its own 200 iterations, not the SQP's one."""
    for sc in (load_docking_scenario(P7), load_docking_scenario(P7, CONFIGURATIONS["real-time"])):
        c = sc.controller
        assert (c.solver, c.solver_options["max_iter"], c.final_max_iter) == ("sqp", 1, 4)
        assert (c.multiplier_update, c.consensus) == ("nesterov", "closed-form")
    data = _data()
    del data["controller"]["solver"]
    assert docking_scenario_from_dict(data).controller.solver == "sqp"
    data["controller"]["solver"] = {"name": "ipopt"}
    c = docking_scenario_from_dict(data).controller
    assert (c.solver_options["max_iter"], c.final_max_iter) == (200, None)
    faithful = load_docking_scenario(P7, CONFIGURATIONS["source-faithful"]).controller
    assert (faithful.solver, faithful.consensus, faithful.multiplier_update) == (
        "ipopt-opti-faithful",
        "states",
        "subgradient",
    )


def test_solver_and_plant_keys_reach_the_settings() -> None:
    """The issue-7 keys (solver name, multiplier update, consensus form, time budget) and the 6-DOF plant keys
    arrive in the domain objects as written (time budget in s, depth in m); the defaults are documented ones:
    IPOPT stage-wise, sub-gradient updates, closed-form consensus, no time budget, planar plant (the IPOPT
    configuration named, the one this test was written for; the real-time default is checked in
    ``test_default_configuration_is_the_real_time_one``)."""
    sc = load_docking_scenario(P7, CONFIGURATIONS["ipopt"])
    c = sc.controller
    assert (c.solver, c.multiplier_update, c.consensus, c.time_budget) == (
        "ipopt",
        "subgradient",
        "closed-form",
        None,
    )
    assert sc.plant == "planar"
    sc = load_docking_scenario(
        P7,
        [
            "controller.solver.name=sqp",
            "controller.solver.max_iter=1",
            "controller.multiplier_update=nesterov",
            "controller.consensus=states",
            "controller.time_budget=0.04",
            "simulation.plant=bluerov-6dof",
            "simulation.bluerov={depth: 2.5, dt: 0.01, gains: {k_z: 50}}",
        ],
    )
    c = sc.controller
    assert (c.solver, c.multiplier_update, c.consensus, c.time_budget) == ("sqp", "nesterov", "states", 0.04)
    assert c.solver_options["max_iter"] == 1
    assert sc.plant == "bluerov-6dof"
    assert (sc.bluerov.depth, sc.bluerov.dt, sc.bluerov.gains.k_z, sc.bluerov.preset) == (
        2.5,
        0.01,
        50.0,
        "bluerov-tank",
    )
