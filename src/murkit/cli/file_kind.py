"""Which murkit file a document is, so that a file given to the wrong command names the right one.

A docking scenario given to ``murkit simulate`` would otherwise fail on the morphology schema's first problem
("key 'modules': required key is missing"); the loaders here try the command's own format first and, only when
it refuses the file, look at its top-level keys: a file that is plainly of another kind gets a message naming
the command it is for.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

FILE_KINDS: dict[str, tuple[str, tuple[str, ...]]] = {
    "docking": ("a docking scenario", ("vehicles",)),
    "morphology": ("a morphology scenario", ("modules",)),
    "preset": ("a vehicle preset", ("mass", "inertia")),
    "network": ("a network file (link faults and timeouts)", ("links",)),
}
"""Kind -> (what it is, in words; the top-level keys that mark it), tried in this order (a docking scenario
has ``links:`` too)."""

COMMAND_FOR: dict[str, str] = {
    "docking": "run it with 'murkit dock FILE'",
    "morphology": "run it with 'murkit simulate FILE'",
    "preset": "show it with 'murkit presets FILE', use it in a scenario as 'preset: FILE', or export it "
    "with 'murkit export urdf FILE -o OUT.urdf'",
    "network": "give it to 'murkit dock SCENARIO --agents processes --network FILE'",
}
"""Kind -> what to do with such a file."""


def kind_of(data: Any) -> str | None:
    """The kind of a parsed document from its top-level keys, or None when it is not plainly one kind.

    Parameters
    ----------
    data : object
        The parsed YAML document.

    Returns
    -------
    str or None
        A key of :data:`FILE_KINDS` (the first whose keys are all there).
    """
    if not isinstance(data, dict):
        return None
    if "modules" in data and "vehicles" in data:
        return None
    return next((kind for kind, (_, keys) in FILE_KINDS.items() if all(k in data for k in keys)), None)


def wrong_kind_error(
    path: str | os.PathLike[str], expected: str | tuple[str, ...], original: Exception
) -> Exception:
    """The error to raise when the loader of ``expected`` refused ``path``.

    Parameters
    ----------
    path : path-like
        The file.
    expected : str or tuple of str
        The kind(s) the command takes (keys of :data:`FILE_KINDS`).
    original : Exception
        The loader's error (returned as it is unless the file is plainly of another kind).

    Returns
    -------
    Exception
        A :class:`murkit.errors.ScenarioError` naming the command the file is for, or ``original``.
    """
    from murkit.errors import MurkitInputError, ScenarioError
    from murkit.formats.yaml_io import load_yaml

    kinds = (expected,) if isinstance(expected, str) else expected
    if not os.path.isfile(path):
        return original
    try:
        kind = kind_of(load_yaml(path))
    except MurkitInputError:
        return original
    if kind is None or kind in kinds:
        return original
    what = FILE_KINDS[kind][0]
    wanted = " or ".join(FILE_KINDS[k][0] for k in kinds)
    return ScenarioError(f"this is {what}, not {wanted}: {COMMAND_FOR[kind]}", file=str(path))


def load_morphology_scenario(path: str | os.PathLike[str]) -> Any:
    """:func:`murkit.scenario.morphology.load_scenario`, naming the right command for a file of another kind.

    Parameters
    ----------
    path : path-like
        The scenario file.

    Returns
    -------
    MorphologyScenario
    """
    from murkit.errors import ScenarioError
    from murkit.scenario.morphology import load_scenario

    try:
        return load_scenario(path)
    except ScenarioError as err:
        raise wrong_kind_error(path, "morphology", err) from None


def load_docking(path: str | os.PathLike[str], overrides: Sequence[str]) -> Any:
    """:func:`murkit.scenario.docking.load_docking_scenario`, naming the right command for another kind.

    Parameters
    ----------
    path : path-like
        The scenario file.
    overrides : sequence of str
        ``KEY=VALUE`` overrides.

    Returns
    -------
    DockingScenario
    """
    from murkit.errors import ScenarioError
    from murkit.scenario.docking import load_docking_scenario

    try:
        return load_docking_scenario(path, overrides)
    except ScenarioError as err:
        raise wrong_kind_error(path, "docking", err) from None
