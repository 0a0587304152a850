"""Schema errors as clear messages at the file's dotted key (``modules.A.position[0]``, ``connections[2].ports``).

One mapper for every strict schema (:class:`~murkit.formats.schema.StrictModel`): the first pydantic error becomes
a :class:`~murkit.errors.ScenarioError` naming the file and the key it lies at, found by following the error's
location through the document, so union member tags and internal field names never appear in a key.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from pydantic import ValidationError

from murkit.errors import ScenarioError


def join_key(path: str, part: int | str) -> str:
    """``path`` extended by a list index (``[i]``) or a mapping key (``.key``; no dot at the start)."""
    if isinstance(part, int):
        return f"{path}[{part}]"
    return f"{path}.{part}" if path else part


def dotted_key(loc: Sequence[int | str]) -> str:
    """``("capture", 0, "between")`` -> ``capture[0].between``."""
    out = ""
    for part in loc:
        out = join_key(out, part)
    return out


def _key_from_loc(loc: Sequence[int | str], data: Any) -> tuple[str, bool]:
    """Dotted key of a pydantic error location, following the document (drops union tags such as ``list[float]``).

    Returns the key and whether the error is about a mapping key itself (pydantic's ``[key]``).
    """
    out = ""
    node = data
    about_key = False
    for i, part in enumerate(loc):
        if part == "[key]":
            about_key = True
            break
        if isinstance(node, dict) and part in node:
            out = f"{out}.{part}" if out else str(part)
            node = node[part]
        elif isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node):
            out = join_key(out, part)
            node = node[part]
        elif i == len(loc) - 1 and isinstance(node, dict) and isinstance(part, str):
            out = join_key(out, part)  # a missing key
            node = None
        # otherwise a union member's tag (or a path below a wrong-typed value): not part of the file's key
    return out, about_key


def scenario_error_from_validation(
    err: ValidationError, *, file: str | None, data: Any = None
) -> ScenarioError:
    """The first schema error as a :class:`ScenarioError` naming the dotted key (and how many more there are).

    Parameters
    ----------
    err : pydantic.ValidationError
    file : str or None
        Named in the message.
    data : object, optional
        The validated document; when given, the key is found by following the error's location through it
        (so union member tags and pydantic's internal names never appear in the key).

    Returns
    -------
    ScenarioError
    """
    errors = err.errors(include_url=False)
    first = errors[0]
    kind = first["type"]
    if data is not None:
        key, about_key = _key_from_loc(first["loc"], data)
    else:
        loc = tuple(
            p
            for p in first["loc"]
            if not (isinstance(p, str) and p.startswith(("function-", "list[", "union[", "dict[")))
        )
        about_key = "[key]" in loc
        key = dotted_key(tuple(p for p in loc if p != "[key]"))
    if kind == "extra_forbidden":
        msg = "unknown key (not part of the scenario format)"
    elif kind == "missing":
        msg = "required key is missing"
    else:
        msg = first["msg"].removeprefix("Value error, ")
        if "input" in first:
            shown = repr(first["input"])
            msg += f" (got {shown[:60]}{'...' if len(shown) > 60 else ''})"
    if about_key:
        msg = f"this key (a name) is invalid: {msg}"
    more = f" ({len(errors) - 1} more problem(s) in the file)" if len(errors) > 1 else ""
    return ScenarioError(msg + more, file=file, key=key or None)
