"""A stranger on the agents' Zenoh network (issue 15, item 9): a separate process with its own Zenoh session.

``python attacker.py MODE (--router ENDPOINT | --peer ENDPOINT...) [--prefix PREFIX]``

It joins as a client of the router (or as a peer connecting to every listed mesh endpoint), prints ``joined``,
listens to ``murkit/dock/**`` to learn the run's key prefix and messages, and at every measured state the
coordinator publishes for v1 (sample k) it attacks, with the genuine seal of a captured message appended when
there is one (the attacker knows the wire format: the source is open):

``forge-u``
    a report of v1 for sample k with ``u = [1000, 0, 0]`` N (v1's limit is 5 N), sent before v1's own;
``no-u``
    the same report without ``u``;
``stop``
    a stop control message (kind 3); with ``--prefix`` it does not wait for traffic and floods stops;
``replay``
    every message captured in sample k-1 (states, negotiation messages, reports), byte for byte.

Every message sent is printed as ``sent <mode> <key>``; ``peers N`` at the end counts the Zenoh sessions the
attacker was connected to.
"""

from __future__ import annotations

import argparse
import json
import signal
import struct
import sys
import threading
from typing import Any

import zenoh

SEAL_BYTES = 1 + 8 + 32
"""The seal of murkit.docking.agents.auth: sender index, sequence number, HMAC-SHA256 tag."""
CONTROL_STOP = 3
FLOOD_PERIOD_S = 0.05


def _config(args: argparse.Namespace) -> Any:
    cfg = zenoh.Config()
    cfg.insert_json5("mode", json.dumps("client" if args.router else "peer"))
    cfg.insert_json5("scouting/multicast/enabled", "false")
    cfg.insert_json5("scouting/gossip/enabled", "false")
    cfg.insert_json5("transport/shared_memory/enabled", "false")
    cfg.insert_json5("connect/endpoints", json.dumps([args.router] if args.router else args.peer))
    if not args.router:
        cfg.insert_json5("connect/timeout_ms", json.dumps({"router": -1, "peer": 0, "client": 0}))
        cfg.insert_json5(
            "connect/exit_on_failure", json.dumps({"router": False, "peer": False, "client": False})
        )
    return cfg


def _split(data: bytes) -> tuple[dict[str, Any] | None, bytes]:
    """(JSON document, seal) of a captured JSON message (old, unsealed messages: seal b'')."""
    for body, seal in ((data, b""), (data[:-SEAL_BYTES], data[-SEAL_BYTES:])):
        try:
            return json.loads(body.decode("utf-8")), seal
        except (UnicodeDecodeError, ValueError):
            continue
    return None, b""


class Attacker:
    """The attack of one mode (module docstring)."""

    def __init__(self, session: Any, mode: str, prefix: str | None) -> None:
        self.session = session
        self.mode = mode
        self.prefix = prefix
        self.lock = threading.Lock()
        self.captured: dict[int, list[tuple[str, bytes]]] = {}
        self.report: tuple[dict[str, Any], bytes] | None = None
        self.control_seal = b""
        self.sample = -1

    def send(self, key: str, data: bytes) -> None:
        self.session.put(key, data)
        sys.stdout.write(f"sent {self.mode} {key}\n")
        sys.stdout.flush()

    def on_sample(self, sample: Any) -> None:
        key, data = str(sample.key_expr), sample.payload.to_bytes()
        parts = key.split("/")
        if len(parts) < 4 or parts[:2] != ["murkit", "dock"]:
            return
        self.prefix = "/".join(parts[:3])
        rel = parts[3:]
        with self.lock:
            if rel == ["report", "v1"]:
                doc, seal = _split(data)
                if doc is not None and doc.get("kind") == "report":
                    self.report = (doc, seal)
            if rel == ["control"] and len(data) > SEAL_BYTES:
                self.control_seal = data[-SEAL_BYTES:]
            if rel == ["state", "v1"] and len(data) >= 5:
                self.sample = int(struct.unpack_from("<BI", data)[1])
                self.attack(self.sample)
            if rel[0] in ("state", "link", "report") and self.sample >= 0:
                self.captured.setdefault(self.sample, []).append((key, data))

    def attack(self, k: int) -> None:
        prefix = self.prefix
        if self.mode in ("forge-u", "no-u") and self.report is not None:
            doc, seal = self.report
            forged = {**doc, "sample": k}
            if self.mode == "forge-u":
                forged["u"] = [1000.0, 0.0, 0.0]
            else:
                forged.pop("u", None)
            self.send(f"{prefix}/report/v1", json.dumps(forged).encode("utf-8") + seal)
        elif self.mode == "stop":
            self.send(f"{prefix}/control", struct.pack("<BI", CONTROL_STOP, 0) + self.control_seal)
        elif self.mode == "replay":
            for key, data in self.captured.pop(k - 1, []):
                self.send(key, data)


def main() -> int:
    """Join, attack until SIGTERM, print the peer count."""
    ap = argparse.ArgumentParser()
    ap.add_argument("mode", choices=("forge-u", "no-u", "stop", "replay"))
    ap.add_argument("--router")
    ap.add_argument("--peer", action="append", default=[])
    ap.add_argument("--prefix")
    args = ap.parse_args()
    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    session = zenoh.open(_config(args))
    attacker = Attacker(session, args.mode, args.prefix)
    session.declare_subscriber("murkit/dock/**", attacker.on_sample)
    sys.stdout.write("joined\n")
    sys.stdout.flush()
    peers = 0
    while not done.wait(FLOOD_PERIOD_S):
        peers = max(peers, len(list(session.info.peers_zid())) + len(list(session.info.routers_zid())))
        if args.prefix and args.mode == "stop":
            attacker.send(f"{args.prefix}/control", struct.pack("<BI", CONTROL_STOP, 0))
    sys.stdout.write(f"peers {peers}\n")
    sys.stdout.flush()
    session.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
