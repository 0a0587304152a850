"""The two-vehicle clearance scenario shared by the distributed and the centralised clearance tests."""

from __future__ import annotations

import numpy as np

from murkit.docking.setup import DmpcSettings, DockingScenario, VehicleSpec

R_HULL = 0.3
"""m: hull radius of both vehicles."""


def clearance_pair(clearance: float, name: str) -> DockingScenario:
    """Two planar vehicles with circular hulls of :data:`R_HULL`, 2.5 m apart, that rendezvous on one point.

    Parameters
    ----------
    clearance : float
        The controller's hull clearance, m (0: hulls may touch).
    name : str
        Scenario name.
    """

    def veh(vname: str, x0: list[float]) -> VehicleSpec:
        return VehicleSpec(
            name=vname,
            M_diag=np.array([10.0, 10.0, 1.0]),
            D_diag=np.array([30.0, 30.0, 1.0]),
            u_max=np.array([5.0, 5.0, 1.5]),
            x0=np.array(x0),
            P=np.full(3, 15.0),
            W=np.full(3, 10.0),
            R=np.full(3, 0.01),
            hull_radius=R_HULL,
        )

    return DockingScenario(
        name=name,
        vehicles=(veh("a", [0, 0, 0, 0, 0, 0]), veh("b", [2.5, 0.5, 0, 0, 0, 0])),
        objects={},
        links=(("a", "b"),),
        controller=DmpcSettings(dt=0.1, horizon=15, rounds=3),
        samples=150,
        clearance=clearance,
    )
