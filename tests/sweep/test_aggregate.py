"""Aggregation pieces and the worker task, without a cluster: percentile bands on hand-computed cases, end
metrics, the common time grid, and a sample that fails numerically."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from sweep_cases import surge_doc

from murkit.sweep import (
    Metric,
    SampleJob,
    percentile_bands,
    plan_from_dict,
    run_sample,
    sample_scenario,
    time_grid,
)

EXACT = 1e-12  # linear interpolation of exact inputs; round-off only


def test_percentiles_of_five_constant_samples_hand_computed() -> None:
    """Five samples constant at 1..5: NumPy's linear rule puts percentile p at rank 4 p / 100, so p05 = 1.2,
    p25 = 2, p50 = 3, p75 = 4, p95 = 4.8 at every time."""
    t = np.array([0.0, 1.0, 2.0])
    samples = [(t, np.full(3, float(v))) for v in (3, 1, 5, 2, 4)]
    bands = percentile_bands(t, samples)
    for row, expected in zip(bands, (1.2, 2.0, 3.0, 4.0, 4.8), strict=True):
        np.testing.assert_allclose(row, expected, rtol=0, atol=EXACT)


def test_samples_are_interpolated_onto_the_grid_and_nan_is_skipped() -> None:
    """y = 2 t sampled at 0, 1, 2 s read at 0.5 and 1.5 s gives 1 and 3 (linear); a sample with NaN entries
    contributes only its finite values, and an all-NaN one none."""
    grid = np.array([0.0, 0.5, 1.5])
    t = np.array([0.0, 1.0, 2.0])
    one = percentile_bands(grid, [(t, 2 * t)], percentiles=(50,))
    np.testing.assert_allclose(one[0], [0.0, 1.0, 3.0], atol=EXACT)
    gappy = percentile_bands(
        grid, [(t, np.array([0.0, np.nan, 4.0])), (t, np.full(3, np.nan))], percentiles=(50,)
    )
    np.testing.assert_allclose(gappy[0], [0.0, 1.0, 3.0], atol=EXACT)


def test_yaw_bands_are_unwrapped_across_pi() -> None:
    """A yaw growing through +pi is stored wrapped (3.0, 3.1, -3.1 rad); unwrapped, it continues to
    2 pi - 3.1 = 3.1832 rad, so the median band is continuous instead of jumping by 2 pi."""
    t = np.array([0.0, 1.0, 2.0])
    yaw = np.array([3.0, 3.1, -3.1])
    band = percentile_bands(t, [(t, yaw), (t, yaw + 0.01 * (yaw > 0))], percentiles=(50,), unwrap=True)
    assert band[0, 2] == pytest.approx(2 * np.pi - 3.1, abs=EXACT)
    assert np.all(np.abs(np.diff(band[0])) < 0.2)


def test_metrics_hand_computed() -> None:
    """y = t - 1 on [0, 2] s: final 1, min -1, max 1, absmax 1, time average 0 (trapezoidal rule is exact for
    a straight line)."""
    t = np.linspace(0.0, 2.0, 11)
    y = t - 1.0
    got = {s: Metric(stat=s, signal="A.u").evaluate(t, y) for s in ("final", "min", "max", "absmax", "mean")}
    assert got == pytest.approx(
        {"final": 1.0, "min": -1.0, "max": 1.0, "absmax": 1.0, "mean": 0.0}, abs=EXACT
    )
    assert Metric(stat="final", signal="A.u").name == "final.A.u"


def test_time_grid_is_the_recorded_output_times() -> None:
    """2 s at dt 0.01 s recording every 10th step: 21 rows, 0.1 s apart, as the simulator records them."""
    plan = plan_from_dict(surge_doc(duration=2.0, dt=0.01, output_every=10), file="s.yaml")
    np.testing.assert_allclose(time_grid(plan), np.arange(21) * 0.1, atol=EXACT)


def test_a_numerically_failing_sample_is_a_result_not_a_crash() -> None:
    """X_u = 1e6 kg/s on a 22.5 kg (with added mass) module at dt = 0.01 s: the surge eigenvalue gives
    |lambda dt| = 444, far outside RK4's stability interval (|lambda dt| <= 2.785), so the state blows up.
    run_sample returns status "failed" with the simulator's SolverError message and the rows recorded before.
    (A scenario file with that damping is refused at load since issue 15 item 5, so the drawn sample's module
    gets it here, as a drawn parameter would.)"""
    doc = surge_doc(duration=5.0, dt=0.01, output_every=1)
    plan = plan_from_dict(doc, file="s.yaml")
    _, scenario = sample_scenario(plan, 0)
    module = scenario.morphology.modules[0]
    params = dataclasses.replace(module.params, linear_damping=np.array([1e6, 5, 5, 0.001, 0.001, 0.001]))
    morphology = dataclasses.replace(
        scenario.morphology, modules=(dataclasses.replace(module, params=params),)
    )
    job = SampleJob(
        index=0,
        name="surge",
        morphology=morphology,
        X0=scenario.X0,
        env=scenario.env,
        inputs=dict(scenario.inputs),
        events=scenario.events,
        options=scenario.options,
        duration=scenario.duration,
        signals=plan.spec.signals(),
        metrics=plan.spec.metrics,
    )
    with np.errstate(all="ignore"):
        outcome = run_sample(job)
    assert outcome.status == "failed" and outcome.metrics == {}
    assert (
        outcome.message is not None
        and outcome.message.startswith("SolverError")
        and "non-finite" in outcome.message
    )
    assert outcome.columns == ("t", "A.x", "A.u", "A.y") and 1 <= outcome.data.shape[0] < 501
