"""Drawing geometry of the figures and the HTML report: camera cones, module boxes, replay framing, sampling.

Frames: NED world {n}; module body {b}; ``R_nb`` from :func:`murkit.kinematics.rotations.R_from_quat`.
The North–East plots put East on the horizontal axis and North on the vertical one (a map).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from murkit.backend import NUMPY
from murkit.kinematics.rotations import R_from_quat
from murkit.report.result_data import Camera, ModuleTrack, ResultData

CONE_SNAPSHOTS: int = 5
"""Camera cones drawn per camera on the North–East plots (figure and HTML), spread evenly over the run."""

CONE_ARC_POINTS: int = 16
"""Points on the far arc of a drawn camera cone."""

CONE_TARGET_MARGIN: float = 1.15
"""A cone whose target is known reaches this many times the target distance (the target lies inside it)."""

CONE_DEFAULT_LENGTHS: float = 3.0
"""Without a known target, a cone is this many module lengths long."""

CONE_MIN_LENGTH_M: float = 0.3
"""Shortest cone drawn, m (so a cone stays visible when the target is almost reached)."""


def camera_cone_ne(
    p_ne: np.ndarray, psi: float, mounting_angle: float, half_angle: float, length: float
) -> np.ndarray:
    """Polygon of a horizontal camera cone in the North–East plane.

    The camera axis points along ``psi + mounting_angle`` (heading measured from North towards East, rad); the
    cone spans ``±half_angle`` about it and is closed by an arc at ``length``.

    Parameters
    ----------
    p_ne : (2,) ndarray
        Apex (the vehicle position), North and East, m.
    psi : float
        Vehicle yaw, rad.
    mounting_angle : float
        Camera axis relative to body x about body z, rad.
    half_angle : float
        Half the field of view, rad.
    length : float
        Cone length, m.

    Returns
    -------
    (CONE_ARC_POINTS + 2, 2) ndarray
        Vertices ``[N, E]`` (m): apex, arc from ``axis - half_angle`` to ``axis + half_angle``, apex again.
    """
    axis = psi + mounting_angle
    angles = np.linspace(axis - half_angle, axis + half_angle, CONE_ARC_POINTS)
    arc = np.column_stack([np.cos(angles), np.sin(angles)]) * length + np.asarray(p_ne, dtype=float)
    apex = np.asarray(p_ne, dtype=float)[None, :]
    return np.vstack([apex, arc, apex])


def cone_length(data: ResultData, cam: Camera, k: int) -> float:
    """Length to draw camera ``cam``'s cone at sample ``k``, m.

    :data:`CONE_TARGET_MARGIN` times the horizontal distance to the target when the target is a module or
    object of the folder, else :data:`CONE_DEFAULT_LENGTHS` times the vehicle's length; never below
    :data:`CONE_MIN_LENGTH_M`.
    """
    vehicle = data.module(cam.vehicle)
    p = vehicle.p_nb_n[k, :2]
    target_ne: np.ndarray | None = None
    if cam.target is not None and cam.target in data.module_names:
        target_ne = data.module(cam.target).p_nb_n[k, :2]
    elif cam.target is not None and cam.target in data.objects:
        target_ne = np.asarray(data.objects[cam.target])
    if target_ne is not None:
        length = CONE_TARGET_MARGIN * float(np.linalg.norm(target_ne - p))
    else:
        length = CONE_DEFAULT_LENGTHS * vehicle.size[0]
    return max(length, CONE_MIN_LENGTH_M)


FRAMING_MARGIN: float = 1.2
"""The replay frames a sphere this many times the distance to the farthest hull corner (room for the labels and
most of the body axes, drawn 0.8 module lengths long)."""


def box_corners_n(p_nb_n: np.ndarray, q_nb: np.ndarray, size: tuple[float, float, float]) -> np.ndarray:
    """World corners of a module's box, ``p + R_nb c_b`` for ``c_b = (±l/2, ±w/2, ±h/2)``.

    Parameters
    ----------
    p_nb_n : (3,) ndarray
        Body origin in NED, m.
    q_nb : (4,) ndarray
        Unit quaternion body to NED, scalar first.
    size : (3,) tuple of float
        Length, width, height, m.

    Returns
    -------
    (8, 3) ndarray
        Corners in NED, m, in the order of :func:`box_corners_b`.
    """
    R_nb = np.asarray(R_from_quat(NUMPY, np.asarray(q_nb, dtype=float)))
    corners: np.ndarray = np.asarray(p_nb_n, dtype=float) + box_corners_b(size) @ R_nb.T
    return corners


def hull_corners_n(p_nb_n: np.ndarray, q_nb: np.ndarray, size: tuple[float, float, float]) -> np.ndarray:
    """:func:`box_corners_n` at every sample of a track.

    Parameters
    ----------
    p_nb_n : (N, 3) ndarray
        Body origins in NED, m.
    q_nb : (N, 4) ndarray
        Unit quaternions body to NED, scalar first.
    size : (3,) tuple of float
        Length, width, height, m.

    Returns
    -------
    (N, 8, 3) ndarray
        Corners in NED, m, corner order of :func:`box_corners_b`.
    """
    R_nb = np.asarray(R_from_quat(NUMPY, np.atleast_2d(np.asarray(q_nb, dtype=float))))
    c_b = box_corners_b(size)
    corners: np.ndarray = np.atleast_2d(np.asarray(p_nb_n, dtype=float))[:, None, :] + np.einsum(
        "nij,cj->nci", R_nb, c_b
    )
    return corners


@dataclass(frozen=True, kw_only=True, slots=True)
class ReplayFraming:
    """What the replay's two camera modes frame.

    Parameters
    ----------
    follow_radius : float
        Follow mode (the view centred on the centroid of the module origins at the shown frame): the largest
        distance of any hull corner from that frame's centroid over the run, times :data:`FRAMING_MARGIN`, m.
        A sphere of this radius about the centroid holds every hull at every frame, whatever the view angle.
    run_centre_n : (3,) ndarray
        Whole-run mode: centre of the axis-aligned bounding box of every hull corner over the run, NED, m.
    run_radius : float
        Half the diagonal of that box times :data:`FRAMING_MARGIN`, m.
    """

    follow_radius: float
    run_centre_n: np.ndarray
    run_radius: float


def replay_framing(tracks: Sequence[ModuleTrack], idx: np.ndarray) -> ReplayFraming:
    """Framing of the replay from the hulls at the shown samples ``idx``.

    The centroid is the mean of the module origins (equal weights: a result folder does not hold the masses).

    Parameters
    ----------
    tracks : sequence of ModuleTrack
        The modules (at least one), their boxes at ``size``.
    idx : (K,) ndarray of int
        Samples shown in the replay (at least one).

    Returns
    -------
    ReplayFraming
    """
    corners = np.concatenate(
        [hull_corners_n(m.p_nb_n[idx], m.q_nb[idx], m.size) for m in tracks], axis=1
    )  # (K, 8 * modules, 3)
    centroid = np.mean([m.p_nb_n[idx] for m in tracks], axis=0)  # (K, 3)
    follow = float(np.max(np.linalg.norm(corners - centroid[:, None, :], axis=2)))
    lo, hi = corners.min(axis=(0, 1)), corners.max(axis=(0, 1))
    return ReplayFraming(
        follow_radius=FRAMING_MARGIN * follow,
        run_centre_n=(lo + hi) / 2.0,
        run_radius=FRAMING_MARGIN * 0.5 * float(np.linalg.norm(hi - lo)),
    )


def box_corners_b(size: tuple[float, float, float]) -> np.ndarray:
    """Corners of a box centred on the body origin, body frame, m; corner ``i`` has signs from bits of ``i``.

    Bit 0 sets the sign of x, bit 1 of y, bit 2 of z (set bit: positive), the order ``replay.js`` uses.

    Returns
    -------
    (8, 3) ndarray
    """
    half = np.asarray(size, dtype=float) / 2.0
    signs = np.array([[1 if (i >> b) & 1 else -1 for b in range(3)] for i in range(8)], dtype=float)
    return np.asarray(signs * half, dtype=float)


def downsample_indices(n: int, cap: int) -> np.ndarray:
    """At most ``cap`` evenly spread sample indices out of ``n``, always the first and the last.

    Parameters
    ----------
    n : int
        Number of samples.
    cap : int
        Largest number of indices returned (at least 2).

    Returns
    -------
    (min(n, cap),) ndarray of int
        Strictly increasing indices.
    """
    if n <= cap:
        return np.arange(n)
    return np.unique(np.round(np.linspace(0, n - 1, cap)).astype(int))


def snapshot_indices(n: int, count: int) -> np.ndarray:
    """``count`` sample indices spread evenly from the first to the last (for cone snapshots).

    Returns
    -------
    (<= count,) ndarray of int
    """
    if n == 0:
        return np.zeros(0, dtype=int)
    return np.unique(np.round(np.linspace(0, n - 1, max(count, 1))).astype(int))
