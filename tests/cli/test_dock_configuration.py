"""`murkit dock --configuration NAME` (issue 17 item 4: the source-faithful configuration "stays, named, for
reproduction"): the name selects the keys of murkit.scenario.docking.CONFIGURATIONS, which summary.json's
timing reports back (solver, multiplier update, consensus form) for the first samples of Table P7; a later
--set changes one of its keys; an unknown name is refused naming the option, with the names to choose from."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
MURKIT = str(Path(sys.executable).with_name("murkit"))


def _dock(tmp_path: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [MURKIT, "dock", str(EXAMPLES / "docking-p7.yaml"), "--samples", "2", "--no-figures",
         "--out", str(tmp_path / "run"), *extra],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip


@pytest.mark.parametrize(
    ("extra", "expected"),
    [
        ((), ("sqp", "nesterov", "closed-form")),
        (("--configuration", "source-faithful"), ("ipopt-opti-faithful", "subgradient", "states")),
        (("--configuration", "ipopt", "--set", "controller.multiplier_update=nesterov"),
         ("ipopt", "nesterov", "closed-form")),
    ],
)  # fmt: skip
def test_a_named_configuration_is_the_one_that_runs(tmp_path, extra, expected):
    res = _dock(tmp_path, *extra)
    assert res.returncode == 0, res.stderr
    timing = json.loads((tmp_path / "run" / "summary.json").read_text())["timing"]
    assert (timing["solver"], timing["multiplier_update"], timing["consensus"]) == expected


def test_an_unknown_configuration_is_refused_by_name(tmp_path):
    res = _dock(tmp_path, "--configuration", "fast")
    assert res.returncode == 2 and "--configuration" in res.stderr, res.stderr
    assert "real-time" in res.stderr and "source-faithful" in res.stderr and "Traceback" not in res.stderr
    assert not (tmp_path / "run").exists()
