"""Gymnasium environments on murkit's simulator: station keeping of a morphology, docking of two vehicles.

Both step a :class:`murkit.sim.Simulation` (the compiled engine unless the scenario asks for NumPy) for one
control period per action, with the action in ``[-1, 1]`` per thruster mapped linearly onto each thruster's
PWM range (``-1`` = ``pwm_min_us``, ``+1`` = ``pwm_max_us``). Observations are float32, in SI units and NED /
body frames as in trajectory.csv. A numerical fault of the simulator ends the episode (``terminated``) with
``info["fault"]`` saying why. Needs the optional dependency ``gymnasium`` (``pip install murkit[gym]``).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from murkit.backend import NUMPY
from murkit.errors import MurkitInputError, SolverError
from murkit.kinematics.rotations import R_from_quat, quat_conj, quat_mult
from murkit.propulsion.params import pwm_limits
from murkit.scenario.morphology import MorphologyScenario, load_scenario, scenario_from_dict
from murkit.sim import Simulation

MAX_DRIFT: float = 3.0
"""Station keeping ends (terminated) when a module is this far from its station, m."""

DOCK_DISTANCE: float = 0.05
"""Docking succeeds when the two ports are this close, m ..."""

DOCK_ANGLE: float = 0.1
"""... and the vehicles' attitudes differ by less than this, rad."""

DOCK_BONUS: float = 100.0
"""Reward on the step that docks."""

START_SPREAD: float = 0.3
"""Half-width of the uniform random offset of the start position on reset, m (each axis)."""

DOCKING_SCENARIO: dict[str, Any] = {
    "murkit": 1,
    "name": "gym-docking",
    "modules": {
        "chaser": {"preset": "bluerov-tank", "position": [-1.0, 0.0, 1.0]},
        "target": {"preset": "bluerov-tank", "position": [0.0, 0.338, 1.0]},
    },
    "simulation": {"duration": 60.0, "dt": 0.01},
}
"""Default of :class:`DockingEnv`: the chaser's starboard port must meet the target's port port."""


def _scenario(source: str | os.PathLike[str] | MorphologyScenario | dict[str, Any]) -> MorphologyScenario:
    if isinstance(source, MorphologyScenario):
        return source
    if isinstance(source, dict):
        return scenario_from_dict(source)
    return load_scenario(source)


def _offset(rng: np.random.Generator, options: dict[str, Any] | None) -> np.ndarray:
    """The start offset: ``options["offset"]`` (3 numbers, m) when given, else uniform in +-START_SPREAD."""
    if options and "offset" in options:
        offset = np.asarray(options["offset"], dtype=float)
        if offset.shape != (3,) or not np.all(np.isfinite(offset)):
            raise MurkitInputError("reset option 'offset' must be 3 finite numbers (m, NED)")
        return offset
    return rng.uniform(-START_SPREAD, START_SPREAD, size=3)


@dataclass(frozen=True, kw_only=True, slots=True)
class _Actuation:
    """Which modules the action drives and each thruster's PWM range."""

    modules: tuple[str, ...]
    offsets: tuple[int, ...]
    lo: np.ndarray
    hi: np.ndarray

    def pwm(self, action: np.ndarray) -> dict[str, np.ndarray]:
        a = np.clip(np.asarray(action, dtype=float), -1.0, 1.0)
        values = self.lo + 0.5 * (a + 1.0) * (self.hi - self.lo)
        return {m: values[self.offsets[i] : self.offsets[i + 1]] for i, m in enumerate(self.modules)}


def _actuation(scenario: MorphologyScenario, names: tuple[str, ...]) -> _Actuation:
    lo, hi, offsets = [], [], [0]
    driven = []
    for name in names:
        thrusters = scenario.morphology.module(name).thrusters
        if not thrusters:
            continue
        a, b = pwm_limits(thrusters)
        lo.append(a)
        hi.append(b)
        offsets.append(offsets[-1] + len(thrusters))
        driven.append(name)
    if not driven:
        raise MurkitInputError("the environment needs a module with thrusters to drive")
    return _Actuation(
        modules=tuple(driven), offsets=tuple(offsets), lo=np.concatenate(lo), hi=np.concatenate(hi)
    )


