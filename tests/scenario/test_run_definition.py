"""A scenario must say one run: whole fixed steps, and one order for the events of a pair (issue 15, item 6).

Measured before: ``dt: 0.3`` with ``duration: 1.0`` ran 3 steps, ended at 0.9 s and wrote ``duration: 0.9`` into
the summary, exit 0; a connect and a disconnect of one pair at the same time were both accepted (the pair
stopped dead). Both are now refused at their key before anything runs.
"""

from __future__ import annotations

from typing import Any

import pytest

from murkit.errors import ScenarioError
from murkit.scenario.morphology import scenario_from_dict


def _doc(**simulation: Any) -> dict[str, Any]:
    return {
        "murkit": 1,
        "name": "run-definition",
        "modules": {"a": {"preset": "test-module", "position": [0, 0, 0]},
                    "b": {"preset": "test-module", "position": [0, 1, 0]}},
        "simulation": {"duration": 1.0, "dt": 0.01, **simulation},
    }  # fmt: skip


def test_duration_not_a_whole_number_of_steps_is_refused_with_both_remedies() -> None:
    with pytest.raises(ScenarioError) as err:
        scenario_from_dict(_doc(dt=0.3))
    assert err.value.key == "simulation.dt"
    assert "0.333333" in str(err.value) and "0.9 s" in str(err.value)


@pytest.mark.parametrize(("duration", "dt"), [(1.0, 0.01), (12.0, 0.005), (0.3, 0.1), (40.0, 0.05)])
def test_decimal_steps_that_divide_the_run_are_accepted(duration: float, dt: float) -> None:
    # 0.3 / 0.1 = 2.9999999999999996 in binary: a whole number of steps all the same. Sphere hulls: RK4 is
    # stable on them up to dt = 0.83 s (test-module's fast mode needs dt <= 0.025 s, see test_rk4_stability).
    doc = _doc(duration=duration, dt=dt)
    for m in doc["modules"].values():
        m["preset"] = "sphere-hull"
    scenario = scenario_from_dict(doc)
    assert scenario.duration == duration


def test_adaptive_integrator_needs_no_whole_steps() -> None:
    scenario = scenario_from_dict(_doc(dt=0.3, integrator="adaptive"))
    assert scenario.duration == 1.0


def test_connect_and_disconnect_of_one_pair_at_one_time_is_refused() -> None:
    doc = _doc()
    doc["events"] = [
        {"at": 0.5, "connect": ["a", "b"], "point": [0, 0.5, 0]},
        {"at": 0.5, "disconnect": ["a", "b"]},
    ]
    with pytest.raises(ScenarioError) as err:
        scenario_from_dict(doc)
    assert err.value.key == "events[1]"
    assert "undefined" in str(err.value)


def test_events_of_one_pair_at_different_times_are_accepted() -> None:
    doc = _doc()
    doc["events"] = [
        {"at": 0.5, "connect": ["a", "b"], "point": [0, 0.5, 0]},
        {"at": 0.51, "disconnect": ["a", "b"]},
    ]
    assert len(scenario_from_dict(doc).events) == 2


def _ring(**simulation: Any) -> dict[str, Any]:
    doc = _doc(**simulation)
    doc["modules"] = {
        m: {"preset": "test-module", "position": pos}
        for m, pos in (("a", [0, 0, 0]), ("b", [1, 0, 0]), ("c", [1, 1, 0]), ("d", [0, 1, 0]))
    }
    doc["connections"] = [
        {"between": ["a", "b"], "point_a": [0.5, 0, 0], "point_b": [-0.5, 0, 0]},
        {"between": ["b", "c"], "point_b": [0, 0.5, 0], "point_c": [0, -0.5, 0]},
        {"between": ["c", "d"], "point_c": [-0.5, 0, 0], "point_d": [0.5, 0, 0]},
        {"between": ["d", "a"], "point_d": [0, -0.5, 0], "point_a": [0, 0.5, 0]},
    ]  # fmt: skip
    return doc


def test_ned_cholesky_on_a_ring_is_refused_at_load() -> None:
    """Before: a SolverError traceback at the first step with the summary left "running" (issue 15 item 6)."""
    with pytest.raises(ScenarioError) as err:
        scenario_from_dict(_ring(constraint_form="ned", uk_method="cholesky"))
    assert err.value.key == "simulation.uk_method" and "loop" in str(err.value)


@pytest.mark.parametrize(("form", "method"), [("ned", "pinv"), ("ned", "auto"), ("body", "cholesky")])
def test_ring_with_a_method_that_handles_loops_loads(form: str, method: str) -> None:
    assert len(scenario_from_dict(_ring(constraint_form=form, uk_method=method)).morphology.connections) == 4
