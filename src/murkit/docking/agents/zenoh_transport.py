"""Zenoh sessions of a multi-process docking run (issue 8, item 1; spec 08, "Messaging and distribution").

Default: peer mode on loopback with multicast scouting (and gossip) off; every process listens on its own
``tcp/127.0.0.1:PORT`` and connects to every other one, a full mesh given explicitly. With a router endpoint
(``--router tcp/HOST:PORT``) every process is a client of that router instead, which is how the agents would
run on separate computers. Keys, under ``murkit/dock/<run id>``: ``state/<vehicle>`` (coordinator → agent,
measured state), ``link/<from>/<to>`` (negotiation messages, one key per directed link), ``report/<vehicle>``
(agent → coordinator, the sample's result), ``status/<vehicle>`` (ready, errors), ``pong/<vehicle>`` and
``control`` (coordinator → all: start, ping, stop).
"""

from __future__ import annotations

import contextlib
import json
import re
import socket
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import zenoh

ENDPOINT_PATTERN = re.compile(r"^(tcp|udp|tls|quic|ws|unixsock-stream)/\S+$")
"""Accepted Zenoh endpoint syntax (``tcp/HOST:PORT`` and the other Zenoh link protocols)."""


@dataclass(frozen=True, kw_only=True, slots=True)
class ZenohSettings:
    """How one process joins the Zenoh network.

    Parameters
    ----------
    mode : {"peer", "client"}
    listen : tuple of str
        Endpoints to listen on (peer mode).
    connect : tuple of str
        Endpoints to connect to (the other peers, or the router).
    """

    mode: str
    listen: tuple[str, ...]
    connect: tuple[str, ...]


def free_ports(n: int, host: str = "127.0.0.1") -> list[int]:
    """Ask the OS for ``n`` distinct free TCP ports on ``host`` (closed again before they are used)."""
    socks = []
    try:
        for _ in range(n):
            s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            s.bind((host, 0))
            socks.append(s)
        return [s.getsockname()[1] for s in socks]
    finally:
        for s in socks:
            s.close()


def mesh_settings(endpoints: Sequence[str], index: int) -> ZenohSettings:
    """Peer ``index`` of a full mesh over ``endpoints``: listen on its own, connect to all others."""
    own = endpoints[index]
    return ZenohSettings(
        mode="peer", listen=(own,), connect=tuple(e for i, e in enumerate(endpoints) if i != index)
    )


def router_settings(router: str) -> ZenohSettings:
    """A client of the Zenoh router at ``router`` (e.g. ``tcp/192.168.1.10:7447``)."""
    return ZenohSettings(mode="client", listen=(), connect=(router,))


def make_config(settings: ZenohSettings) -> Any:
    """The ``zenoh.Config`` of the settings (scouting off: the endpoints are explicit)."""
    cfg = zenoh.Config()
    cfg.insert_json5("mode", json.dumps(settings.mode))
    cfg.insert_json5("scouting/multicast/enabled", "false")
    cfg.insert_json5("scouting/gossip/enabled", "false")
    cfg.insert_json5("connect/endpoints", json.dumps(list(settings.connect)))
    if settings.mode == "peer":
        cfg.insert_json5("listen/endpoints", json.dumps(list(settings.listen)))
        # peers may start in any order: keep retrying in the background instead of failing the open
        cfg.insert_json5("connect/timeout_ms", json.dumps({"router": -1, "peer": 0, "client": 0}))
        cfg.insert_json5(
            "connect/exit_on_failure", json.dumps({"router": False, "peer": False, "client": False})
        )
        cfg.insert_json5(
            "connect/retry",
            json.dumps({"period_init_ms": 50, "period_max_ms": 500, "period_increase_factor": 2}),
        )
    return cfg


class ZenohNode:
    """One process's Zenoh session with its publishers and subscribers.

    Parameters
    ----------
    settings : ZenohSettings
    prefix : str
        Key prefix of the run (``murkit/dock/<run id>``).
    """

    def __init__(self, settings: ZenohSettings, prefix: str) -> None:
        self.settings = settings
        self.prefix = prefix.rstrip("/")
        self.session: Any = zenoh.open(make_config(settings))
        self._publishers: dict[str, Any] = {}
        self._subscribers: list[Any] = []
        self._lock = threading.Lock()
        self._closed = False

    def key(self, *parts: str) -> str:
        """Full key expression of a relative key."""
        return "/".join([self.prefix, *parts])

    def publisher(self, *parts: str) -> Any:
        """The (cached) publisher of a relative key."""
        key = self.key(*parts)
        with self._lock:
            pub = self._publishers.get(key)
            if pub is None:
                pub = self.session.declare_publisher(key)
                self._publishers[key] = pub
        return pub

    def put(self, data: bytes, *parts: str) -> None:
        """Publish ``data`` on a relative key."""
        if not self._closed:
            self.publisher(*parts).put(data)

    def subscribe(self, callback: Callable[[str, bytes], None], *parts: str) -> None:
        """Call ``callback(full key, payload)`` (on a Zenoh thread) for every sample on a relative key.

        A key part may be ``*`` (one chunk of any value).
        """

        def on_sample(sample: Any) -> None:
            callback(str(sample.key_expr), sample.payload.to_bytes())

        self._subscribers.append(self.session.declare_subscriber(self.key(*parts), on_sample))

    def matched(self, *parts: str) -> bool:
        """Whether a subscriber somewhere matches the publisher of a relative key."""
        status = self.publisher(*parts).matching_status
        return bool(getattr(status, "matching", status))

    def wait_matched(self, keys: Sequence[Sequence[str]], timeout: float, poll: float = 0.01) -> list[str]:
        """Wait until every publisher in ``keys`` has a matching subscriber; returns the unmatched keys."""
        deadline = time.monotonic() + timeout
        pending = [tuple(k) for k in keys]
        while True:
            pending = [k for k in pending if not self.matched(*k)]
            if not pending or time.monotonic() >= deadline:
                return ["/".join(k) for k in pending]
            time.sleep(poll)

    def close(self) -> None:
        """Undeclare everything and close the session (idempotent)."""
        if self._closed:
            return
        self._closed = True
        with contextlib.suppress(Exception):  # closing is best effort at shutdown
            self.session.close()


def check_endpoint(endpoint: str) -> bool:
    """Whether ``endpoint`` looks like a Zenoh endpoint (``tcp/HOST:PORT``, ``udp/...``, ...)."""
    return bool(ENDPOINT_PATTERN.match(endpoint))
