"""A controller for any morphology: one LQR (or MPC) per welded assembly, rebuilt when the morphology changes.

:class:`AssemblyController` plugs into :meth:`murkit.sim.simulation.Simulation.set_controller`. At every call
it compares ``sim.connections`` (and the set of failed thrusters) with what it was built for; on a change it
rebuilds, for every connected component with thrusters, the frame (:mod:`~murkit.assembly.frame`), the
layout and actuation report (:mod:`~murkit.assembly.allocation`), the hover linearisation
(:mod:`~murkit.assembly.linearise`) and the gain (:mod:`~murkit.assembly.lqr`), all from the current poses
(:func:`~murkit.assembly.design.design_assembly`).

Per assembly and call: the error ``dz = [R_z(psi)^T (p - p_ref), phi - phi_eq, theta - theta_eq,
wrap(psi - psi_ref), nu - nu_ref]`` (position error in the heading frame: the dynamics do not depend on
yaw, so one linearisation at yaw 0 serves every heading), integral states (positions integrated in {n},
rotated into the heading frame when used), wrench ``tau = tau_eq + U c`` with ``c = -K [dz, xi]`` (or the MPC's
input), then allocation to PWMs. Integration pauses while the allocation saturates (anti-windup).

**Bumpless transfer** at a rebuild:

* the integrators: each old assembly's integral wrench is taken to {n}, shared among its modules by mass, summed
  into the new assemblies about their own CoMs, and the new integrator state is the least-squares solution
  giving that wrench through the new gain;
* the reference: each new assembly inherits the pose error of the old assembly it mostly came from (the old
  target moved rigidly with the old-to-new offset), so the proportional term does not jump; the assembly
  that follows the path then closes that offset onto the path over ``blend_time``.

**Faults**: an optional :class:`~murkit.assembly.thruster_faults.FaultInjector` changes the PWMs on their way to the
simulator (the controller keeps what it commanded); a :class:`~murkit.assembly.thruster_faults.FaultDetector` per
assembly finds the failed thruster, which is then left out of the allocation (its assembly is rebuilt
without it, with the same transfer), and a stuck thruster's estimated thrust is fed forward.

**Supply voltage**: at every call the controller reads each module's battery voltage from the simulation
(:attr:`Simulation.supply_voltages <murkit.sim.simulation.Simulation.supply_voltages>`) and allocates at it:
the layout's thrust limits, dead-zone edges and thrust-to-PWM inversion follow a sag
(:func:`~murkit.assembly.allocation.layout_at_voltages`; the geometry is kept), and the fault detector expects
the thrust of the voltage held over its interval. The LQR gain (and the MPC's input bounds) stay those of the
design, made at the voltages of the last rebuild.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from murkit.assembly.allocation import (
    ActuationReport,
    AssemblyAllocation,
    AssemblyLayout,
    QpAllocator,
    allocate_pinv,
    layout_at_voltages,
)
from murkit.assembly.config import ALLOCATORS as ALLOCATORS  # re-exported
from murkit.assembly.config import CONTROLLER_KINDS as CONTROLLER_KINDS  # re-exported
from murkit.assembly.config import ControllerConfig as ControllerConfig  # re-exported
from murkit.assembly.design import AssemblyDesign as AssemblyDesign  # re-exported (tests, callers)
from murkit.assembly.design import design_assembly as design_assembly
from murkit.assembly.frame import AssemblyFrame, assembly_frame, components_with_thrusters
from murkit.assembly.linearise import LinearModel
from murkit.assembly.lqr import LqrDesign
from murkit.assembly.mpc import AssemblyMpc
from murkit.assembly.reference import ReferencePath, hold_path, waypoint_path, wrap_angle
from murkit.assembly.thruster_faults import Detection, FaultDetector, FaultInjector
from murkit.backend import NUMPY
from murkit.errors import ScenarioError
from murkit.kinematics.rotations import R_from_quat, euler_from_quat
from murkit.multibody.morphology import Morphology
from murkit.params.vehicle import Environment


@dataclass(kw_only=True)
class AssemblyUnit:
    """The controller of one assembly (lives until the next rebuild).

    Attributes
    ----------
    frame, layout, report, model, design : the assembly's frame, thrusters, actuation, linear model, gain
    path : ReferencePath
        Nominal reference of the assembly's combined CoM and heading.
    follows_path : bool
        Whether this assembly carries the configured path (else it holds station).
    shift, yaw_shift : where this assembly's CoM and heading sit relative to the point the path was made for,
        in the path's heading frame (m, rad): the path is carried rigidly when the CoM moves with the morphology
    offset, yaw_offset : inherited pose error closed onto the path over ``blend_time`` (m, rad)
    t_built : time of the rebuild, s
    xi : (6,) integrals ``[p (3, {n}), roll, pitch, yaw]`` (m s, rad s)
    """

    frame: AssemblyFrame
    layout: AssemblyLayout
    report: ActuationReport
    model: LinearModel
    design: LqrDesign
    path: ReferencePath
    follows_path: bool
    t_built: float
    shift: np.ndarray = field(default_factory=lambda: np.zeros(3))
    yaw_shift: float = 0.0
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    yaw_offset: float = 0.0
    xi: np.ndarray = field(default_factory=lambda: np.zeros(6))
    allocator: QpAllocator | None = None
    mpc: AssemblyMpc | None = None
    detector: FaultDetector | None = None
    c_eq: np.ndarray = field(default_factory=lambda: np.zeros(0))
    last: AssemblyAllocation | None = None
    last_error: np.ndarray = field(default_factory=lambda: np.zeros(12))
    failed_ff: dict[tuple[str, int], float] = field(default_factory=dict)

    def at_voltages(self, voltages: Mapping[str, float]) -> None:
        """Allocate at the modules' supply voltages (V) from now on: layout limits, edges and PWM inversion."""
        layout = layout_at_voltages(self.layout, voltages)
        if layout is not self.layout:
            self.layout = layout
            if self.allocator is not None:
                self.allocator.use_layout(layout)

    def nominal(self, t: float) -> tuple[np.ndarray, float, np.ndarray, float]:
        """The path carried to this assembly's CoM: position (m), yaw (rad), velocity (m/s), yaw rate (rad/s)."""
        p, yaw, v, r = self.path.at(t)
        R = _rz(yaw)
        dR = r * np.array(
            [[-np.sin(yaw), -np.cos(yaw), 0.0], [np.cos(yaw), -np.sin(yaw), 0.0], [0.0, 0.0, 0.0]]
        )
        return p + R @ self.shift, yaw + self.yaw_shift, v + dR @ self.shift, r

    def target(self, t: float, blend_time: float) -> tuple[np.ndarray, float, np.ndarray, float]:
        """Reference position (m), yaw (rad), velocity (m/s, {n}) and yaw rate (rad/s) at time t."""
        p, yaw, v, r = self.nominal(t)
        decay = np.exp(-(t - self.t_built) / blend_time) if self.follows_path else 1.0
        d_rate = -decay / blend_time if self.follows_path else 0.0
        return (
            p + decay * self.offset,
            yaw + decay * self.yaw_offset,
            v + d_rate * self.offset,
            r + d_rate * self.yaw_offset,
        )

    def integral_wrench(self, yaw: float) -> np.ndarray:
        """Wrench (6,) in {a} that the integral states contribute at heading ``yaw`` (bumpless transfer)."""
        if self.design.n_integral == 0:
            return np.zeros(6)
        K_i = self.design.K[:, 12:]
        return np.asarray(self.design.basis @ (-K_i @ self.xi_selected(yaw)))

    def xi_selected(self, yaw: float) -> np.ndarray:
        """Integral states of the design's channels, positions rotated into the heading frame."""
        c, s = np.cos(yaw), np.sin(yaw)
        xi_h = self.xi.copy()
        xi_h[0] = c * self.xi[0] + s * self.xi[1]
        xi_h[1] = -s * self.xi[0] + c * self.xi[1]
        return xi_h[list(self.design.channels)]


