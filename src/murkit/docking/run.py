"""A rendezvous-and-docking run, steppable sample by sample (spec 05; issue 5).

``run = DockingRun(scenario)``; each ``run.step()`` measures the plant, lets the controller (the distributed
MPC by default) negotiate the sample's inputs, applies them for δt and returns a :class:`DockingSample`;
``run.result()`` collects everything into a :class:`DockingResult`. :func:`run_docking` does the whole run.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from murkit.control.mpc import Fallback
from murkit.docking.capture import CaptureMonitor
from murkit.docking.cones import bearing
from murkit.docking.model import dock_pose_np
from murkit.docking.plant import Plant, WeldingPlant, make_plant
from murkit.docking.setup import DockingScenario
from murkit.docking.target import consensus_slots, mated_poses
from murkit.docking.transport import (
    CaptureListener,
    ControlOutput,
    DistributedDockingController,
    DockingController,
)

FALLBACK_CODES: dict[Fallback, int] = {Fallback.NONE: 0, Fallback.SHIFTED: 1, Fallback.ZERO: 2}
"""Integer codes of the fallbacks in result files."""


def camera_bearings(scenario: DockingScenario, states: dict[str, np.ndarray]) -> dict[str, float]:
    """Bearing of every camera's target relative to its axis, rad (``"vehicle.camera"`` keys; spec 05).

    NaN when the target coincides with the camera's vehicle.
    """
    out: dict[str, float] = {}
    for v, cam in scenario.cameras():
        x = states[v.name]
        target = scenario.objects[cam.target] if cam.target in scenario.objects else states[cam.target][0:2]
        out[f"{v.name}.{cam.name}"] = float(bearing(np.asarray(target) - x[0:2], x[2] + cam.mounting_angle))
    return out


def object_distances(scenario: DockingScenario, states: dict[str, np.ndarray]) -> dict[str, float]:
    """Distance of every vehicle with a distance limit to its object, m (``"vehicle.object"`` keys)."""
    return {
        f"{v.name}.{lim.target}": float(np.hypot(*(scenario.objects[lim.target] - states[v.name][0:2])))
        for v in scenario.vehicles
        for lim in v.distance_limits
    }


@dataclass(frozen=True, kw_only=True, slots=True)
class DockingSample:
    """One sample of a docking run.

    Parameters
    ----------
    index : int
        Sample number k (t = k δt).
    t : float
        Time at the start of the sample, s.
    states : dict vehicle -> (6,) measured planar state at ``t``.
    inputs : dict vehicle -> (3,) input applied over ``[t, t + δt]`` (N, N, N m).
    bearings : dict ``"vehicle.camera"`` -> bearing of the target at ``t``, rad.
    captured : bool
        Every capture pair docked at or before ``t``.
    control : ControlOutput
        Everything the controller reported (plans, consensus, solve times, multipliers, fallbacks).
    """

    index: int
    t: float
    states: dict[str, np.ndarray]
    inputs: dict[str, np.ndarray]
    bearings: dict[str, float]
    captured: bool
    control: ControlOutput


@dataclass(frozen=True, kw_only=True, slots=True)
class DockingResult:
    """A finished docking run (arrays over samples k = 0 … n; states also at the final time).

    Parameters
    ----------
    scenario : DockingScenario
    controller : str
        ``"distributed"`` or ``"centralised"`` (for reports).
    t : (n+1,) times, s.
    states : dict vehicle -> (n+1, 6) planar states.
    module_states : dict vehicle -> (n+1, 16) trajectory fields (``MODULE_FIELDS``).
    inputs : dict vehicle -> (n, 3) applied inputs.
    bearings : dict camera -> (n+1,) bearings, rad.
    distances : dict ``"vehicle.object"`` -> (n+1,) distances to limited objects, m.
    consensus : dict vehicle -> (n, 3 S) consensus pose of each of its S slots at stage 0 after each sample.
    docked_at : dict (a, b) -> first capture time, s.
    solve_times : dict vehicle -> (n, L) local solve times, s.
    failed_solves : dict vehicle -> (n,) failed solves per sample.
    fallbacks : dict vehicle -> (n,) fallback codes (:data:`FALLBACK_CODES`).
    bits_per_round : (n, L) payload bits per round (all senders).
    time_solve, time_exchange, time_update, time_sample : (n,) wall time per sample, s.
    multiplier_columns : list of str
    multipliers : (n, len(multiplier_columns)) multiplier summaries after each sample.
    wall_time : float
        Wall time of the whole run, s.
    compute_time : dict vehicle -> (n,) wall time each vehicle spent computing per sample (all rounds), s.
    compute_cpu_time : dict vehicle -> (n,) the same in CPU time, s.
    rounds_run : (n,) negotiation rounds run per sample.
    rejected_messages : dict vehicle -> (n,) neighbour messages refused as unusable per sample.
    failure_statuses : dict vehicle -> dict status -> count
        How often each solver return status ended a failed solve over the run.
    bits_by_sender : dict vehicle -> (n,) bits each vehicle broadcast per sample (empty when the controller
        does not report them).
    """

    scenario: DockingScenario
    controller: str
    t: np.ndarray
    states: dict[str, np.ndarray]
    module_states: dict[str, np.ndarray]
    inputs: dict[str, np.ndarray]
    bearings: dict[str, np.ndarray]
    distances: dict[str, np.ndarray]
    consensus: dict[str, np.ndarray]
    docked_at: dict[tuple[str, str], float]
    solve_times: dict[str, np.ndarray]
    failed_solves: dict[str, np.ndarray]
    fallbacks: dict[str, np.ndarray]
    bits_per_round: np.ndarray
    time_solve: np.ndarray
    time_exchange: np.ndarray
    time_update: np.ndarray
    time_sample: np.ndarray
    multiplier_columns: list[str]
    multipliers: np.ndarray
    wall_time: float
    compute_time: dict[str, np.ndarray] = field(default_factory=dict)
    compute_cpu_time: dict[str, np.ndarray] = field(default_factory=dict)
    rounds_run: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    rejected_messages: dict[str, np.ndarray] = field(default_factory=dict)
    failure_statuses: dict[str, dict[str, int]] = field(default_factory=dict)
    bits_by_sender: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def docked(self) -> bool:
        """Whether every capture pair docked."""
        return bool(self.scenario.capture) and all(c.between in self.docked_at for c in self.scenario.capture)

    @property
    def docking_time(self) -> float | None:
        """Time the last pair docked, s (None if not docked)."""
        return max(self.docked_at.values()) if self.docked else None

    def cone_violation(self, *, after_docking: bool = False) -> dict[str, float]:
        """Largest excess of each camera's bearing over its half-angle, rad (0 if always in view).

        Parameters
        ----------
        after_docking : bool
            Look at the samples after the docking time instead of those up to it (all samples if not docked).
            Once docked the cameras no longer navigate, and with coinciding dock points the bearing of a
            vanishing relative position is meaningless.
        """
        out = {}
        t_dock = self.docking_time
        if t_dock is None:
            mask = np.full(self.t.size, not after_docking)
        else:
            mask = self.t > t_dock if after_docking else self.t <= t_dock
        for v, cam in self.scenario.cameras():
            b = self.bearings[f"{v.name}.{cam.name}"][mask]
            excess = np.abs(b[np.isfinite(b)]) - cam.half_angle
            out[f"{v.name}.{cam.name}"] = float(max(0.0, np.max(excess))) if excess.size else 0.0
        return out

    def distance_violation(self) -> dict[str, float]:
        """Largest excess of each limited distance over its d_max, m (0 if always within)."""
        out = {}
        for v in self.scenario.vehicles:
            for lim in v.distance_limits:
                d = self.distances[f"{v.name}.{lim.target}"]
                out[f"{v.name}.{lim.target}"] = float(max(0.0, np.max(d) - lim.d_max))
        return out

    def bit_rate(self) -> float:
        """Mean payload bit rate over the run, bit/s (all senders, all rounds)."""
        if self.bits_per_round.size == 0:
            return 0.0
        return float(np.mean(np.sum(self.bits_per_round, axis=1)) / self.scenario.controller.dt)


@dataclass(kw_only=True, slots=True)
class _Log:
    t: list[float] = field(default_factory=list)
    states: list[dict[str, np.ndarray]] = field(default_factory=list)
    modules: list[dict[str, np.ndarray]] = field(default_factory=list)
    inputs: list[dict[str, np.ndarray]] = field(default_factory=list)
    bearings: list[dict[str, float]] = field(default_factory=list)
    distances: list[dict[str, float]] = field(default_factory=list)
    controls: list[ControlOutput] = field(default_factory=list)
    time_sample: list[float] = field(default_factory=list)


class DockingRun:
    """A docking run stepped sample by sample.

    Parameters
    ----------
    scenario : DockingScenario
    controller : DockingController, optional
        The distributed MPC of spec 05 by default; e.g.
        :class:`murkit.docking.centralised.CentralisedDockingController` for the baseline.
    plant : Plant, optional
        The plant the scenario's ``simulation.plant`` names by default (:func:`murkit.docking.plant.
        make_plant`: planar, or 6-DOF BlueROVs).
    """

    def __init__(
        self,
        scenario: DockingScenario,
        *,
        controller: DockingController | None = None,
        plant: Plant | None = None,
    ) -> None:
        self.scenario = scenario
        self.controller: DockingController = controller or DistributedDockingController(scenario)
        self.plant: Plant = plant or make_plant(scenario)
        self.dt = scenario.controller.dt
        self.capture = CaptureMonitor(scenario.capture, {v.name: v for v in scenario.vehicles})
        self.index = 0
        self._log = _Log()
        self._t_start = time.perf_counter()
        self._wall = 0.0
        self._closed = False

    @property
    def t(self) -> float:
        """Time of the next sample, s."""
        return self.index * self.dt

    @property
    def captured(self) -> bool:
        """Every capture pair has docked."""
        return self.capture.all_docked

    @property
    def done(self) -> bool:
        """The scenario's samples are used up (or every pair docked and the scenario stops at capture)."""
        return self.index >= self.scenario.samples or (self.scenario.stop_at_capture and self.captured)

    @property
    def last_module_states(self) -> dict[str, np.ndarray]:
        """Trajectory fields (``MODULE_FIELDS``) of every vehicle at the start of the last sample run."""
        return dict(self._log.modules[-1])

    def step(self) -> DockingSample:
        """Run one sample: measure, negotiate, apply for δt. Never raises for a failed solve."""
        t0 = time.perf_counter()
        t = self.t
        states = self.plant.measure()
        self._capture_and_weld(t, states)
        control = self.controller.compute(self.index, states)
        bearings = camera_bearings(self.scenario, states)
        log = self._log
        log.t.append(t)
        log.states.append(states)
        log.modules.append(self.plant.module_states())
        log.bearings.append(bearings)
        log.distances.append(object_distances(self.scenario, states))
        log.inputs.append(control.inputs)
        log.controls.append(control)
        self.plant.apply(control.inputs, self.dt)
        sample = DockingSample(
            index=self.index,
            t=t,
            states=states,
            inputs=control.inputs,
            bearings=bearings,
            captured=self.captured,
            control=control,
        )
        self.index += 1
        log.time_sample.append(time.perf_counter() - t0)
        self._wall = time.perf_counter() - self._t_start
        return sample

    def _capture_and_weld(self, t: float, states: dict[str, np.ndarray]) -> None:
        """Latch new captures; weld a captured target pair in a plant that can, tell the controller (issue 18)."""
        before = set(self.capture.docked_at)
        self.capture.update(t, states)
        new = [pair for pair in self.capture.docked_at if pair not in before]
        if not (new and self.scenario.target):
            return
        if self.scenario.weld and isinstance(self.plant, WeldingPlant):
            for a, b in new:
                pair = self.scenario.pair_of(a, b)
                assert pair is not None
                self.plant.weld(pair.a, pair.b, snap=mated_poses(self.scenario, pair, self.plant.measure()))
            states.update(self.plant.measure())
        if isinstance(self.controller, CaptureListener):
            self.controller.captured(set(self.capture.docked_at))

    def result(self) -> DockingResult:
        """Everything so far, with the state at the end of the last sample."""
        log = self._log
        names = self.scenario.vehicle_names()
        final = self.plant.measure()
        t_end = self.t
        self.capture.update(t_end, final)
        all_states = [*log.states, final]
        all_modules = [*log.modules, self.plant.module_states()]
        all_bearings = [*log.bearings, camera_bearings(self.scenario, final)]
        all_dist = [*log.distances, object_distances(self.scenario, final)]
        rounds = max((len(c.bits_per_round) for c in log.controls), default=0)

        def stack(rows: list[np.ndarray], width: int) -> np.ndarray:
            return np.array(rows, dtype=float).reshape(len(rows), width)

        def per_round(c: ControlOutput, name: str) -> np.ndarray:
            out = np.full(rounds, np.nan)
            out[: c.solve_times[name].size] = c.solve_times[name]
            return out

        cols = self.controller.multiplier_columns()
        return DockingResult(
            scenario=self.scenario,
            controller=self.controller.label,
            t=np.array([*log.t, t_end]),
            states={v: stack([s[v] for s in all_states], 6) for v in names},
            module_states={v: stack([m[v] for m in all_modules], 16) for v in names},
            inputs={v: stack([u[v] for u in log.inputs], 3) for v in names},
            bearings={k: np.array([b[k] for b in all_bearings]) for k in all_bearings[0]},
            distances={k: np.array([d[k] for d in all_dist]) for k in all_dist[0]},
            consensus={
                v: stack(
                    [c.consensus[v][0] for c in log.controls], 3 * len(consensus_slots(self.scenario, v))
                )
                for v in names
            },
            docked_at=dict(self.capture.docked_at),
            solve_times={v: stack([per_round(c, v) for c in log.controls], rounds) for v in names},
            failed_solves={v: np.array([c.failed_solves[v] for c in log.controls], dtype=int) for v in names},
            fallbacks={
                v: np.array([FALLBACK_CODES[c.fallbacks[v]] for c in log.controls], dtype=int) for v in names
            },
            multiplier_columns=list(cols),
            wall_time=self._wall,
            time_sample=np.array(log.time_sample),
            **_control_log(log.controls, names, rounds, list(cols)),
        )


def _control_log(
    controls: Sequence[ControlOutput], names: Sequence[str], rounds: int, cols: list[str]
) -> dict[str, Any]:
    """The per-sample columns of the controller's outputs (bits, timings, multipliers, rejections) as arrays."""
    n = len(controls)
    return {
        "bits_per_round": np.array(
            [
                np.pad(np.asarray(c.bits_per_round, dtype=float), (0, rounds - len(c.bits_per_round)))
                for c in controls
            ]
        ).reshape(n, -1)
        if n
        else np.zeros((0, 0)),
        "time_solve": np.array([c.time_solve for c in controls]),
        "time_exchange": np.array([c.time_exchange for c in controls]),
        "time_update": np.array([c.time_update for c in controls]),
        "multipliers": np.array(
            [[c.multipliers.get(k, math.nan) for k in cols] for c in controls], dtype=float
        ).reshape(n, len(cols)),
        "compute_time": {
            v: np.array([c.compute_times.get(v, math.nan) for c in controls], dtype=float) for v in names
        },
        "compute_cpu_time": {
            v: np.array([c.compute_cpu_times.get(v, math.nan) for c in controls], dtype=float) for v in names
        },
        "rounds_run": np.array([c.rounds_run for c in controls], dtype=int),
        "rejected_messages": {
            v: np.array([c.rejected_messages.get(v, 0) for c in controls], dtype=int) for v in names
        },
        "failure_statuses": {
            v: dict(Counter(s for c in controls for s in c.failure_statuses.get(v, ()))) for v in names
        },
        "bits_by_sender": {
            v: np.array([c.bits_by_sender.get(v, 0) for c in controls], dtype=float)
            for v in names
            if any(v in c.bits_by_sender for c in controls)
        },
    }


def run_docking(
    scenario: DockingScenario,
    progress: Callable[[int], Any] | None = None,
    *,
    controller: DockingController | None = None,
    plant: Plant | None = None,
) -> DockingResult:
    """Run a docking scenario to the end (or to capture when it says so).

    Parameters
    ----------
    scenario : DockingScenario
    progress : callable, optional
        Called with 1 after every sample (e.g. a tqdm bar's ``update``).
    controller, plant : optional
        See :class:`DockingRun`.

    Returns
    -------
    DockingResult
    """
    run = DockingRun(scenario, controller=controller, plant=plant)
    while not run.done:
        run.step()
        if progress is not None:
            progress(1)
    return run.result()


def consensus_point(result: DockingResult) -> np.ndarray:
    """Return the rendezvous point reached: the mean dock-point pose of all vehicles at the final time.

    Returns
    -------
    (3,) N, E (m), ψ (rad).
    """
    return np.asarray(
        np.mean(
            [dock_pose_np(result.states[v.name][-1], v.dock_point) for v in result.scenario.vehicles], axis=0
        )
    )