class _SimEnv(gymnasium.Env[np.ndarray, np.ndarray]):
    """Shared stepping: one Simulation per episode, one control period per step."""

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012

    def __init__(
        self, scenario: MorphologyScenario, driven: tuple[str, ...], period: float, max_steps: int
    ) -> None:
        if period <= 0.0 or max_steps < 1:
            raise MurkitInputError("period must be positive and max_steps at least 1")
        self.scenario = scenario
        self.period = period
        self.max_steps = max_steps
        self.substeps = max(1, round(period / scenario.options.dt))
        self.actuation = _actuation(scenario, driven)
        n = int(self.actuation.offsets[-1])
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n,), dtype=np.float32)
        self.sim: Simulation | None = None
        self.steps = 0

    def _start(self, X0: np.ndarray) -> None:
        s = self.scenario
        self.sim = Simulation(s.morphology, X0, s.env, {}, s.options)
        self.steps = 0

    def _advance(self, action: np.ndarray) -> str | None:
        """Apply one action for one period; the fault's message when the simulator stopped."""
        assert self.sim is not None, "call reset() first"
        for name, pwm in self.actuation.pwm(action).items():
            self.sim.set_pwm(name, pwm)
        self.steps += 1
        try:
            self.sim.step(self.substeps)
        except SolverError as err:
            return str(err)
        return None

    def _state(self, name: str) -> np.ndarray:
        assert self.sim is not None
        return self.sim.state(name)


class StationKeepingEnv(_SimEnv):
    """Hold a morphology at its scenario start pose.

    Observation: per module ``[p - p_station (3) m, q (4), nu (6)]`` (NED, body), 13 n values. Reward:
    ``-(mean |p - p_station|^2 + 0.1 mean |nu|^2 + 0.01 |a|^2)``. Reset starts the whole (rigid) morphology
    shifted by a uniform random offset of up to :data:`START_SPREAD` per axis, or by ``options["offset"]``.

    Parameters
    ----------
    scenario : path, MorphologyScenario or dict
        A morphology scenario (its ``inputs`` are ignored: the action drives every module with thrusters).
    period : float
        Control period, s.
    max_steps : int
        Episode length (truncated after it).
    """

    def __init__(
        self,
        scenario: str | os.PathLike[str] | MorphologyScenario | dict[str, Any],
        *,
        period: float = 0.1,
        max_steps: int = 200,
    ) -> None:
        sc = _scenario(scenario)
        super().__init__(sc, sc.morphology.names, period, max_steps)
        n = len(sc.morphology.names)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(13 * n,), dtype=np.float32)
        self.station = np.array(sc.X0[:, 0:3])

    def _observe(self) -> np.ndarray:
        assert self.sim is not None
        rows = [
            np.r_[self.sim.X[i, 0:3] - self.station[i], self.sim.X[i, 3:13]] for i in range(len(self.station))
        ]
        return np.concatenate(rows).astype(np.float32)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode (see :class:`gymnasium.Env`)."""
        super().reset(seed=seed)
        X0 = np.array(self.scenario.X0)
        X0[:, 0:3] += _offset(self.np_random, options)
        self._start(X0)
        return self._observe(), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Apply one action for one control period (see :class:`gymnasium.Env`)."""
        fault = self._advance(action)
        obs = self._observe()
        assert self.sim is not None
        err = self.sim.X[:, 0:3] - self.station
        e2 = float(np.mean(np.sum(err**2, axis=1)))
        v2 = float(np.mean(np.sum(self.sim.X[:, 7:13] ** 2, axis=1)))
        a2 = float(np.sum(np.square(np.clip(action, -1.0, 1.0))))
        reward = -(e2 + 0.1 * v2 + 0.01 * a2)
        far = bool(np.max(np.linalg.norm(err, axis=1)) > MAX_DRIFT)
        info: dict[str, Any] = {"position_error": math.sqrt(e2), "t": self.sim.t}
        if fault is not None:
            info["fault"] = fault
        return obs, reward, far or fault is not None, self.steps >= self.max_steps, info


