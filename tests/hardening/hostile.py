"""Shared machinery of the hostile-input tests: a YAML writer that can write what no dumper would, the tally
of cases tried and refused correctly, and the checks every refusal must pass (spec 00: exit status 2, a message
naming the file and the key).
"""

from __future__ import annotations

import copy
import functools
import json
import math
import os
import re
import resource
import signal
import subprocess
import sys
from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, settings

from murkit.errors import MurkitInputError

_NOT_YAML_PRINTABLE = re.compile("[^\t\n\r\x20-\x7e\x85\xa0-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")
"""Characters YAML 1.2 does not allow raw in a file (5.1): written as escapes by :func:`emit`."""

TALLY: Counter[str] = Counter()
"""``<area>.tried`` and ``<area>.refused`` counts, printed at the end of the session (conftest.py)."""

SUBPROCESS_MEMORY_BYTES = 1 << 30
"""Address-space limit of the CLI subprocesses (1 GiB): a refusal must not need more."""
SUBPROCESS_CPU_S = 60
"""CPU-time limit of one CLI subprocess (RLIMIT_CPU, seconds): a refusal of test_hostile_cli.py needs 1 to 5 s
of CPU (measured; most of it the interpreter and murkit's imports), and CPU time hardly grows with the load of
the machine; an endless parse or loop is killed here (SIGXCPU)."""
SUBPROCESS_HANG_S = 120.0
"""Wall-clock time after which a CLI subprocess counts as hung (a blocked read spends no CPU time): a hang
timeout, not a limit on speed. The slowest refusal took 13 s of wall time on two cores at load 4.7 (5 s of
CPU), its idle time is about 5 s."""

