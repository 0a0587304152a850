"""The agents' reports as the coordinator takes them: schema and bounds, then the sample's control output.

A report (agent → coordinator, JSON, see :meth:`murkit.docking.agents.agent_process.AgentRuntime.run_sample`)
is used only when every field the coordinator reads is there with its type and size (X: (N+1, 6), θ: (N+1, 3),
one entry per round) and the input is finite and within the vehicle's ``u_max``
(:func:`check_report`); otherwise it is refused as if it were lost (issue 15, item 9), and the coordinator's
existing handling of a missing report applies. Status messages are checked the same way
(:func:`check_status`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np

from murkit.control.mpc import Fallback
from murkit.docking.agents.agent_process import shift_message
from murkit.docking.agents.auth import REASON_BOUNDS, REASON_SCHEMA, Refused
from murkit.docking.dmpc import NTHETA, NX, AgentMessage
from murkit.docking.model import dock_pose_np
from murkit.docking.setup import DockingScenario
from murkit.docking.transport import ControlOutput

U_MAX_REL_TOL = 1e-6
"""Relative: a reported input may exceed ``u_max`` by this much (IPOPT relaxes bounds by 1e-8 relative)."""
_FALLBACKS = frozenset(f.value for f in Fallback)
_EVENT_TYPES = frozenset({"link_lost", "link_restored"})


@dataclass(kw_only=True, slots=True)
class AgentHandle:
    """One agent process as the coordinator sees it."""

    name: str
    proc: Any
    log_path: Path
    log_file: IO[bytes]
    pid: int
    ready: bool = False
    columns: list[str] = field(default_factory=list)
    failed: dict[str, Any] | None = None
    error: str | None = None
    last_plan: np.ndarray | None = None
    last_theta: np.ndarray | None = None
    last_sample: int = -1
    refused: dict[str, int] = field(default_factory=dict)

    @property
    def alive(self) -> bool:
        """Not failed (as far as the coordinator knows)."""
        return self.failed is None


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _numbers(doc: Mapping[str, Any], key: str, shape: tuple[int, ...], *, finite: bool) -> np.ndarray:
    """``doc[key]`` as an array of that shape of JSON numbers (finite ones if asked)."""
    value = doc.get(key)

    def leaves_ok(v: Any, depth: int) -> bool:
        if depth == len(shape):
            return _is_number(v)
        return isinstance(v, list) and len(v) == shape[depth] and all(leaves_ok(x, depth + 1) for x in v)

    if not leaves_ok(value, 0):
        raise Refused(REASON_SCHEMA, f"{key!r} is not a {'x'.join(map(str, shape))} array of numbers")
    arr = np.asarray(value, dtype=float).reshape(shape)
    if finite and not np.all(np.isfinite(arr)):
        raise Refused(REASON_BOUNDS, f"{key!r} holds a non-finite number")
    return arr


def _require(doc: Mapping[str, Any], key: str, ok: Any, what: str) -> Any:
    value = doc.get(key)
    if not ok(value):
        raise Refused(REASON_SCHEMA, f"{key!r} is missing or not {what}")
    return value


def _check_counts(doc: Mapping[str, Any], neighbours: tuple[str, ...]) -> None:
    """bits_sent, received (per neighbour), rejected, refused: non-negative integer counts."""
    bits = _require(doc, "bits_sent", lambda v: isinstance(v, dict), "a mapping")
    received = _require(doc, "received", lambda v: isinstance(v, dict), "a mapping")
    if set(bits) != set(neighbours) or set(received) != set(neighbours):
        raise Refused(REASON_SCHEMA, f"bits_sent and received must name the neighbours {list(neighbours)}")
    counts = [*bits.values(), doc.get("rejected")]
    counts += [c for per in received.values() if isinstance(per, dict) for c in per.values()]
    counts += list(_require(doc, "refused", lambda v: isinstance(v, dict), "a mapping").values())
    if not all(isinstance(per, dict) for per in received.values()) or not all(
        _is_int(c) and c >= 0 for c in counts
    ):
        raise Refused(REASON_SCHEMA, "the message counts must be non-negative integers")


def _check_events(doc: Mapping[str, Any], name: str, neighbours: tuple[str, ...]) -> None:
    """Check the link events (lost or restored, this agent and a neighbour, a finite time) and `lost`."""
    events = _require(doc, "events", lambda v: isinstance(v, list), "a list")
    for ev in events:
        if not (
            isinstance(ev, dict)
            and ev.get("type") in _EVENT_TYPES
            and ev.get("agent") == name
            and ev.get("neighbour") in neighbours
            and _is_number(ev.get("t"))
            and np.isfinite(ev["t"])
        ):
            raise Refused(REASON_SCHEMA, f"a link event of {name} is malformed")
    lost = _require(doc, "lost", lambda v: isinstance(v, list), "a list")
    if not set(lost) <= set(neighbours):
        raise Refused(REASON_SCHEMA, "'lost' names a vehicle that is not a neighbour")


def check_report(doc: Mapping[str, Any], scenario: DockingScenario, name: str, sample: int) -> None:
    """Refuse a report of vehicle ``name`` for ``sample`` that the coordinator cannot use safely.

    Raises
    ------
    Refused
        ``schema``: a field the coordinator reads is missing or of the wrong type or size; ``bounds``: the
        input is not finite or exceeds ``u_max`` (beyond ``U_MAX_REL_TOL``), or the name or sample is not the
        expected one.
    """
    if doc.get("kind") != "report":
        raise Refused(REASON_SCHEMA, f"kind {doc.get('kind')!r} on a report key")
    if doc.get("name") != name or not _is_int(doc.get("sample")):
        raise Refused(REASON_SCHEMA, f"a report on {name}'s key must name {name} and a sample number")
    if doc["sample"] > sample:
        raise Refused(REASON_BOUNDS, f"report of the future sample {doc['sample']} (now {sample})")
    L, N = scenario.controller.rounds, scenario.controller.horizon
    u_max = np.asarray(scenario.vehicle(name).u_max, dtype=float)
    u = _numbers(doc, "u", (3,), finite=True)
    if np.any(np.abs(u) > u_max * (1.0 + U_MAX_REL_TOL)):
        raise Refused(REASON_BOUNDS, f"input {u.tolist()} exceeds u_max {u_max.tolist()}")
    _numbers(doc, "X", (N + 1, NX), finite=False)
    _numbers(doc, "theta", (N + 1, NTHETA), finite=False)
    _numbers(doc, "solve_times", (L,), finite=False)
    for key in ("t_solve", "t_wait", "t_update", "t_sample"):
        _require(doc, key, lambda v: _is_number(v) and np.isfinite(v) and v >= 0, "a time >= 0")
    _require(doc, "fallback", lambda v: v in _FALLBACKS, f"one of {sorted(_FALLBACKS)}")
    _require(doc, "successes", lambda v: isinstance(v, list) and len(v) == L, f"{L} flags")
    if not all(isinstance(s, bool) for s in doc["successes"]):
        raise Refused(REASON_SCHEMA, "'successes' must be true/false flags")
    _require(doc, "rounds_complete", lambda v: _is_int(v) and 0 <= v <= L, f"an integer in 0..{L}")
    _require(doc, "holding", lambda v: isinstance(v, bool), "true/false")
    _require(
        doc,
        "bits_per_round",
        lambda v: isinstance(v, list) and len(v) <= L and all(_is_int(b) and b >= 0 for b in v),
        f"at most {L} bit counts",
    )
    _require(
        doc,
        "multipliers",
        lambda v: isinstance(v, dict) and all(_is_number(x) for x in v.values()),
        "a mapping of numbers",
    )
    _require(
        doc,
        "failure_statuses",
        lambda v: isinstance(v, list) and all(isinstance(s, str) for s in v),
        "a list of strings",
    )
    neighbours = tuple(scenario.graph.neighbours(name))
    _check_counts(doc, neighbours)
    _check_events(doc, name, neighbours)


def check_status(doc: Mapping[str, Any], name: str) -> None:
    """Refuse a status message on ``name``'s key that is not a well-formed ready or error message."""
    if doc.get("name") != name:
        raise Refused(REASON_SCHEMA, f"a status on {name}'s key names {doc.get('name')!r}")
    kind = doc.get("kind")
    if kind == "ready":
        cols = doc.get("multiplier_columns")
        if not (isinstance(cols, list) and all(isinstance(c, str) for c in cols) and _is_int(doc.get("pid"))):
            raise Refused(REASON_SCHEMA, "a ready message needs a pid and multiplier column names")
    elif kind != "error" or not isinstance(doc.get("error"), str):
        raise Refused(REASON_SCHEMA, f"status kind {kind!r} (ready or error expected)")


