"""Wire formats (issue 8, item 1: compact and versioned) and the bit counts they imply against spec 05's
estimate of about 1.7 Mbit/s for Table P7."""

from __future__ import annotations

import numpy as np
import pytest

from murkit.docking.agents import wire
from murkit.docking.dmpc import AgentMessage

NAMES = ("v1", "v2")
FLOAT32_REL = 2.0**-24
"""Relative rounding of a float32 (half an ulp)."""


def _message(stages: int, seed: int = 0) -> AgentMessage:
    rng = np.random.default_rng(seed)
    return AgentMessage(
        sender="v2",
        sample=123456,
        round=14,
        X=rng.normal(size=(stages, 6)) * 5,
        theta=rng.normal(size=(stages, 3)),
    )


def test_float64_full_round_trip_is_exact() -> None:
    """The default encoding carries AgentMessage bit for bit (so a fault-free run equals the in-process one)."""
    codec = wire.LinkCodec(NAMES)
    msg = _message(31)
    back = codec.decode(codec.encode(msg))
    assert (back.sender, back.sample, back.round, back.success) == ("v2", 123456, 14, True)
    np.testing.assert_array_equal(back.X, msg.X)
    np.testing.assert_array_equal(back.theta, msg.theta)


def test_compact_encodings_round() -> None:
    """float32: every number within half an ulp; pose layout: N, E, ψ and θ kept, velocities not sent (NaN)."""
    codec = wire.LinkCodec(NAMES, "float32", "pose")
    msg = _message(16, 1)
    back = codec.decode(codec.encode(msg))
    np.testing.assert_allclose(back.X[:, 0:3], msg.X[:, 0:3], rtol=FLOAT32_REL, atol=0)
    np.testing.assert_allclose(back.theta, msg.theta, rtol=FLOAT32_REL, atol=0)
    assert np.all(np.isnan(back.X[:, 3:6]))


def test_message_sizes_against_spec_estimate() -> None:
    """Bytes per message: 12-byte header + (N+1) stages x numbers x size. Table P7 (N = 30, L = 15 rounds,
    δt = 0.05 s) per directed link: float64 full 12 + 31·9·8 = 2244 B → 2244·8·15/0.05 = 5.39 Mbit/s;
    float32 pose 12 + 31·6·4 = 756 B → 1.81 Mbit/s, within 7 % of the source's 1.7 Mbit/s (its figure
    matches 30 stages x 6 float32 numbers x 15 rounds / 50 ms = 1.728 Mbit/s)."""
    full, compact = wire.LinkCodec(NAMES), wire.LinkCodec(NAMES, "float32", "pose")
    assert full.size_bytes(31) == 2244 == len(full.encode(_message(31)))
    assert compact.size_bytes(31) == 756 == len(compact.encode(_message(31)))
    rate = compact.size_bytes(31) * 8 * 15 / 0.05
    assert rate == pytest.approx(1.8144e6)
    assert abs(rate / 1.7e6 - 1.0) < 0.07
    assert full.size_bytes(31) * 8 * 15 / 0.05 == pytest.approx(5.3856e6)


def test_versions_and_corruption_are_refused() -> None:
    """A wrong version byte, a truncated message or an unknown sender index is a WireError, not garbage."""
    codec = wire.LinkCodec(NAMES)
    data = bytearray(codec.encode(_message(4)))
    with pytest.raises(wire.WireError, match="version"):
        codec.decode(bytes([99]) + bytes(data[1:]))
    with pytest.raises(wire.WireError, match="length"):
        codec.decode(bytes(data[:-3]))
    with pytest.raises(wire.WireError, match="sender"):
        wire.LinkCodec(("v1",)).decode(bytes(data))
    with pytest.raises(wire.WireError, match="version"):
        wire.decode_state(bytes([2]) + wire.encode_state(3, np.zeros(6))[1:])
    with pytest.raises(wire.WireError):
        wire.decode_json(b'{"v": 2, "kind": "report"}')


def test_state_and_control_round_trip() -> None:
    """Measured state: sample and six float64 exactly; control: kind, sequence, payload."""
    x = np.array([4.0, 3.0, -0.2, 0.1, -0.05, 0.01])
    k, back = wire.decode_state(wire.encode_state(41, x))
    assert k == 41
    np.testing.assert_array_equal(back, x)
    assert wire.decode_control(wire.encode_control(wire.CONTROL_PING, 7, b"abc")) == (
        wire.CONTROL_PING,
        7,
        b"abc",
    )
    doc = wire.decode_json(wire.encode_json("report", {"u": [0.1, float("nan")]}))
    assert doc["kind"] == "report" and doc["u"][0] == 0.1 and np.isnan(doc["u"][1])
