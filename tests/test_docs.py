"""Documentation: the Sphinx build is warning-free, the API reference and the scenario reference are complete,
and the public API of the lead packages documents every parameter (style.md: numpydoc everywhere, "a test that
fails when a public parameter is undocumented", as in python-control)."""

from __future__ import annotations

import importlib
import importlib.util
import inspect
import pkgutil
import re
import subprocess
import sys
import typing
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

import murkit

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"

#: The whole HTML build takes 20-40 s alone on 2 cores, 160 s beside the rest of the suite (two workers) and
#: passed 300 s at a load average of 8; this only guards against a hung build, so it leaves a busy machine room.
SPHINX_TIMEOUT_S = 1200

#: Packages whose public functions, classes and methods must document every parameter (the lead-owned core).
PARAMETER_CHECKED_PACKAGES = ("murkit.multibody", "murkit.sim", "murkit.dynamics", "murkit.kinematics")


# --- the Sphinx build -----------------------------------------------------------------------------------------


def test_sphinx_build_is_warning_free(tmp_path: Path) -> None:
    """The user guide (Markdown via myst-parser) and the API reference (autodoc + napoleon over every module)
    build with ``-W``: any warning (broken link, bad docstring markup, failed import of a module) fails."""
    missing = [m for m in ("sphinx", "myst_parser") if importlib.util.find_spec(m) is None]
    assert not missing, (
        f"the documentation build needs {missing} (pip install 'sphinx>=7.3' 'myst-parser>=3,<6')"
    )
    cmd = [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
           "-d", str(tmp_path / "doctrees"), str(DOCS), str(tmp_path / "html")]  # fmt: skip
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=SPHINX_TIMEOUT_S, cwd=ROOT)
    assert r.returncode == 0, f"sphinx failed (exit {r.returncode}):\n{r.stderr[-6000:]}"
    pages = ("index", "scenario-reference", "results", "reproduce", "api", "theory/multibody",
             "theory/assembly-control", "decisions/004-dmpc-transport", "decisions/005-assembly-control",
             "decisions/006-sweeps")  # fmt: skip
    for page in pages:
        assert (tmp_path / "html" / f"{page}.html").is_file(), page


def _documentation_modules() -> list[str]:
    """Every importable murkit module except the CLI layer (documented by ``murkit COMMAND -h``)."""
    names = []
    for info in pkgutil.walk_packages(murkit.__path__, "murkit."):
        if info.name.startswith("murkit.cli") or info.name.endswith("__main__"):
            continue
        names.append(info.name)
    return names


def test_every_module_is_in_the_api_reference() -> None:
    """Each murkit module (but the CLI) is in the API reference: named by an ``automodule`` entry under
    docs/api/, or a submodule of a package named by a ``murkit-modules`` entry (which lists its submodules at
    build time); so a new package cannot go undocumented silently, and every entry names a real module."""
    listed: set[str] = set()
    expanded: set[str] = set()
    for page in (DOCS / "api").glob("*.rst"):
        text = page.read_text(encoding="utf-8")
        listed |= set(re.findall(r"^\.\. automodule:: (\S+)", text, re.M))
        expanded |= set(re.findall(r"^\.\. murkit-modules:: (\S+)", text, re.M))
    covered = listed | {m for m in _documentation_modules() if m.rpartition(".")[0] in expanded}
    modules = set(_documentation_modules())
    assert not sorted(modules - covered), f"add to docs/api/*.rst: {sorted(modules - covered)}"
    stale = sorted(name for name in listed | expanded if importlib.util.find_spec(name) is None)
    assert not stale, f"entries naming no module: {stale}"


# --- the docstring normalisation of docs/conf.py ------------------------------------------------------------


