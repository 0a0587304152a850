"""``murkit compare SIM.csv MEASURED.csv`` end to end (spec 00 command line, spec 04 scores)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from murkit.cli import main
from murkit.results import MODULE_FIELDS, write_csv

MURKIT = str(Path(sys.executable).parent / "murkit")
"""The installed console script of the environment running the tests."""


def _murkit(*args, cwd):
    return subprocess.run([MURKIT, *map(str, args)], capture_output=True, text=True, cwd=cwd, timeout=120)


def _files(tmp_path):
    """A simulated straight run (all result-folder columns) and a 200 Hz tracker log (x, y, yaw only)."""
    t = np.arange(0.0, 8.0, 0.02)
    u = np.where(t > 2.0, 0.3 * (1.0 - np.exp(-(t - 2.0))), 0.0)
    cols = {f: np.zeros_like(t) for f in MODULE_FIELDS}
    cols.update(u=u, qw=np.ones_like(t), x=np.concatenate([[0.0], np.cumsum(0.5 * (u[1:] + u[:-1]) * 0.02)]))
    sim = tmp_path / "sim" / "trajectory.csv"
    sim.parent.mkdir()
    write_csv(sim, ["t", *[f"A.{f}" for f in MODULE_FIELDS]], np.column_stack([t, *cols.values()]))
    tm = np.arange(0.0, 8.0, 0.005) + 0.05
    um = np.where(tm > 2.1, 0.3 * (1.0 - np.exp(-(tm - 2.1))), 0.0)  # 0.1 s late
    xm = np.concatenate([[0.0], np.cumsum(0.5 * (um[1:] + um[:-1]) * 0.005)])
    rng = np.random.default_rng(1)
    meas = tmp_path / "measured.csv"
    noise = rng.normal(0.0, 1e-3, (2, tm.size))
    write_csv(meas, ["t", "A.x", "A.y", "A.yaw"], np.column_stack([tm, xm + noise[0], noise[1], 0.0 * tm]))
    return sim, meas


def test_compare_writes_table_json_and_plots(tmp_path, capsys):
    """Exit 0; the table lists the signals; comparison.json has mu, R (or undefined), MSE; plots are PNGs."""
    sim, meas = _files(tmp_path)
    out = tmp_path / "cmp"
    res = _murkit("compare", sim, meas, "--signals", "A.u", "A.speed", "A.yaw", "--out", out, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert "DTW mu" in res.stdout and "A.speed" in res.stdout and "undefined" in res.stdout
    doc = json.loads((out / "comparison.json").read_text())
    assert set(doc["signals"]) == {"A.u", "A.speed", "A.yaw"}
    u = doc["signals"]["A.u"]
    assert u["unit"] == "m/s" and u["dtw_mean_distance"] < 0.01 and u["pearson_r"] > 0.95
    assert doc["signals"]["A.yaw"]["pearson_r"] is None  # both headings constant: undefined, not NaN
    assert set(doc["estimated_from_poses"]) == {"A.u", "A.v"}
    for name in doc["figures"]:
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # (in-process through the script's entry point) an existing folder is refused; --force replaces our output
    args = ["compare", str(sim), str(meas), "--signals", "A.u", "--out", str(out)]
    assert main(args) == 2 and "already exists" in capsys.readouterr().err
    assert main([*args, "--force"]) == 0, capsys.readouterr().err
    assert set(json.loads((out / "comparison.json").read_text())["signals"]) == {"A.u"}


def test_default_output_next_to_sim_and_default_signals(tmp_path, capsys):
    """Without --out the results go to 'comparison' beside SIM.csv; default signals skip positions.

    Run in-process through ``murkit.cli.main`` (the same code path as the script, without a second start-up).
    """
    sim, meas = _files(tmp_path)
    assert main(["compare", str(sim), str(meas)]) == 0, capsys.readouterr().err
    doc = json.loads((sim.parent / "comparison" / "comparison.json").read_text())
    assert "A.u" in doc["signals"] and "A.yaw" in doc["signals"]
    assert not any(s.endswith((".x", ".y", ".z")) for s in doc["signals"])


def test_bad_files_exit_2_and_write_nothing(tmp_path, capsys):
    """A measured file with a missing time column, NaN, or an unknown signal: exit 2, the message names the
    file and the column, no traceback, and the output folder is not created."""
    sim, _ = _files(tmp_path)
    bad = tmp_path / "bad.csv"
    cases = [
        ("A.x,A.y\n0,0\n1,1\n2,2\n", [], "'t'"),
        ("t,A.x,A.y,A.yaw\n0,0,0,0\n0.1,nan,0,0\n0.2,0,0,0\n0.3,0,0,0\n", [], "'A.x'"),
        ("t,A.x,A.y,A.yaw\n0,0,0,0\n0.2,0,0,0\n0.1,0,0,0\n0.3,0,0,0\n", [], "strictly increasing"),
        ("t,A.x,A.y,A.yaw\n0,0,0,0\n0.1,0,0,0\n0.2,0,0,0\n0.3,0,0,0\n", ["--signals", "A.w"], "'A.w'"),
    ]
    out = tmp_path / "never"
    for k, (text, extra, needle) in enumerate(cases):
        bad.write_text(text)
        args = ["compare", str(sim), str(bad), *extra, "--out", str(out)]
        if k == 0:  # the installed script once; the other cases in-process through the same entry point
            res = _murkit(*args, cwd=tmp_path)
            status, err = res.returncode, res.stderr
        else:
            status, err = main(args), capsys.readouterr().err
        assert status == 2, (text, err)
        assert str(bad) in err and needle in err
        assert "Traceback" not in err
        assert not out.exists()
