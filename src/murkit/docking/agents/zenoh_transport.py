"""Zenoh sessions of a multi-process docking run (issue 8, item 1; spec 08, "Messaging and distribution").

Default: peer mode on loopback with multicast scouting (and gossip) off; every process listens on its own
``tcp/127.0.0.1:PORT`` and connects to every other one, a full mesh given explicitly. With a router endpoint
(``--router tcp/HOST:PORT``) every process is a client of that router instead, which is how the agents would
run on separate computers. Keys, under ``murkit/dock/<run id>``: ``state/<vehicle>`` (coordinator → agent,
measured state), ``link/<from>/<to>`` (negotiation messages, one key per directed link), ``report/<vehicle>``
(agent → coordinator, the sample's result), ``status/<vehicle>`` (ready, errors), ``pong/<vehicle>`` and
``control`` (coordinator → all: start, ping, stop).

Every payload is sealed and opened by :mod:`murkit.docking.agents.auth` when the node has a
:class:`~murkit.docking.agents.auth.MessageAuth`: a message that does not open is dropped (as if lost) and
counted in :attr:`ZenohNode.refusals`. In the peer mesh every process also authenticates to the others with
Zenoh's user-password extension (a password derived from the run's secret; the listeners' user file lives in a
private temporary folder), so a stranger's session is refused before it sees any traffic. Shared memory is
off: on loopback TCP costs about 0.2 ms per round trip, and Zenoh's ``/dev/shm`` pools (16 MiB per process)
outlived the run (issue 15, item 13).
"""

from __future__ import annotations

import contextlib
import json
import os
import random
import re
import socket
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import zenoh

from murkit.docking.agents.auth import MessageAuth, RefusalCounter, Refused

ENDPOINT_PATTERN = re.compile(r"^(tcp|udp|tls|quic|ws|unixsock-stream)/\S+$")
"""Accepted Zenoh endpoint syntax (``tcp/HOST:PORT`` and the other Zenoh link protocols)."""
ZENOH_USER = "murkit"
"""The Zenoh user name of every process of a peer-mesh run (its password is per run)."""
_SOURCE_LOCATION = re.compile(r"\s+at\s+\S+\.rs:\d+\.?\s*$")


