"""The seal of every message (issue 15, item 9; decision 009) and the coordinator's checks of a report: what a
stranger, a replay or a malformed report looks like to a receiver, without processes."""

from __future__ import annotations

import copy
import pickle
from typing import Any

import pytest

from murkit.docking.agents import auth
from murkit.docking.agents.agent_process import AgentConfig
from murkit.docking.agents.network import default_network
from murkit.docking.agents.reports import check_report, check_status
from murkit.docking.agents.zenoh_transport import mesh_settings
from murkit.docking.setup import DockingScenario

NAMES = ("v1", "v2")
KEY = "murkit/dock/abc/report/v1"


def _pair(secret: bytes | None = None) -> tuple[auth.MessageAuth, auth.MessageAuth]:
    s = secret or auth.new_secret()
    return auth.MessageAuth(s, NAMES, "v1"), auth.MessageAuth(s, NAMES, auth.COORDINATOR)


def _reason(fn: Any, *args: Any) -> str:
    with pytest.raises(auth.Refused) as err:
        fn(*args)
    return err.value.reason


def test_sealed_message_opens_once() -> None:
    """A sealed message opens to its payload; the same bytes again are a replay; a later one opens."""
    v1, coord = _pair()
    first, second = v1.seal(KEY, b"hello"), v1.seal(KEY, b"again")
    assert len(first) == 5 + auth.TRAILER_BYTES
    assert coord.open(KEY, first, "report/v1") == b"hello"
    assert _reason(coord.open, KEY, first, "report/v1") == auth.REASON_REPLAYED
    assert coord.open(KEY, second, "report/v1") == b"again"


@pytest.mark.parametrize(
    "tamper",
    [
        lambda d: b"x" + d[1:],  # payload altered
        lambda d: d[:-1] + bytes([d[-1] ^ 1]),  # tag altered
        lambda d: d[: -auth.TRAILER_BYTES],  # unsealed (main's format)
        lambda d: b"",
    ],
)
def test_altered_or_unsealed_message_is_unauthenticated(tamper: Any) -> None:
    """Any change of the payload or the seal, or no seal at all, does not verify."""
    v1, coord = _pair()
    assert (
        _reason(coord.open, KEY, tamper(v1.seal(KEY, b"hello")), "report/v1") == auth.REASON_UNAUTHENTICATED
    )


def test_other_secret_or_other_key_does_not_verify() -> None:
    """A message sealed with another run's secret, or moved to another key, does not verify."""
    stranger, _ = _pair()
    _, coord = _pair()
    assert _reason(coord.open, KEY, stranger.seal(KEY, b"x"), "report/v1") == auth.REASON_UNAUTHENTICATED
    v1, coord = _pair(b"k" * 32)
    moved = v1.seal("murkit/dock/abc/report/v2", b"x")
    assert _reason(coord.open, KEY, moved, "report/v1") == auth.REASON_UNAUTHENTICATED


def test_sender_must_be_the_party_of_the_key() -> None:
    """v1 holds the secret but publishes on v2's report key: refused as the wrong sender."""
    v1, coord = _pair()
    key = "murkit/dock/abc/report/v2"
    assert _reason(coord.open, key, v1.seal(key, b"x"), "report/v2") == auth.REASON_SENDER
    assert auth.sender_of("link/v2/v1") == "v2" and auth.sender_of("control") == auth.COORDINATOR
    assert _reason(auth.sender_of, "debug/v1") == auth.REASON_SCHEMA


def test_secret_reaches_the_agent_only_in_its_pickled_config(short_p7: DockingScenario) -> None:
    """The secret travels in the AgentConfig written to the agent's stdin; it is not in its repr (logs)."""
    secret = auth.new_secret()
    cfg = AgentConfig(
        name="v1",
        scenario=short_p7,
        network=default_network(short_p7),
        zenoh=mesh_settings(["tcp/127.0.0.1:1", "tcp/127.0.0.1:2"], 1),
        prefix="murkit/dock/abc",
        parent_pid=1,
        idle_timeout_s=1.0,
        secret=secret,
    )
    assert pickle.loads(pickle.dumps(cfg)).secret == secret
    assert secret.hex() not in repr(cfg) and repr(secret) not in repr(cfg)