class DockingEnv(_SimEnv):
    """Fly a chaser vehicle until its port meets a target vehicle's port; then the two are welded.

    Observation (19 values): the target port relative to the chaser port in the chaser's body frame (3, m), the
    relative attitude ``q_chaser* (x) q_target`` (4), the chaser's and the target's body velocities (6 + 6).
    Reward: ``-|d| - 0.5 angle - 0.01 |a|^2`` per step and :data:`DOCK_BONUS` on docking (terminated).

    Parameters
    ----------
    scenario : path, MorphologyScenario or dict
        Two free modules (default :data:`DOCKING_SCENARIO`).
    chaser, target : str
        Module names; the action drives the chaser's thrusters only.
    chaser_port, target_port : str
        Port names of the two presets.
    period : float
        Control period, s.
    max_steps : int
        Episode length (truncated after it).
    """

    def __init__(
        self,
        scenario: str | os.PathLike[str] | MorphologyScenario | dict[str, Any] | None = None,
        *,
        chaser: str = "chaser",
        target: str = "target",
        chaser_port: str = "starboard",
        target_port: str = "port",
        period: float = 0.1,
        max_steps: int = 300,
    ) -> None:
        sc = _scenario(DOCKING_SCENARIO if scenario is None else scenario)
        if sc.morphology.connections:
            raise MurkitInputError("a docking environment starts with free modules: remove the connections")
        super().__init__(sc, (chaser,), period, max_steps)
        self.chaser, self.target = chaser, target
        ports = []
        for module, port in ((chaser, chaser_port), (target, target_port)):
            known = sc.morphology.module(module).ports
            if port not in known:
                raise MurkitInputError(
                    f"module '{module}' has no port '{port}' (ports: {', '.join(known) or 'none'})"
                )
            ports.append(np.asarray(known[port].position, dtype=float))
        self.r_chaser, self.r_target = ports
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(19,), dtype=np.float32)

    def _relative(self) -> tuple[np.ndarray, np.ndarray]:
        xc, xt = self._state(self.chaser), self._state(self.target)
        R_c = np.asarray(R_from_quat(NUMPY, xc[3:7]))
        R_t = np.asarray(R_from_quat(NUMPY, xt[3:7]))
        d_n = (xt[0:3] + R_t @ self.r_target) - (xc[0:3] + R_c @ self.r_chaser)
        q_rel = np.asarray(quat_mult(NUMPY, quat_conj(NUMPY, xc[3:7]), xt[3:7]))
        return R_c.T @ d_n, q_rel

    def _observe(self) -> np.ndarray:
        d_b, q_rel = self._relative()
        nu = np.r_[self._state(self.chaser)[7:13], self._state(self.target)[7:13]]
        return np.asarray(np.r_[d_b, q_rel, nu], dtype=np.float32)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode with the chaser shifted at random or by ``options["offset"]`` (:class:`gymnasium.Env`)."""
        super().reset(seed=seed)
        X0 = np.array(self.scenario.X0)
        X0[self.scenario.morphology.index(self.chaser), 0:3] += _offset(self.np_random, options)
        self._start(X0)
        return self._observe(), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Apply one action; weld the vehicles when the ports meet (see :class:`gymnasium.Env`)."""
        fault = self._advance(action)
        d_b, q_rel = self._relative()
        distance = float(np.linalg.norm(d_b))
        angle = 2.0 * math.atan2(float(np.linalg.norm(q_rel[1:])), abs(float(q_rel[0])))
        a2 = float(np.sum(np.square(np.clip(action, -1.0, 1.0))))
        reward = -(distance + 0.5 * angle + 0.01 * a2)
        docked = fault is None and distance < DOCK_DISTANCE and angle < DOCK_ANGLE
        assert self.sim is not None
        if docked:
            xc = self._state(self.chaser)
            point = xc[0:3] + np.asarray(R_from_quat(NUMPY, xc[3:7])) @ self.r_chaser
            self.sim.connect(self.chaser, self.target, point)
            reward += DOCK_BONUS
        info: dict[str, Any] = {"distance": distance, "angle": angle, "docked": docked, "t": self.sim.t}
        if fault is not None:
            info["fault"] = fault
        return self._observe(), reward, docked or fault is not None, self.steps >= self.max_steps, info