def control_output(
    scenario: DockingScenario,
    agents: Mapping[str, AgentHandle],
    sample: int,
    states: Mapping[str, np.ndarray],
    reports: Mapping[str, Mapping[str, Any]],
) -> ControlOutput:
    """The sample's :class:`ControlOutput` from the (checked) reports; a vehicle without one gets zero input.

    The last plan of each reporting agent is kept in its handle: it stands (shifted) for a failed agent's plan.
    """
    L, horizon = scenario.controller.rounds, scenario.controller.horizon
    inputs: dict[str, np.ndarray] = {}
    fallbacks: dict[str, Fallback] = {}
    plans: dict[str, np.ndarray] = {}
    consensus: dict[str, np.ndarray] = {}
    solve_times: dict[str, np.ndarray] = {}
    failed_solves: dict[str, int] = {}
    statuses: dict[str, tuple[str, ...]] = {}
    rejected: dict[str, int] = {}
    bits = np.zeros(L, dtype=int)
    for name, a in agents.items():
        rep = reports.get(name)
        if rep is not None:
            inputs[name] = np.asarray(rep["u"], dtype=float)
            fallbacks[name] = Fallback(rep["fallback"])
            plans[name] = np.asarray(rep["X"], dtype=float)
            consensus[name] = np.asarray(rep["theta"], dtype=float)
            solve_times[name] = np.asarray(rep["solve_times"], dtype=float)
            failed_solves[name] = int(np.sum(~np.asarray(rep["successes"], dtype=bool)))
            statuses[name] = tuple(str(s) for s in rep["failure_statuses"])
            rejected[name] = int(rep["rejected"])
            per_round = np.asarray(rep["bits_per_round"], dtype=int)
            bits[: per_round.size] += per_round
            a.last_plan, a.last_theta, a.last_sample = plans[name], consensus[name], sample
        else:  # failed agent: thrusters off; its last plan (shifted) stands for it in the records
            x = np.asarray(states[name], dtype=float)
            inputs[name] = np.zeros(3)
            fallbacks[name] = Fallback.ZERO
            if a.last_plan is not None and a.last_theta is not None:
                old = AgentMessage(
                    sender=name, sample=a.last_sample, round=0, X=a.last_plan, theta=a.last_theta
                )
                moved = shift_message(old, sample - a.last_sample)
                plans[name], consensus[name] = moved.X, moved.theta
            else:
                plans[name] = np.tile(x, (horizon + 1, 1))
                pose = dock_pose_np(x, scenario.vehicle(name).dock_point)
                consensus[name] = np.tile(pose, (horizon + 1, 1))
            solve_times[name] = np.full(L, np.nan)
            failed_solves[name] = 0
    multipliers: dict[str, float] = {}
    for name in scenario.vehicle_names():
        rep = reports.get(name)
        if rep is not None:
            for k, v in rep["multipliers"].items():
                multipliers.setdefault(k, float(v))
    return ControlOutput(
        inputs=inputs,
        fallbacks=fallbacks,
        plans=plans,
        consensus=consensus,
        solve_times=solve_times,
        failed_solves=failed_solves,
        bits_per_round=bits,
        time_solve=max((float(r["t_solve"]) for r in reports.values()), default=0.0),
        time_exchange=max((float(r["t_wait"]) for r in reports.values()), default=0.0),
        time_update=max((float(r["t_update"]) for r in reports.values()), default=0.0),
        multipliers=multipliers,
        failure_statuses=statuses,
        rejected_messages=rejected,
    )
