"""``simulation.uk_method: composite`` in scenario files (issue 17, build item 2; decision 013).

The composite rigid body integrates each welded component as one 6-DOF body with the composite mass matrix
``M_c = sum Ad_i^T M_i Ad_i``; by Gauss' principle restricted to the welds' rigid motions its accelerations are
the Udwadia–Kalaba projection's (``P = A M_c^-1 A^T M``), so a scenario run with it must follow the reference
(``udwadia-kalaba``, the constant body-form projection) to the reference tolerance of tests/sim/test_composite.py.
Where it cannot apply (the NED rows, Baumgarte's residual feedback) the file is refused at the key.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from murkit.errors import ScenarioError
from murkit.scenario.morphology import MorphologyScenario, scenario_from_dict
from murkit.sim import Simulation

#: Agreement of the composite body with the Udwadia–Kalaba reference over the run, as in
#: tests/sim/test_composite.py (both are exact in exact arithmetic; round-off of the 1e-12 pose projections).
TRAJECTORY_ATOL = 1e-9


def _pair(**simulation: Any) -> dict[str, Any]:
    """Two welded ``bluerov-tank`` modules under a constant wrench (the CLI benchmark's scenario), 0.5 s."""
    return {
        "murkit": 1,
        "name": "tank-pair",
        "modules": {"A": {"preset": "bluerov-tank", "position": [0, 0, 0]},
                    "B": {"preset": "bluerov-tank", "position": [0, 0.338, 0]}},
        "connections": [{"between": ["A", "B"], "ports": ["starboard", "port"]}],
        "inputs": {"A": {"wrench": [10, 0, 2, 0, 0, 1]}, "B": {"wrench": [10, 1, 0, 0.3, 0, 0]}},
        "simulation": {"duration": 0.5, "dt": 0.005, "backend": "numpy", **simulation},
    }  # fmt: skip


def _run(scenario: MorphologyScenario) -> Simulation:
    sim = Simulation(scenario.morphology, scenario.X0, env=scenario.env, inputs=scenario.inputs,
                     options=scenario.options)  # fmt: skip
    sim.run_until(scenario.duration)
    return sim


def test_composite_from_the_file_integrates_one_body_and_equals_the_reference() -> None:
    scenario = scenario_from_dict(_pair(uk_method="composite"))
    assert scenario.options.constraints.method == "composite"
    sim = _run(scenario)
    ref = _run(scenario_from_dict(_pair(uk_method="udwadia-kalaba")))
    assert sim.system.components is not None and sim.system.components.n_components == 1
    assert ref.system.components is None  # udwadia-kalaba: the reference projection, asked for by name
    ta, tb = ref.trajectory(), sim.trajectory()
    assert ta.data.shape == tb.data.shape
    assert np.array_equal(np.isnan(ta.data), np.isnan(tb.data))
    assert np.nanmax(np.abs(ta.data - tb.data)) < TRAJECTORY_ATOL
    # the pair moved (10 N surge on each module for 0.5 s): the agreement is not that of two resting bodies
    assert sim.X[0, 7] > 0.1


@pytest.mark.parametrize("drift", ["projection", "none"])
@pytest.mark.parametrize("integrator", ["rk4", "adaptive"])
def test_composite_loads_with_every_drift_control_that_applies(drift: str, integrator: str) -> None:
    options = scenario_from_dict(_pair(uk_method="composite", drift=drift, integrator=integrator)).options
    assert options.constraints.method == "composite" and options.drift == drift


@pytest.mark.parametrize(
    ("keys", "named"),
    [({"constraint_form": "ned"}, "constraint_form: ned"), ({"drift": "baumgarte"}, "drift: baumgarte")],
)
def test_composite_where_it_cannot_apply_is_refused_at_the_key_with_the_reason(
    keys: dict[str, str], named: str
) -> None:
    """Before: ``ConstraintOptions`` raised a bare ValueError (a traceback) for these combinations."""
    with pytest.raises(ScenarioError) as err:
        scenario_from_dict(_pair(uk_method="composite", **keys), file="pair.yaml")
    assert err.value.key == "simulation.uk_method" and err.value.file == "pair.yaml"
    assert named in str(err.value) and "rigid body" in str(err.value)


def test_an_unknown_uk_method_is_refused_naming_composite_among_the_choices() -> None:
    with pytest.raises(ScenarioError) as err:
        scenario_from_dict(_pair(uk_method="merged"))
    assert err.value.key == "simulation.uk_method" and "composite" in str(err.value)


def test_the_default_is_the_composite_body_and_equals_the_reference() -> None:
    """No ``uk_method`` key: ``auto``, the composite rigid body for the welded pair (one component), and the
    run follows the Udwadia–Kalaba reference asked for by name to the same tolerance."""
    scenario = scenario_from_dict(_pair())
    assert scenario.options.constraints.method == "auto"
    sim = _run(scenario)
    ref = _run(scenario_from_dict(_pair(uk_method="udwadia-kalaba")))
    assert sim.system.components is not None and sim.system.components.n_components == 1
    assert sim.constraint_summary() == {"constraint_method": "composite"}
    assert ref.constraint_summary() == {"constraint_method": "udwadia-kalaba"}
    ta, tb = ref.trajectory(), sim.trajectory()
    assert np.nanmax(np.abs(ta.data - tb.data)) < TRAJECTORY_ATOL
    assert sim.X[0, 7] > 0.1


@pytest.mark.parametrize("keys", [{"constraint_form": "ned"}, {"drift": "baumgarte"}])
def test_the_default_leaves_ned_rows_and_baumgarte_to_udwadia_kalaba(keys: dict[str, str]) -> None:
    """Where the composite body does not apply, the default is not refused (as ``composite`` by name is): the
    Udwadia–Kalaba reference imposes the welds, and the run stays on them (position residual far below the
    weld's size; the NED rows are held by projection or Baumgarte's feedback)."""
    sim = _run(scenario_from_dict(_pair(**keys)))
    assert sim.system.components is None
    assert sim.constraint_summary() == {"constraint_method": "udwadia-kalaba"}
    assert sim.max_residuals[0] < 1e-6 and sim.X[0, 7] > 0.1
