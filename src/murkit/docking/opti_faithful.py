"""The source's transcription of a docking agent's local problem (issue 7's baseline; spec 05).

CasADi Opti with matrix variables X (6 x N+1), U (3 x N), Θ (3 per consensus slot x N+1), MX graphs not
expanded, IPOPT with its default options, and the initial guess of every round the last solution of the
previous sample (no dual warm start). The problem is the one of :mod:`murkit.docking.local_solvers`.
"""

from __future__ import annotations

import time
from typing import Any

import casadi as ca
import numpy as np

from murkit.control.mpc import IPOPT_QUIET
from murkit.docking.local_solvers import LocalSolution, _local_rows, _sizes, local_items, stage_param_size
from murkit.docking.model import NTHETA, NU, NX, dock_pose, dock_pose_np, planar_step, quadratic
from murkit.docking.setup import DockingScenario, VehicleSpec
from murkit.docking.target import consensus_slots


class OptiFaithfulSolver:
    """The source's transcription: CasADi Opti, IPOPT defaults, warm start from the previous sample only.

    Parameters
    ----------
    scenario : DockingScenario
    vehicle : VehicleSpec

    Notes
    -----
    Every round of a sample starts IPOPT from the same point, the last solution of the previous sample
    (unshifted, primal only); IPOPT runs with its default options (only its output silenced), on the MX
    graph Opti builds (not expanded).
    """

    def __init__(self, scenario: DockingScenario, vehicle: VehicleSpec) -> None:
        s = scenario.controller
        N = s.horizon
        self.horizon = N
        self.vehicle = vehicle
        self.local = local_items(scenario, vehicle)
        n_param, _ = _sizes(self.local)
        F = planar_step(vehicle, s.dt, s.tableau)
        opti = ca.Opti()
        X = opti.variable(NX, N + 1)
        U = opti.variable(NU, N)
        self.slots = consensus_slots(scenario, vehicle.name)
        nth = NTHETA * len(self.slots)
        TH = opti.variable(nth, N + 1)
        x0 = opti.parameter(NX)
        C = opti.parameter(stage_param_size(len(self.slots)), N + 1)
        G = opti.parameter(max(n_param, 1))
        J: Any = 0
        for k in range(N + 1):
            J = J + quadratic(X[3:6, k], vehicle.W) + ca.dot(C[0:2, k], X[0:2, k])
            for i, sl in enumerate(self.slots):
                th = TH[NTHETA * i : NTHETA * (i + 1), k]
                e = dock_pose(X[:, k], sl.point, sl.offset) - th
                J = J + quadratic(e, vehicle.P) + ca.dot(C[2 + NTHETA * i : 2 + NTHETA * (i + 1), k], th)
            if k < N:
                J = J + quadratic(U[:, k], vehicle.R)
        opti.minimize(J)
        opti.subject_to(X[:, 0] == x0)
        u_max = ca.DM(vehicle.u_max)
        for k in range(N):
            opti.subject_to(X[:, k + 1] == F(X[:, k], U[:, k]))
            opti.subject_to(opti.bounded(-u_max, U[:, k], u_max))
        if self.local:
            for k in range(1, N + 1):
                opti.subject_to(_local_rows(self.local, X[:, k], G, s.cone_margin) <= 0)
        opti.solver("ipopt", {"print_time": False}, dict(IPOPT_QUIET))
        self.opti, self._X, self._U, self._TH = opti, X, U, TH
        self._x0, self._C, self._G = x0, C, G
        self._plan = (np.zeros((N + 1, NX)), np.zeros((N + 1, nth)), np.zeros((N, NU)))
        self._n_param = n_param

    def _set_guess(self, X: np.ndarray, theta: np.ndarray, U: np.ndarray) -> None:
        self.opti.set_initial(self._X, X.T)
        self.opti.set_initial(self._TH, theta.T)
        self.opti.set_initial(self._U, U.T)

    def start(self, x_meas: np.ndarray) -> None:
        """Initial guess as the stage-wise solver's: state held, θ at the dock pose, zero inputs."""
        N = self.horizon
        theta0 = np.concatenate([dock_pose_np(x_meas, sl.point, sl.offset) for sl in self.slots])
        self._plan = (np.tile(x_meas, (N + 1, 1)), np.tile(theta0, (N + 1, 1)), np.zeros((N, NU)))
        self._set_guess(*self._plan)

    def next_sample(self) -> None:
        """Start the new sample's rounds from the previous sample's last solution (unshifted)."""
        self._set_guess(*self._plan)

    def solve(
        self, x_meas: np.ndarray, coeffs: np.ndarray, params: np.ndarray, *, final: bool = False
    ) -> LocalSolution:
        """Set the parameters and solve with Opti (a failed solve returns the last good plan).

        Every round is solved alike (``final`` does not change anything here).
        """
        t0 = time.perf_counter()
        opti = self.opti
        opti.set_value(self._x0, x_meas)
        opti.set_value(self._C, coeffs.T)
        opti.set_value(self._G, params if self._n_param else np.zeros(1))
        try:
            sol = opti.solve()
            stats = sol.stats()
            X = np.atleast_2d(sol.value(self._X)).reshape(NX, -1).T
            TH = np.atleast_2d(sol.value(self._TH)).reshape(NTHETA * len(self.slots), -1).T
            U = np.atleast_2d(sol.value(self._U)).reshape(NU, -1).T
            success = bool(np.all(np.isfinite(X)) and np.all(np.isfinite(U)))
            status = str(stats.get("return_status", "unknown"))
            iterations = int(stats.get("iter_count", -1))
        except RuntimeError as err:  # Opti raises when IPOPT does not succeed
            success, status = False, f"exception: {str(err).strip().splitlines()[-1:]}"
            try:
                iterations = int(opti.debug.stats().get("iter_count", -1))
            except RuntimeError:
                iterations = -1
        if success:
            self._plan = (X, TH, U)
        X, TH, U = self._plan
        return LocalSolution(
            success=success,
            status=status,
            X=np.array(X),
            theta=np.array(TH),
            U=np.array(U),
            iterations=iterations,
            solve_time=time.perf_counter() - t0,
        )
