"""The loopback mesh's ports lie outside the OS's ephemeral range (where outgoing connections take theirs)."""

from __future__ import annotations

import random
import socket

import pytest

from murkit.docking.agents import zenoh_transport
from murkit.docking.agents.zenoh_transport import ephemeral_range, free_ports


def test_ports_are_distinct_free_and_below_the_ephemeral_range() -> None:
    low, _ = ephemeral_range()
    ports = free_ports(12, rng=random.Random(4))
    assert len(set(ports)) == 12
    assert all(zenoh_transport.MESH_PORT_FLOOR <= p < low for p in ports)
    for p in ports:  # each one can be listened on right away
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
            s.bind(("127.0.0.1", p))
            s.listen()


def test_a_port_someone_listens_on_is_never_handed_out(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every port of the range but one is pretended taken by a listener; the pick must skip the real listener."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        busy = taken.getsockname()[1]

        class Fixed(random.Random):
            """Draws the busy port first, then a free one."""

            def __init__(self) -> None:
                super().__init__(0)
                self.calls = 0

            def randint(self, a: int, b: int) -> int:
                self.calls += 1
                return busy if self.calls == 1 else super().randint(a, b)

        # the busy port lies in the ephemeral range; widen the pick's range so that it could be drawn
        monkeypatch.setattr(zenoh_transport, "ephemeral_range", lambda: (65535, 65535))
        got = free_ports(1, rng=Fixed())
        assert got != [busy]
