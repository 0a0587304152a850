"""Help in plain words and global options anywhere (issue 19, item 6).

Every parser's help (``murkit``, each command and each kind of ``identify``) is free of reST markup and of
references to the spec's section numbers; ``--debug`` is accepted after the subcommand as before it.
"""

from __future__ import annotations

import argparse
import re
from collections.abc import Iterator

import pytest
from cli_helpers import murkit

from murkit.cli import COMMANDS, build_parser

MARKUP = re.compile(r"``|:(?:class|func|mod|data|meth|attr|ref):`|\bspec\s+\d|\bissue\s+\d", re.IGNORECASE)
"""reST roles and literals, and "spec 00" / "issue 8" style references."""


def parsers() -> Iterator[tuple[str, argparse.ArgumentParser]]:
    def walk(parser: argparse.ArgumentParser, name: str) -> Iterator[tuple[str, argparse.ArgumentParser]]:
        yield name, parser
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for sub_name, sub in action.choices.items():
                    yield from walk(sub, f"{name} {sub_name}")

    yield from walk(build_parser(), "murkit")


ALL = dict(parsers())


def test_every_command_is_walked() -> None:
    assert {f"murkit {c}" for c in COMMANDS} <= set(ALL)
    assert {"murkit identify drag", "murkit identify thruster", "murkit identify free-decay"} <= set(ALL)


@pytest.mark.parametrize("name", sorted(ALL))
def test_help_has_no_markup_or_spec_numbers(name: str) -> None:
    """The help text, joined across its line breaks, has no ``literals``, :roles: or spec numbers."""
    text = " ".join(ALL[name].format_help().split())
    assert MARKUP.findall(text) == [], text


@pytest.mark.parametrize(
    ("argv", "debug"),
    [
        (["simulate", "x.yaml", "--debug"], True),
        (["--debug", "simulate", "x.yaml"], True),
        (["simulate", "x.yaml"], False),
        (["identify", "drag", "a.csv", "--axis", "surge", "--debug"], True),
        (["dock", "d.yaml", "--debug", "--samples", "2"], True),
    ],
)
def test_debug_before_or_after_the_command(argv: list[str], debug: bool) -> None:
    assert build_parser().parse_args(argv).debug is debug


def test_debug_after_the_command_shows_the_traceback(tmp_path) -> None:
    """``murkit simulate missing.yaml --debug``: bad input, exit 2, and the traceback --debug asks for."""
    proc = murkit("simulate", str(tmp_path / "missing.yaml"), "--debug", cwd=tmp_path)
    assert proc.returncode == 2
    assert "Traceback" in proc.stderr and "missing.yaml" in proc.stderr, proc.stderr


def test_version_after_the_command() -> None:
    proc = murkit("presets", "--version")
    assert proc.returncode == 0 and proc.stdout.startswith("murkit "), proc.stderr
