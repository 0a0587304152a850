"""Fixtures of the multi-process docking tests: the shortened P7 scenario, the in-process reference run, and
the orphan check that runs after every test."""

from __future__ import annotations

import os
from collections.abc import Iterator

import pytest
from dist_cases import P7, SHORT_P7, agent_pids_of, assert_gone

from murkit.docking.agents.processes import live_pids
from murkit.docking.run import DockingResult, run_docking
from murkit.docking.setup import DockingScenario
from murkit.scenario.docking import load_docking_scenario


@pytest.fixture(autouse=True)
def no_orphans() -> Iterator[None]:
    """After every test: no agent process started by this test process is left, and none is registered."""
    yield
    assert_gone(agent_pids_of(os.getpid()))
    assert live_pids() == []


@pytest.fixture(scope="session")
def short_p7() -> DockingScenario:
    """The shortened P7 scenario (SHORT_P7)."""
    return load_docking_scenario(P7, SHORT_P7)


@pytest.fixture(scope="session")
def inprocess_run(short_p7: DockingScenario) -> DockingResult:
    """The reference: the same scenario with every agent in this process (murkit.control)."""
    return run_docking(short_p7)
