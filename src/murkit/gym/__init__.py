"""Gymnasium environments on murkit's simulator (optional dependency: ``pip install murkit[gym]``).

:class:`StationKeepingEnv` (hold a morphology on station) and :class:`DockingEnv` (bring a chaser's port to a
target's port, then weld them); :func:`register_envs` registers them as ``murkit/StationKeeping-v0`` and
``murkit/Docking-v0``, and :func:`make_vector_env` builds a vectorised copy of either
(``gymnasium.vector.SyncVectorEnv``, one simulator per copy).
"""

from __future__ import annotations

from typing import Any

from murkit.errors import MurkitInputError

try:
    import gymnasium
except ImportError as err:  # pragma: no cover - exercised only without the extra
    raise MurkitInputError(
        "murkit.gym needs the optional dependency gymnasium: pip install 'murkit[gym]'"
    ) from err

from murkit.gym.envs import DOCKING_SCENARIO, DockingEnv, StationKeepingEnv

ENV_IDS: dict[str, str] = {
    "murkit/StationKeeping-v0": "murkit.gym.envs:StationKeepingEnv",
    "murkit/Docking-v0": "murkit.gym.envs:DockingEnv",
}
"""Gymnasium ids and their entry points."""


def register_envs() -> None:
    """Register the environments with gymnasium (idempotent)."""
    for env_id, entry in ENV_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=entry)


def make_vector_env(env_id: str, num_envs: int, **kwargs: Any) -> gymnasium.vector.SyncVectorEnv:
    """A vectorised environment: ``num_envs`` independent copies stepped together.

    Parameters
    ----------
    env_id : str
        One of :data:`ENV_IDS`.
    num_envs : int
        Number of copies (>= 1).
    **kwargs
        Passed to each environment's constructor (e.g. ``scenario=...``).

    Returns
    -------
    gymnasium.vector.SyncVectorEnv

    Raises
    ------
    MurkitInputError
        If the id is unknown or ``num_envs`` is below 1.
    """
    if env_id not in ENV_IDS:
        raise MurkitInputError(f"unknown environment {env_id!r}; known: {', '.join(ENV_IDS)}")
    if num_envs < 1:
        raise MurkitInputError("num_envs must be at least 1")
    register_envs()
    return gymnasium.vector.SyncVectorEnv([lambda: gymnasium.make(env_id, **kwargs) for _ in range(num_envs)])


__all__ = [
    "DOCKING_SCENARIO",
    "ENV_IDS",
    "DockingEnv",
    "StationKeepingEnv",
    "make_vector_env",
    "register_envs",
]
