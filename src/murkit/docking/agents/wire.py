"""Wire formats of a multi-process docking run: compact, versioned, little-endian (issue 8, item 1).

Negotiation messages (agent → neighbour, every round) are binary: a 12-byte header
``<version u8, flags u8, sender u8, sample u32, round u16, stages u16, success u8>`` then the payload, row by
row. ``flags`` bit 0 selects float32 numbers (float64 otherwise), bit 1 the pose-only layout: the receiver of
spec 05's algorithm uses only the neighbour's predicted positions and heading (cones, linearisation) and its
consensus sequence, so ``[N, E, ψ]`` of X (the velocity columns arrive as NaN) and θ suffice, 6 numbers per
stage instead of 9. The default (float64, full) carries :class:`~murkit.docking.dmpc.AgentMessage`
exactly. Measured states (coordinator → agent) are binary too; the rest (control, reports) is small
versioned JSON or a one-byte kind.
"""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass
from typing import Any

import numpy as np

from murkit.docking.dmpc import NTHETA, NX, AgentMessage

LINK_VERSION = 1
"""Version byte of the negotiation messages."""
STATE_VERSION = 1
"""Version byte of the measured-state messages."""
JSON_VERSION = 1
"""``"v"`` of the JSON messages (status, reports)."""

_LINK_HEADER = struct.Struct("<BBBIHHB")
_STATE_HEADER = struct.Struct("<BI")
_PING_HEADER = struct.Struct("<BI")
FLAG_FLOAT32 = 1
FLAG_POSE = 2
POSE_COLUMNS = 3
"""Columns of X sent in the pose-only layout: N, E, ψ."""

CONTROL_START = 1
"""Control kind: the agents may stop announcing themselves (the run starts)."""
CONTROL_PING = 2
"""Control kind: answer with a pong carrying the same bytes (round-trip measurement)."""
CONTROL_STOP = 3
"""Control kind: finish and exit."""


class WireError(ValueError):
    """A message that cannot be decoded (wrong version, truncated, unknown sender)."""


@dataclass(frozen=True, kw_only=True, slots=True)
class LinkHeader:
    """The header of a negotiation message."""

    sender: str
    sample: int
    round: int
    stages: int
    success: bool


class LinkCodec:
    """Encode and decode negotiation messages.

    Parameters
    ----------
    names : sequence of str
        Vehicle names; a message carries its sender's index (at most 255 vehicles).
    precision : {"float64", "float32"}
    fields : {"full", "pose"}
    """

    def __init__(self, names: tuple[str, ...], precision: str = "float64", fields: str = "full") -> None:
        if precision not in ("float64", "float32") or fields not in ("full", "pose"):
            raise ValueError("precision must be float64 or float32, fields full or pose")
        if len(names) > 255:
            raise ValueError("at most 255 vehicles")
        self.names = tuple(names)
        self.flags = (FLAG_FLOAT32 if precision == "float32" else 0) | (FLAG_POSE if fields == "pose" else 0)

    @staticmethod
    def _layout(flags: int) -> tuple[np.dtype[Any], int]:
        dtype = np.dtype("<f4") if flags & FLAG_FLOAT32 else np.dtype("<f8")
        cols = POSE_COLUMNS if flags & FLAG_POSE else NX
        return dtype, cols

    def size_bytes(self, stages: int) -> int:
        """Bytes of one message with ``stages`` (N+1) rows."""
        dtype, cols = self._layout(self.flags)
        return _LINK_HEADER.size + stages * (cols + NTHETA) * dtype.itemsize

    def encode(self, msg: AgentMessage) -> bytes:
        """Serialise a message (X (N+1, 6), θ (N+1, 3))."""
        dtype, cols = self._layout(self.flags)
        X = np.asarray(msg.X, dtype=float)
        theta = np.asarray(msg.theta, dtype=float)
        header = _LINK_HEADER.pack(
            LINK_VERSION,
            self.flags,
            self.names.index(msg.sender),
            msg.sample,
            msg.round,
            X.shape[0],
            int(msg.success),
        )
        body = np.concatenate([X[:, 0:cols], theta], axis=1).astype(dtype)
        return header + body.tobytes()

    def header(self, data: bytes) -> LinkHeader:
        """Decode only the header."""
        if len(data) < _LINK_HEADER.size:
            raise WireError("truncated negotiation message")
        version, _flags, sender, sample, rnd, stages, success = _LINK_HEADER.unpack_from(data)
        if version != LINK_VERSION:
            raise WireError(f"unsupported negotiation message version {version}")
        if sender >= len(self.names):
            raise WireError(f"unknown sender index {sender}")
        return LinkHeader(
            sender=self.names[sender], sample=sample, round=rnd, stages=stages, success=bool(success)
        )

    def decode(self, data: bytes) -> AgentMessage:
        """Inverse of :meth:`encode` (pose-only: velocity columns NaN; float32: rounded)."""
        head = self.header(data)
        flags = data[1]
        dtype, cols = self._layout(flags)
        n = head.stages * (cols + NTHETA)
        if len(data) != _LINK_HEADER.size + n * dtype.itemsize:
            raise WireError("negotiation message has the wrong length")
        body = np.frombuffer(data, dtype=dtype, count=n, offset=_LINK_HEADER.size).astype(float)
        body = body.reshape(head.stages, cols + NTHETA)
        X = np.full((head.stages, NX), np.nan)
        X[:, 0:cols] = body[:, 0:cols]
        theta = body[:, cols:].copy()
        return AgentMessage(
            sender=head.sender, sample=head.sample, round=head.round, X=X, theta=theta, success=head.success
        )


def encode_state(sample: int, x: np.ndarray) -> bytes:
    """Measured planar state ``x`` (6,) of one vehicle at sample ``sample``."""
    return _STATE_HEADER.pack(STATE_VERSION, sample) + np.asarray(x, dtype="<f8").reshape(NX).tobytes()


def decode_state(data: bytes) -> tuple[int, np.ndarray]:
    """Inverse of :func:`encode_state`: (sample, x (6,))."""
    if len(data) != _STATE_HEADER.size + NX * 8:
        raise WireError("state message has the wrong length")
    version, sample = _STATE_HEADER.unpack_from(data)
    if version != STATE_VERSION:
        raise WireError(f"unsupported state message version {version}")
    return int(sample), np.frombuffer(data, dtype="<f8", offset=_STATE_HEADER.size).astype(float)


def encode_control(kind: int, seq: int = 0, payload: bytes = b"") -> bytes:
    """A control message: kind, sequence number, opaque payload (pings)."""
    return _PING_HEADER.pack(kind, seq) + payload


def decode_control(data: bytes) -> tuple[int, int, bytes]:
    """Inverse of :func:`encode_control`: (kind, seq, payload)."""
    if len(data) < _PING_HEADER.size:
        raise WireError("truncated control message")
    kind, seq = _PING_HEADER.unpack_from(data)
    return int(kind), int(seq), data[_PING_HEADER.size :]


def encode_json(kind: str, body: dict[str, Any]) -> bytes:
    """A versioned JSON message ``{"v": 1, "kind": kind, ...}`` (floats round-trip exactly)."""
    return json.dumps({"v": JSON_VERSION, "kind": kind, **body}, allow_nan=True).encode("utf-8")


def decode_json(data: bytes) -> dict[str, Any]:
    """Inverse of :func:`encode_json`."""
    try:
        doc = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise WireError(f"bad JSON message: {err}") from None
    if not isinstance(doc, dict) or doc.get("v") != JSON_VERSION:
        raise WireError("unsupported JSON message version")
    return doc
