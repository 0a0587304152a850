"""MPC option for the assembly: the earlier receding-horizon class on the composite linear model (spec 05).

The prediction model is the LQR's augmented, zero-order-hold discretised plant (:class:`LqrDesign`:
``x_{k+1} = A_d x_k + B_d c_k`` with ``x = [dz, xi]``), the stage cost ``x^T Q x + c^T R c`` and the terminal
cost ``x_N^T P x_N`` with the Riccati solution P, so that without active bounds the MPC input equals the LQR
input (a test checks it). The inputs are bounded by what the thrusters can give along each wrench direction,
``-u_max - c_eq <= c <= u_max - c_eq`` (``c_eq``: the hover wrench's coordinates). Solved by
:class:`murkit.control.mpc.MPC` (IPOPT, warm-started), with its plan fallback when a solve fails.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from murkit.assembly.lqr import LqrDesign
from murkit.control.mpc import MPC, MpcController, OcpDefinition


class AssemblyMpc:
    """Receding-horizon controller on an assembly's augmented linear model.

    Parameters
    ----------
    design : LqrDesign
        Model, weights and terminal cost.
    c_eq : (r,) array
        Coordinates of the hover wrench along the design's basis.
    horizon : int
        Prediction steps (of the controller period).
    """

    def __init__(self, design: LqrDesign, c_eq: np.ndarray, *, horizon: int = 15) -> None:
        self.design = design
        Ad, Bd = ca.DM(design.Ad), ca.DM(design.Bd)
        Q, R, P = ca.DM(design.Q), ca.DM(design.R), ca.DM(design.P)
        nx, nu = design.Ad.shape[0], design.Bd.shape[1]

        def step(x: Any, u: Any) -> Any:
            return Ad @ x + Bd @ u

        def stage(x: Any, u: Any, pk: Any, p: Any) -> Any:
            return ca.bilin(Q, x, x) + ca.bilin(R, u, u)

        def terminal(x: Any, pk: Any, p: Any) -> Any:
            return ca.bilin(P, x, x)

        ocp = OcpDefinition(
            nx=nx,
            nu=nu,
            horizon=horizon,
            step=step,
            stage_cost=stage,
            terminal_cost=terminal,
            u_lo=-design.u_max - c_eq,
            u_hi=design.u_max - c_eq,
            name="assembly_mpc",
        )
        self.controller = MpcController(MPC(ocp, solver_options={"max_iter": 100}))
        self.last_fallback = "none"
        self.fallbacks = 0

    def input(self, x: np.ndarray) -> np.ndarray:
        """Wrench coordinates ``c`` (r,) for the augmented state ``x = [dz, xi]``."""
        out = self.controller.step(np.asarray(x, dtype=float))
        self.last_fallback = out.fallback.value
        self.fallbacks += out.fallback.value != "none"
        return np.asarray(out.u, dtype=float)
