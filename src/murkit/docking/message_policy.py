"""What a docking agent sends over a slow link and how it uses old news (issue 18, item 2).

*Send less*: the message encoding (:mod:`murkit.docking.compact`) and event-triggered sending: a vehicle
transmits a round's plan only when its pose prediction moved by more than ``send_threshold_m`` (positions, m;
headings count at 1 m per rad) from what it last transmitted, compared stage by stage after shifting the old
one to the current sample, never sooner than ``min_interval_s`` after its last transmission, and always once
``max_interval_s`` has passed (a heartbeat).

*Predict more*: every message carries the sample it was computed at; a receiver shifts a neighbour's
trajectory forward to its own sample (:func:`predict_forward`), and :class:`StalePolicy` scales the
multiplier step of the constraints that use a neighbour's data by how old they are: the full step up to
``fresh_s``, ``fresh_s / age`` beyond it (damped), none beyond ``max_age_s`` (frozen). A frozen multiplier
keeps its value, so the last negotiated price stands until fresh data arrive. ``update_on: new_data`` steps
the multipliers once per received message rather than every round on the same old data.
``neighbour_consensus: rebuilt`` takes a neighbour's consensus pose from its shifted pose and the receiver's
own multipliers (:mod:`murkit.docking.neighbour_consensus`) rather than from the old message.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from murkit.docking.dmpc import AgentMessage


@dataclass(frozen=True, kw_only=True, slots=True)
class StalePolicy:
    """Multiplier steps against the age of a neighbour's data.

    Parameters
    ----------
    fresh_s : float
        Age up to which the full step is taken, s.
    max_age_s : float or None
        Age beyond which the multipliers that use the data are frozen, s (None: never frozen).
    """

    fresh_s: float
    max_age_s: float | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.fresh_s) and self.fresh_s >= 0.0):
            raise ValueError("fresh_s must be a non-negative finite number")
        if self.max_age_s is not None and not (
            math.isfinite(self.max_age_s) and self.max_age_s >= self.fresh_s
        ):
            raise ValueError("max_age_s must be finite and at least fresh_s")

    def gain(self, age_s: float) -> float:
        """Factor on the multiplier step for data ``age_s`` seconds old: 1, ``fresh_s / age``, or 0."""
        if self.max_age_s is not None and age_s > self.max_age_s:
            return 0.0
        if age_s <= self.fresh_s:
            return 1.0
        return self.fresh_s / age_s


@dataclass(frozen=True, kw_only=True, slots=True)
class MessageOptions:
    """The ``message`` section of a network file beyond ``precision`` and ``fields``.

    Parameters
    ----------
    encoding : {"raw", "compact"}
        ``raw``: the float64/float32 layouts of :mod:`murkit.docking.agents.wire`; ``compact``: decimated and
        quantised poses (:mod:`murkit.docking.compact`).
    stride : int
        Compact: stages between knots.
    quantum_m, quantum_rad : float
        Compact: resolution of positions (m) and angles (rad).
    send_threshold_m : float
        Event trigger: transmit when the prediction moved more than this (m; rad count as m); 0: every round.
    min_interval_s : float
        Least simulated time between two transmissions of a vehicle, s (0: no limit).
    max_interval_s : float or None
        Transmit at least this often whatever the trigger says, s (None: no heartbeat).
    stale : StalePolicy or None
        Multiplier steps against the data's age (None: the full step whatever the age, today's behaviour).
    update_on : {"every_round", "new_data"}
        Step the multipliers on a neighbour's newest data in every round (today) or only in the round it
        arrived (one step per message).
    neighbour_consensus : {"sent", "rebuilt"}
        The neighbour's consensus sequence in the consensus multipliers' step: as sent (today), or rebuilt
        from its predicted pose and the receiver's own multipliers
        (:mod:`murkit.docking.neighbour_consensus`), so the step never uses a multiplier a second old.
    """

    encoding: str = "raw"
    stride: int = 1
    quantum_m: float = 1e-3
    quantum_rad: float = 1e-3
    send_threshold_m: float = 0.0
    min_interval_s: float = 0.0
    max_interval_s: float | None = None
    stale: StalePolicy | None = None
    update_on: str = "every_round"
    neighbour_consensus: str = "sent"

    @property
    def triggered(self) -> bool:
        """Whether any sending rule differs from "every round"."""
        return self.send_threshold_m > 0.0 or self.min_interval_s > 0.0


def predict_forward(msg: AgentMessage, stages: int) -> AgentMessage:
    """The message's trajectories shifted ``stages`` stages forward, the last stage held (``stages >= 0``).

    A plan computed ``n`` samples ago predicts the neighbour at the receiver's sample in its stage ``n``; beyond
    its horizon the plan's last stage (where the MPC brings the vehicle to rest) is the best prediction. The
    message keeps its own ``sample`` stamp, so the receiver still knows how old the data are.
    """
    if stages <= 0:
        return msg
    X, theta = np.asarray(msg.X), np.asarray(msg.theta)
    m = min(stages, X.shape[0] - 1)
    Xs = np.concatenate([X[m:], np.repeat(X[-1:], m, axis=0)], axis=0)
    Ts = np.concatenate([theta[m:], np.repeat(theta[-1:], m, axis=0)], axis=0)
    return AgentMessage(
        sender=msg.sender, sample=msg.sample, round=msg.round, X=Xs, theta=Ts, success=msg.success
    )


def prediction_change(new: AgentMessage, old: AgentMessage) -> float:
    """Largest stage-wise change of pose and consensus between ``new`` and ``old`` shifted to new's sample.

    Positions in m, angles in rad counted as m (the event trigger's measure).
    """
    past = predict_forward(old, new.sample - old.sample)
    dx = np.max(np.abs(np.asarray(new.X)[:, 0:3] - np.asarray(past.X)[:, 0:3]))
    dth = np.max(np.abs(np.asarray(new.theta) - np.asarray(past.theta)))
    return float(max(dx, dth))