def _report(sc: DockingScenario) -> dict[str, Any]:
    L, N = sc.controller.rounds, sc.controller.horizon
    return {
        "v": 1,
        "kind": "report",
        "name": "v1",
        "sample": 4,
        "u": [5.0, -5.0, 0.5],
        "dmpc_u": [5.0, -5.0, 0.5],
        "fallback": "none",
        "X": [[0.0] * 6] * (N + 1),
        "theta": [[0.0] * 3] * (N + 1),
        "solve_times": [0.01] * L,
        "successes": [True] * L,
        "iterations": [5] * L,
        "multipliers": {"v1-v2.lambda": 0.5},
        "rounds_complete": L,
        "holding": False,
        "lost": [],
        "events": [
            {"type": "link_lost", "agent": "v1", "neighbour": "v2", "sample": 4, "round": 0, "t": 0.2}
        ],
        "bits_sent": {"v2": 100},
        "bits_per_round": [10] * L,
        "received": {"v2": {"received": 3}},
        "failure_statuses": [],
        "rejected": 0,
        "refused": {"control/unauthenticated": 2},
        "t_solve": 0.1,
        "t_wait": 0.1,
        "t_update": 0.1,
        "t_sample": 0.3,
    }


def _spoil(doc: dict[str, Any], key: str, value: Any) -> dict[str, Any]:
    out = copy.deepcopy(doc)
    if value is _DELETE:
        del out[key]
    else:
        out[key] = value
    return out


_DELETE = object()


@pytest.mark.parametrize(
    ("key", "value", "reason"),
    [
        ("u", _DELETE, auth.REASON_SCHEMA),
        ("u", [1000.0, 0.0, 0.0], auth.REASON_BOUNDS),
        ("u", [float("nan"), 0.0, 0.0], auth.REASON_BOUNDS),
        ("u", [1.0, 0.0], auth.REASON_SCHEMA),
        ("u", ["1", 0.0, 0.0], auth.REASON_SCHEMA),
        ("X", [[0.0] * 6] * 3, auth.REASON_SCHEMA),
        ("theta", _DELETE, auth.REASON_SCHEMA),
        ("name", "v2", auth.REASON_SCHEMA),
        ("sample", 5, auth.REASON_BOUNDS),
        ("fallback", "teleport", auth.REASON_SCHEMA),
        ("bits_per_round", [10] * 99, auth.REASON_SCHEMA),
        ("rejected", -1, auth.REASON_SCHEMA),
        ("events", [{"type": "link_lost"}], auth.REASON_SCHEMA),
        ("lost", ["v9"], auth.REASON_SCHEMA),
        ("t_sample", float("inf"), auth.REASON_SCHEMA),
    ],
)
def test_report_checks_refuse_what_the_coordinator_cannot_use(
    short_p7: DockingScenario, key: str, value: Any, reason: str
) -> None:
    """A well-formed report passes; each spoilt field is refused for the reason stated (u beyond u_max = 5 N,
    sizes other than (N+1, 6), (N+1, 3) and L entries, a name other than the key's, a future sample)."""
    good = _report(short_p7)
    check_report(good, short_p7, "v1", 4)
    assert _reason(check_report, _spoil(good, key, value), short_p7, "v1", 4) == reason


def test_status_checks() -> None:
    """A ready or error status of the key's vehicle passes; another vehicle's name or another kind is refused."""
    check_status({"kind": "ready", "name": "v1", "pid": 3, "multiplier_columns": ["a"]}, "v1")
    check_status({"kind": "error", "name": "v1", "error": "boom"}, "v1")
    assert _reason(check_status, {"kind": "ready", "name": "v2", "pid": 3, "multiplier_columns": []}, "v1")
    assert _reason(check_status, {"kind": "stop", "name": "v1"}, "v1") == auth.REASON_SCHEMA
