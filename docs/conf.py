"""Sphinx configuration of murkit's documentation (user guide in Markdown, API reference from docstrings).

Build: ``python -m sphinx -W --keep-going -b html docs docs/_build/html`` (``tests/test_docs.py`` runs it and
fails on any warning).
"""

from __future__ import annotations

import importlib
import pkgutil
import re
import sys
from pathlib import Path
from typing import Any

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.util.docutils import SphinxDirective
from sphinx.util.nodes import nested_parse_with_titles

ROOT = Path(__file__).resolve().parent.parent
# Document this checkout: its source tree goes first on the path (the editable install points at it anyway).
sys.path.insert(0, str(ROOT / "src"))

import murkit  # noqa: E402

project = "murkit"
author = "murkit developers"
copyright = "murkit developers"
release = murkit.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "myst_parser",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store"]

# Markdown (MyST): dollar maths for the theory pages, heading anchors for cross-page links.
myst_enable_extensions = ["dollarmath", "amsmath"]
myst_heading_anchors = 3

# Docstrings are numpydoc (style.md); Attributes become field lists (``:ivar:``) so that they do not create
# object descriptions that clash with autodoc's own entries for dataclass fields and NamedTuple members.
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_ivar = True
napoleon_use_rtype = False

autodoc_default_options = {
    "members": True,
    "show-inheritance": False,
    "member-order": "bysource",
}
autodoc_typehints = "signature"
autodoc_preserve_defaults = True
autodoc_class_signature = "mixed"

# Cross-references to types are not checked: many annotations are NumPy/CasADi aliases (``Array``, ``Ops``)
# with no documentation target, and checking them would only add noise.
nitpicky = False

html_theme = "alabaster"
html_title = f"murkit {release}"
html_static_path: list[str] = []

# Cross-references generated from numpydoc type fields ("events : tuple of Event", "M : (6, 6) array") resolve
# by name; a few short names exist in two modules (murkit.sim.simulation.Event and
# murkit.report.result_data.Event; HydroTerms.M and ModuleParams.M) and Sphinx then warns "more than one target
# found". The link is merely ambiguous, not wrong or missing, so only that warning type is silenced.
suppress_warnings = ["ref.python"]


# --- docstring normalisation ---------------------------------------------------------------------------------
# murkit docstrings follow the spec's plain-text maths: ``|u| u`` is an absolute value, not a reStructuredText
# substitution reference. The hook below makes four mechanical, meaning-preserving repairs so that such text
# renders as written instead of failing the ``-W`` build:
#   1. ``|`` outside inline literals and literal blocks is escaped (absolute values such as ``|sin(pitch)|``),
#      and so is the underscore of SNAME names such as ``K_|p|p`` (else ``K_`` reads as a hyperlink reference);
#   2. a bullet that directly follows a non-blank line (other than a sibling bullet) gets the blank line reST
#      needs to start a (nested) list;
#   3. a dash underline shorter than its title is lengthened to the title.
#   4. a Markdown code fence (```yaml ... ```) becomes a ``.. code-block::`` directive.
# Everything else (wrong directives, bad cross-references, unbalanced markup) still fails the build.

_INLINE_LITERAL = re.compile(r"(``.+?``|`[^`]+`)", re.S)  # may span lines
_BULLET = re.compile(r"^(\s*)[-*+] \S")
_VERBATIM_DIRECTIVE = re.compile(r"^\.\. (code-block|code|sourcecode|math)::")
_FENCE = re.compile(r"^(\s*)```\s*([A-Za-z0-9_+-]*)\s*$")
_TABLE_ROW = re.compile(r"^\s*(\+[-=]|\| )")  # grid-table rows and line blocks keep their pipes


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip())


def _escape_pipes(text: str) -> str:
    parts = _INLINE_LITERAL.split(text)
    return "".join(
        p if i % 2 else p.replace("|", r"\|").replace(r"_\|", r"\_\|") for i, p in enumerate(parts)
    )


def _markdown_fences(lines: list[str]) -> list[str]:
    """Turn Markdown code fences (```yaml ... ```) into ``.. code-block::`` directives."""
    out: list[str] = []
    fence: str | None = None  # indentation of the open fence
    for line in lines:
        m = _FENCE.match(line)
        if fence is None and m:
            fence = m.group(1)
            out += [f"{fence}.. code-block:: {m.group(2) or 'text'}", ""]
        elif fence is not None and line.strip() == "```":
            fence = None
            out.append("")
        elif fence is not None:
            out.append(f"{fence}   {line[len(fence) :]}" if line.strip() else "")
        else:
            out.append(line)
    return out


def normalise_docstring(lines: list[str]) -> list[str]:
    """Apply the repairs above to one docstring (a list of lines) and return the new lines."""
    lines = _markdown_fences(lines)
    out: list[str] = []
    literal: list[bool] = []  # whether each output line is verbatim (literal block, table row)
    literal_indent: int | None = None
    for line in lines:
        stripped = line.strip()
        if literal_indent is not None and stripped and _indent(line) <= literal_indent:
            literal_indent = None
        verbatim = literal_indent is not None or bool(_TABLE_ROW.match(line))
        if literal_indent is None:
            prev = out[-1] if out else ""
            bullet_prev = _BULLET.match(prev)
            if _BULLET.match(line) and prev.strip() and not (bullet_prev and _indent(prev) == _indent(line)):
                out.append("")
                literal.append(False)
            if re.fullmatch(r"-{3,}", stripped) and prev.strip() and len(stripped) < len(prev.rstrip()):
                line = line[: _indent(line)] + "-" * len(prev.strip())
            if stripped.endswith("::") or _VERBATIM_DIRECTIVE.match(stripped):
                literal_indent = _indent(line)
        out.append(line)
        literal.append(verbatim)
    # escape pipes run by run of non-verbatim lines (an inline literal may continue on the next line)
    result: list[str] = []
    i = 0
    while i < len(out):
        j = i
        while j < len(out) and literal[j] == literal[i]:
            j += 1
        chunk = out[i:j]
        result.extend(chunk if literal[i] else _escape_pipes("\n".join(chunk)).split("\n"))
        i = j
    return result


class ModulesDirective(SphinxDirective):
    """``.. murkit-modules:: murkit.sim``: one section with an ``automodule`` per submodule of a package.

    The submodules are listed when the page is built, so a module added to a package appears in the API
    reference without editing the page.
    """

    required_arguments = 1

    def run(self) -> list[nodes.Node]:
        package = importlib.import_module(self.arguments[0])
        lines: list[str] = []
        for info in sorted(
            pkgutil.iter_modules(package.__path__, package.__name__ + "."), key=lambda i: i.name
        ):
            if info.ispkg:  # a subpackage has a page of its own
                continue
            title = f"``{info.name}``"
            lines += [title, "-" * len(title), "", f".. automodule:: {info.name}", ""]
        container = nodes.section()
        container.document = self.state.document
        nested_parse_with_titles(self.state, StringList(lines, source=self.get_source_info()[0]), container)
        return list(container.children)


def _process_docstring(app: Any, what: str, name: str, obj: Any, options: Any, lines: list[str]) -> None:
    lines[:] = normalise_docstring(lines)


def setup(app: Any) -> dict[str, Any]:
    """Register the docstring normalisation (runs after napoleon's conversion) and ``murkit-modules``."""
    app.connect("autodoc-process-docstring", _process_docstring)
    app.add_directive("murkit-modules", ModulesDirective)
    return {"parallel_read_safe": True}
