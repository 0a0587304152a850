"""``murkit identify thruster`` on steady-point tables and on short plateaus (issue 16), through the CLI.

- Against the world: Blue Robotics' published T200 table (shipped, provenance in the sysid data README):
  exit 0, every voltage within 1.5 % RMS of its peak thrust, the preset's reverse ratio the table's within 3 %.
- Unit mistakes (against the world's units): the same table in kgf under a column named ``thrust`` (N) is
  refused naming file, column and the cause; named ``thrust_kgf`` it is converted and fits the same.
- Against murkit's own model: a synthetic bollard staircase (table P2 map) held 2 s per step is refused with the
  plateau's length and the option that admits it, and accepted with that option.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from murkit.backend import NUMPY
from murkit.params.preset import load_preset
from murkit.propulsion.power_law import PowerLawMap
from murkit.propulsion.thrust import thrust
from murkit.sysid import synthetic as S

TABLE = Path(S.__file__).parent / "data" / "t200_bluerobotics_2019.csv"
RMS_TARGET = 0.015
"""Issue 16: within 1.5 % RMS of peak thrust at each voltage."""
RATIO_TARGET = 0.03
"""Issue 16: reverse/forward ratio within 3 %."""


def murkit(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "murkit.cli", *args], capture_output=True, text=True, timeout=300
    )


def test_published_table_identified_and_preset_loadable(tmp_path: Path) -> None:
    """World: the published table fits within the targets; preset.yaml loads with the table's reverse ratio."""
    out = tmp_path / "thr"
    proc = murkit("identify", "thruster", str(TABLE), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((out / "thruster_fit.json").read_text())
    pl = doc["power_law"]
    assert set(pl["rms_fraction_of_peak"]) == {"10", "12", "16", "18", "20"}
    assert max(pl["rms_fraction_of_peak"].values()) < RMS_TARGET
    preset = load_preset(out / "preset.yaml")
    model = preset.thrusters[0].model
    assert isinstance(model, PowerLawMap)  # the preset carries the fitted per-direction, voltage-aware law
    ratio_16v = pl["reverse_ratio"]["16"]["data"]
    peak_reverse, peak_forward = (
        abs(float(thrust(NUMPY, pwm, 0.0, model, 1000.0, voltage_V=16.0))) for pwm in (1100.0, 1900.0)
    )
    assert abs(peak_reverse / peak_forward / ratio_16v - 1.0) < RATIO_TARGET
    assert (out / "thrust_map.png").read_bytes().startswith(b"\x89PNG")


def test_kgf_under_a_newton_column_is_refused_and_thrust_kgf_converted(tmp_path: Path) -> None:
    """World units: kgf values in 'thrust' give K_T0 ~ 0.045 (refused, cause named); 'thrust_kgf' converts."""
    text = TABLE.read_text()
    wrong = tmp_path / "wrong.csv"
    wrong.write_text(text.replace("thrust_kgf", "thrust"))
    proc = murkit("identify", "thruster", str(wrong), "--out", str(tmp_path / "a"))
    assert proc.returncode == 2
    assert "kgf" in proc.stderr and "wrong.csv" in proc.stderr and "'thrust'" in proc.stderr
    assert not (tmp_path / "a").exists()
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("pwm_us"))
    rows = [line.split(",") for line in lines[start + 1 :]]
    newton = tmp_path / "newton.csv"
    body = [f"{p},{r},{i},{v},{float(f) * 9.80665!r}" for p, r, i, v, f in rows]
    newton.write_text("\n".join(["pwm_us,rpm,current_A,voltage_V,thrust", *body]) + "\n")
    for name, path in (("n", newton), ("kgf", TABLE)):
        proc = murkit("identify", "thruster", str(path), "--out", str(tmp_path / name))
        assert proc.returncode == 0, proc.stderr
    fits = [json.loads((tmp_path / n / "thruster_fit.json").read_text())["power_law"] for n in ("n", "kgf")]
    assert fits[0]["rms_fraction_of_peak"] == pytest.approx(fits[1]["rms_fraction_of_peak"], rel=1e-6)


def test_two_second_plateaus_named_with_their_length_and_admitted_by_the_option(tmp_path: Path) -> None:
    """Own model: 2 s steps leave a plateau shorter than the 1 s default after trimming; the message names it."""
    data = S.bollard_dataset(seed=1603, step_s=2.0)
    path = tmp_path / "short.csv"
    S.write_table(path, data)
    proc = murkit("identify", "thruster", f"bollard={path}", "--out", str(tmp_path / "a"))
    assert proc.returncode == 2
    assert "longest plateau lasts" in proc.stderr and "--min-duration-s" in proc.stderr
    option = proc.stderr.split("--min-duration-s ")[1].split()[0]
    proc = murkit(
        "identify", "thruster", f"bollard={path}", "--min-duration-s", option, "--out", str(tmp_path / "b")
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((tmp_path / "b" / "thruster_fit.json").read_text())
    k_l, k_q = S.P2_STATIC_MAP
    params = doc["static_maps"]["pwm"]["parameters"]
    assert params["K_L"]["ci_low"] <= k_l <= params["K_L"]["ci_high"]
    assert params["K_Q"]["ci_low"] <= k_q <= params["K_Q"]["ci_high"]
