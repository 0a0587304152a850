"""Rotations, quaternions and Euler-angle transforms (spec 01, kinematics): pure math on either backend."""

from murkit.kinematics.rotations import (
    J_q,
    R_from_euler,
    R_from_quat,
    T_euler,
    T_q,
    euler_from_quat,
    quat_conj,
    quat_from_euler,
    quat_mult,
    quat_normalize,
    quat_rate,
    skew,
)

__all__ = [
    "J_q",
    "R_from_euler",
    "R_from_quat",
    "T_euler",
    "T_q",
    "euler_from_quat",
    "quat_conj",
    "quat_from_euler",
    "quat_mult",
    "quat_normalize",
    "quat_rate",
    "skew",
]
