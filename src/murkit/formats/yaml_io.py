"""Reading scenario YAML safely (spec 00, "Scenario files"); schema errors are mapped by :mod:`.schema_errors`.

Scenario files are hand-written, so anything unusual is refused with a :class:`~murkit.errors.ScenarioError`
naming the file, the line and, where there is one, the dotted key (``modules.A.position[0]``):

- files that are not regular files, larger than :data:`MAX_FILE_BYTES`, not UTF-8, with NUL bytes, or empty;
- YAML syntax errors (with line and column), tab indentation, several documents in one file;
- anchors and aliases (``&``/``*``: no "billion laughs" expansion; preset files, which YAML dumpers may write
  with aliases for shared values, accept them through ``parse_yaml_text(aliases=True)``, each alias counted at
  its expanded size against the limits below), merge keys (``<<``) and explicit tags other than YAML 1.2's core
  ones (``!!binary``, ``!!set``, ``!!python/...``, ``!custom``); unquoted dates;
- nesting deeper than :data:`MAX_DEPTH`, more than :data:`MAX_NODES` values, strings longer than
  :data:`MAX_SCALAR_CHARS` (checked while parsing, so the bound on time and memory holds before the document
  is built);
- duplicate keys in a mapping (YAML says keys are unique; a silent last-one-wins would drop a module);
- empty (null) or non-scalar mapping keys;
- NaN and infinities (``.nan``, ``.inf``), numbers that overflow to infinity (``1e400``) and integers outside
  the 64-bit range (``|n| >= 2**63``, which NumPy cannot hold).

Numbers follow YAML 1.2 (``1e3`` is a number; ``yes``/``no`` are strings).
"""

from __future__ import annotations

import io
import math
import os
import re
import stat
from typing import Any

from ruamel.yaml import YAML
from ruamel.yaml.composer import Composer
from ruamel.yaml.error import MarkedYAMLError, YAMLError
from ruamel.yaml.events import AliasEvent, ScalarEvent
from ruamel.yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from murkit.errors import MurkitInputError, ScenarioError
from murkit.formats.schema_errors import join_key
from murkit.formats.schema_errors import scenario_error_from_validation as scenario_error_from_validation

MAX_FILE_BYTES = 1_000_000
"""Largest scenario file accepted, bytes (hand-written files are a few kB; a long PWM table fits easily)."""
MAX_DEPTH = 64
"""Deepest nesting of mappings and sequences accepted (the scenario format needs 6)."""
MAX_NODES = 30_000
"""Most values (scalars, sequences, mappings) in one file: bounds the pure-Python parse to a few seconds."""
MAX_SCALAR_CHARS = 10_000
"""Longest single value (a name, a description), characters."""
INT_LIMIT = 2**63
"""Integers must satisfy ``|n| < INT_LIMIT`` (NumPy's int64)."""

_NOT_PRINTABLE = re.compile("[^\t\n\r\x20-\x7e\x85\xa0-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")
"""Characters YAML 1.2 does not allow in a stream (its production [1] c-printable)."""
_DOCUMENTS = "scenario files"
"""What the refusal messages call the files (:func:`parse_yaml_text` ``document=`` replaces it)."""
_CORE = "tag:yaml.org,2002:"
_ALLOWED_TAGS = frozenset(_CORE + t for t in ("str", "int", "float", "bool", "null", "seq", "map"))


