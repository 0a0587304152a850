"""The bit rate each direction of a docking link needs, as ``summary.json`` reports it (issue 18, item 2).

Reference: spec 05, "Communication": every round each vehicle broadcasts its predicted state trajectory
(N+1) x 6 and its consensus sequence (N+1) x 3 as 64-bit floats, so one direction carries
``(N+1) · 9 · 64 · L / δt`` bit/s, counted here from the spec and not from the transport.
"""

from __future__ import annotations

import pytest

from murkit.docking.results import bit_rate_per_direction, docking_summary
from murkit.docking.run import DockingResult, run_docking
from murkit.scenario.docking import CONFIGURATIONS, load_docking_scenario

P7 = "examples/docking-p7.yaml"
SAMPLES = 4
"""Samples run: the message layout does not change along a run, so a few samples measure the rate."""
ROUNDS = 3
"""Negotiation rounds per sample (15 in Table P7; 3 keeps the run short, the formula takes L)."""


@pytest.fixture(scope="module")
def short_p7() -> DockingResult:
    """P7 with R = 0.01, ROUNDS rounds and SAMPLES samples."""
    sc = load_docking_scenario(
        P7,
        [
            *CONFIGURATIONS["ipopt"],
            "controller.weights.R=[0.01, 0.01, 0.01]",
            f"controller.rounds={ROUNDS}",
            f"simulation.samples={SAMPLES}",
        ],
    )
    return run_docking(sc)


def test_each_direction_carries_one_broadcast_per_round(short_p7: DockingResult) -> None:
    """v1->v2 and v2->v1 each carry (N+1) · 9 · 64 · L / δt bit/s (spec 05 layout, N = 30, δt = 0.05 s)."""
    N, dt = 30, 0.05
    expected = (N + 1) * (6 + 3) * 64 * ROUNDS / dt
    rates = bit_rate_per_direction(short_p7)
    assert set(rates) == {"v1->v2", "v2->v1"}
    for rate in rates.values():
        assert rate == pytest.approx(expected, rel=1e-12)
    summary = docking_summary(short_p7)
    assert summary["bit_rate_per_direction"] == rates
    assert summary["max_bit_rate_per_direction"] == pytest.approx(expected, rel=1e-12)
    # the two directions together are what all senders sent (the summary's total)
    assert sum(rates.values()) == pytest.approx(summary["bit_rate"], rel=1e-12)
