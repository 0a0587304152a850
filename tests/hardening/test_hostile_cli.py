"""A sample of hostile inputs through the installed command line in subprocesses, each under a 1 GiB
address-space limit and a wall-clock limit: exit status 2, one message naming the file (and key), no traceback
(spec 00, "Command line"). The in-process tests cover the many cases; these catch what only a real process
shows: tracebacks printed by the interpreter, memory blow-ups (alias bombs, endless files) and hangs.

The subprocesses run concurrently (they are independent) and each test checks one of them.
"""

from __future__ import annotations

import os
import random
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from hostile import (
    BILLION_LAUGHS,
    EXAMPLES,
    SUBPROCESS_TIMEOUT_S,
    CliResult,
    check_cli_refusal,
    run_cli,
    write,
)

from murkit.formats.yaml_io import MAX_NODES

_VALID = """murkit: 1
name: cli
modules:
  A: {preset: test-module, position: [0, 0, 0]}
  B: {preset: test-module, position: [0, 1.0, 0], euler_deg: [90, 0, 0]}
connections:
  - {between: [A, B], point_A: [0, 0.5, 0], point_B: [0, 0, 0.5]}
simulation: {duration: 0.1, dt: 0.01}
"""
_RUN = "t,A.x,A.y,A.yaw\n" + "".join(f"{0.1 * i:.1f},{0.01 * i},{0.02 * i},0.1\n" for i in range(30))
_DECAY = "t,roll_deg\n" + "".join(f"{0.1 * i:.1f},{10 * 0.9**i}\n" for i in range(40))
FIFO_TIMEOUT_S = SUBPROCESS_TIMEOUT_S
"""Time after which a read of an empty FIFO counts as a hang: the general limit, since a blocked read never ends
and a start-up of four concurrent CLI processes on two busy cores was measured at 6.7 s (more than 5 s)."""


def _cases(tmp: Path) -> dict[str, tuple[list[str], str, str | None, float | None]]:
    """case id -> (arguments, file the message must name, key it must name, time limit)."""
    rng = random.Random(20240611)
    garbage = bytes(rng.randrange(256) for _ in range(200_000))
    good = write(tmp, "good.csv", _RUN)
    fifo = tmp / "fifo.csv"
    os.mkfifo(fifo)
    many = "murkit: 1\nname: many\nlist:\n" + "  - 1\n" * (MAX_NODES + 10)
    files = {
        "laughs": write(tmp, "laughs.yaml", BILLION_LAUGHS),
        "deep": write(tmp, "deep.yaml", "murkit: 1\nname: " + "[" * 100_000 + "]" * 100_000 + "\n"),
        "dup": write(tmp, "dup.yaml", _VALID.replace("  B: {preset", "  A: {preset")),
        "overflow": write(tmp, "overflow.yaml", _VALID.replace("duration: 0.1", "duration: 1e400")),
        "devzero": write(
            tmp, "devzero.yaml", _VALID.replace("A: {preset: test-module", "A: {preset: /dev/zero")
        ),
        "garbage": write(tmp, "garbage.yaml", garbage),
        "many": write(tmp, "many.yaml", many),
        "dock-nan": write(
            tmp, "dock.yaml", (EXAMPLES / "docking-p7.yaml").read_text().replace("kappa: 30", "kappa: .nan")
        ),
        "csv-garbage": write(tmp, "garbage.csv", garbage),
        "csv-bigfield": write(
            tmp, "bigfield.csv", _RUN.replace("0.1,0.01,", "0.1," + "9" * 200_000 + ",", 1)
        ),
        "tow-garbage": write(tmp, "tow.csv", garbage),
        "decay": write(tmp, "decay.csv", _DECAY),
        "deep-preset": write(tmp, "deep-preset.yaml", "murkit: 1\nname: " + "[" * 500 + "]" * 500 + "\n"),
    }
    out = str(tmp / "out")
    return {
        "simulate-billion-laughs": (["simulate", str(files["laughs"]), "--out", out], str(files["laughs"]), None, None),
        "simulate-deep-nesting": (["simulate", str(files["deep"]), "--out", out], str(files["deep"]), "name", None),
        "simulate-duplicate-module": (["simulate", str(files["dup"]), "--out", out], str(files["dup"]), "modules.A", None),
        "simulate-overflow": (["simulate", str(files["overflow"]), "--out", out], str(files["overflow"]),
                              "simulation.duration", None),
        "simulate-preset-dev-zero": (["simulate", str(files["devzero"]), "--out", out], str(files["devzero"]),
                                     "modules.A.preset", None),
        "simulate-binary": (["simulate", str(files["garbage"]), "--out", out], str(files["garbage"]), None, None),
        "simulate-too-many-values": (["simulate", str(files["many"]), "--out", out], str(files["many"]), None, None),
        "dock-nan": (["dock", str(files["dock-nan"]), "--out", out], str(files["dock-nan"]), "controller.kappa", None),
        "dock-billion-laughs": (["dock", str(files["laughs"]), "--out", out], str(files["laughs"]), None, None),
        "compare-binary": (["compare", str(good), str(files["csv-garbage"]), "--out", out],
                           str(files["csv-garbage"]), None, None),
        "compare-huge-field": (["compare", str(good), str(files["csv-bigfield"]), "--out", out],
                               str(files["csv-bigfield"]), None, None),
        "compare-dev-zero": (["compare", str(good), "/dev/zero", "--out", out], "/dev/zero", None, None),
        "compare-fifo": (["compare", str(good), str(fifo), "--out", out], str(fifo), None, FIFO_TIMEOUT_S),
        "identify-binary": (["identify", "drag", "--axis", "surge", str(files["tow-garbage"]), "--out", out],
                            str(files["tow-garbage"]), None, None),
        "identify-preset-dev-zero": (["identify", "free-decay", str(files["decay"]), "--hull", "/dev/zero", "--out",
                                      out], "/dev/zero", None, None),
        "identify-preset-deep": (["identify", "free-decay", str(files["decay"]), "--hull", str(files["deep-preset"]),
                                  "--out", out], str(files["deep-preset"]), None, None),
    }  # fmt: skip


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> dict[str, tuple[CliResult, str, str | None]]:
    tmp = tmp_path_factory.mktemp("hostile-cli")
    cases = _cases(tmp)

    def one(item):
        name, (args, file, key, limit) = item
        r = run_cli(args, tmp) if limit is None else run_cli(args, tmp, timeout_s=limit)
        return name, (r, file, key)

    with ThreadPoolExecutor(max_workers=4) as pool:
        return dict(pool.map(one, cases.items()))


CASES = [
    "simulate-billion-laughs", "simulate-deep-nesting", "simulate-duplicate-module", "simulate-overflow",
    "simulate-preset-dev-zero", "simulate-binary", "simulate-too-many-values", "dock-nan", "dock-billion-laughs",
    "compare-binary", "compare-huge-field", "compare-dev-zero", "compare-fifo", "identify-binary",
    "identify-preset-dev-zero", "identify-preset-deep",
]  # fmt: skip


@pytest.mark.parametrize("case", CASES)
def test_cli_refuses_within_time_and_memory(results, case):
    """Exit status 2 and a message naming the file (and key), under 1 GiB and the time limit."""
    r, file, key = results[case]
    area = f"{case.split('-')[0]} CLI (subprocess)"
    check_cli_refusal(area, r, file=file, key=key)
