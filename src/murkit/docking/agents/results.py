"""What a multi-process docking run adds to its result folder (issue 8, "Measured and reported").

``network.csv`` (per sample: which agents are alive, rounds completed with every neighbour's fresh message,
rounds that used a neighbour's shifted old message, holding, lost links, bits sent per directed link,
divergence of the two ends' multiplier copies) and a ``"distributed"`` section plus an ``"outcome"`` sentence
in ``summary.json`` (written first by :func:`murkit.docking.results.write_docking_results`): bit rate
per link against the spec's estimate, round-trip time, rounds completed, lost links, failed agents, time per
sample, and the messages refused by each process (unauthenticated, replayed, from the wrong sender, malformed or
out of bounds: each dropped as if lost; decision 009).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from murkit.docking.agents.auth import TRAILER_BYTES
from murkit.docking.agents.coordinator import ProcessDockingController
from murkit.docking.agents.network import directed_links
from murkit.docking.capture import check_capture
from murkit.docking.run import DockingResult
from murkit.results import write_csv, write_json

SPEC_BIT_RATE_ESTIMATE = 1.7e6
"""bit/s: the source's estimate of the bit rate of Table P7 (spec 05, "Communication")."""


def outcome(result: DockingResult, controller: ProcessDockingController, *, interrupted: bool = False) -> str:
    """One sentence: docked and when, or why not (failed agents, lost links, the capture tolerance missed)."""
    sc = result.scenario
    if result.docked and result.docking_time is not None:
        text = f"docked at t = {result.docking_time:.2f} s"
        if interrupted:
            text += f" (then interrupted after {result.t.size - 1} samples)"
    else:
        reasons: list[str] = []
        if interrupted:
            reasons.append(f"interrupted after {result.t.size - 1} samples")
        for f in controller.failures:
            reasons.append(f"agent {f['agent']} {f['kind']} at sample {f['sample']} ({f['reason']})")
        for ev in lost_link_events(controller):
            if ev["type"] == "link_lost":
                reasons.append(
                    f"{ev['agent']} lost its link to {ev['neighbour']} at t = {ev['t']:.2f} s and held position"
                )
        final = {v: result.states[v][-1] for v in sc.vehicle_names()}
        for cap in sc.capture:
            a, b = cap.between
            if cap.between in result.docked_at:
                continue
            chk = check_capture(cap, sc.vehicle(a), final[a], sc.vehicle(b), final[b])
            miss = []
            if chk.distance > cap.position_tol:
                miss.append(f"dock points {chk.distance:.3f} m apart (tolerance {cap.position_tol} m)")
            if chk.heading_error > cap.heading_tol:
                miss.append(
                    f"headings {np.degrees(chk.heading_error):.1f} deg apart "
                    f"(tolerance {np.degrees(cap.heading_tol):.1f} deg)"
                )
            if chk.relative_speed > cap.speed_tol:
                miss.append(f"relative speed {chk.relative_speed:.3f} m/s (tolerance {cap.speed_tol} m/s)")
            reasons.append(
                f"{a}-{b} not captured by t = {result.t[-1]:.2f} s: "
                + (", ".join(miss) or "within tolerance")
            )
        if not sc.capture:
            reasons.append("the scenario has no capture pair")
        text = "not docked: " + "; ".join(reasons)
    return text


def lost_link_events(controller: ProcessDockingController) -> list[dict[str, Any]]:
    """Every ``link_lost`` / ``link_restored`` event the agents reported, in time order."""
    events = [ev for s in controller.log for rep in s.reports.values() for ev in rep["events"]]
    return sorted(events, key=lambda e: (e["t"], e["agent"]))


