"""A 6-DOF plant for the docking run: BlueROVs in the morphology simulator under the planar controller.

Issue 5 item 8: the docking controller plans with the planar model of spec 05; the plant is the full 6-DOF
model of each vehicle (spec 01, a preset such as ``bluerov-tank``) run by :class:`murkit.sim.Simulation`,
unconnected. What the source assumes of the real vehicle, its own depth and attitude hold, runs here as an
inner loop every ``hold_period`` (10 ms by default; the simulator steps at ``dt``, 5 ms):

* the planar command ``[X, Y, N]`` (horizontal force in the yaw frame, N; yaw moment, N m) becomes a force and
  moment in NED, ``f_n = R_z(ψ) [X, Y, 0]``, ``m_n = [0, 0, N]``;
* depth hold: ``f_n,z = k_z (z_ref - z) - d_z ż + (B - W)`` (PD plus the known net buoyancy, NED z down);
* roll and pitch hold: body moments ``K = -k_a φ - d_a p``, ``M = -k_a θ - d_a q`` (on a standard BlueROV2
  pitch is not actuated, rank 5: the allocation's least-squares leaves it to the buoyancy moment);
* the body wrench ``[Rᵀ f_n, Rᵀ m_n + (K, M, 0)]`` is allocated to PWMs by
  :func:`murkit.propulsion.allocation.allocate` (weighted pseudo-inverse, saturation, dead zone) and held
  until the next step.

The planar state the controller measures is ``[N, E, ψ, u_h, v_h, ψ̇]``: position, yaw (unwrapped, so it is
continuous like the planar model's), the NED velocity resolved in the yaw frame and the yaw rate
``ψ̇ = (q sin φ + r cos φ) / cos θ``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from murkit.backend import NUMPY
from murkit.docking.setup import BlueRovPlantOptions, VehicleSpec
from murkit.dynamics.fossen import state_vector
from murkit.kinematics.rotations import R_from_quat, euler_from_quat, quat_from_euler
from murkit.multibody.morphology import Module, Morphology
from murkit.params.preset import Preset, load_preset
from murkit.params.vehicle import Environment
from murkit.propulsion.allocation import allocate
from murkit.results import MODULE_FIELDS
from murkit.sim.simulation import SimOptions, Simulation


def planar_model_of(
    preset: Preset, speed: Sequence[float] = (0.15, 0.1, 0.1)
) -> tuple[np.ndarray, np.ndarray]:
    """The planar model (spec 05 form) that stands for a 6-DOF vehicle at a reference speed.

    ``M = [m + X_u̇, m + Y_v̇, I_z + N_ṙ]`` (rigid body plus added mass) and ``D = d_lin + d_quad |ν_ref|``
    per axis (quadratic damping linearised at the reference speed), from the preset's parameters (spec 01).

    Parameters
    ----------
    preset : Preset
    speed : (3,) reference surge, sway speed (m/s) and yaw rate (rad/s).

    Returns
    -------
    M_diag : (3,) kg, kg, kg m².
    D_diag : (3,) kg/s, kg/s, kg m²/s.
    """
    p = preset.params
    s = np.abs(np.asarray(speed, dtype=float).reshape(3))
    axes = [0, 1, 5]
    M = np.array(
        [
            p.mass + p.added_mass[0],
            p.mass + p.added_mass[1],
            float(np.asarray(p.inertia)[2, 2]) + p.added_mass[5],
        ]
    )
    D = np.asarray(p.linear_damping)[axes] + np.asarray(p.quadratic_damping)[axes] * s
    return M, D


def _yaw_rate(euler: np.ndarray, w_b: np.ndarray) -> float:
    """``ψ̇`` from roll, pitch and the body rates (zyx Euler kinematics, spec 01), rad/s."""
    phi, theta = float(euler[0]), float(euler[1])
    return (float(w_b[1]) * math.sin(phi) + float(w_b[2]) * math.cos(phi)) / math.cos(theta)


class BlueRovPlant:
    """Two (or more) unconnected 6-DOF vehicles under their own depth/attitude hold (issue 5 item 8).

    Parameters
    ----------
    vehicles : tuple of VehicleSpec
        Names and initial planar states (their planar M, D, u_max belong to the controller, not the plant).
    options : BlueRovPlantOptions, optional
    """

    def __init__(self, vehicles: tuple[VehicleSpec, ...], options: BlueRovPlantOptions | None = None) -> None:
        self.options = options or BlueRovPlantOptions()
        o = self.options
        preset = load_preset(o.preset)
        self.env = Environment(rho=o.rho)
        self.names = tuple(v.name for v in vehicles)
        modules = tuple(
            Module(
                name=v.name,
                params=preset.params,
                thrusters=preset.thrusters,
                ports=preset.ports,
                size=preset.size if preset.size is not None else np.array(v.size),
            )
            for v in vehicles
        )
        X0 = np.array(
            [
                state_vector(
                    np.array([v.x0[0], v.x0[1], o.depth]),
                    quat_from_euler(0.0, 0.0, float(v.x0[2])),
                    np.array([v.x0[3], v.x0[4], 0.0, 0.0, 0.0, v.x0[5]]),
                )
                for v in vehicles
            ]
        )
        self.sim = Simulation(Morphology(modules=modules), X0, env=self.env, options=SimOptions(dt=o.dt))
        self._thrusters = preset.thrusters
        self._net_buoyancy = preset.params.buoyancy(self.env) - preset.params.weight(self.env)
        self._yaw = {v.name: float(v.x0[2]) for v in vehicles}
        self._command = {v.name: np.zeros(3) for v in vehicles}
        self.saturated_steps = 0
        """Inner-loop updates in which some thruster saturated."""
        self._hold_phase = 0

    # -- the vehicles' own inner loop ------------------------------------------------------------------------
    def wrench(self, name: str, command: np.ndarray) -> np.ndarray:
        """Body wrench (6,) of the planar command ``[X, Y, N]`` plus depth/attitude hold (module docstring)."""
        g, o = self.options.gains, self.options
        x = self.sim.state(name)
        q, v_b, w_b = x[3:7], x[7:10], x[10:13]
        R = np.asarray(R_from_quat(NUMPY, q))
        euler = np.asarray(euler_from_quat(NUMPY, q))
        psi = float(euler[2])
        c, s = math.cos(psi), math.sin(psi)
        X, Y, Nz = (float(a) for a in command)
        z_dot = float((R @ v_b)[2])
        f_n = np.array(
            [c * X - s * Y, s * X + c * Y, g.k_z * (o.depth - x[2]) - g.d_z * z_dot + self._net_buoyancy]
        )
        m_b = R.T @ np.array([0.0, 0.0, Nz])
        m_b[0] += -g.k_att * euler[0] - g.d_att * w_b[0]
        m_b[1] += -g.k_att * euler[1] - g.d_att * w_b[1]
        return np.concatenate([R.T @ f_n, m_b])

    # -- Plant protocol ----------------------------------------------------------------------------------------
    def measure(self) -> dict[str, np.ndarray]:
        """Planar states ``[N, E, ψ, u_h, v_h, ψ̇]`` (yaw unwrapped)."""
        out = {}
        for name in self.names:
            x = self.sim.state(name)
            euler = np.asarray(euler_from_quat(NUMPY, x[3:7]))
            prev = self._yaw[name]
            psi = prev + (float(euler[2]) - prev + math.pi) % (2.0 * math.pi) - math.pi
            self._yaw[name] = psi
            v_n = np.asarray(R_from_quat(NUMPY, x[3:7])) @ x[7:10]
            c, s = math.cos(psi), math.sin(psi)
            out[name] = np.array(
                [
                    x[0],
                    x[1],
                    psi,
                    c * v_n[0] + s * v_n[1],
                    -s * v_n[0] + c * v_n[1],
                    _yaw_rate(euler, x[10:13]),
                ]
            )
        return out

    def apply(self, u: Mapping[str, np.ndarray], dt: float) -> None:
        """Hold the planar commands for ``dt`` (s), running the inner loop every ``hold_period``."""
        steps = round(dt / self.options.dt)
        if steps < 1 or abs(steps * self.options.dt - dt) > 1e-9 * max(dt, 1.0):
            raise ValueError(f"the plant step {self.options.dt} s must divide the sample time {dt} s")
        for name in self.names:
            self._command[name] = np.asarray(u[name], dtype=float).reshape(3)
        every = max(1, round(self.options.hold_period / self.options.dt))
        for _ in range(steps):
            if self._hold_phase % every == 0:
                for name in self.names:
                    alloc = allocate(
                        self.wrench(name, self._command[name]), self._thrusters, rho=self.env.rho
                    )
                    self.saturated_steps += int(np.any(alloc.saturated))
                    self.sim.set_pwm(name, alloc.pwm_us)
            self._hold_phase += 1
            self.sim.step(1)

    def module_states(self) -> dict[str, np.ndarray]:
        """The 16 trajectory fields of every vehicle (``murkit.results.MODULE_FIELDS``), yaw wrapped."""
        out = {}
        for name in self.names:
            x = self.sim.state(name)
            euler = np.asarray(euler_from_quat(NUMPY, x[3:7]))
            values = dict(zip(("x", "y", "z", "qw", "qx", "qy", "qz"), x[0:7], strict=True))
            values.update(roll=euler[0], pitch=euler[1], yaw=euler[2])
            values.update(zip(("u", "v", "w", "p", "q", "r"), x[7:13], strict=True))
            out[name] = np.array([values[f] for f in MODULE_FIELDS], dtype=float)
        return out
