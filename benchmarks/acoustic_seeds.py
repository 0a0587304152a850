"""P7 over the acoustic-class link, loss seed by seed (issue 18, item 2; decision 018): a closed-loop study.

Scenario: ``examples/docking-p7.yaml`` with ``R = 0.01``, one negotiation round per sample, at most 60 s,
stopped at capture (the test configuration of ``tests/docking/test_acoustic_links.py``), over a network file
(default ``examples/docking-p7-network-acoustic-rebuilt.yaml``: 1 s latency, 20 % loss, 10 kbit/s, compact
event-triggered messages, the neighbour's consensus rebuilt from its pose) with its ``seed`` replaced by each
seed in turn. Per seed: docking time (s, ``-`` when not docked within 60 s), bit rate per direction
(kbit/s, from the bytes the transport sent), and the worst excess of each coupled camera's bearing beyond its
half-angle up to capture (rad; negative: the target stayed inside the field of view).

``python benchmarks/acoustic_seeds.py [--network FILE] [--seeds 1,2,3] [--latency S] [--loss P]
[--set KEY=VALUE ...]`` prints a Markdown table (about 10-25 s of wall time per seed).
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

import numpy as np

from murkit.docking.agents.network import load_network
from murkit.docking.link_transport import LinkTransport
from murkit.docking.results import docking_summary
from murkit.docking.run import run_docking
from murkit.docking.transport import DistributedDockingController
from murkit.scenario.docking import load_docking_scenario

ROOT = Path(__file__).resolve().parents[1]
P7 = ROOT / "examples" / "docking-p7.yaml"
NETWORK = ROOT / "examples" / "docking-p7-network-acoustic-rebuilt.yaml"
FAST = [
    "controller.weights.R=[0.01, 0.01, 0.01]",
    "controller.rounds=1",
    "simulation.samples=1200",
    "simulation.stop_at_capture=true",
]


def row(network: Path, seed: int, overrides: list[str], latency: float | None, loss: float | None) -> str:
    """One Markdown row: seed, docking time, bit rate per direction, worst bearing excess per coupled camera."""
    sc = load_docking_scenario(P7, FAST + overrides)
    spec = replace(load_network(network, sc), seed=seed)
    if latency is not None or loss is not None:
        links = {
            k: replace(
                f,
                latency_s=f.latency_s if latency is None else latency,
                loss=f.loss if loss is None else loss,
            )
            for k, f in spec.links.items()
        }
        spec = replace(spec, links=links)
    result = run_docking(sc, controller=DistributedDockingController(sc, LinkTransport(sc, spec)))
    rates = docking_summary(result)["bit_rate_per_direction"]
    excess = [
        f"{float(np.max(np.abs(result.bearings[f'{v.name}.{c.name}']) - c.half_angle)):+.3f}"
        for v, c in sc.cameras()
        if c.target not in sc.objects
    ]
    t = "-" if result.docking_time is None else f"{result.docking_time:.2f}"
    bits = " / ".join(f"{rates[k] / 1000:.2f}" for k in sorted(rates))
    return f"| {seed} | {t} | {bits} | {' / '.join(excess)} |"


def main() -> None:
    """Command line (module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--network", type=Path, default=NETWORK)
    ap.add_argument("--seeds", default="1,2,3,4,5,6,7,8,9,10")
    ap.add_argument("--latency", type=float, default=None, help="one-way latency of every link, s")
    ap.add_argument("--loss", type=float, default=None, help="loss probability of every link")
    ap.add_argument("--set", dest="overrides", action="append", default=[], help="scenario KEY=VALUE")
    args = ap.parse_args()
    print("| seed | docking time, s | bit rate v1->v2 / v2->v1, kbit/s | worst bearing excess, rad |")
    print("| --- | --- | --- | --- |")
    for seed in (int(s) for s in args.seeds.split(",")):
        print(row(args.network, seed, args.overrides, args.latency, args.loss), flush=True)


if __name__ == "__main__":
    main()
