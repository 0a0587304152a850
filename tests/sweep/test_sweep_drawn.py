"""Samples built from the validated plan without the scenario loader (issue 17, sweeps, session 7; decision 021).

Reference: the strict scenario loader itself (:func:`murkit.sweep.plan.sample_scenario`, the document path of
:func:`murkit.sweep.plan.sample_document` and :func:`murkit.scenario.morphology.scenario_from_dict`), an
independent construction of the same sample: the direct path must give the same module parameters to the last
bit, and refuse exactly the draws the loader refuses, with the loader's message.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from sweep_cases import surge_doc

from murkit.sweep import plan_from_dict
from murkit.sweep.drawn import DIRECT_FIELDS, direct_applies, direct_morphology_scenario
from murkit.sweep.plan import sample_scenario
from murkit.sweep.sample import SampleJob, SampleOutcome, drawn_job, sample_job
from murkit.sweep.uncertainty import draw_values

PARAM_FIELDS = ("mass", "inertia", "added_mass", "linear_damping", "quadratic_damping", "r_b", "volume",
                "rigid_body_inertia")  # fmt: skip


def _pair_doc(parameters: list[dict[str, Any]]) -> dict[str, Any]:
    """Two Table-P1 modules welded side by side (verification case B's layout) and a free third one."""
    doc = surge_doc(duration=1.0, output_every=10, parameters=parameters)
    doc["modules"] = {
        "A": {"preset": "test-module", "position": [0, 0, 0]},
        "B": {"preset": "test-module", "position": [0, 1.0, 0],
              "overrides": {"linear_damping": [10, 5, 5, 0.001, 0.001, 0.001]}},
        "C": {"preset": "test-module", "position": [3.0, 0, 0]},
    }  # fmt: skip
    doc["connections"] = [{"between": ["A", "B"], "point_A": [0, 0.5, 0], "point_B": [0, -0.5, 0]}]
    doc["inputs"] = {m: {"wrench": [1, 0, 0, 0, 0, 0]} for m in ("A", "B", "C")}
    return doc


def _same_params(a: Any, b: Any) -> bool:
    return all(np.array_equal(np.asarray(getattr(a, f)), np.asarray(getattr(b, f))) for f in PARAM_FIELDS)


def test_direct_samples_equal_the_loaders_to_the_last_bit():
    """Every key of DIRECT_FIELDS drawn on welded and free modules (mass and inertia together on one module):
    the direct scenario has the loader's parameters bit for bit, and the rest of the sample is the loader's."""
    doc = _pair_doc([
        {"key": "mass", "modules": ["A", "B", "C"], "distribution": "normal", "std": 0.05, "relative": True},
        {"key": "inertia[1]", "modules": ["A"], "distribution": "uniform", "low": -0.2, "high": 0.2,
         "relative": True},
        {"key": "added_mass[2]", "modules": ["B", "C"], "distribution": "normal", "std": 0.1, "relative": True},
        {"key": "linear_damping[0]", "modules": ["B"], "distribution": "uniform", "low": -5.0, "high": 5.0,
         "relative": False},
        {"key": "quadratic_damping[3]", "modules": ["C"], "distribution": "uniform", "low": 0.0, "high": 2.0,
         "relative": False},
    ])  # fmt: skip
    plan = plan_from_dict(doc, file="pair.yaml")
    assert direct_applies(plan)
    for k in range(24):
        _, loaded = sample_scenario(plan, k)
        direct = direct_morphology_scenario(plan, draw_values(plan.spec, k))
        assert direct is not None
        for a, b in zip(loaded.morphology.modules, direct.morphology.modules, strict=True):
            assert a.name == b.name and _same_params(a.params, b.params), (k, a.name)
            assert a.thrusters == b.thrusters and a.ports.keys() == b.ports.keys()
            assert np.array_equal(a.size, b.size)
        assert np.array_equal(loaded.X0, direct.X0) and loaded.options == direct.options
        assert loaded.events == direct.events and repr(loaded.inputs) == repr(direct.inputs)
        assert [(c.a, c.b) for c in loaded.morphology.connections] == [
            (c.a, c.b) for c in direct.morphology.connections
        ]
        # the draws really moved the parameters (else equal-to-nominal would pass)
        nominal = plan.scenario.morphology.modules
        assert all(
            d.params.mass != n.params.mass for d, n in zip(direct.morphology.modules, nominal, strict=True)
        )
        _, job = drawn_job(plan, k)
        assert isinstance(job, SampleJob) and job.index == k
        assert all(_same_params(a.params, b.params)
                   for a, b in zip(job.morphology.modules, loaded.morphology.modules, strict=True))  # fmt: skip


def test_rk4_stability_refusals_of_drawn_damping_are_the_loaders():
    """A free module's surge damping drawn up to 2e4 kg/s: with m + X_udot = 22.5 kg the surge mode
    -X_u / 22.5 1/s leaves RK4's real stability interval (|lambda| dt <= 2.785) above X_u ~ 6.3e3 kg/s at
    dt = 0.01 s. The direct path refuses exactly the samples the loader refuses, with its message."""
    doc = surge_doc(duration=0.1, output_every=5, parameters=[
        {"key": "linear_damping[0]", "modules": ["A"], "distribution": "uniform", "low": 0.0, "high": 2.0e4,
         "relative": False},
    ])  # fmt: skip
    plan = plan_from_dict(doc, file="surge.yaml")
    refused = set()
    for k in range(16):
        values, strict = sample_job(plan, k)
        direct_values, direct = drawn_job(plan, k)
        assert values == direct_values
        damping = values["A.linear_damping[0]"]
        if isinstance(strict, SampleOutcome):
            refused.add(k)
            assert isinstance(direct, SampleOutcome) and direct.message == strict.message
            assert "beyond RK4's stability" in (strict.message or "")
            assert damping * 0.01 / 22.5 > 2.78
        else:
            assert isinstance(direct, SampleJob)
            assert damping * 0.01 / 22.5 < 2.79
    assert 0 < len(refused) < 16


def test_refused_parameters_fall_back_to_the_loaders_message():
    """A mass drawn as 20 kg + N(0, 30 kg) is often negative: those samples are refused with the loader's own
    message (positive mass), the others are built directly; which are refused is the sign of the draw."""
    doc = surge_doc(duration=0.1, output_every=5, parameters=[
        {"key": "mass", "modules": ["A"], "distribution": "normal", "std": 30.0, "relative": False},
    ])  # fmt: skip
    plan = plan_from_dict(doc, file="surge.yaml")
    signs = []
    for k in range(12):
        values, strict = sample_job(plan, k)
        _, direct = drawn_job(plan, k)
        negative = values["A.mass"] <= 0.0
        signs.append(negative)
        assert isinstance(strict, SampleOutcome) == negative
        if negative:
            assert isinstance(direct, SampleOutcome) and direct.message == strict.message
            assert "mass" in (direct.message or "")
    assert any(signs) and not all(signs)


def test_other_keys_go_through_the_loader():
    """Volume, centre of buoyancy, initial conditions and inputs have more to check on their document path:
    a plan varying any of them is built by the loader (the direct path declines)."""
    assert {"volume", "r_b"}.isdisjoint(DIRECT_FIELDS)
    for key in ("r_b[2]", "initial.velocity[0]", "input.wrench[0]"):
        doc = surge_doc(duration=0.1, parameters=[
            {"key": key, "modules": ["A"], "distribution": "uniform", "low": -0.01, "high": 0.01,
             "relative": False},
        ])  # fmt: skip
        plan = plan_from_dict(doc, file="surge.yaml")
        assert not direct_applies(plan)
        assert direct_morphology_scenario(plan, draw_values(plan.spec, 0)) is None