def distributed_summary(
    result: DockingResult, controller: ProcessDockingController, *, interrupted: bool = False
) -> dict[str, Any]:
    """The ``"distributed"`` section of ``summary.json`` (module docstring)."""
    names = result.scenario.vehicle_names()
    L = result.scenario.controller.rounds
    links = controller.link_statistics()
    rates = {k: v["bit_rate"] for k, v in links.items()}
    rounds: dict[str, Any] = {}
    holding: dict[str, int] = {}
    for v in names:
        done = [int(s.reports[v]["rounds_complete"]) for s in controller.log if v in s.reports]
        rounds[v] = {
            "mean": float(np.mean(done)) if done else 0.0,
            "min": int(min(done)) if done else 0,
            "max": int(max(done)) if done else 0,
            "samples_reported": len(done),
        }
        holding[v] = sum(1 for s in controller.log if v in s.reports and s.reports[v]["holding"])
    ts = np.asarray(result.time_sample, dtype=float)
    refused = controller.refused_messages()
    return {
        "agents": "processes",
        "middleware": {
            "name": "zenoh",
            "mode": "client of a router" if controller.router else "peer mesh on loopback",
            "endpoints": list(controller.endpoints),
            "authentication": {
                "messages": "HMAC-SHA256 over key, sender, sequence number and payload; per-run secret",
                "seal_bytes": TRAILER_BYTES,
                "sessions": "none (the router's own)" if controller.router else "Zenoh user-password",
            },
        },
        "network": controller.network.as_dict(),
        "round_trip": controller.round_trip_summary(),
        "message_bytes": controller.codec.size_bytes(controller.horizon + 1),
        "links": links,
        "bit_rate_per_link": rates,
        "spec_estimate_bit_rate": SPEC_BIT_RATE_ESTIMATE,
        "bit_rate_per_link_over_spec_estimate": {k: r / SPEC_BIT_RATE_ESTIMATE for k, r in rates.items()},
        "rounds_per_sample": L,
        "rounds_completed": rounds,
        "holding_samples": holding,
        "link_events": lost_link_events(controller),
        "failures": list(controller.failures),
        "refused_messages": refused,
        "refused_messages_total": sum(n for per in refused.values() for n in per.values()),
        "multiplier_divergence_max": max((s.multiplier_divergence for s in controller.log), default=0.0),
        "time_per_sample": {
            "median_s": float(np.median(ts)) if ts.size else None,
            "mean_s": float(np.mean(ts)) if ts.size else None,
            "max_s": float(np.max(ts)) if ts.size else None,
        },
        "interrupted": interrupted,
    }


def write_distributed_results(
    result: DockingResult,
    controller: ProcessDockingController,
    out_dir: str | os.PathLike[str],
    *,
    interrupted: bool = False,
) -> dict[str, Any]:
    """Write ``network.csv`` and merge the distributed section into ``summary.json``; returns that section.

    ``summary.json`` must already exist (:func:`murkit.docking.results.write_docking_results`).
    """
    out = Path(out_dir)
    names = result.scenario.vehicle_names()
    n = len(controller.log)
    dt = result.scenario.controller.dt
    cols = ["t"]
    data: list[np.ndarray] = [np.array([s.sample * dt for s in controller.log])]

    def column(name: str, values: list[float]) -> None:
        cols.append(name)
        data.append(np.asarray(values, dtype=float))

    for v in names:
        rep = [s.reports.get(v) for s in controller.log]
        column(f"{v}.alive", [float(s.alive[v]) for s in controller.log])
        column(f"{v}.rounds_complete", [r["rounds_complete"] if r else np.nan for r in rep])
        column(
            f"{v}.stale_rounds",
            [sum(c["used_stale"] for c in r["received"].values()) if r else np.nan for r in rep],
        )
        column(f"{v}.holding", [float(r["holding"]) if r else np.nan for r in rep])
        column(f"{v}.lost_links", [len(r["lost"]) if r else np.nan for r in rep])
        column(f"{v}.agent_time", [r["t_sample"] if r else np.nan for r in rep])
    for a, b in directed_links(result.scenario):
        column(
            f"{a}.{b}.bits_sent",
            [s.reports[a]["bits_sent"].get(b, 0) if a in s.reports else 0.0 for s in controller.log],
        )
    column("multiplier_divergence", [s.multiplier_divergence for s in controller.log])
    column("coordinator_time", [s.wall for s in controller.log])
    write_csv(out / "network.csv", cols, np.column_stack(data) if n else np.zeros((0, len(cols))))

    section = distributed_summary(result, controller, interrupted=interrupted)
    path = out / "summary.json"
    summary = json.loads(path.read_text(encoding="utf-8"))
    summary["agents"] = "processes"
    summary["outcome"] = outcome(result, controller, interrupted=interrupted)
    summary["distributed"] = section
    write_json(path, summary)
    return section
