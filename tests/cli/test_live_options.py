"""``--live`` options refused with a clear message (exit status 2, no traceback) before anything is written.

References: the options' documented ranges (a TCP port is 0 to 65535; the speed is a positive factor of real
time), a port another process holds (bound here by a real socket), and an interpreter where ``foxglove``
cannot be imported (``sys.modules["foxglove"] = None`` makes ``import foxglove`` raise ImportError, as a
missing package does): the message says how to install the extra.
"""

from __future__ import annotations

import socket
import subprocess
import sys
from pathlib import Path

import pytest
from cli_helpers import RUN_TIMEOUT_S, murkit, short_case_a


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--live-speed", "2"], "--live-speed"),
        (["--live-port", "9000"], "--live-port"),
        (["--live-host", "0.0.0.0"], "--live-host"),
        (["--live", "--live-speed", "0"], "--live-speed"),
        (["--live", "--live-speed", "nan"], "--live-speed"),
        (["--live", "--live-port", "70000"], "--live-port"),
    ],
)
def test_bad_live_options_refused_before_the_run(tmp_path: Path, args: list[str], needle: str) -> None:
    out = tmp_path / "run"
    proc = murkit("simulate", str(short_case_a(tmp_path)), "--out", str(out), "--no-figures", *args)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert needle in proc.stderr, proc.stderr
    assert not out.exists()


def test_a_port_in_use_is_named(tmp_path: Path) -> None:
    with socket.socket() as held:
        held.bind(("127.0.0.1", 0))
        held.listen()
        port = held.getsockname()[1]
        out = tmp_path / "run"
        proc = murkit(
            "simulate", str(short_case_a(tmp_path)), "--out", str(out), "--no-figures", "--live",
            "--live-port", str(port),
        )  # fmt: skip
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "--live-port" in proc.stderr and str(port) in proc.stderr, proc.stderr
    assert not out.exists()


@pytest.mark.parametrize("command", ["simulate", "dock", "demo"])
def test_without_foxglove_sdk_the_message_says_how_to_install_it(tmp_path: Path, command: str) -> None:
    scenario = {
        "simulate": [str(short_case_a(tmp_path))],
        "dock": [str(Path(__file__).resolve().parents[2] / "examples" / "docking-p7.yaml")],
        "demo": [],
    }[command]
    argv = [command, *scenario, "--out", str(tmp_path / "run"), "--live"]
    code = (
        f"import sys; sys.modules['foxglove'] = None\nfrom murkit.cli import main\nsys.exit(main({argv!r}))\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=RUN_TIMEOUT_S, cwd=tmp_path
    )
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "pip install 'murkit[live]'" in proc.stderr, proc.stderr
    assert not (tmp_path / "run").exists()


def test_help_names_the_live_options() -> None:
    for command in ("simulate", "dock", "demo"):
        proc = murkit(command, "--help")
        assert proc.returncode == 0
        for option in ("--live", "--live-speed", "--live-port", "--live-host"):
            assert option in proc.stdout, (command, option)