def _rz(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class AssemblyController:
    """Station keeping and waypoint tracking for any morphology (module docstring).

    Parameters
    ----------
    config : ControllerConfig
    faults : FaultInjector, optional
        Fault layer between command and thruster.
    detection_env : Environment, optional
        The water the fault detector assumes (default: the simulation's environment, current included).
    model : Morphology, optional
        The morphology the controller believes: its modules' parameters (mass, inertia, damping, thrusters) are
        what it designs, allocates and detects faults with, while the connections are always the simulation's
        current ones. Default: the simulated modules themselves (a perfect model). A Monte-Carlo sweep passes
        the nominal modules, so each sample's drawn plant meets the controller designed for the nominal one.
    """

    def __init__(
        self,
        config: ControllerConfig,
        *,
        faults: FaultInjector | None = None,
        detection_env: Environment | None = None,
        model: Morphology | None = None,
    ) -> None:
        self.config = config
        self.faults = faults
        self.detection_env = detection_env
        self.model = model
        self.units: list[AssemblyUnit] = []
        self.failed: set[tuple[str, int]] = set()
        self.detections: list[Detection] = []
        self.rebuilds: list[dict[str, Any]] = []
        self.log: list[dict[str, float]] = []
        self.commanded: dict[str, np.ndarray] = {}
        self._key: tuple[Any, ...] | None = None
        self._volts: dict[str, float] = {}
        self._path: ReferencePath | None = None
        self._reference: str | None = config.reference

    @property
    def reference(self) -> str | None:
        """The module whose assembly follows the path (resolved at the first call when not configured)."""
        return self._reference

    # --- building ------------------------------------------------------------------------------------------
    @staticmethod
    def _topology(sim: Any, failed: set[tuple[str, int]]) -> tuple[Any, ...]:
        return (tuple(sorted(tuple(sorted((c.a, c.b))) for c in sim.connections)), tuple(sorted(failed)))

    def _believed(self, sim: Any) -> Morphology:
        """The controller's model of the current morphology (see ``model``)."""
        plant: Morphology = sim.system.morphology
        if self.model is None:
            return plant
        if self.model.names != plant.names:
            raise ScenarioError(
                f"the controller's model has modules {list(self.model.names)}, the simulation {list(plant.names)}"
            )
        return Morphology(modules=self.model.modules, connections=plant.connections)

    def _build_unit(self, t: float, sim: Any, X: np.ndarray, names: list[str]) -> AssemblyUnit | None:
        morph = self._believed(sim)
        env = sim.system.env
        try:
            built = design_assembly(
                morph,
                X,
                names,
                env=env,
                gains=self.config.gains,
                period=self.config.period,
                reference=self._reference if self._reference in names else None,
                excluded=self.failed,
                voltages=self._volts,
            )
        except ScenarioError as err:
            self.rebuilds.append({"t": t, "modules": names, "stabilisable": False, "message": err.message})
            return None
        frame, layout, report, model, design = built
        p, q = frame.pose(X)
        yaw = float(np.asarray(euler_from_quat(NUMPY, q))[2])
        follows = self._reference in names
        path = self._path if follows and self._path is not None else hold_path(p, yaw, t)
        unit = AssemblyUnit(
            frame=frame,
            layout=layout,
            report=report,
            model=model,
            design=design,
            path=path,
            follows_path=follows,
            t_built=t,
        )
        unit.c_eq = np.linalg.lstsq(report.actuated, model.tau_eq, rcond=None)[0]
        if self.config.allocator == "qp":
            w = None
            if self.config.weights:
                w = np.array(
                    [
                        float(self.config.weights.get(th.module, [1.0] * (th.index + 1))[th.index])
                        for th in layout.thrusters
                    ]
                )
            unit.allocator = QpAllocator(
                layout, weights=w, rate_limit=self.config.rate_limit, period=self.config.period
            )
        if self.config.kind == "mpc":
            unit.mpc = AssemblyMpc(design, unit.c_eq, horizon=self.config.horizon)
        if self.config.detect:
            unit.detector = FaultDetector(
                frame=frame,
                morphology=morph,
                env=self.detection_env or env,
                period=self.config.period,
                options=self.config.detection,
                excluded=frozenset(self.failed),
            )
        self.rebuilds.append(
            {
                "t": t,
                "modules": names,
                "rank": report.rank,
                "stabilisable": True,
                "integral_channels": list(design.channels),
                "spectral_radius": design.spectral_radius,
                "actuation": report.describe(),
            }
        )
        return unit

    def _rebuild(self, t: float, sim: Any, X: np.ndarray) -> None:
        old = self.units
        morph = self._believed(sim)
        if self._reference is None:
            self._reference = next((m.name for m in morph.modules if m.thrusters), morph.names[0])
        if self._path is None:
            names = next((c for c in components_with_thrusters(morph) if self._reference in c), None)
            if names is not None:
                fr = assembly_frame(morph, X, names, reference=self._reference)
                p, q = fr.pose(X)
                yaw = float(np.asarray(euler_from_quat(NUMPY, q))[2])
                self._path = (
                    waypoint_path(
                        p,
                        yaw,
                        t,
                        self.config.waypoints,
                        speed=self.config.speed,
                        yaw_rate=self.config.yaw_rate,
                    )
                    if self.config.waypoints
                    else hold_path(p, yaw, t)
                )
        # old integral wrenches, in {n}, shared among the old modules by mass
        module_wrench: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for u in old:
            _p_o, q_o = u.frame.pose(X)
            R_o = np.asarray(R_from_quat(NUMPY, q_o))
            w = u.integral_wrench(float(np.asarray(euler_from_quat(NUMPY, q_o))[2]))
            f_n, m_n = R_o @ w[0:3], R_o @ w[3:6]
            for i, name in enumerate(u.frame.names):
                share = u.frame.masses[i] / u.frame.mass
                module_wrench[name] = (share * f_n, share * m_n)
        new_units = []
        for names in components_with_thrusters(morph):
            unit = self._build_unit(t, sim, X, names)
            if unit is None:
                continue
            self._transfer(t, X, unit, old, module_wrench)
            new_units.append(unit)
        self.units = new_units

    def _transfer(
        self,
        t: float,
        X: np.ndarray,
        unit: AssemblyUnit,
        old: list[AssemblyUnit],
        module_wrench: Mapping[str, tuple[np.ndarray, np.ndarray]],
    ) -> None:
        if not old:
            return
        p_n, q_n = unit.frame.pose(X)
        R_n = np.asarray(R_from_quat(NUMPY, q_n))
        yaw_n = float(np.asarray(euler_from_quat(NUMPY, q_n))[2])
        # integrators: the inherited integral wrench about the new CoM, in the new frame
        f = np.zeros(3)
        m = np.zeros(3)
        for i, name in enumerate(unit.frame.names):
            if name in module_wrench:
                fi, mi = module_wrench[name]
                p_i = X[unit.frame.indices[i], 0:3]
                f += fi
                m += mi + np.cross(p_i - p_n, fi)
        if unit.design.n_integral and (np.any(f) or np.any(m)):
            wrench_a = np.concatenate([R_n.T @ f, R_n.T @ m])
            gain = unit.design.basis @ (-unit.design.K[:, 12:])
            xi_h = np.linalg.lstsq(gain, wrench_a, rcond=None)[0]
            full = np.zeros(6)
            full[list(unit.design.channels)] = xi_h
            c, s = np.cos(yaw_n), np.sin(yaw_n)
            unit.xi = full.copy()
            unit.xi[0] = c * full[0] - s * full[1]
            unit.xi[1] = s * full[0] + c * full[1]

        # reference: inherit the pose error of the old assembly that carried the path (for the new path
        # follower) or of the one with the largest mass in common
        def overlap(u: AssemblyUnit) -> float:
            return float(sum(u.frame.masses[i] for i, n in enumerate(u.frame.names) if n in unit.frame.names))

        followers = [u for u in old if u.follows_path]
        src = followers[0] if unit.follows_path and followers else max(old, key=overlap)
        if overlap(src) <= 0.0 and not (unit.follows_path and src.follows_path):
            return
        p_o, q_o = src.frame.pose(X)
        yaw_o = float(np.asarray(euler_from_quat(NUMPY, q_o))[2])
        p_t, yaw_t, _, _ = src.target(t, self.config.blend_time)
        p_new_t = p_t + _rz(yaw_t) @ _rz(yaw_o).T @ (p_n - p_o)
        yaw_new_t = yaw_t + wrap_angle(yaw_n - yaw_o)
        if unit.follows_path:
            # the shift lives in the path's heading frame: the old assembly's heading less its own yaw shift
            shift0, yaw_shift0 = (src.shift, src.yaw_shift) if src.follows_path else (np.zeros(3), 0.0)
            unit.shift = shift0 + _rz(yaw_o - yaw_shift0).T @ (p_n - p_o)
            unit.yaw_shift = yaw_shift0 + wrap_angle(yaw_n - yaw_o)
            p_nom, yaw_nom, _, _ = unit.nominal(t)
            unit.offset = p_new_t - p_nom
            unit.yaw_offset = wrap_angle(yaw_new_t - yaw_nom)
        else:
            unit.path = hold_path(p_new_t, yaw_new_t, t)
        unit.failed_ff = {k: v for k, v in src.failed_ff.items() if k[0] in unit.frame.names}

    # --- running -------------------------------------------------------------------------------------------
    def __call__(self, t: float, sim: Any) -> None:
        """Control callback ``(t, sim)`` for :meth:`Simulation.set_controller`."""
        X = np.array([sim.state(n) for n in sim.names])
        held, self._volts = self._volts, dict(sim.supply_voltages)  # over the last period; from now on
        key = self._topology(sim, self.failed)
        if key != self._key:
            self._rebuild(t, sim, X)
            self._key = key
        detections = []
        for unit in self.units:
            if unit.detector is not None:
                det = unit.detector.update(t, X, self.commanded, held)
                unit.failed_ff = unit.detector.failed_thrusts()
                if det is not None:
                    detections.append(det)
        if detections:
            for det in detections:
                self.failed.add((det.module, det.thruster))
                self.detections.append(det)
            self._rebuild(t, sim, X)
            self._key = self._topology(sim, self.failed)
            for unit in self.units:
                if unit.detector is not None:
                    unit.detector.update(t, X, self.commanded)  # start the new detector's history
        commands: dict[str, np.ndarray] = {}
        for unit in self.units:
            unit.at_voltages(self._volts)
            commands.update(self._command(t, X, unit, primary=unit.follows_path))
        for name in sim.names:
            mod = sim.system.morphology.module(name)
            if mod.thrusters and name not in commands:
                commands[name] = np.array([th.model.neutral_us for th in mod.thrusters])
        for name, pwm in commands.items():
            self.commanded[name] = pwm.copy()
            sent = self.faults.apply(t, name, pwm) if self.faults is not None else pwm
            sim.set_pwm(name, sent)

    def _command(
        self, t: float, X: np.ndarray, unit: AssemblyUnit, *, primary: bool
    ) -> dict[str, np.ndarray]:
        d = unit.design
        p, q = unit.frame.pose(X)
        nu = unit.frame.twist(X)
        eul = np.asarray(euler_from_quat(NUMPY, q))
        yaw = float(eul[2])
        p_ref, yaw_ref, v_ref_n, r_ref = unit.target(t, self.config.blend_time)
        R = np.asarray(R_from_quat(NUMPY, q))
        dz = np.zeros(12)
        e_n = p - p_ref
        dz[0:3] = _rz(yaw).T @ e_n
        dz[3] = eul[0] - unit.model.z_eq[3]
        dz[4] = eul[1] - unit.model.z_eq[4]
        dz[5] = wrap_angle(yaw - yaw_ref)
        dz[6:9] = nu[0:3] - R.T @ v_ref_n
        dz[9:12] = nu[3:6] - R.T @ np.array([0.0, 0.0, r_ref])
        x_aug = np.concatenate([dz, unit.xi_selected(yaw)])
        c = unit.mpc.input(x_aug) if unit.mpc is not None else -d.K @ x_aug
        wrench = unit.model.tau_eq + d.basis @ c
        ff = np.zeros(6)
        for (mod, idx), value in unit.failed_ff.items():
            col = _column(unit, mod, idx)
            if col is not None:
                ff += col * value
        wanted = wrench - ff
        alloc = (
            unit.allocator.allocate(wanted)
            if unit.allocator is not None
            else allocate_pinv(unit.layout, wanted)
        )
        unit.last = alloc
        unit.last_error = dz
        if not alloc.saturated:
            unit.xi[0:3] += d.period * e_n
            unit.xi[3:5] += d.period * dz[3:5]
            unit.xi[5] += d.period * dz[5]
        if primary:
            self.log.append(
                {
                    "t": t,
                    "x_ref": p_ref[0],
                    "y_ref": p_ref[1],
                    "z_ref": p_ref[2],
                    "yaw_ref": yaw_ref,
                    "x": p[0],
                    "y": p[1],
                    "z": p[2],
                    "roll": eul[0],
                    "pitch": eul[1],
                    "yaw": yaw,
                    "position_error": float(np.linalg.norm(e_n)),
                    "yaw_error": float(dz[5]),
                    **{f"tau_{k}": float(v) for k, v in zip("XYZKMN", wrench, strict=True)},
                    **{
                        f"achieved_{k}": float(v)
                        for k, v in zip("XYZKMN", alloc.wrench_achieved, strict=True)
                    },
                    **{
                        f"residual_{k}": float(v)
                        for k, v in zip(
                            "XYZKMN",
                            unit.detector.residual if unit.detector is not None else np.zeros(6),
                            strict=True,
                        )
                    },
                    "saturated": float(alloc.saturated),
                    "failed": float(len(self.failed)),
                    "modules": float(unit.frame.k),
                }
            )
        return {name: np.asarray(v) for name, v in alloc.pwm_us.items()}


def _column(unit: AssemblyUnit, module: str, index: int) -> np.ndarray | None:
    """Column of a (failed) thruster in the unit's frame, from the detector's full layout."""
    det = unit.detector
    if det is None:
        return None
    for j, th in enumerate(det.layout.thrusters):
        if th.module == module and th.index == index:
            return np.asarray(det.layout.B[:, j])
    return None
