"""`murkit dock --mcap --mcap-flavour json` writes the run as MCAP: one /tf message per trajectory row whose
translations are the trajectory's positions (read back with the mcap reader, an independent decoder of the
file). The JSON flavour is asked for by name since ROS 2 messages became the default (tests/cli/
test_mcap_options.py reads those)."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
from mcap.reader import make_reader

from murkit.results import read_csv

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def test_dock_writes_mcap_matching_the_trajectory(tmp_path):
    out = tmp_path / "dock"
    murkit = Path(sys.executable).with_name("murkit")
    r = subprocess.run(
        [str(murkit), "dock", str(EXAMPLES / "docking-p7.yaml"), "--samples", "3", "--out", str(out),
         "--no-figures", "--mcap", "--mcap-flavour", "json"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    traj = read_csv(out / "trajectory.csv")
    with open(out / "run.mcap", "rb") as fh:
        msgs = [json.loads(m.data) for _, _, m in make_reader(fh).iter_messages(topics=["/tf"])]
    assert len(msgs) == traj["t"].size
    last = {tr["child_frame_id"]: tr for tr in msgs[-1]["transforms"]}
    for v in ("v1", "v2"):
        p = last[v]["translation"]
        assert np.allclose([p["x"], p["y"]], [traj[f"{v}.x"][-1], traj[f"{v}.y"][-1]], atol=1e-9)
