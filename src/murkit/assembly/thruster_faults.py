"""Thruster faults: injection between command and thruster, and detection from the wrench residual.

**Injection** (:class:`FaultInjector`) sits in the control callback between the controller's PWM command
and :meth:`murkit.sim.simulation.Simulation.set_pwm`; the controller only ever sees what it commanded.
From its onset time a fault replaces the PWM of one thruster:

* ``dead``: the neutral PWM (no thrust);
* ``stuck``: a fixed PWM ``value`` (us), or the command held at the onset when no value is given;
* ``weakened``: the PWM whose static thrust is ``value`` (0..1) times the commanded one (inverse map, zero inflow).

A fault takes effect at the first controller call at or after its onset (commands are held between calls).

**Detection** (:class:`FaultDetector`): the assembly wrench the commands should have produced is compared
with the wrench the motion shows. Over one controller period ``T`` the commands were held, so with module
velocities ``nu_i`` at the two ends of the period (the state estimate), the mean acceleration is
``(nu_i(t) - nu_i(t - T)) / T`` and, evaluated at the midpoint state, the wrench that produced it is
``tau_est,i = M_i (nu_dot_i - nu_dot_u,i(tau = 0))`` (spec 01: ``M nu_dot + C nu + D nu + g = tau``; the
detector's model knows the water current, as from a water-relative velocity measurement). The expected wrench
is ``B_i t_i(PWM, inflow)`` (spec 03 chain). Summed with ``G^T`` over the assembly (constraint forces cancel,
spec 02) the residual is ``r = G^T (tau_exp - tau_est)``, low-pass filtered. A thruster j that produces
``l_j`` newtons less than expected leaves ``r ~ b_j l_j`` (``b_j``: its column of the assembly configuration
matrix). For every monitored thruster the least-squares loss
``l_j = b_j^T W r / b_j^T W b_j`` and the share of the residual it explains,
``e_j = l_j^2 b_j^T W b_j / r^T W r``, are computed in the metric ``W = M_a^{-1}`` (accelerations:
unit-consistent). A fault on j is declared when ``|l_j|`` exceeds a threshold and ``e_j`` a minimum share, with
the same j, for a confirmation time.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from murkit.assembly.allocation import AssemblyLayout, assembly_layout
from murkit.assembly.config import FAULT_KINDS as FAULT_KINDS  # re-exported
from murkit.assembly.config import DetectionOptions as DetectionOptions  # re-exported
from murkit.assembly.config import ThrusterFault as ThrusterFault  # re-exported
from murkit.assembly.frame import AssemblyFrame
from murkit.backend import NUMPY
from murkit.dynamics.fossen import nu_dot_unconstrained, terms_from_params
from murkit.errors import ScenarioError
from murkit.kinematics.rotations import R_from_quat
from murkit.multibody.morphology import Morphology
from murkit.params.vehicle import Environment
from murkit.propulsion.geometry import configuration_matrix, thruster_thrusts
from murkit.propulsion.thrust import pwm_from_thrust, thrust


class FaultInjector:
    """Applies scheduled faults to the PWMs on their way to the simulator (module docstring).

    Parameters
    ----------
    faults : sequence of ThrusterFault
    morphology : Morphology
        To check module and thruster names and read the thrust models.
    rho : float
        Water density for the weakened fault's inverse map, kg/m^3.
    """

    def __init__(self, faults: Sequence[ThrusterFault], morphology: Morphology, rho: float = 1000.0) -> None:
        for i, f in enumerate(faults):
            if f.module not in morphology.names:
                raise ScenarioError(f"unknown module '{f.module}'", key=f"faults[{i}].module")
            n = len(morphology.module(f.module).thrusters)
            if not 0 <= f.thruster < n:
                raise ScenarioError(
                    f"module '{f.module}' has {n} thrusters; no thruster {f.thruster + 1}",
                    key=f"faults[{i}].thruster",
                )
        self.faults = tuple(sorted(faults, key=lambda f: f.at))
        self.morphology = morphology
        self.rho = rho
        self.onsets: dict[int, float] = {}
        self._stuck_at: dict[int, float] = {}

    def active(self, t: float) -> list[ThrusterFault]:
        """Faults whose onset is at or before t."""
        return [f for f in self.faults if f.at <= t + 1e-12]

    def apply(self, t: float, module: str, pwm_us: np.ndarray) -> np.ndarray:
        """The PWMs (us) the thrusters of ``module`` actually receive at time t (a copy)."""
        out = np.array(pwm_us, dtype=float, copy=True)
        for k, f in enumerate(self.faults):
            if f.module != module or f.at > t + 1e-12:
                continue
            self.onsets.setdefault(k, t)
            th = self.morphology.module(module).thrusters[f.thruster]
            j = f.thruster
            if f.kind == "dead":
                out[j] = th.model.neutral_us
            elif f.kind == "stuck":
                if k not in self._stuck_at:
                    self._stuck_at[k] = float(out[j]) if f.value is None else float(f.value)
                out[j] = self._stuck_at[k]
            else:
                assert f.value is not None
                wanted = f.value * float(thrust(NUMPY, out[j], 0.0, th.model, self.rho))
                pwm = (
                    float(pwm_from_thrust(wanted, th.model, self.rho))
                    if wanted != 0.0
                    else th.model.neutral_us
                )
                out[j] = float(np.clip(pwm, th.pwm_min_us, th.pwm_max_us))
        return out

    def log(self) -> list[dict[str, object]]:
        """Faults with their scheduled and effective onset times (for ``summary.json``)."""
        return [
            {
                "at": f.at,
                "effective": self.onsets.get(k),
                "module": f.module,
                "thruster": f.thruster + 1,
                "kind": f.kind,
                "value": f.value,
            }
            for k, f in enumerate(self.faults)
        ]


@dataclass(frozen=True, kw_only=True, slots=True)
class Detection:
    """A detected thruster fault.

    Attributes
    ----------
    t : float
        Time of the detection, s.
    module : str
    thruster : int
        0-based index in the module's list.
    loss : float
        Estimated missing thrust, N (commanded minus produced).
    commanded : float
        Thrust the command should have produced, N.
    explained : float
        Share of the residual explained by this thruster.
    """

    t: float
    module: str
    thruster: int
    loss: float
    commanded: float
    explained: float


@dataclass(kw_only=True)
class _Sample:
    rows: np.ndarray
    t: float


@dataclass(kw_only=True)
class FaultDetector:
    """Residual-based detection and isolation of thruster faults for one assembly (module docstring).

    Parameters
    ----------
    frame : AssemblyFrame
    morphology : Morphology
    excluded : frozenset of (module, 0-based index)
        Thrusters already known to have failed: still fitted (so their residual is not blamed on a healthy
        thruster, and their actual thrust is estimated), never reported again.
    env : Environment
        The water the detector's model assumes (including the current).
    period : float
        Controller period, s.
    options : DetectionOptions
    """

    frame: AssemblyFrame
    morphology: Morphology
    env: Environment
    excluded: frozenset[tuple[str, int]] = frozenset()
    period: float
    options: DetectionOptions = field(default_factory=DetectionOptions)
    residual: np.ndarray = field(default_factory=lambda: np.zeros(6))
    _prev: _Sample | None = None
    _count: int = 0
    _candidate: int = -1

    def __post_init__(self) -> None:
        self._terms = [
            terms_from_params(self.morphology.module(n).params, self.env) for n in self.frame.names
        ]
        self._mods = [self.morphology.module(n) for n in self.frame.names]
        self._B = [configuration_matrix(m.thrusters) if m.thrusters else np.zeros((6, 0)) for m in self._mods]
        M_blk = scipy.linalg.block_diag(*[t.M for t in self._terms])
        self.M_a = self.frame.G.T @ M_blk @ self.frame.G
        self.W = np.linalg.inv(self.M_a)
        self._n_confirm = max(1, math.ceil(self.options.confirm / self.period - 1e-9))
        self.layout: AssemblyLayout = assembly_layout(self.frame, self.morphology, rho=self.env.rho)
        self._failed = [
            j for j, th in enumerate(self.layout.thrusters) if (th.module, th.index) in self.excluded
        ]

    def failed_thrusts(self) -> dict[tuple[str, int], float]:
        """Estimated thrust (N) of each known-failed thruster: the joint fit of their columns to the residual.

        With the failed thrusters commanded neutral, the residual is ``-sum_j b_j t_j`` (they produce ``t_j``
        that nobody commanded): a stuck thruster's thrust, ~0 for a dead one.
        """
        if not self._failed:
            return {}
        Bf = self.layout.B[:, self._failed]
        L = np.linalg.cholesky(self.W)
        est = np.linalg.lstsq(L.T @ Bf, -(L.T @ self.residual), rcond=None)[0]
        return {
            (self.layout.thrusters[j].module, self.layout.thrusters[j].index): float(v)
            for j, v in zip(self._failed, est, strict=True)
        }

    def reset(self) -> None:
        """Forget the previous sample (after a topology change the velocities jump)."""
        self._prev = None
        self._count = 0
        self._candidate = -1
        self.residual = np.zeros(6)

    def wrench_residual(
        self,
        rows0: np.ndarray,
        rows1: np.ndarray,
        dt: float,
        pwm: Mapping[str, np.ndarray],
        voltages: Mapping[str, float] | None = None,
    ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Residual ``G^T (tau_exp - tau_est)`` (6,) over one held-command interval, and expected thrusts.

        Parameters
        ----------
        rows0, rows1 : (k, 13) arrays
            Component module states at the start and end of the interval.
        dt : float
            Interval, s.
        pwm : mapping of module name to (n_i,) array
            Commands held over the interval, us.
        voltages : mapping of module name to float, optional
            Supply voltage of each module at the start of the interval, V (absent: the maps' nominal).
        """
        r_stack = np.zeros(6 * self.frame.k)
        expected: dict[str, np.ndarray] = {}
        for i, (name, mod) in enumerate(zip(self.frame.names, self._mods, strict=True)):
            x0, x1 = rows0[i], rows1[i]
            q = x0[3:7] + x1[3:7]
            q = q / np.linalg.norm(q)
            nu = 0.5 * (x0[7:13] + x1[7:13])
            nu_dot = (x1[7:13] - x0[7:13]) / dt
            free = np.asarray(nu_dot_unconstrained(NUMPY, q, nu, np.zeros(6), self._terms[i]))
            tau_est = self._terms[i].M @ (nu_dot - free)
            tau_exp = np.zeros(6)
            if mod.thrusters and name in pwm:
                R = np.asarray(R_from_quat(NUMPY, q))
                th = np.asarray(
                    thruster_thrusts(
                        NUMPY,
                        pwm[name],
                        nu,
                        R.T @ self.env.current_n,
                        mod.thrusters,
                        self.env.rho,
                        (voltages or {}).get(name),
                    )
                ).reshape(-1)
                expected[name] = th
                tau_exp = self._B[i] @ th
            r_stack[6 * i : 6 * i + 6] = tau_exp - tau_est
        return self.frame.G.T @ r_stack, expected

    def _share(self, j: int, rf: np.ndarray, norm2: float) -> float:
        b = self.layout.B[:, j]
        bb = float(b @ self.W @ b)
        loss = float(b @ self.W @ rf) / bb
        return loss * loss * bb / norm2

    def update(
        self,
        t: float,
        X: np.ndarray,
        pwm: Mapping[str, np.ndarray],
        voltages: Mapping[str, float] | None = None,
    ) -> Detection | None:
        """Feed the state estimate at time t and the commands and voltages held since the previous call.

        Parameters
        ----------
        t : float
            Time, s.
        X : (n, 13) array
            State estimate of the whole morphology.
        pwm : mapping of module name to (n_i,) array
            Commands (us) held over the last period, as the controller commanded them.
        voltages : mapping of module name to float, optional
            Supply voltage of each module at the start of the last period, V (absent: the maps' nominal).

        Returns
        -------
        Detection or None
        """
        rows = X[list(self.frame.indices)].copy()
        prev, self._prev = self._prev, _Sample(rows=rows, t=t)
        if prev is None or t - prev.t <= 0.0 or not pwm:
            return None
        r, expected = self.wrench_residual(prev.rows, rows, t - prev.t, pwm, voltages)
        alpha = (
            1.0 if self.options.filter_time == 0.0 else (t - prev.t) / (t - prev.t + self.options.filter_time)
        )
        self.residual = self.residual + alpha * (r - self.residual)
        rf = self.residual
        norm2 = float(rf @ self.W @ rf)
        if norm2 <= 0.0 or self.layout.size == 0:
            self._count = 0
            return None
        best, best_share, best_loss = -1, 0.0, 0.0
        for j in range(self.layout.size):
            b = self.layout.B[:, j]
            if j in self._failed:
                continue
            bb = float(b @ self.W @ b)
            loss = float(b @ self.W @ rf) / bb
            share = loss * loss * bb / norm2
            if abs(loss) >= self.options.threshold and share > best_share:
                best, best_share, best_loss = j, share, loss
        known = max((self._share(j, rf, norm2) for j in self._failed), default=0.0)
        if best < 0 or best_share < self.options.explained or known >= best_share:
            self._count = 0
            self._candidate = -1
            return None
        self._count = self._count + 1 if best == self._candidate else 1
        self._candidate = best
        if self._count < self._n_confirm:
            return None
        th = self.layout.thrusters[best]
        cmd = float(expected.get(th.module, np.zeros(th.index + 1))[th.index])
        return Detection(
            t=t, module=th.module, thruster=th.index, loss=best_loss, commanded=cmd, explained=best_share
        )
