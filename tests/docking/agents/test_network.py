"""The network file (issue 8, item 2): strict schema, defaults, per-link merging, errors naming file and key."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from dist_cases import P7

from murkit.docking.agents.network import LinkFaults, default_network, load_network, network_from_dict
from murkit.docking.setup import DockingScenario
from murkit.errors import ScenarioError


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "network.yaml"
    path.write_text(text)
    return path


def test_defaults_are_perfect_links_and_real_time_rounds(short_p7: DockingScenario) -> None:
    """Without a file: both directions of the one P7 link, no faults, round period δt / L = 0.05 / 3 s (the
    rounds share the sample time), float64 full messages (exact)."""
    net = default_network(short_p7)
    assert set(net.links) == {("v1", "v2"), ("v2", "v1")}
    assert all(f == LinkFaults() and f.perfect for f in net.links.values())
    assert net.timing.round_period_s == pytest.approx(0.05 / 3)
    assert (net.precision, net.fields) == ("float64", "full")
    assert not net.faulty


def test_links_merge_defaults_between_and_directed_entries(tmp_path: Path, short_p7: DockingScenario) -> None:
    """defaults apply to every direction; a 'between' entry to both; a later from/to entry overrides one
    direction only, keeping the keys it does not set. YAML 1.2 reads 1e-3 and 2e6 as numbers."""
    path = _write(
        tmp_path,
        """murkit: 1
seed: 11
defaults: {latency_s: 1e-3, bandwidth_bps: 2e6}
links:
  - {between: [v1, v2], loss: 0.1, jitter_s: 0.01}
  - {from: v2, to: v1, loss: 0.3}
""",
    )
    net = load_network(path, short_p7)
    ab, ba = net.links[("v1", "v2")], net.links[("v2", "v1")]
    assert (ab.latency_s, ab.loss, ab.jitter_s, ab.bandwidth_bps) == (1e-3, 0.1, 0.01, 2e6)
    assert (ba.latency_s, ba.loss, ba.jitter_s, ba.bandwidth_bps) == (1e-3, 0.3, 0.01, 2e6)
    assert net.seed == 11 and net.faulty and net.source == str(path)


@pytest.mark.parametrize(
    ("text", "key", "words"),
    [
        ("murkit: 1\ndefaults: {latency: 0.1}\n", "defaults.latency", "unknown key"),
        ("murkit: 1\nlinks:\n  - {between: [v1, v2], lossy: 0.1}\n", "links[0].lossy", "unknown key"),
        ("murkit: 1\ndefaults: {latncy_s: 0.1}\n", "defaults.latncy_s", "did you mean 'latency_s'?"),
        ("murkit: 1\ndefaults: {xyz: 0.1}\n", "defaults.xyz", "not part of the network file format"),
        ("murkit: 1\ndefaults: {loss: 1.5}\n", "defaults.loss", "less than or equal to 1"),
        ("murkit: 1\ndefaults: {latency_s: '0.1'}\n", "defaults.latency_s", "valid number"),
        ("murkit: 1\ndefaults: {latency_s: -0.1}\n", "defaults.latency_s", "greater than or equal"),
        ("murkit: 1\nlinks:\n  - {between: [v1, v9]}\n", "links[0].between[1]", "unknown vehicle"),
        ("murkit: 1\nlinks:\n  - {from: v1, to: v1}\n", "links[0]", "not linked"),
        ("murkit: 1\nlinks:\n  - {from: v1}\n", "links[0]", "both 'from' and 'to'"),
        ("murkit: 1\ntiming: {round_period_s: 0.02}\n", "timing.round_period_s", "do not fit"),
        ("murkit: 1\nagents:\n  v3: {crash_at_sample: 2}\n", "agents.v3", "unknown vehicle"),
        ("murkit: 1\nmessage: {precision: float16}\n", "message.precision", "float64"),
        ("seed: 1\n", "murkit", "format version"),
        ("murkit: 1.0\n", "murkit", "format version"),
        (
            "murkit: 1\ntiming: {round_timeout_s: 1.0e9}\n",
            "timing.round_timeout_s",
            "less than or equal to 3600",
        ),
        ("murkit: 1\ndefaults: {latency_s: 1.0e308}\n", "defaults.latency_s", "less than or equal"),
        (
            "murkit: 1\nlinks:\n  - {between: [v1, v2], corrupt: 2}\n",
            "links[0].corrupt",
            "less than or equal to 1",
        ),
    ],
)
def test_bad_files_name_file_and_key(
    tmp_path: Path, short_p7: DockingScenario, text: str, key: str, words: str
) -> None:
    """Each mistake is a ScenarioError naming the file and the dotted key (3 rounds of 0.02 s exceed δt =
    0.05 s; a quoted number is a string, not coerced)."""
    path = _write(tmp_path, text)
    with pytest.raises(ScenarioError) as info:
        load_network(path, short_p7)
    err = info.value
    assert err.file == str(path) and err.key == key, (err.file, err.key, str(err))
    assert words in str(err), str(err)


def test_top_level_must_be_a_mapping(short_p7: DockingScenario) -> None:
    """A list is refused with a clear message."""
    with pytest.raises(ScenarioError, match="mapping"):
        network_from_dict([1, 2], short_p7, file="x.yaml")


def _murkit(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "murkit.cli", *args], capture_output=True, text=True, cwd=cwd, timeout=120
    )


def test_cli_rejects_bad_network_options_with_status_2(tmp_path: Path) -> None:
    """Bad input never starts an agent: a bad network file names file and key (in this process or with agents);
    --router without --agents processes, --network with --centralised, and a malformed router endpoint, are
    refused; exit status 2, no traceback."""
    bad = _write(tmp_path, "murkit: 1\ndefaults: {lattency_s: 0.1}\n")
    cases = [
        (["--agents", "processes", "--network", str(bad)], ["defaults.lattency_s", str(bad)]),
        # in this process the network file drives the link model (decision 018): its errors are the same
        (["--network", str(bad)], ["defaults.lattency_s", str(bad)]),
        (["--centralised", "--network", str(bad)], ["--centralised", "no --network"]),
        (["--router", "tcp/127.0.0.1:7447"], ["--router needs --agents processes"]),
        (["--agents", "processes", "--router", "127.0.0.1:7447"], ["not a Zenoh endpoint"]),
        (["--agents", "processes", "--centralised"], ["--centralised"]),
    ]
    for i, (extra, words) in enumerate(cases):
        proc = _murkit("dock", str(P7), "--out", str(tmp_path / f"o{i}"), *extra, cwd=tmp_path)
        assert proc.returncode == 2, (extra, proc.stderr)
        assert "Traceback" not in proc.stderr
        for w in words:
            assert w in proc.stderr, (extra, proc.stderr)
        assert not (tmp_path / f"o{i}").exists()
