"""A sample of hostile inputs through the installed command line in subprocesses, each under a 1 GiB
address-space limit and a CPU-time limit, killed as hung far above its idle time: exit status 2, one message
naming the file (and key), no traceback (spec 00, "Command line"). The in-process tests cover the many cases;
these catch what only a real process shows: tracebacks printed by the interpreter, memory blow-ups (alias bombs,
endless files), endless loops and hangs. No wall-clock limit is a pass condition, so a busy machine cannot fail
them; the last test shows that each limit does fail what it is there for.

The subprocesses run concurrently (they are independent; up to four, at most one per core) and each test checks
one of them.
"""

from __future__ import annotations

import os
import random
import signal
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from hostile import (
    BILLION_LAUGHS,
    EXAMPLES,
    SUBPROCESS_HANG_S,
    CliResult,
    check_cli_refusal,
    run_cli,
    run_limited,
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


def _cases(tmp: Path) -> dict[str, tuple[list[str], str, str | None]]:
    """case id -> (arguments, file the message must name, key it must name)."""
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
        "simulate-billion-laughs": (["simulate", str(files["laughs"]), "--out", out], str(files["laughs"]), None),
        "simulate-deep-nesting": (["simulate", str(files["deep"]), "--out", out], str(files["deep"]), "name"),
        "simulate-duplicate-module": (["simulate", str(files["dup"]), "--out", out], str(files["dup"]), "modules.A"),
        "simulate-overflow": (["simulate", str(files["overflow"]), "--out", out], str(files["overflow"]),
                              "simulation.duration"),
        "simulate-preset-dev-zero": (["simulate", str(files["devzero"]), "--out", out], str(files["devzero"]),
                                     "modules.A.preset"),
        "simulate-binary": (["simulate", str(files["garbage"]), "--out", out], str(files["garbage"]), None),
        "simulate-too-many-values": (["simulate", str(files["many"]), "--out", out], str(files["many"]), None),
        "dock-nan": (["dock", str(files["dock-nan"]), "--out", out], str(files["dock-nan"]), "controller.kappa"),
        "dock-billion-laughs": (["dock", str(files["laughs"]), "--out", out], str(files["laughs"]), None),
        "compare-binary": (["compare", str(good), str(files["csv-garbage"]), "--out", out],
                           str(files["csv-garbage"]), None),
        "compare-huge-field": (["compare", str(good), str(files["csv-bigfield"]), "--out", out],
                               str(files["csv-bigfield"]), None),
        "compare-dev-zero": (["compare", str(good), "/dev/zero", "--out", out], "/dev/zero", None),
        "compare-fifo": (["compare", str(good), str(fifo), "--out", out], str(fifo), None),
        "identify-binary": (["identify", "drag", "--axis", "surge", str(files["tow-garbage"]), "--out", out],
                            str(files["tow-garbage"]), None),
        "identify-preset-dev-zero": (["identify", "free-decay", str(files["decay"]), "--hull", "/dev/zero", "--out",
                                      out], "/dev/zero", None),
        "identify-preset-deep": (["identify", "free-decay", str(files["decay"]), "--hull", str(files["deep-preset"]),
                                  "--out", out], str(files["deep-preset"]), None),
    }  # fmt: skip


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> dict[str, tuple[CliResult, str, str | None]]:
    tmp = tmp_path_factory.mktemp("hostile-cli")
    cases = _cases(tmp)

    def one(item):
        name, (args, file, key) = item
        return name, (run_cli(args, tmp), file, key)

    with ThreadPoolExecutor(max_workers=min(4, os.cpu_count() or 1)) as pool:
        return dict(pool.map(one, cases.items()))


CASES = [
    "simulate-billion-laughs", "simulate-deep-nesting", "simulate-duplicate-module", "simulate-overflow",
    "simulate-preset-dev-zero", "simulate-binary", "simulate-too-many-values", "dock-nan", "dock-billion-laughs",
    "compare-binary", "compare-huge-field", "compare-dev-zero", "compare-fifo", "identify-binary",
    "identify-preset-dev-zero", "identify-preset-deep",
]  # fmt: skip


@pytest.mark.parametrize("case", CASES)
def test_cli_refuses_within_cpu_and_memory(results, case):
    """Exit status 2 and a message naming the file (and key), under 1 GiB and the CPU-time limit, not hung."""
    r, file, key = results[case]
    area = f"{case.split('-')[0]} CLI (subprocess)"
    check_cli_refusal(area, r, file=file, key=key)


@pytest.mark.parametrize(
    ("code", "cpu_s", "hang_s", "failure"),
    [
        ("while True: pass", 1, SUBPROCESS_HANG_S, "cpu"),
        ("bytearray(2 << 30)", 60, SUBPROCESS_HANG_S, "memory"),
        ("import time; time.sleep(3600)", 60, 2.0, "hang"),
    ],
    ids=["endless-loop", "memory-blow-up", "blocked"],
)
def test_the_limits_catch_loops_blow_ups_and_hangs(tmp_path, code, cpu_s, hang_s, failure):
    """The guards of the tests above are not decoration: an endless loop is killed by the CPU-time limit (1 s of
    CPU, however long that takes on a busy machine), a 2 GiB allocation fails under the address-space limit, a
    process that sleeps for an hour is reported as hung (here after 2 s, it is never going to finish)."""
    r = run_limited([sys.executable, "-c", code], tmp_path, cpu_s=cpu_s, hang_s=hang_s)
    if failure == "cpu":
        assert r.returncode == -signal.SIGXCPU, (r.returncode, r.stderr[-500:])
    elif failure == "memory":
        assert r.returncode == 1 and "MemoryError" in r.stderr, (r.returncode, r.stderr[-500:])
    else:
        assert r.returncode is None, (r.returncode, r.stderr[-500:])
