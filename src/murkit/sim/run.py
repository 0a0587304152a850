"""One call from a morphology and its initial state to a trajectory, and small conveniences of the API."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from murkit.backend import NUMPY
from murkit.kinematics.rotations import R_from_quat
from murkit.multibody.morphology import Morphology
from murkit.params.vehicle import Environment
from murkit.sim.inputs import ModuleInput
from murkit.sim.options import Controller, Event, SimOptions
from murkit.sim.simulation import Simulation
from murkit.sim.trajectory import Trajectory

__all__ = ["rotation", "simulate"]


def rotation(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a NumPy quaternion (convenience for users).

    Parameters
    ----------
    q : (4,) array
        Unit quaternion, scalar first, body {b} to NED {n} (e.g. ``sim.state(name)[3:7]``).

    Returns
    -------
    (3, 3) array
        ``R_nb`` (spec 01, "Kinematics").
    """
    return np.asarray(R_from_quat(NUMPY, q))


def simulate(
    morphology: Morphology,
    X0: np.ndarray,
    duration: float,
    *,
    env: Environment | None = None,
    inputs: Mapping[str, ModuleInput] | None = None,
    events: Sequence[Event] = (),
    options: SimOptions | None = None,
    controller: tuple[Controller, float] | None = None,
    name: str = "run",
    progress: Any = None,
    stream_to: str | Path | None = None,
) -> Trajectory:
    """Simulate a morphology for ``duration`` seconds and return the Trajectory.

    Parameters
    ----------
    morphology, X0, env, inputs, options, stream_to : see :class:`Simulation`
    duration : float
        Simulated time, s.
    events : connect/disconnect events
    controller : (callback, period in s) or None
    name : run name stored in the result
    progress : optional tqdm-like bar
    """
    sim = Simulation(morphology, X0, env=env, inputs=inputs, options=options, stream_to=stream_to)
    for ev in events:
        sim.schedule(ev)
    if controller is not None:
        sim.set_controller(*controller)
    sim.run_until(duration, progress=progress)
    traj = sim.trajectory(name)
    sim.close()
    return traj
