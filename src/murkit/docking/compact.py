"""Compact negotiation messages for slow links: decimated, quantised pose trajectories (issue 18, item 2).

The receiver of spec 05's algorithm uses only a neighbour's predicted pose ``[N, E, ψ]`` (cones, clearance,
linearisation) and its consensus sequence θ, so a compact message carries those columns only, at the knots
``k = 0, s, 2 s, …`` of the horizon (stride ``s``; the last stage N is always a knot), each column as a float32
value at k = 0 and int16 offsets from it in quanta of ``quantum_m`` (positions) or ``quantum_rad`` (angles).
The receiver rebuilds every stage by linear interpolation between knots and the velocity columns from the
rebuilt pose by finite differences, rotated into the body frame (``u = cos ψ Ṅ + sin ψ Ė``,
``v = -sin ψ Ṅ + cos ψ Ė``, ``r = ψ̇``).

Reconstruction error: quantisation adds at most half a quantum; interpolation of a trajectory with bounded
acceleration a over knots h = s δt apart errs by at most ``a h² / 8`` (the linear-interpolation bound). For
P7 (``|u| ≤ 5 N`` on 10 kg, a ≤ 0.5 m/s²), stride 5 at δt = 0.05 s gives at most 4 mm, 1 mm quanta 0.5 mm.

Wire layout (little-endian): header ``<version u8, sender u8, sample u32, round u16, stages u16, success u8,
stride u8, columns u8>``, then per column a float32 base and ``knots`` int16 offsets.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

import numpy as np

from murkit.docking.dmpc import AgentMessage
from murkit.docking.model import NTHETA, NX

COMPACT_VERSION = 1
"""Version byte of the compact negotiation messages."""

_HEADER = struct.Struct("<BBIHHBBB")
POSE_COLUMNS = 3
"""Columns of X sent: N, E, ψ."""
INT16_MAX = 32767


class CompactError(ValueError):
    """A compact message that cannot be decoded or a trajectory that does not fit the quantisation range."""


@dataclass(frozen=True, kw_only=True, slots=True)
class CompactFormat:
    """Options of the compact encoding.

    Parameters
    ----------
    stride : int
        Stages between transmitted knots (1: every stage).
    quantum_m : float
        Resolution of positions, m.
    quantum_rad : float
        Resolution of angles, rad.
    dt : float
        Sample time δt, s (for the rebuilt velocities).
    """

    stride: int = 1
    quantum_m: float = 1e-3
    quantum_rad: float = 1e-3
    dt: float = 0.05

    def __post_init__(self) -> None:
        if not 1 <= self.stride <= 255:
            raise ValueError("stride must be an integer in [1, 255]")
        for name in ("quantum_m", "quantum_rad", "dt"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"{name} must be a positive finite number")


def knots(stages: int, stride: int) -> np.ndarray:
    """Stage indices transmitted for a trajectory of ``stages`` rows: ``0, s, 2 s, …`` and the last one."""
    idx = np.arange(0, stages, stride)
    if idx[-1] != stages - 1:
        idx = np.append(idx, stages - 1)
    return idx


def _quanta(fmt: CompactFormat, n_theta: int) -> np.ndarray:
    """Quantum of every transmitted column: N, E (m), ψ (rad), then (N, E, ψ) per consensus slot."""
    pose = np.array([fmt.quantum_m, fmt.quantum_m, fmt.quantum_rad])
    return np.concatenate([pose, np.tile(pose, n_theta // NTHETA)])


def message_bits(fmt: CompactFormat, stages: int, n_theta: int = NTHETA) -> int:
    """Size on the wire of one compact message, bit (header included)."""
    cols = POSE_COLUMNS + n_theta
    return 8 * (_HEADER.size + cols * (4 + 2 * knots(stages, fmt.stride).size))


def body_velocities(pose: np.ndarray, dt: float) -> np.ndarray:
    """Body-frame velocities ``[u, v, r]`` (K, 3) of a pose trajectory ``[N, E, ψ]`` (K, 3) sampled every dt s.

    Forward differences at every stage but the last (which repeats the previous one).
    """
    d = np.diff(pose, axis=0) / dt
    d = np.concatenate([d, d[-1:]], axis=0) if d.shape[0] else np.zeros_like(pose)
    c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
    return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], d[:, 2]], axis=1)


class CompactCodec:
    """Encode and decode compact negotiation messages (module docstring).

    Parameters
    ----------
    names : sequence of str
        Vehicle names (a message carries its sender's index; at most 255).
    fmt : CompactFormat
    """

    def __init__(self, names: tuple[str, ...], fmt: CompactFormat) -> None:
        if len(names) > 255:
            raise ValueError("at most 255 vehicles")
        self.names = tuple(names)
        self.fmt = fmt

    def encode(self, msg: AgentMessage) -> bytes:
        """Serialise the pose columns of X (N+1, 6) and θ (N+1, 3 S) at the knots.

        Raises
        ------
        CompactError
            A column moves further from its value at k = 0 than 32767 quanta.
        """
        X, theta = np.asarray(msg.X, dtype=float), np.asarray(msg.theta, dtype=float)
        stages = X.shape[0]
        cols = np.concatenate([X[:, 0:POSE_COLUMNS], theta], axis=1)
        idx = knots(stages, self.fmt.stride)
        base = cols[0].astype("<f4")
        q = np.round((cols[idx] - base.astype(float)) / _quanta(self.fmt, theta.shape[1]))
        if not np.all(np.isfinite(q)) or np.max(np.abs(q)) > INT16_MAX:
            raise CompactError(f"the trajectory of {msg.sender} leaves the quantisation range of its message")
        header = _HEADER.pack(
            COMPACT_VERSION,
            self.names.index(msg.sender),
            msg.sample,
            msg.round,
            stages,
            int(msg.success),
            self.fmt.stride,
            cols.shape[1],
        )
        body = b"".join(
            base[j : j + 1].tobytes() + q[:, j].astype("<i2").tobytes() for j in range(cols.shape[1])
        )
        return header + body

    def decode(self, data: bytes) -> AgentMessage:
        """Rebuild the message: every stage by linear interpolation, velocities from the rebuilt pose."""
        if len(data) < _HEADER.size:
            raise CompactError("truncated compact message")
        version, sender, sample, rnd, stages, success, stride, ncols = _HEADER.unpack_from(data)
        if version != COMPACT_VERSION:
            raise CompactError(f"unsupported compact message version {version}")
        if sender >= len(self.names) or stride < 1 or ncols <= POSE_COLUMNS or stages < 1:
            raise CompactError("compact message header out of range")
        idx = knots(stages, stride)
        if len(data) != _HEADER.size + ncols * (4 + 2 * idx.size):
            raise CompactError("compact message has the wrong length")
        quanta = _quanta(self.fmt, ncols - POSE_COLUMNS)
        cols = np.empty((stages, ncols))
        offset = _HEADER.size
        k = np.arange(stages)
        for j in range(ncols):
            base = float(np.frombuffer(data, dtype="<f4", count=1, offset=offset)[0])
            q = np.frombuffer(data, dtype="<i2", count=idx.size, offset=offset + 4).astype(float)
            cols[:, j] = np.interp(k, idx, base + q * quanta[j])
            offset += 4 + 2 * idx.size
        X = np.empty((stages, NX))
        X[:, 0:POSE_COLUMNS] = cols[:, 0:POSE_COLUMNS]
        X[:, POSE_COLUMNS:] = body_velocities(cols[:, 0:POSE_COLUMNS], self.fmt.dt)
        return AgentMessage(
            sender=self.names[sender],
            sample=sample,
            round=rnd,
            X=X,
            theta=cols[:, POSE_COLUMNS:].copy(),
            success=bool(success),
        )