SETTINGS = settings(
    max_examples=25,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
"""Hypothesis settings of every hostile-input test: 25 derandomised examples per property (reproducible runs
within the suite's time budget), no deadline (a refusal may read a file or start a subprocess, and a per-example
time limit is a wall-clock assertion a busy machine fails)."""
CLI_SETTINGS = settings(SETTINGS, max_examples=10)
"""The in-process command-line properties: 10 examples each (every one runs ``murkit.cli.main``)."""

REPO = Path(__file__).resolve().parents[2]
EXAMPLES = REPO / "examples"


# --- writing YAML (including what a dumper refuses to write) -------------------------------------------------


@dataclass(frozen=True)
class Raw:
    """Text written verbatim where a value goes (``1e400``, ``.nan``, ``&a [1]``, ``*a``)."""

    text: str


@dataclass(frozen=True)
class Pairs:
    """A mapping written from a list of pairs, so a key can appear twice."""

    items: tuple[tuple[str, Any], ...]


def emit(value: Any) -> str:
    """YAML 1.2 flow text of ``value`` (floats round-trip exactly; strings double-quoted)."""
    if isinstance(value, Raw):
        return value.text
    if isinstance(value, Pairs):
        return "{" + ", ".join(f"{emit(k)}: {emit(v)}" for k, v in value.items) + "}"
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return ".nan"
        if math.isinf(value):
            return ".inf" if value > 0 else "-.inf"
        return repr(value)
    if isinstance(value, str):
        return _NOT_YAML_PRINTABLE.sub(
            lambda m: f"\\u{ord(m.group()):04x}", json.dumps(value, ensure_ascii=False)
        )
    if isinstance(value, dict):
        return "{" + ", ".join(f"{emit(k)}: {emit(v)}" for k, v in value.items()) + "}"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(emit(v) for v in value) + "]"
    raise TypeError(type(value))


def emit_document(doc: dict[str, Any] | Pairs) -> str:
    """A document in block style at the top level (one key per line) and flow style below."""
    items = doc.items if isinstance(doc, Pairs) else tuple(doc.items())
    return "".join(f"{emit(k)}: {emit(v)}\n" for k, v in items)


def emit_block(value: Any, indent: int = 0) -> str:
    """Block-style YAML of plain mappings and lists (exercises the indentation rules of the parser)."""
    pad = " " * indent
    if isinstance(value, dict) and value:
        out = []
        for k, v in value.items():
            if isinstance(v, dict | list) and v:
                out.append(f"{pad}{emit(k)}:\n{emit_block(v, indent + 2)}")
            else:
                out.append(f"{pad}{emit(k)}: {emit(v)}\n")
        return "".join(out)
    if isinstance(value, list) and value:
        out = []
        for v in value:
            if isinstance(v, dict | list) and v:
                inner = emit_block(v, indent + 2)
                out.append(f"{pad}-\n{inner}")
            else:
                out.append(f"{pad}- {emit(v)}\n")
        return "".join(out)
    return f"{pad}{emit(value)}\n"


BILLION_LAUGHS = "\n".join(
    ["murkit: 1", 'a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    + [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 9)}]" for i in range(1, 10)]
    + ["name: *a9", ""]
)
"""The classic alias bomb: 9**10 strings if expanded."""


# --- walking and editing documents by dotted path -----------------------------------------------------------

Path_ = tuple[str | int, ...]


def dotted(path: Path_) -> str:
    """``("modules", "A", "position", 0)`` -> ``modules.A.position[0]`` (the key style of murkit's messages)."""
    out = ""
    for part in path:
        out = f"{out}[{part}]" if isinstance(part, int) else (f"{out}.{part}" if out else str(part))
    return out


def walk(node: Any, path: Path_ = ()) -> Iterator[tuple[Path_, Any]]:
    """Every (path, value) below ``node``, containers included (pre-order)."""
    yield path, node
    if isinstance(node, dict):
        for k, v in node.items():
            yield from walk(v, (*path, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from walk(v, (*path, i))


def get(doc: Any, path: Path_) -> Any:
    for part in path:
        doc = doc[part]
    return doc


def replaced(doc: Any, path: Path_, value: Any) -> Any:
    """A deep copy of ``doc`` with the value at ``path`` replaced (``path == ()`` replaces the document)."""
    if not path:
        return value
    out = copy.deepcopy(doc)
    parent = get(out, path[:-1])
    parent[path[-1]] = value
    return out


def deleted(doc: Any, path: Path_) -> Any:
    out = copy.deepcopy(doc)
    parent = get(out, path[:-1])
    del parent[path[-1]]
    return out


def numeric_paths(doc: Any) -> list[Path_]:
    return [p for p, v in walk(doc) if isinstance(v, int | float) and not isinstance(v, bool)]


def mapping_paths(doc: Any) -> list[Path_]:
    return [p for p, v in walk(doc) if isinstance(v, dict) and v]


def category(value: Any) -> str:
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int | float):
        return "number"
    if value is None:
        return "null"
    return {str: "str", list: "list", dict: "dict"}[type(value)]


WRONG_VALUES: dict[str, Any] = {
    "number": 3.5,
    "str": "not a valid value",
    "bool": True,
    "null": None,
    "list": [{"x": 1}],
    "dict": {"x": [1]},
}
"""One value per type that no slot of the scenario formats accepts unless the slot has that type (a list of a
mapping fits no list of the formats; a mapping with key ``x`` fits no mapping)."""


NON_FINITE_TEXTS = (".nan", ".inf", "-.inf", "1e400", "-1e999")
"""YAML literals of NaN, the infinities and numbers that overflow to infinity."""


def document_paths(base: Any) -> tuple[list[Path_], list[Path_], list[Path_]]:
    """Every key path of ``base`` (the document itself excluded), the paths of its non-empty mappings and of
    its numbers: where the property tests mutate."""
    return [p for p, _ in walk(base) if p], mapping_paths(base), numeric_paths(base)


def wrong_kinds(original: Any, *, null_ok: bool = False, also: tuple[str, ...] = ()) -> list[str]:
    """The kinds of :data:`WRONG_VALUES` a slot holding ``original`` does not take (``null_ok``: ``null`` is
    valid there; ``also``: further kinds it takes)."""
    allowed = {category(original), *also} | ({"null"} if null_ok else set())
    return [k for k in WRONG_VALUES if k not in allowed]


def with_wrong_value(base: Any, path: Path_, kind: str) -> Any:
    """``base`` with the :data:`WRONG_VALUES` entry of ``kind`` at ``path``."""
    return replaced(base, path, copy.deepcopy(WRONG_VALUES[kind]))


def with_unknown_key(base: Any, path: Path_, name: str, value: Any) -> Any:
    """``base`` with the extra key ``name: value`` in the mapping at ``path``."""
    doc = copy.deepcopy(base)
    get(doc, path)[name] = copy.deepcopy(value)
    return doc


def with_duplicate_key(base: Any, path: Path_, key: str, second: Any) -> Any:
    """``base`` with ``key`` given a second time (value ``second``) in the mapping at ``path``."""
    node = get(base, path)
    pairs = Pairs((*node.items(), (key, second)))
    return replaced(base, path, pairs)


# --- checking refusals --------------------------------------------------------------------------------------


def key_related(got: str | None, want: str) -> bool:
    """Whether the reported key names the mutated key: the same, a key inside it, or a mapping containing it."""
    if got is None:
        return False
    if got == want:
        return True
    for a, b in ((got, want), (want, got)):
        if a.startswith(b + ".") or a.startswith(b + "["):
            return True
    return False


def expect_refusal(
    area: str,
    load: Callable[[], Any],
    *,
    file: str | os.PathLike[str] | None,
    key: str | None = None,
    exact: bool = False,
    other_files: tuple[str | None, ...] = (),
) -> MurkitInputError:
    """Run ``load``; it must raise a :class:`MurkitInputError` naming ``file`` and (if given) ``key``.

    Counts the case under ``area``. ``exact`` asks for the very key; otherwise a related one is accepted (see
    :func:`key_related`). ``other_files`` are further files the error may name instead (a preset file).
    """
    TALLY[f"{area}.tried"] += 1
    try:
        value = load()
    except MurkitInputError as err:
        files: set[str | None] = {str(file), *other_files} if file is not None else set(other_files)
        assert err.file in files, f"the error names file {err.file!r}, not {sorted(files)}: {err}"
        if key is not None:
            ok = err.key == key if exact else key_related(err.key, key)
            assert ok, f"the error names key {err.key!r}, expected {key!r}: {err}"
        assert err.message.strip(), "empty message"
        TALLY[f"{area}.refused"] += 1
        return err
    raise AssertionError(f"accepted (expected a refusal naming {key!r}): {value!r:.300}")


def refuse_file(
    area: str,
    load: Callable[[Path], Any],
    path: Path,
    *,
    key: str | None = None,
    exact: bool = False,
    other_files: tuple[str | None, ...] = (),
) -> MurkitInputError:
    """``load(path)`` must be refused naming ``path`` (and ``key``): :func:`expect_refusal` on a file."""
    return expect_refusal(area, lambda: load(path), file=path, key=key, exact=exact, other_files=other_files)


def refuse_doc(
    area: str,
    load: Callable[[Path], Any],
    work: Path,
    doc: Any,
    *,
    key: str | None = None,
    exact: bool = False,
    name: str = "s.yaml",
) -> MurkitInputError:
    """``doc`` written to ``work/name`` (:func:`write_doc`) must be refused by ``load`` naming that file (and
    ``key``)."""
    return refuse_file(area, load, write_doc(work, doc, name), key=key, exact=exact)


def write(tmp: Path, name: str, content: str | bytes) -> Path:
    path = tmp / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8")
    return path


def write_doc(work: Path, doc: Any, name: str = "s.yaml") -> Path:
    """``doc`` written to ``work/name`` by :func:`emit_document`."""
    return write(work, name, emit_document(doc))


def work_folder(name: str) -> Any:
    """A module-scoped ``work`` fixture: one temporary folder, named ``name``, for the files a test module
    writes (assign it: ``work = work_folder("hostile-docking")``)."""

    @pytest.fixture(scope="module")
    def work(tmp_path_factory: pytest.TempPathFactory) -> Path:
        return tmp_path_factory.mktemp(name)

    return work


# --- the CLI in a subprocess, with bounded memory and CPU time, and a hang timeout --------------------------------------------------


def _limit_resources(cpu_s: int) -> None:  # pragma: no cover - runs in the child
    resource.setrlimit(resource.RLIMIT_AS, (SUBPROCESS_MEMORY_BYTES, SUBPROCESS_MEMORY_BYTES))
    resource.setrlimit(resource.RLIMIT_CPU, (cpu_s, cpu_s + 5))


@dataclass(frozen=True)
class CliResult:
    returncode: int | None  # None: still running after the hang timeout (killed as hung)
    stdout: str
    stderr: str


def run_limited(
    argv: list[str], cwd: Path, *, cpu_s: int = SUBPROCESS_CPU_S, hang_s: float = SUBPROCESS_HANG_S
) -> CliResult:
    """``argv`` under :data:`SUBPROCESS_MEMORY_BYTES` of address space and ``cpu_s`` of CPU time (SIGXCPU past
    it), killed as hung after ``hang_s`` of wall-clock time; one BLAS thread, no stdin."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    env["PYTHONWARNINGS"] = "ignore"
    try:
        r = subprocess.run(
            argv,
            capture_output=True,
            text=True,
            timeout=hang_s,
            preexec_fn=functools.partial(_limit_resources, cpu_s),
            env=env,
            cwd=cwd,
            stdin=subprocess.DEVNULL,
        )
    except subprocess.TimeoutExpired as err:
        out = err.stdout.decode(errors="replace") if isinstance(err.stdout, bytes) else (err.stdout or "")
        errs = err.stderr.decode(errors="replace") if isinstance(err.stderr, bytes) else (err.stderr or "")
        return CliResult(None, out, errs)
    return CliResult(r.returncode, r.stdout, r.stderr)


def run_cli(args: list[str], cwd: Path) -> CliResult:
    """``python -m murkit.cli ARGS`` under the limits of :func:`run_limited`."""
    return run_limited([sys.executable, "-m", "murkit.cli", *args], cwd)


def check_cli_refusal(area: str, r: CliResult, *, file: str, key: str | None = None) -> None:
    """The CLI exited 2 within the limits (memory, CPU time, no hang), with one message naming the file (and key) and no traceback."""
    TALLY[f"{area}.tried"] += 1
    assert r.returncode is not None, f"hung: still running after {SUBPROCESS_HANG_S:.0f} s"
    assert r.returncode != -signal.SIGXCPU, f"used more than {SUBPROCESS_CPU_S} s of CPU time"
    assert "Traceback" not in r.stderr, r.stderr[-2000:]
    assert r.returncode == 2, f"exit status {r.returncode}: {r.stderr[-1500:]}"
    assert f"file '{file}'" in r.stderr, r.stderr[-1500:]
    if key is not None:
        assert f"key '{key}" in r.stderr, r.stderr[-1500:]
    TALLY[f"{area}.refused"] += 1


def expect_main_refusal(
    area: str, args: list[str], *, file: str, key: str | None = None, out: Path | None = None
) -> str:
    """``murkit.cli.main(ARGS)`` in this process must return 2 with a message naming the file (and key), and
    create no result folder ``out``."""
    import contextlib
    import io

    from murkit.cli import main

    TALLY[f"{area}.tried"] += 1
    err, printed = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(printed):
        code = main(args)
    text = err.getvalue()
    assert code == 2, f"exit status {code}: {text[-1500:]}"
    assert "Traceback" not in text, text[-1500:]
    assert f"file '{file}'" in text, text[-1500:]
    if key is not None:
        assert f"key '{key}" in text, text[-1500:]
    assert out is None or not out.exists(), f"a refused command created its result folder {out}"
    TALLY[f"{area}.refused"] += 1
    return text
