"""The message a docking agent broadcasts after each local solve (spec 05, "Communication")."""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from murkit.docking.model import NX

FLOAT_BITS = 64
"""Bits per transmitted number (IEEE float64)."""


@dataclass(frozen=True, kw_only=True, slots=True)
class AgentMessage:
    """What a vehicle broadcasts to its neighbours after a local solve (spec 05, "Communication").

    Parameters
    ----------
    sender : str
    sample, round : int
        Sample index and negotiation round the message belongs to.
    X : (N+1, 6) predicted state trajectory ``[N, E, ψ, u, v, r]``.
    theta : (N+1, 3 S) consensus sequence ``[N, E, ψ]`` of each of the sender's S consensus slots
        (:func:`murkit.docking.target.consensus_slots`; S = 1 without a target morphology).
    success : bool
        Whether the local solve succeeded (otherwise X and theta are the sender's previous plan).
    """

    sender: str
    sample: int
    round: int
    X: np.ndarray
    theta: np.ndarray
    success: bool = True

    VERSION: ClassVar[int] = 1
    """Format version of :meth:`to_bytes`."""

    def payload(self) -> np.ndarray:
        """Return the transmitted numbers: X then theta, row-major, float64."""
        return np.concatenate([np.ravel(self.X), np.ravel(self.theta)]).astype(np.float64)

    @property
    def payload_bits(self) -> int:
        """Size of the payload in bits (numbers x 64); the small header is not counted."""
        return int(self.X.size + self.theta.size) * FLOAT_BITS

    def to_bytes(self) -> bytes:
        """Serialise: a versioned header (sender, sample, round, success, horizon) and the float64 payload."""
        name = self.sender.encode("utf-8")
        header = struct.pack(
            "<BHIIBI", self.VERSION, len(name), self.sample, self.round, int(self.success), self.X.shape[0]
        )
        return header + name + self.payload().tobytes()

    @classmethod
    def from_bytes(cls, data: bytes) -> AgentMessage:
        """Inverse of :meth:`to_bytes`."""
        head = struct.calcsize("<BHIIBI")
        version, n_name, sample, rnd, success, n1 = struct.unpack("<BHIIBI", data[:head])
        if version != cls.VERSION:
            raise ValueError(f"unsupported message version {version}")
        sender = data[head : head + n_name].decode("utf-8")
        values = np.frombuffer(data[head + n_name :], dtype=np.float64)
        X = values[: n1 * NX].reshape(n1, NX).copy()
        theta = values[n1 * NX :].reshape(n1, -1).copy()
        return cls(sender=sender, sample=sample, round=rnd, X=X, theta=theta, success=bool(success))