def _conf() -> ModuleType:
    spec = importlib.util.spec_from_file_location("murkit_docs_conf", DOCS / "conf.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_docstring_normalisation_repairs_only_what_it_names() -> None:
    """Hand-written cases: absolute-value pipes (and the underscore of ``K_|p|p``) are escaped outside literals
    (also across a line break inside an inline literal) and kept in literal blocks and tables; a nested bullet gets its blank line; a short
    underline is lengthened; a Markdown fence becomes a code block; other lines are untouched."""
    norm = _conf().normalise_docstring
    assert norm(["|sin(pitch)| above 1"]) == [r"\|sin(pitch)\| above 1"]
    assert norm(["``D_Q |nu| nu`` and |x|"]) == [r"``D_Q |nu| nu`` and \|x\|"]
    assert norm(["c_Q = 2 K_|p|p + D_Q"]) == [r"c_Q = 2 K\_\|p\|p + D_Q"]
    assert norm(["see ``K_T = 4 pi^2 tau /", "(rho |omega| omega)`` here"]) == [
        "see ``K_T = 4 pi^2 tau /",
        "(rho |omega| omega)`` here",
    ]
    assert norm(["Example::", "", "    a: |x|", "after |y|"]) == [
        "Example::",
        "",
        "    a: |x|",
        r"after \|y\|",
    ]
    assert norm(["| a | b |", "+---+---+"]) == ["| a | b |", "+---+---+"]
    assert norm(["* item, either", "  - first", "  - second"]) == [
        "* item, either",
        "",
        "  - first",
        "  - second",
    ]
    assert norm(["Title (long)", "-----"]) == ["Title (long)", "------------"]
    assert norm(["Intro.", "", "```yaml", "a: |x|", "```", "after |y|"]) == [
        "Intro.",
        "",
        ".. code-block:: yaml",
        "",
        "   a: |x|",
        "",
        r"after \|y\|",
    ]
    plain = ["Plain text.", "", "Parameters", "----------", "x : float"]
    assert norm(plain) == plain


# --- the scenario reference covers the schema -------------------------------------------------------------------


def _literals(annotation: Any) -> set[str]:
    """String values of every ``Literal[...]`` inside a type annotation."""
    if typing.get_origin(annotation) is typing.Literal:
        return {v for v in typing.get_args(annotation) if isinstance(v, str)}
    return set().union(*(_literals(arg) for arg in typing.get_args(annotation)))


def _schema_fields(module: ModuleType) -> set[str]:
    """Keys of the module's pydantic schema models as written in a file (a field's alias, e.g. ``from`` for
    ``from_``, else its name), and the string values their Literal types allow."""
    from pydantic import BaseModel

    names: set[str] = set()
    for obj in vars(module).values():
        if inspect.isclass(obj) and issubclass(obj, BaseModel) and obj.__module__ == module.__name__:
            for name, field in obj.model_fields.items():
                names |= {field.alias or name} | _literals(field.annotation)
    return names


#: Modules whose pydantic models define a file format documented in docs/scenario-reference.md: the morphology
#: and docking scenarios, their ``uncertainties:``, ``controller:`` and ``faults:`` sections, and network files.
SCHEMA_MODULES = (
    "murkit.scenario.morphology",
    "murkit.scenario.docking",
    "murkit.sweep.uncertainty",
    "murkit.scenario.control_sections",
    "murkit.docking.agents.network",
)


@pytest.mark.parametrize("loader", SCHEMA_MODULES)
def test_scenario_reference_names_every_schema_key(loader: str) -> None:
    """Every key of the strict scenario schemas (the pydantic models of the loader), and every value of their
    enumerated keys (``integrator: rk4 | adaptive``), appears in docs/scenario-reference.md as code (`key`, or
    inside a dotted `a.key`), so the reference cannot fall behind the format."""
    text = (DOCS / "scenario-reference.md").read_text(encoding="utf-8")
    text = re.sub(r"^```.*?^```", "", text, flags=re.M | re.S)  # fenced examples are not the reference
    code = set()
    for span in re.findall(r"`([^`]+)`", text):
        code |= set(re.findall(r"[A-Za-z_][A-Za-z0-9_]*", span))
        code |= set(
            re.findall(r"[A-Za-z_][A-Za-z0-9_-]*[A-Za-z0-9_]", span)
        )  # hyphenated values (closed-form)
    missing = sorted(_schema_fields(importlib.import_module(loader)) - code)
    assert not missing, f"undocumented scenario keys of {loader}: {missing}"


def test_scenario_reference_examples_load(tmp_path: Path) -> None:
    """The YAML examples of docs/scenario-reference.md are valid, read and validated exactly as the CLI reads
    a file: a docking scenario (it has ``vehicles``), a network file (no ``name``; checked against the shipped
    Table-P7 scenario it is written for), or a morphology scenario whose ``controller:``/``faults:`` sections
    are validated as ``murkit simulate`` validates them; so the reference never shows a file murkit would refuse."""
    from murkit.docking.agents.network import load_network
    from murkit.scenario.control_sections import control_from_scenario
    from murkit.scenario.docking import load_docking_scenario
    from murkit.scenario.morphology import load_scenario

    text = (DOCS / "scenario-reference.md").read_text(encoding="utf-8")
    blocks = re.findall(r"^```yaml\n(.*?)^```", text, re.M | re.S)
    kinds = []
    for i, block in enumerate(blocks):
        path = tmp_path / f"example-{i}.yaml"
        path.write_text(block, encoding="utf-8")
        if re.search(r"^vehicles:", block, re.M):
            load_docking_scenario(path)
            kinds.append("docking")
        elif not re.search(r"^name:", block, re.M):
            load_network(path, load_docking_scenario(ROOT / "examples" / "docking-p7.yaml"))
            kinds.append("network")
        else:
            config, _faults = control_from_scenario(load_scenario(path))
            kinds.append("controlled" if config is not None else "morphology")
    assert sorted(kinds) == ["controlled", "docking", "morphology", "network"]


def test_reproduce_page_covers_every_shipped_example() -> None:
    """docs/reproduce.md gives a command for every scenario (and network file) in examples/."""
    text = (DOCS / "reproduce.md").read_text(encoding="utf-8")
    missing = [p.name for p in sorted((ROOT / "examples").glob("*.yaml")) if f"examples/{p.name}" not in text]
    assert not missing, f"examples without a reproduction command in docs/reproduce.md: {missing}"


# --- docstrings of the lead packages ---------------------------------------------------------------------------


def _modules(package: str) -> list[ModuleType]:
    pkg = importlib.import_module(package)
    out = [pkg]
    for info in pkgutil.iter_modules(pkg.__path__, package + "."):
        out.append(importlib.import_module(info.name))
    return out


def _public_callables(package: str) -> list[tuple[str, Any, bool]]:
    """``(qualified name, object, is_class)`` of the public functions, classes and methods defined in a package."""
    found = []
    for mod in _modules(package):
        for name, obj in vars(mod).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != mod.__name__:
                continue
            qual = f"{mod.__name__}.{name}"
            if inspect.isfunction(obj):
                found.append((qual, obj, False))
            elif inspect.isclass(obj):
                found.append((qual, obj, True))
                for mname, member in vars(obj).items():
                    func = member.__func__ if isinstance(member, (staticmethod, classmethod)) else member
                    if not mname.startswith("_") and inspect.isfunction(func):
                        found.append((f"{qual}.{mname}", func, False))
    return found


def _sections(doc: str) -> dict[str, str]:
    """numpydoc sections of a docstring: title -> body."""
    doc = inspect.cleandoc(doc)
    heads = list(re.finditer(r"^([A-Z][A-Za-z ]+)\n-{3,}[ \t]*$", doc, re.M))
    return {
        m.group(1).strip(): doc[m.end() : heads[i + 1].start() if i + 1 < len(heads) else len(doc)]
        for i, m in enumerate(heads)
    }


def _documented_names(body: str) -> set[str]:
    """Names of the entries of a numpydoc section (``a, b : type`` lines at the section's indentation)."""
    names: set[str] = set()
    for line in body.splitlines():
        if line and not line[0].isspace():
            head = line.split(" : ")[0]
            names |= {n.strip().lstrip("*") for n in head.split(",")}
    return names


def _undocumented_parameters() -> dict[str, tuple[str, ...]]:
    out: dict[str, tuple[str, ...]] = {}
    for package in PARAMETER_CHECKED_PACKAGES:
        for qual, obj, is_class in _public_callables(package):
            if is_class and getattr(obj, "_is_protocol", False):
                continue  # a typing.Protocol is never constructed: its (*args, **kwargs) are not parameters
            try:
                params = [
                    p
                    for p in inspect.signature(obj).parameters
                    if p not in ("self", "cls") and not p.startswith("_")
                ]
            except (TypeError, ValueError):
                continue
            if not params:
                continue
            sections = _sections(obj.__doc__ or "")
            have: set[str] = set()
            for title in ("Parameters", "Attributes") if is_class else ("Parameters",):
                have |= _documented_names(sections.get(title, ""))
            missing = tuple(p for p in params if p not in have)
            if missing:
                out[qual] = missing
    return out


@pytest.mark.parametrize("package", PARAMETER_CHECKED_PACKAGES)
def test_public_objects_have_docstrings(package: str) -> None:
    """Every public function, class and method of the lead packages has a docstring (style.md)."""
    bare = [q for q, obj, _ in _public_callables(package) if not (obj.__doc__ or "").strip()]
    assert not bare, f"public objects without a docstring: {bare}"


def test_every_public_parameter_is_documented() -> None:
    """Every parameter of every public callable of the lead packages appears in its numpydoc ``Parameters``
    (classes: ``Parameters`` or ``Attributes``) section (numpydoc; python-control's rule: a new or renamed
    parameter must be documented)."""
    missing = _undocumented_parameters()
    assert not missing, f"document these parameters (numpydoc 'Parameters' section): {missing}"
