"""The centralised docking MPC: the baseline the distributed controller is compared with (spec 05).

One problem over every vehicle's states and inputs with the Laplacian cost of spec 05,

``l = Σ_{(a,b)∈E} (q_a - q_b)ᵀ P_ab (q_a - q_b) + Σ_i ν_iᵀ W_i ν_i + u_iᵀ R_i u_i``

(``q_i`` the pose of vehicle i's dock point, or for a target morphology the poses of the pair's two ports,
:mod:`murkit.docking.target`; ``P_ab = (P_a + P_b)/2``; for equal weights this is ``qᵀ(L ⊗ P)q``), and every
constraint hard: all camera cones exact in the owners' headings, the object cones, the distance limits and
the hull clearance of every two linked vehicles that are not a target pair (:mod:`murkit.docking.clearance`),
on stages k = 1 … N. The clearance is the true, non-convex one, ``d_min² - |p_j - p_i|² ≤ 0`` with
``d_min = r_i + r_j + clearance``: one problem sees every position, so it needs neither the distributed
controller's separating line nor multipliers. Solved once per sample; a failed solve falls back to the
shifted previous plan, then zero thrust.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

import casadi as ca
import numpy as np

from murkit.control.mpc import MpcController, OcpDefinition
from murkit.docking.clearance import clearance_couples
from murkit.docking.dmpc import NU, NX, make_mpc
from murkit.docking.model import cone_rows, dock_pose, dock_pose_np, planar_step, quadratic
from murkit.docking.setup import DockingScenario
from murkit.docking.target import consensus_links, consensus_slots
from murkit.docking.transport import ControlOutput


def build_centralised_problem(scenario: DockingScenario) -> OcpDefinition:
    """Build the centralised problem: state ``[x_1, …, x_n]`` (6n), input ``[u_1, …, u_n]`` (3n).

    Object positions and d_max are constants of the problem (the centralised baseline is rebuilt per
    scenario).
    """
    s = scenario.controller
    names = scenario.vehicle_names()
    idx = {n: i for i, n in enumerate(names)}
    steps = {v.name: planar_step(v, s.dt, s.tableau) for v in scenario.vehicles}
    n = len(names)
    slots = {v: consensus_slots(scenario, v) for v in names}

    def xs(z: Any, name: str) -> Any:
        i = idx[name]
        return z[NX * i : NX * (i + 1)]

    def step(z: Any, a: Any) -> Any:
        return ca.vertcat(*[steps[v](xs(z, v), a[NU * idx[v] : NU * (idx[v] + 1)]) for v in names])

    def state_cost(z: Any) -> Any:
        J: Any = 0
        for link in consensus_links(scenario):
            vt, vh = scenario.vehicle(link.tail), scenario.vehicle(link.head)
            st, sh = slots[link.tail][link.tail_slot], slots[link.head][link.head_slot]
            e = dock_pose(xs(z, link.tail), st.point, st.offset) - dock_pose(
                xs(z, link.head), sh.point, sh.offset
            )
            J = J + quadratic(e, 0.5 * (vt.P + vh.P))
        for v in scenario.vehicles:
            J = J + quadratic(xs(z, v.name)[3:6], v.W)
        return J

    def stage_cost(z: Any, a: Any, pk: Any, p: Any) -> Any:
        J = state_cost(z)
        for v in scenario.vehicles:
            J = J + quadratic(a[NU * idx[v.name] : NU * (idx[v.name] + 1)], v.R)
        return J

    def terminal_cost(z: Any, pk: Any, p: Any) -> Any:
        return state_cost(z)

    couples = clearance_couples(scenario)
    rows_n = len(couples)
    for v in scenario.vehicles:
        rows_n += 2 * len(v.cameras) + len(v.distance_limits)

    def path(z: Any, pk: Any, p: Any) -> Any:
        rows: list[Any] = []
        for v in scenario.vehicles:
            x = xs(z, v.name)
            for cam in v.cameras:
                if cam.target in scenario.objects:
                    target = ca.DM(scenario.objects[cam.target])
                else:
                    target = xs(z, cam.target)[0:2]
                rows.append(
                    cone_rows(x[2], cam.mounting_angle, cam.half_angle - s.cone_margin, target - x[0:2])
                )
            for lim in v.distance_limits:
                e = ca.DM(scenario.objects[lim.target]) - x[0:2]
                rows.append(ca.dot(e, e) - lim.d_max**2)
        for a, b, d_min in couples:
            e = xs(z, b)[0:2] - xs(z, a)[0:2]
            rows.append(d_min**2 - ca.dot(e, e))
        return ca.vertcat(*rows)

    u_max = np.concatenate([v.u_max for v in scenario.vehicles])
    return OcpDefinition(
        nx=NX * n,
        nu=NU * n,
        horizon=s.horizon,
        step=step,
        stage_cost=stage_cost,
        terminal_cost=terminal_cost,
        u_lo=-u_max,
        u_hi=u_max,
        path_constraint=path if rows_n else None,
        n_path=rows_n,
        name="centralised_docking",
    )


class CentralisedDockingController:
    """Centralised docking MPC (Laplacian cost, hard cones), one solve per sample.

    Parameters
    ----------
    scenario : DockingScenario
    """

    label = "centralised"

    def __init__(self, scenario: DockingScenario) -> None:
        self.scenario = scenario
        self.names = scenario.vehicle_names()
        self.controller = MpcController(make_mpc(build_centralised_problem(scenario), scenario.controller))

    def multiplier_columns(self) -> list[str]:
        """Return no columns: the centralised controller has no negotiation multipliers."""
        return []

    def _consensus(self, name: str, plan: np.ndarray) -> np.ndarray:
        """Predicted poses (N+1, 3S) of the vehicle's consensus slots (its dock point, or its paired ports)."""
        return np.hstack(
            [dock_pose_np(plan, s.point, s.offset) for s in consensus_slots(self.scenario, name)]
        )

    def compute(self, sample: int, states: Mapping[str, np.ndarray]) -> ControlOutput:
        """Solve the centralised problem from the measured states and return the first inputs."""
        z0 = np.concatenate([np.asarray(states[n], dtype=float) for n in self.names])
        t0, c0 = time.perf_counter(), time.process_time()
        step = self.controller.step(z0)
        t_solve = time.perf_counter() - t0
        c_solve = time.process_time() - c0
        X = step.solution.x if step.solution.success else self.controller.mpc.guess()[0]
        plans = {n: X[:, NX * i : NX * (i + 1)] for i, n in enumerate(self.names)}
        return ControlOutput(
            inputs={n: step.u[NU * i : NU * (i + 1)] for i, n in enumerate(self.names)},
            fallbacks={n: step.fallback for n in self.names},
            plans=plans,
            consensus={n: self._consensus(n, plans[n]) for n in self.names},
            solve_times={n: np.array([step.solution.solve_time]) for n in self.names},
            failed_solves={n: int(not step.solution.success) for n in self.names},
            bits_per_round=np.zeros(1, dtype=int),
            time_solve=t_solve,
            time_exchange=0.0,
            time_update=0.0,
            multipliers={},
            compute_times={n: t_solve for n in self.names},
            compute_cpu_times={n: c_solve for n in self.names},
        )
