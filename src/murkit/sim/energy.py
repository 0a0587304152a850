"""Energy balance of a morphology run (issue 9, item 4; spec 01 and spec 02).

The stored energy of module i is its kinetic energy, rigid body and added mass together, plus the potential of
gravity and buoyancy (spec 01, restoring forces with ``r_g = 0``):

``E_i = 1/2 nu_i^T M_i nu_i + U_i(p_i, q_i)``,  ``U_i = -W z_i + B z_CoB,i`` (z down).

Along a motion, ``dE_i/dt = nu_i^T (tau_thr,i + tau_ext,i + f_c,i) - nu_r,i^T D(nu_r,i) nu_r,i`` since the
Coriolis term is skew (``nu^T C(nu) nu = 0``) and ``d U_i/dt = nu_i^T g_i(eta)``. The weld forces do no work on
motions the welds allow (body form ``Phi nu = 0``, spec 02), so summed over the morphology, with no current,

``E(t) - E(0) = W_thr + W_ext - D + Delta_proj``

where ``W_thr = int sum tau_thr,i . nu_i dt`` (thruster work), ``W_ext`` the work of the external wrenches,
``D = int sum nu_i . D(nu_i) nu_i dt >= 0`` (dissipated by damping) and ``Delta_proj`` the energy change of the
projections done outside the integration step: the impulsive velocity projection of a connect (a perfectly
inelastic impact, <= 0) and drift projections done in Python (the dense fallback). The drift projections inside
the compiled loop are not counted: their energy change is part of the balance error. The powers are integrated
inside each RK4 step with the step's own weights (quadrature states), so the balance closes to the
integration error. With a current the kinetic energy relative to the ground is not the storage function of
the damping, and the balance does not close; it is still reported.

**Electrical energy** (issue 16, item 2): where every thruster of a module has a map with a current law
(:func:`murkit.propulsion.supply.has_current_law`), the energy drawn from its battery is
``E_el,i = int V_i(t) sum_j I_j(PWM_j, V_i) dt`` (J). PWM and voltage are held over each step, and the current
depends on them alone (the laws are bollard maps, not functions of the state), so the integral is the exact sum
``sum_steps V I dt``. It is not part of the mechanical balance (the propulsive efficiency lies between them).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from murkit.backend import NUMPY
from murkit.dynamics.fossen import current_in_body, damping_force, kinetic_energy, restoring_energy
from murkit.kinematics.rotations import R_from_quat
from murkit.propulsion.params import ThrusterParams
from murkit.propulsion.supply import has_current_law, supply_current
from murkit.sim.system import MorphologySystem

POWER_TERMS = ("thrusters", "external", "damping")
"""The three powers integrated per module, in this order (W): ``tau_thr . nu``, ``tau_ext . nu``,
``nu_r . D(nu_r) nu_r``."""


def stored_energy(system: MorphologySystem, X: np.ndarray) -> tuple[float, float]:
    """Kinetic and potential energy of a morphology state (J), summed over modules (module docstring).

    Parameters
    ----------
    system : MorphologySystem
    X : (n, 13) states ``[p_n, q, v_b, w_b]``
    """
    kin = sum(kinetic_energy(t.M, X[i, 7:13]) for i, t in enumerate(system.terms))
    pot = sum(restoring_energy(X[i, 3:7], X[i, 0:3], t) for i, t in enumerate(system.terms))
    return float(kin), float(pot)


def module_powers(
    system: MorphologySystem, X: np.ndarray, tau_thr: np.ndarray, tau_ext: np.ndarray
) -> np.ndarray:
    """Powers per module (n, 3), W: thrusters ``tau_thr . nu``, external ``tau_ext . nu``, damping ``nu_r . D nu_r``.

    Parameters
    ----------
    system : MorphologySystem
    X : (n, 13) states
    tau_thr, tau_ext : (n, 6) thruster and external body wrenches, N and N m in {b}
    """
    out = np.zeros((system.n, 3))
    for i, t in enumerate(system.terms):
        nu = X[i, 7:13]
        R = np.asarray(R_from_quat(NUMPY, X[i, 3:7]))
        v_c_b = np.asarray(current_in_body(NUMPY, R, t.v_c_n)).reshape(3)
        nu_r = nu - np.concatenate([v_c_b, np.zeros(3)])
        out[i, 0] = tau_thr[i] @ nu
        out[i, 1] = tau_ext[i] @ nu
        out[i, 2] = nu_r @ np.asarray(damping_force(NUMPY, t.D_L, t.D_Q, nu_r)).reshape(6)
    return out


@dataclass(frozen=True, kw_only=True, slots=True)
class EnergyBalance:
    """The energy balance of a run so far (module docstring), J.

    Attributes
    ----------
    module_names : tuple of str
    initial : float
        Stored energy at t = 0 (after the initial velocity projection).
    kinetic, potential : float
        Stored energy now.
    thruster_work, external_work, dissipated : (n,) arrays
        Work of the thrusters and of the external wrenches on each module, and the energy its damping
        dissipated (>= 0).
    projections : float
        Energy change of the projections outside the step (connects: <= 0; drift projections in Python).
    t : float
        Time of the balance, s.
    electrical : (n,) array
        Electrical energy drawn by each module's thrusters, J (module docstring); NaN for a module whose maps
        have no current law.
    """

    module_names: tuple[str, ...]
    initial: float
    kinetic: float
    potential: float
    thruster_work: np.ndarray
    external_work: np.ndarray
    dissipated: np.ndarray
    projections: float
    t: float
    electrical: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def change(self) -> float:
        """``E(t) - E(0)``, J."""
        return self.kinetic + self.potential - self.initial

    @property
    def supplied(self) -> float:
        """``W_thr + W_ext - D + Delta_proj``: what the balance says the change should be, J."""
        return float(
            self.thruster_work.sum() + self.external_work.sum() - self.dissipated.sum() + self.projections
        )

    @property
    def error(self) -> float:
        """``E(t) - E(0) - (W_thr + W_ext - D + Delta_proj)``, J (zero up to integration error without current)."""
        return self.change - self.supplied

    @property
    def scale(self) -> float:
        """The largest energy flow (J): the reference of :attr:`relative_error`."""
        flows = (
            float(np.abs(self.thruster_work).sum() + np.abs(self.external_work).sum()),
            float(self.dissipated.sum()),
            abs(self.change),
            abs(self.projections),
        )
        return max(max(flows), 1e-300)

    @property
    def relative_error(self) -> float:
        """``|error| / scale``."""
        return abs(self.error) / self.scale

    def to_dict(self) -> dict[str, Any]:
        """The ``"energy"`` entry of ``summary.json`` (J); ``electrical_J`` only where a current law exists."""
        out = self._mechanical_dict()
        known = np.isfinite(self.electrical)
        if np.any(known):
            out["electrical_J"] = float(self.electrical[known].sum())
            for i, name in enumerate(self.module_names):
                if known[i]:
                    out["per_module"][name]["electrical_J"] = float(self.electrical[i])
        return out

    def _mechanical_dict(self) -> dict[str, Any]:
        return {
            "t": self.t,
            "initial_J": self.initial,
            "final_J": self.kinetic + self.potential,
            "kinetic_J": self.kinetic,
            "potential_J": self.potential,
            "thruster_work_J": float(self.thruster_work.sum()),
            "external_work_J": float(self.external_work.sum()),
            "dissipated_J": float(self.dissipated.sum()),
            "projections_J": self.projections,
            "error_J": self.error,
            "relative_error": self.relative_error,
            "per_module": {
                name: {
                    "thruster_work_J": float(self.thruster_work[i]),
                    "external_work_J": float(self.external_work[i]),
                    "dissipated_J": float(self.dissipated[i]),
                }
                for i, name in enumerate(self.module_names)
            },
        }


class ElectricalMeter:
    """Electrical energy of the modules whose thrusters all have current laws (module docstring).

    Parameters
    ----------
    thrusters : sequence of tuples of ThrusterParams
        The thrusters of each module, in state order.
    v_modules : tuple of int
        The modules whose supply voltage follows the PWM in the packed command row
        (:attr:`murkit.sim.inputs.HeldInputs.v_modules`).
    """

    def __init__(self, thrusters: Sequence[tuple[ThrusterParams, ...]], v_modules: tuple[int, ...]) -> None:
        n_thr = [len(t) for t in thrusters]
        off = np.concatenate([[0], np.cumsum(n_thr)]).astype(int)
        self.thrusters = tuple(thrusters)
        self.columns = {
            i: (int(off[i]), int(off[i + 1]), int(off[-1]) + k)
            for k, i in enumerate(v_modules)
            if has_current_law(thrusters[i])
        }
        self.energy = np.where([i in self.columns for i in range(len(n_thr))], 0.0, np.nan)

    def add(self, U: np.ndarray, steps: int, dt: float) -> None:
        """Add the energy of ``steps`` steps of ``dt`` (s) under packed commands ``U`` (held over each step).

        Parameters
        ----------
        U : (n_in,) array or (>= steps, n_in) array
            Packed commands (PWM in us, then supply voltages in V): one row held over all the steps, or row
            j held over step j.
        steps : int
        dt : float
        """
        if not self.columns or steps <= 0:
            return
        rows = np.tile(U, (steps, 1)) if U.ndim == 1 else U[:steps]
        for i, (a, b, c) in self.columns.items():
            V = rows[:, c]
            current = supply_current(rows[:, a:b], self.thrusters[i], V).sum(axis=1)
            self.energy[i] += float(np.sum(V * current)) * dt


class EnergyAccount:
    """The energy bookkeeping of a running simulation (``SimOptions(energy=True)``; module docstring).

    Parameters
    ----------
    system : MorphologySystem
    X : (n, 13) array
        The state at t = 0 (after the initial velocity projection): its stored energy is the initial one.
    meter : ElectricalMeter, optional
        Counts the electrical energy (the simulation adds each chunk's commands to it).

    Attributes
    ----------
    initial : float
        Stored energy at t = 0, J.
    work : (n, 3) array
        Per module the thruster work, the external work and the dissipated energy so far, J.
    projections : float
        Energy change of the projections done outside the integration step, J.
    """

    def __init__(self, system: MorphologySystem, X: np.ndarray, meter: ElectricalMeter | None = None) -> None:
        self.initial = sum(stored_energy(system, X))
        self.work = np.zeros((system.n, 3))
        self.projections = 0.0
        self.meter = meter

    def add_work(self, increments: np.ndarray) -> None:
        """Add the work increments of some steps.

        Parameters
        ----------
        increments : (k, 3n) array
            One row per step: thrusters, external, dissipated of each module, J.
        """
        self.work += increments.sum(axis=0).reshape(self.work.shape)

    def add_projection(self, before: float, after: float) -> None:
        """Count a projection that changed the stored energy from ``before`` to ``after`` (J).

        Parameters
        ----------
        before : float
            Stored energy (kinetic plus potential, :func:`stored_total`) of the state just before the
            projection (a connect's velocity projection or a drift projection done in Python), J.
        after : float
            Stored energy of the projected state, J; ``after - before`` is added to :attr:`projections`.
        """
        self.projections += after - before

    def balance(self, system: MorphologySystem, X: np.ndarray, t: float) -> EnergyBalance:
        """The :class:`EnergyBalance` at the state ``X`` (n, 13) and time ``t`` (s).

        Parameters
        ----------
        system : MorphologySystem
            The current system (its module names label the balance).
        X : (n, 13) array
        t : float
        """
        kin, pot = stored_energy(system, X)
        return EnergyBalance(
            module_names=tuple(system.morphology.names),
            initial=float(self.initial),
            kinetic=kin,
            potential=pot,
            thruster_work=self.work[:, 0].copy(),
            external_work=self.work[:, 1].copy(),
            dissipated=self.work[:, 2].copy(),
            projections=float(self.projections),
            t=t,
            electrical=(self.meter.energy.copy() if self.meter is not None else np.full(system.n, np.nan)),
        )


class StoredEnergyForm:
    """The stored energy of a morphology state as one quadratic form of its states (the per-chunk measure).

    Without a water surface the energy of :func:`stored_energy` is, per module, a quadratic polynomial of its
    state ``x_i = [p, q, v, w]``: ``1/2 nu^T M nu`` plus ``U = (B - W) z + B n . r_b`` (z down), where
    ``n = [2 (q_x q_z - q_w q_y), 2 (q_y q_z + q_w q_x), 1 - 2 (q_x^2 + q_y^2)]`` is the third row of ``R(q)``
    as :func:`murkit.kinematics.rotations.R_from_quat` writes it (the quaternion need not be unit). So
    ``E = sum_i x_i^T H_i x_i + c_i^T x_i + kappa``, evaluated for all modules in a few NumPy calls
    instead of a rotation matrix per module: the runaway check (:mod:`murkit.sim.runaway`) measures it after
    every chunk of steps. It equals :func:`stored_total` up to round-off (a different order of the same sums);
    the reported balance keeps :func:`stored_energy`.

    Parameters
    ----------
    system : MorphologySystem
        Its module terms (``M``, ``W``, ``B``, ``r_b``); all without a water surface (:meth:`applies`).

    Attributes
    ----------
    H : (n, 13, 13) array
        The quadratic part per module (J per squared state unit).
    c : (n, 13) array
        The linear part per module (``B - W`` at the z entry, N).
    kappa : float
        The constant ``sum_i B_i r_b2,i``, J.
    weights : (n,) array
        ``W_i + B_i`` (N), for :meth:`magnitude`.
    """

    __slots__ = ("H", "_reach", "c", "kappa", "weights")

    def __init__(self, system: MorphologySystem) -> None:
        n = system.n
        H, c = np.zeros((n, 13, 13)), np.zeros((n, 13))
        kappa = 0.0
        for i, t in enumerate(system.terms):
            B, r = float(t.B), np.asarray(t.r_b, dtype=float).reshape(3)
            H[i, 7:13, 7:13] = 0.5 * np.asarray(t.M, dtype=float)
            # q = (w, x, y, z) at entries 3..6: 2 B r0 (x z - w y) + 2 B r1 (y z + w x) - 2 B r2 (x^2 + y^2)
            for a, b, v in ((4, 6, B * r[0]), (3, 5, -B * r[0]), (5, 6, B * r[1]), (3, 4, B * r[1])):
                H[i, a, b] = H[i, b, a] = v
            H[i, 4, 4] = H[i, 5, 5] = -2.0 * B * r[2]
            c[i, 2] = B - float(t.W)
            kappa += B * r[2]
        self.H, self.c, self.kappa = H, c, kappa
        self.weights = np.array([float(t.W) + float(t.B) for t in system.terms])
        self._reach = 3.0 * float(sum(float(t.B) * float(np.linalg.norm(t.r_b)) for t in system.terms))

    @staticmethod
    def applies(system: MorphologySystem) -> bool:
        """Whether the form holds: no module's buoyancy follows a water surface (its potential is not quadratic).

        Parameters
        ----------
        system : MorphologySystem
        """
        return all(t.water is None for t in system.terms)

    def total(self, X: np.ndarray) -> float:
        """Kinetic plus potential energy of the state ``X`` (n, 13), J (:func:`stored_total` to round-off).

        Parameters
        ----------
        X : (n, 13) array
            Row i is module i's ``[p_n (m), q (scalar first), v_b (m/s), w_b (rad/s)]``.
        """
        Y = np.matmul(self.H, X[:, :, None])[:, :, 0]
        Y += self.c
        return float(np.vdot(X, Y)) + self.kappa

    def magnitude(self, X: np.ndarray, energy: float) -> float:
        """A bound of the size of the terms summed in :meth:`total` (J): the scale of its round-off.

        The potential's terms are at most ``(W + B) |z| + 3 B |r_b|`` per module (unit quaternion), and the
        kinetic energy ``K = E - U`` at most ``|E| + |U|``.

        Parameters
        ----------
        X : (n, 13) array
            The state given to :meth:`total`.
        energy : float
            Its :meth:`total`, J.
        """
        potential = float(np.abs(X[:, 2]) @ self.weights) + self._reach
        return 2.0 * potential + abs(energy)


def stored_total(system: MorphologySystem, X: np.ndarray) -> float:
    """Kinetic plus potential energy of all modules at the state ``X`` (n, 13), J (:func:`stored_energy`).

    Parameters
    ----------
    system : MorphologySystem
        The morphology whose module terms (mass matrix ``M_RB + M_A``, weight, buoyancy, centre of
        buoyancy) give each module's energy.
    X : (n, 13) array
        Morphology state; row i is module i's ``[p_n (m), q (scalar first, body->NED), v_b (m/s),
        w_b (rad/s)]``.

    Returns
    -------
    float
        ``sum_i 1/2 nu_i^T M_i nu_i + U_i(p_i, q_i)``, J (each potential is zero with its CoM and CoB at
        ``z = 0``).
    """
    return float(sum(stored_energy(system, X)))
