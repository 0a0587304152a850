"""Schema errors as clear messages at the file's dotted key (``modules.A.position[0]``, ``connections[2].ports``).

One mapper for every strict schema (:class:`~murkit.formats.schema.StrictModel`): the first pydantic error becomes
a :class:`~murkit.errors.ScenarioError` naming the file and the key it lies at, found by following the error's
location through the document, so union member tags and internal field names never appear in a key.

An unknown key close to a key the schema knows at the same place (a typo, by :func:`difflib.get_close_matches`)
gets a "did you mean" and is reported before the problems it causes (the intended key then looks missing).
"""

from __future__ import annotations

import difflib
import typing
from collections.abc import Mapping, Sequence
from typing import Any

from pydantic import BaseModel, ValidationError

from murkit.errors import ScenarioError

SUGGESTION_CUTOFF = 0.75
"""Least :class:`difflib.SequenceMatcher` ratio for a known key to be offered for an unknown one (a typo of one
or two letters in a word of six or more)."""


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


def _schema_members(annotation: Any) -> list[Any]:
    """The types an annotation allows, with ``Annotated``, unions and ``None`` taken apart."""
    origin = typing.get_origin(annotation)
    if origin is typing.Annotated:
        return _schema_members(typing.get_args(annotation)[0])
    if origin is typing.Union or type(annotation).__name__ == "UnionType":
        return [m for arg in typing.get_args(annotation) for m in _schema_members(arg)]
    return [] if annotation is type(None) else [annotation]


def _step(types: list[Any], part: int | str) -> list[Any]:
    """The types one location part further down (a field, a list item, a mapping value; a union tag stays)."""
    out: list[Any] = []
    for tp in types:
        origin = typing.get_origin(tp)
        if isinstance(tp, type) and issubclass(tp, BaseModel):
            fields = {(f.alias or name): f for name, f in tp.model_fields.items()}
            if isinstance(part, str) and part in fields:
                out.extend(_schema_members(fields[part].annotation))
            elif part == tp.__name__:
                out.append(tp)
        elif origin in (list, tuple, Sequence) and isinstance(part, int):
            out.extend(m for arg in typing.get_args(tp) if arg is not Ellipsis for m in _schema_members(arg))
        elif origin in (dict, Mapping) and len(typing.get_args(tp)) == 2:
            out.extend(_schema_members(typing.get_args(tp)[1]))
        elif isinstance(part, str) and ("[" in part or "-" in part):  # a tag such as list[float]
            out.append(tp)
    return out


def known_keys(model: type[BaseModel], loc: Sequence[int | str]) -> list[str]:
    """The keys the schema allows in the mapping at ``loc`` (the location of a key in it, or of the mapping).

    Parameters
    ----------
    model : pydantic model class
        The schema of the whole document.
    loc : sequence of int or str
        A pydantic error location; its last part is the key in question.

    Returns
    -------
    list of str
        The field names (aliases where given) of every model that can stand there; empty when unknown.
    """
    types: list[Any] = [model]
    for part in loc[:-1]:
        types = _step(types, part)
    keys: dict[str, None] = {}
    for tp in types:
        if isinstance(tp, type) and issubclass(tp, BaseModel):
            keys.update({(f.alias or name): None for name, f in tp.model_fields.items()})
    return list(keys)


def did_you_mean(key: str, known: Sequence[str]) -> str | None:
    """The known key closest to ``key`` when it is close enough to be a typo of it, else None.

    Parameters
    ----------
    key : str
        The unknown key.
    known : sequence of str
        The keys allowed there.

    Returns
    -------
    str or None
    """
    close = difflib.get_close_matches(key, known, n=1, cutoff=SUGGESTION_CUTOFF)
    return close[0] if close else None


def _model_named(title: str) -> type[BaseModel] | None:
    """The strict schema class called ``title`` (a ValidationError's title), when exactly one is."""
    from murkit.formats.schema import StrictModel

    found: list[type[BaseModel]] = []
    todo: list[type[BaseModel]] = [StrictModel]
    while todo:
        cls = todo.pop()
        todo.extend(cls.__subclasses__())
        if cls.__name__ == title:
            found.append(cls)
    return found[0] if len(found) == 1 else None


def _typo(errors: list[Any], model: type[BaseModel] | None) -> tuple[Any, str] | None:
    """The first unknown-key error whose key is a typo of a known one, with that known key."""
    if model is None:
        return None
    for e in errors:
        if e["type"] == "extra_forbidden" and e["loc"] and isinstance(e["loc"][-1], str):
            guess = did_you_mean(e["loc"][-1], known_keys(model, e["loc"]))
            if guess is not None:
                return e, guess
    return None


def scenario_error_from_validation(
    err: ValidationError,
    *,
    file: str | None,
    data: Any = None,
    model: type[BaseModel] | None = None,
    document: str = "scenario",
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
    model : pydantic model class, optional
        The schema validated against (default: the strict schema named by the error's title), for "did you
        mean": an unknown key that is a typo of a known one is reported first, with the known key.
    document : str
        What the file is, for an unknown key without a close known one ("not part of the <document> format").

    Returns
    -------
    ScenarioError
    """
    errors = err.errors(include_url=False)
    typo = _typo(errors, model or _model_named(err.title))
    first = typo[0] if typo is not None else errors[0]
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
        msg = f"unknown key (not part of the {document} format)"
        if typo is not None:
            msg = f"unknown key: did you mean '{typo[1]}'?"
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
