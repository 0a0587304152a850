"""Shared helpers of the identification tests: synthetic tables turned into run objects, in memory."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from murkit.sysid.bookkeeping import total_force
from murkit.sysid.data import BollardRun, TowRun


def tow_runs_from_table(table: dict[str, np.ndarray]) -> list[TowRun]:
    """Split a synthetic towing table (``run`` column) into runs, combining the rig's sensors (spec 03 step 3)."""
    runs = []
    for k in np.unique(table["run"]):
        m = table["run"] == k
        if "f_total" in table:
            force = table["f_total"][m]
        else:
            force = total_force(
                table["f_m1"][m], table["f_m2"][m], table["f_m3"][m], np.deg2rad(table["phi_deg"][m])
            )
        runs.append(
            TowRun(
                label=f"mem#{int(k)}",
                file="mem",
                t=table["t"][m],
                speed=table["speed"][m],
                force=force,
                pwm_us=table["pwm_us"][m] if "pwm_us" in table else None,
                rpm=table["rpm"][m] if "rpm" in table else None,
            )
        )
    return runs


def bollard_runs_from_table(table: dict[str, np.ndarray]) -> list[BollardRun]:
    """One bollard-pull record from a synthetic table."""
    return [
        BollardRun(
            label="mem",
            file="mem",
            t=table["t"],
            pwm_us=table["pwm_us"],
            thrust=table["thrust"],
            rpm=table["rpm"],
        )
    ]


@pytest.fixture
def tow_runs() -> Callable[[dict[str, np.ndarray]], list[TowRun]]:
    return tow_runs_from_table


@pytest.fixture
def bollard_runs() -> Callable[[dict[str, np.ndarray]], list[BollardRun]]:
    return bollard_runs_from_table