class _Refusal(Exception):
    """Raised inside the parser; :func:`load_yaml` turns it into a :class:`ScenarioError` with the file."""

    def __init__(self, message: str, mark: Any = None, key: str | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.mark = mark
        self.key = key


class _GuardedComposer(Composer):  # type: ignore[misc]
    """ruamel's composer with limits checked before each node is built (depth, count, length, aliases).

    It also keeps the dotted key of the node being composed, so that a refusal names it.
    """

    allow_aliases = False
    """Refuse anchors and aliases (scenario files); :class:`_AliasComposer` counts them instead."""

    def __init__(self, loader: Any = None) -> None:
        super().__init__(loader)
        self.node_count = 0
        self.paths: list[str] = [""]
        self.open_anchors: set[str] = set()
        self.sizes: dict[int, tuple[int, int]] = {}

    def expanded(self, node: Node) -> tuple[int, int]:
        """(values, levels below) of ``node`` with every alias inside expanded (memoised per node)."""
        known = self.sizes.get(id(node))
        if known is not None:
            return known
        children: list[Node] = []
        if isinstance(node, SequenceNode):
            children = list(node.value)
        elif isinstance(node, MappingNode):
            children = [n for pair in node.value for n in pair]
        sizes = [self.expanded(c) for c in children]
        levels = 1 + max(h for _, h in sizes) if sizes else 0
        out = (1 + sum(n for n, _ in sizes), levels)
        self.sizes[id(node)] = out
        return out

    def _alias(self, event: Any, key: str | None) -> None:
        """Count an alias at the size of what it stands for (no "billion laughs"), refusing recursion."""
        if event.anchor in self.open_anchors:
            raise _Refusal(
                "an alias (*) refers to the value that contains it (recursive)", event.start_mark, key
            )
        node = self.anchors.get(event.anchor)
        if node is None:
            return  # undefined alias: ruamel reports it
        count, levels = self.expanded(node)
        self.node_count += count
        if self.node_count > MAX_NODES:
            raise _Refusal(
                f"the file holds more than {MAX_NODES} values (aliases counted at their expanded size)",
                event.start_mark,
                key,
            )
        if self.depth + levels >= MAX_DEPTH:
            raise _Refusal(f"values are nested deeper than {MAX_DEPTH} levels", event.start_mark, key)

    def compose_node(self, parent: Any, index: Any) -> Any:
        path = self.paths[-1]
        if isinstance(index, int):
            path = join_key(path, index)
        elif isinstance(index, ScalarNode):
            path = join_key(path, str(index.value))
        event = self.parser.peek_event()
        key = path or None
        anchor = getattr(event, "anchor", None)
        if not self.allow_aliases and (isinstance(event, AliasEvent) or anchor is not None):
            raise _Refusal(
                f"YAML anchors and aliases (&, *) are not allowed in {_DOCUMENTS}", event.start_mark, key
            )
        if isinstance(event, AliasEvent):
            self._alias(event, key)
            return super().compose_node(parent, index)
        self.node_count += 1
        if self.node_count > MAX_NODES:
            raise _Refusal(f"the file holds more than {MAX_NODES} values", event.start_mark, key)
        if self.depth >= MAX_DEPTH:
            short = path if len(path) <= 80 else path[:77] + "..."
            raise _Refusal(
                f"values are nested deeper than {MAX_DEPTH} levels", event.start_mark, short or None
            )
        if isinstance(event, ScalarEvent) and len(event.value) > MAX_SCALAR_CHARS:
            raise _Refusal(f"a value is longer than {MAX_SCALAR_CHARS} characters", event.start_mark, key)
        self.paths.append(path)
        if anchor is not None:
            self.open_anchors.add(anchor)
        try:
            return super().compose_node(parent, index)
        finally:
            self.paths.pop()
            self.open_anchors.discard(anchor)


class _AliasComposer(_GuardedComposer):
    """The guarded composer that accepts anchors and aliases, each alias counted at its expanded size."""

    allow_aliases = True


def _yaml(aliases: bool = False) -> YAML:
    yaml = YAML(typ="safe", pure=True)
    yaml.version = (1, 2)
    yaml.Composer = _AliasComposer if aliases else _GuardedComposer
    return yaml


def _float_value(text: str) -> float:
    """The value of a YAML 1.2 float scalar (``.nan``, ``.inf``, ``1e400`` included)."""
    s = text.strip().lower().replace("_", "")
    if s == ".nan":
        return math.nan
    if s in (".inf", "+.inf", "-.inf"):
        return -math.inf if s.startswith("-") else math.inf
    try:
        return float(s)
    except ValueError:
        return 0.0  # not a float after all: the constructor reports it


def _int_in_range(text: str) -> bool:
    s = text.strip().replace("_", "")
    body = s[1:] if s[:1] in ("+", "-") else s
    if len(body) > 80:  # far beyond 2**63 in any base (and keeps int() away from huge digit strings)
        return False
    try:
        if body[:2] in ("0x", "0o", "0b"):
            value = int(body[2:], {"0x": 16, "0o": 8, "0b": 2}[body[:2]])
        else:
            value = int(body, 10) if body else 0
    except ValueError:
        return True  # not an int after all: the constructor reports it
    return value < INT_LIMIT


def _check_tree(root: Node) -> None:
    """Walk the composed document (iteratively) and refuse what the module docstring lists, naming the key."""
    stack: list[tuple[Node, str]] = [(root, "")]
    while stack:
        node, path = stack.pop()
        tag = str(node.tag)
        if tag not in _ALLOWED_TAGS:
            if tag == _CORE + "timestamp":
                raise _Refusal(
                    "dates are not values of the scenario format (quote it to make it text)",
                    node.start_mark,
                    path or None,
                )
            raise _Refusal(f"YAML tag '{tag}' is not allowed in {_DOCUMENTS}", node.start_mark, path or None)
        if isinstance(node, ScalarNode):
            if tag == _CORE + "float":
                value = _float_value(node.value)
                if math.isnan(value):
                    raise _Refusal(
                        f"NaN is not allowed in {_DOCUMENTS}; values must be finite (not NaN or Inf)",
                        node.start_mark,
                        path or None,
                    )
                if math.isinf(value):
                    what = (
                        f"infinity is not allowed in {_DOCUMENTS}"
                        if "inf" in node.value.lower()
                        else f"the number {node.value[:30]} is too large (it overflows to infinity)"
                    )
                    raise _Refusal(
                        f"{what}; values must be finite (not NaN or Inf)", node.start_mark, path or None
                    )
            elif tag == _CORE + "int" and not _int_in_range(node.value):
                raise _Refusal(
                    f"the integer {node.value[:30]}{'...' if len(node.value) > 30 else ''} is out of range "
                    "(|n| < 2**63)",
                    node.start_mark,
                    path or None,
                )
        elif isinstance(node, SequenceNode):
            stack.extend((item, join_key(path, i)) for i, item in enumerate(node.value))
        elif isinstance(node, MappingNode):
            seen: dict[tuple[str, str], Any] = {}
            for key_node, value_node in node.value:
                key_tag = str(key_node.tag)
                if not isinstance(key_node, ScalarNode):
                    raise _Refusal(
                        "a key must be a plain name, not a list or a mapping",
                        key_node.start_mark,
                        path or None,
                    )
                if key_tag == _CORE + "merge":
                    raise _Refusal(
                        f"YAML merge keys (<<) are not allowed in {_DOCUMENTS}",
                        key_node.start_mark,
                        path or None,
                    )
                if key_tag == _CORE + "null":
                    raise _Refusal("a key is empty (null)", key_node.start_mark, path or None)
                stack.append((key_node, join_key(path, key_node.value)))
                ident = (key_tag, key_node.value)
                if ident in seen:
                    first = seen[ident]
                    raise _Refusal(
                        f"duplicate key '{key_node.value}' (first given at line {first.line + 1}); keys of a "
                        "mapping must be unique",
                        key_node.start_mark,
                        join_key(path, key_node.value),
                    )
                seen[ident] = key_node.start_mark
                stack.append((value_node, join_key(path, key_node.value)))


def _where(mark: Any) -> str:
    return f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""


def check_regular_file(
    path: str | os.PathLike[str],
    *,
    file: str,
    max_bytes: int,
    error: type[MurkitInputError] = ScenarioError,
    what: str = "scenario file",
    missing: str | None = None,
) -> int:
    """Refuse, before opening it, a path that cannot be read safely as a file.

    That is a missing path, a folder, a device or a FIFO (reading ``/dev/zero`` never ends, opening a FIFO
    blocks) or a file over ``max_bytes``.

    Parameters
    ----------
    path : path-like
        The path.
    file : str
        Named in error messages.
    max_bytes : int
        Largest size accepted, bytes.
    error : type of MurkitInputError
        The error raised (:class:`ScenarioError`, :class:`~murkit.errors.ParameterError`,
        :class:`~murkit.errors.DataError`).
    what : str
        What the file should be, for the message about a folder ("scenario file", "CSV file").
    missing : str, optional
        Message for a path that does not exist (default: "cannot read the file: <reason>").

    Returns
    -------
    int
        The file's size, bytes.

    Raises
    ------
    MurkitInputError
        Of type ``error``, naming ``file``.
    """
    try:
        st = os.stat(path)
    except FileNotFoundError as err:
        raise error(missing or f"cannot read the file: {err.strerror or err}", file=file) from None
    except (OSError, ValueError) as err:  # ValueError: a NUL byte in the path
        raise error(f"cannot read the file: {getattr(err, 'strerror', None) or err}", file=file) from None
    if stat.S_ISDIR(st.st_mode):
        raise error(f"is a folder, not a {what}", file=file)
    if not stat.S_ISREG(st.st_mode):
        raise error("is not a regular file (a device or a pipe?)", file=file)
    if st.st_size > max_bytes:
        raise error(f"file is larger than {max_bytes} bytes", file=file)
    return int(st.st_size)


def read_regular_file(
    path: str | os.PathLike[str],
    *,
    file: str,
    max_bytes: int = MAX_FILE_BYTES,
    error: type[MurkitInputError] = ScenarioError,
    what: str = "scenario file",
) -> bytes:
    """The bytes of a regular file of at most ``max_bytes`` (checks of :func:`check_regular_file`).

    Parameters
    ----------
    path : path-like
        The file.
    file : str
        Named in error messages.
    max_bytes : int
        Largest size accepted, bytes (also enforced while reading, for a file that grows).
    error : type of MurkitInputError
        The error raised.
    what : str
        What the file should be (see :func:`check_regular_file`).

    Returns
    -------
    bytes

    Raises
    ------
    MurkitInputError
        Of type ``error``, naming ``file``.
    """
    check_regular_file(path, file=file, max_bytes=max_bytes, error=error, what=what)
    try:
        with open(path, "rb") as fh:
            raw = fh.read(max_bytes + 1)
    except OSError as err:
        raise error(f"cannot read the file: {err.strerror or err}", file=file) from None
    if len(raw) > max_bytes:
        raise error(f"file is larger than {max_bytes} bytes", file=file)
    return raw


def decode_utf8(raw: bytes, *, file: str, error: type[MurkitInputError] = ScenarioError) -> str:
    """Decode a file's bytes as UTF-8, dropping a leading byte-order mark (as editors on Windows write it).

    Parameters
    ----------
    raw : bytes
        The file's content.
    file : str
        Named in error messages.
    error : type of MurkitInputError
        The error raised.

    Returns
    -------
    str

    Raises
    ------
    MurkitInputError
        Of type ``error``, when the bytes are not UTF-8 (binary data, or another encoding such as Latin-1).
    """
    try:
        return raw.decode("utf-8").removeprefix("\ufeff")
    except UnicodeDecodeError as err:
        raise error(
            f"file is not UTF-8 text (binary data, or another encoding?) at byte {err.start}", file=file
        ) from None


def parse_yaml_text(
    text: str, *, file: str | None = None, document: str = _DOCUMENTS, aliases: bool = False
) -> Any:
    """Parse YAML text under the rules of the module docstring.

    Parameters
    ----------
    text : str
        The document.
    file : str, optional
        Named in error messages.
    document : str
        What the messages call such files ("scenario files", "preset files").
    aliases : bool
        Accept anchors and aliases (``&a``, ``*a``, as YAML dumpers write shared values), each alias counted
        at its expanded size against :data:`MAX_NODES` and :data:`MAX_DEPTH` (so an alias bomb is refused
        before it is built); recursive aliases are refused. Merge keys (``<<``) stay refused.

    Returns
    -------
    object
        The parsed document (mappings as dict, sequences as list, YAML 1.2 core scalars).

    Raises
    ------
    ScenarioError
        Any refusal of the module docstring, with line and column, and the dotted key where there is one.
    """
    if "\0" in text:
        raise ScenarioError("file contains NUL bytes (binary data?)", file=file)
    bad = _NOT_PRINTABLE.search(text)
    if bad is not None:
        line = text.count("\n", 0, bad.start()) + 1
        column = bad.start() - (text.rfind("\n", 0, bad.start()) + 1) + 1
        raise ScenarioError(
            f"character U+{ord(bad.group()):04X} at line {line}, column {column} is not allowed in YAML text "
            "(write control characters as escapes inside double quotes)",
            file=file,
        )
    if not text.strip():
        raise ScenarioError("file is empty", file=file)
    yaml = _yaml(aliases)
    try:
        node = yaml.compose(io.StringIO(text))
        if node is None:
            raise ScenarioError("file is empty (only comments)", file=file)
        _check_tree(node)
        return yaml.constructor.construct_document(node)
    except _Refusal as err:
        message = err.message.replace(_DOCUMENTS, document)
        raise ScenarioError(message + _where(err.mark), file=file, key=err.key) from None
    except MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        problem = err.problem or err.context or "invalid YAML"
        raise ScenarioError(f"invalid YAML{_where(mark)}: {problem}", file=file) from None
    except (YAMLError, RecursionError, ValueError, OverflowError, TypeError) as err:
        raise ScenarioError(f"invalid YAML: {str(err)[:200]}", file=file) from None


def load_yaml(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read and parse a scenario file into a mapping (rules in the module docstring).

    Parameters
    ----------
    path : path-like
        The file.

    Returns
    -------
    dict
        The top-level mapping.

    Raises
    ------
    ScenarioError
        Unreadable, too large, empty, binary or invalid YAML (with line and column), a refused construct (with
        the dotted key where there is one), or a top level that is not a mapping.
    """
    file = str(path)
    data = parse_yaml_text(decode_utf8(read_regular_file(path, file=file), file=file), file=file)
    if not isinstance(data, dict):
        raise ScenarioError("the top level must be a mapping of keys (murkit, name, ...)", file=file)
    return data


def require_versioned_mapping(data: Any, *, file: str | None, version: int, document: str) -> dict[str, Any]:
    """Check that a parsed file is a mapping that states its format version (``murkit: N``).

    Parameters
    ----------
    data : the parsed document
    file : file name for the messages
    version : the format version this murkit reads
    document : what the file is, for the message (e.g. ``"a scenario file"``)

    Raises
    ------
    ScenarioError
        Not a mapping, no ``murkit`` key, or a version other than the integer ``version`` (``1.0``, ``true``
        and ``"1"`` are refused: the version is compared exactly, not coerced).
    """
    if not isinstance(data, dict):
        raise ScenarioError(
            f"the top level of {document} must be a mapping of keys (murkit, name, ...)", file=file
        )
    if "murkit" not in data:
        raise ScenarioError(
            f"the format version is missing: {document} must start with 'murkit: {version}'",
            file=file,
            key="murkit",
        )
    stated = data["murkit"]
    if type(stated) is not int or stated != version:
        shown = repr(stated)
        raise ScenarioError(
            f"unsupported format version {shown[:40]}: this murkit reads the integer 'murkit: {version}'",
            file=file,
            key="murkit",
        )
    return data
