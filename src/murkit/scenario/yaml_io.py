"""Reading scenario YAML safely (YAML 1.2, no aliases) and turning schema errors into clear messages."""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

from pydantic import ValidationError
from ruamel.yaml import YAML
from ruamel.yaml.error import MarkedYAMLError, YAMLError

from murkit.errors import ScenarioError

#: Largest scenario file accepted, bytes (scenario files are hand-written; a bigger one is a mistake).
MAX_FILE_BYTES = 5_000_000


def _reject_aliases(node: Any, file: str) -> None:
    """Walk the composed node graph and refuse anchors/aliases (no billion-laughs expansion)."""
    stack = [node]
    seen: set[int] = set()
    while stack:
        n = stack.pop()
        if id(n) in seen:
            raise ScenarioError(
                "YAML anchors and aliases (&, *) are not allowed in scenario files", file=file
            )
        seen.add(id(n))
        if getattr(n, "anchor", None):
            raise ScenarioError(
                "YAML anchors and aliases (&, *) are not allowed in scenario files", file=file
            )
        value = getattr(n, "value", None)
        if isinstance(value, list):
            for item in value:
                if isinstance(item, tuple):
                    stack.extend(item)
                else:
                    stack.append(item)


def load_yaml(path: str | Path) -> dict[str, Any]:
    """Parse a scenario file into a mapping.

    Raises
    ------
    ScenarioError
        Unreadable, too large, empty, binary or invalid YAML (with line and column), aliases, or a top level
        that is not a mapping.
    """
    file = str(path)
    try:
        raw = Path(path).read_bytes()
    except OSError as err:
        raise ScenarioError(f"cannot read the file: {err.strerror or err}", file=file) from None
    if len(raw) > MAX_FILE_BYTES:
        raise ScenarioError(f"file is larger than {MAX_FILE_BYTES} bytes", file=file)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ScenarioError("file is not UTF-8 text (binary data?)", file=file) from None
    if "\0" in text:
        raise ScenarioError("file contains NUL bytes (binary data?)", file=file)
    if not text.strip():
        raise ScenarioError("file is empty", file=file)
    yaml = YAML(typ="safe", pure=True)
    yaml.version = (1, 2)
    try:
        node = yaml.compose(io.StringIO(text))
        _reject_aliases(node, file)
        data = yaml.load(io.StringIO(text))
    except MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        raise ScenarioError(f"invalid YAML{where}: {err.problem or err.context}", file=file) from None
    except (YAMLError, RecursionError, ValueError) as err:
        raise ScenarioError(f"invalid YAML: {err}", file=file) from None
    if not isinstance(data, dict):
        raise ScenarioError("the top level must be a mapping of keys (murkit, name, ...)", file=file)
    return data


def _dotted(loc: tuple[int | str, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def scenario_error_from_validation(err: ValidationError, *, file: str | None) -> ScenarioError:
    """The first schema error as a :class:`ScenarioError` naming the dotted key (and how many more there are)."""
    errors = err.errors(include_url=False)
    first = errors[0]
    loc = tuple(
        p for p in first["loc"] if not (isinstance(p, str) and p.startswith(("function-", "list[", "union[")))
    )
    kind = first["type"]
    if kind == "extra_forbidden":
        msg = "unknown key (not part of the scenario format)"
    elif kind == "missing":
        msg = "required key is missing"
    else:
        msg = first["msg"]
        if "input" in first and kind not in ("missing",):
            shown = repr(first["input"])
            msg += f" (got {shown[:60]})"
    more = f" ({len(errors) - 1} more problem(s) in the file)" if len(errors) > 1 else ""
    return ScenarioError(msg + more, file=file, key=_dotted(loc) or None)