class TransportError(RuntimeError):
    """A Zenoh session could not be opened (e.g. no router answers at the endpoint); the message says why."""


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
    password : str, optional
        Password of :data:`ZENOH_USER` (Zenoh's user-password authentication); None: no authentication.
    users_file : str, optional
        The listener's file of accepted ``user:password`` lines (with ``password``).
    """

    mode: str
    listen: tuple[str, ...]
    connect: tuple[str, ...]
    password: str | None = field(default=None, repr=False)
    users_file: str | None = None


EPHEMERAL_RANGE_FILE = "/proc/sys/net/ipv4/ip_local_port_range"
"""Linux's range of ports the OS hands out for ``bind(0)`` and the local end of outgoing connections."""

MESH_PORT_FLOOR = 20000
"""Lowest port the loopback mesh picks (above the registered services most machines run)."""


def ephemeral_range() -> tuple[int, int]:
    """The OS's ephemeral port range (Linux's file; 32768–60999, Linux's default, where it cannot be read)."""
    try:
        low, high = (int(v) for v in Path(EPHEMERAL_RANGE_FILE).read_text().split())
    except (OSError, ValueError):
        return 32768, 60999
    return low, high


def free_ports(n: int, host: str = "127.0.0.1", rng: random.Random | None = None) -> list[int]:
    """``n`` distinct TCP ports on ``host`` that are free now and outside the OS's ephemeral range.

    The ports are closed again before the peers bind them. A port from ``bind(0)`` would lie in the ephemeral
    range, where the OS may hand the same number to the local end of any outgoing connection in that window (a
    neighbour's connect, another program's) and the peer that should listen there then cannot. Ports below the
    range are only ever taken by an explicit bind, so a random free one is still free a moment later unless
    another program picks the same number on purpose.
    """
    rng = rng or random.Random()
    low, _ = ephemeral_range()
    floor = MESH_PORT_FLOOR if low > MESH_PORT_FLOOR + 1000 else 1024
    ceiling = low - 1 if low > floor + 1000 else 65535
    ports: list[int] = []
    for _ in range(200 * n):
        port = rng.randint(floor, ceiling)
        if port in ports:
            continue
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
            try:
                s.bind((host, port))
            except OSError:
                continue
        ports.append(port)
        if len(ports) == n:
            return ports
    raise OSError(f"no {n} free TCP ports found on {host} between {floor} and {ceiling}")


def mesh_settings(endpoints: Sequence[str], index: int) -> ZenohSettings:
    """Peer ``index`` of a full mesh over ``endpoints``: listen on its own, connect to all others."""
    own = endpoints[index]
    return ZenohSettings(
        mode="peer", listen=(own,), connect=tuple(e for i, e in enumerate(endpoints) if i != index)
    )


def with_password(settings: ZenohSettings, password: str, users_file: str) -> ZenohSettings:
    """The settings with Zenoh's user-password authentication (:data:`ZENOH_USER`, ``password``)."""
    return replace(settings, password=password, users_file=users_file)


def write_users_file(path: str | os.PathLike[str], password: str) -> None:
    """Write the listeners' user file (mode 0600, created anew: an existing file is an error)."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        f.write(f"{ZENOH_USER}:{password}\n")


def router_settings(router: str) -> ZenohSettings:
    """A client of the Zenoh router at ``router`` (e.g. ``tcp/192.168.1.10:7447``)."""
    return ZenohSettings(mode="client", listen=(), connect=(router,))


def make_config(settings: ZenohSettings) -> Any:
    """The ``zenoh.Config`` of the settings (scouting off: the endpoints are explicit)."""
    cfg = zenoh.Config()
    cfg.insert_json5("mode", json.dumps(settings.mode))
    cfg.insert_json5("scouting/multicast/enabled", "false")
    cfg.insert_json5("scouting/gossip/enabled", "false")
    cfg.insert_json5("transport/shared_memory/enabled", "false")
    cfg.insert_json5("connect/endpoints", json.dumps(list(settings.connect)))
    if settings.password is not None:
        cfg.insert_json5("transport/auth/usrpwd/user", json.dumps(ZENOH_USER))
        cfg.insert_json5("transport/auth/usrpwd/password", json.dumps(settings.password))
        if settings.users_file is not None:
            cfg.insert_json5("transport/auth/usrpwd/dictionary_file", json.dumps(settings.users_file))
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
    auth : MessageAuth, optional
        Seals every payload put and opens every payload received (unsealed messages when omitted).
    who : str
        Name of the process in log lines about refused messages.

    Raises
    ------
    TransportError
        When the session cannot be opened (the message names the endpoints and Zenoh's reason).
    """

    def __init__(
        self, settings: ZenohSettings, prefix: str, auth: MessageAuth | None = None, who: str = "zenoh"
    ) -> None:
        self.settings = settings
        self.prefix = prefix.rstrip("/")
        self.auth = auth
        self.refusals = RefusalCounter(who)
        try:
            self.session: Any = zenoh.open(make_config(settings))
        except zenoh.ZError as err:
            reason = _SOURCE_LOCATION.sub("", str(err)).strip()
            where = ", ".join(settings.connect) or ", ".join(settings.listen)
            raise TransportError(f"cannot open a Zenoh {settings.mode} session ({where}): {reason}") from None
        self._publishers: dict[str, Any] = {}
        self._subscribers: list[Any] = []
        self._lock = threading.Lock()
        self._closed = False

    def key(self, *parts: str) -> str:
        """Full key expression of a relative key."""
        return "/".join([self.prefix, *parts])

    def relative(self, key: str) -> str:
        """The relative key of a full key expression of the run."""
        return key[len(self.prefix) + 1 :] if key.startswith(self.prefix + "/") else key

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
        """Publish ``data`` on a relative key (sealed when the node has an ``auth``)."""
        if not self._closed:
            if self.auth is not None:
                data = self.auth.seal(self.key(*parts), data)
            self.publisher(*parts).put(data)

    def subscribe(self, callback: Callable[[str, bytes], None], *parts: str) -> None:
        """Call ``callback(full key, payload)`` (on a Zenoh thread) for every sample on a relative key.

        A key part may be ``*`` (one chunk of any value). With an ``auth``, a message that does not open is
        counted in :attr:`refusals` and dropped before the callback; the callback gets the opened payload.
        """

        def on_sample(sample: Any) -> None:
            key = str(sample.key_expr)
            data = sample.payload.to_bytes()
            if self.auth is not None:
                relative = self.relative(key)
                try:
                    data = self.auth.open(key, data, relative)
                except Refused as err:
                    self.refusals.add(relative, err)
                    return
            callback(key, data)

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
