"""Thruster geometry: axes, configuration matrix and its inverse, body wrench, BlueROV2 layouts (spec 03, 07).

Each thruster j sits at ``p_j`` (body frame {b}, relative to the body origin = CoM) and pushes along the unit
axis ``t_j``. Its column of the 6 x n configuration matrix is ``[t_j ; p_j x t_j]`` and the body wrench of the
thrusts ``tau_j`` is ``tau_b = B tau = sum_j [t_j tau_j ; p_j x t_j tau_j]`` (spec 03, "Geometry").

Positions and axes are NumPy constants of the parameter sets; the functions that take ``ops`` build CasADi
graphs in the PWMs and velocities.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from murkit.backend import Array, Ops
from murkit.errors import ParameterError
from murkit.propulsion.params import PropellerMap, StaticPwmMap, ThrusterParams
from murkit.propulsion.power_law import PowerLawMap
from murkit.propulsion.thrust import command_size, thrust_command, thrust_from_command

#: Horizontal thrusters of the BlueROV2 (standard and Heavy): positions in {b} relative to the body origin, m.
#: They reproduce the spec-07 configuration matrix (columns 1-4). The matrix fixes each position only up to a
#: shift along its axis; these values take the point spec 07 quotes for thruster 1, (0.156, 0.111, 0.085) m,
#: and the others by the table's mirror symmetry (all lie on the matrix's lines of action).
_BLUEROV2_HORIZONTAL_POSITIONS = (
    (0.156, 0.111, 0.085),
    (0.156, -0.111, 0.085),
    (-0.156, 0.111, 0.085),
    (-0.156, -0.111, 0.085),
)
#: Horizontal axes at +-45 deg (azimuths 45, -45, -135, 135 deg; ``0.707`` in spec 07 is 1/sqrt 2).
_BLUEROV2_HORIZONTAL_DIRECTIONS = (
    (1.0, -1.0, 0.0),
    (1.0, 1.0, 0.0),
    (-1.0, -1.0, 0.0),
    (-1.0, 1.0, 0.0),
)
#: Heavy vertical thrusters (spec 07 columns 5-8): (x, y) from the K and M rows, z = 0 (the minimal-norm
#: point; the matrix cannot fix z for a vertical axis). Axis signs as in the Z row (they encode propeller
#: handedness).
_HEAVY_VERTICAL_POSITIONS = (
    (0.12, 0.218, 0.0),
    (0.12, -0.218, 0.0),
    (-0.12, 0.218, 0.0),
    (-0.12, -0.218, 0.0),
)
_HEAVY_VERTICAL_DIRECTIONS = ((0.0, 0.0, -1.0), (0.0, 0.0, 1.0), (0.0, 0.0, 1.0), (0.0, 0.0, -1.0))
#: Standard BlueROV2 vertical thrusters: **assumed** (not in the source) on the side panels at x = 0, y =
#: +-0.11 m, z = 0, with the handedness pattern of the Heavy's front pair (starboard -z, port +z).
_STANDARD_VERTICAL_POSITIONS = ((0.0, 0.11, 0.0), (0.0, -0.11, 0.0))
_STANDARD_VERTICAL_DIRECTIONS = ((0.0, 0.0, -1.0), (0.0, 0.0, 1.0))


class LinesOfAction(NamedTuple):
    """Thruster positions and axes recovered from a configuration matrix (:func:`lines_of_action`).

    Attributes
    ----------
    positions : (n, 3) array
        A point on each thruster's line of action in {b}, m.
    directions : (n, 3) array
        Unit thrust axes in {b}.
    axial_moment : (n,) array
        Moment about the thruster's own axis per newton of thrust, m (``t_j . m_j``); no position produces it
        (e.g. a propeller reaction torque written into the matrix), so it is reported rather than lost.
    """

    positions: np.ndarray
    directions: np.ndarray
    axial_moment: np.ndarray


def direction_from_angles(ops: Ops, elevation: Array, azimuth: Array) -> Array:
    """Compute the thrust axis ``t = [cos a cos b, -cos a sin b, sin a]`` from elevation, azimuth (spec 03).

    Same formula as :meth:`ThrusterParams.direction_from_angles`, for either backend.

    Parameters
    ----------
    ops : backend
    elevation : scalar
        Elevation angle a, rad (positive: axis tilted towards +z, i.e. down in {b}).
    azimuth : scalar
        Azimuth angle b, rad (positive: axis turned towards -y, i.e. port).

    Returns
    -------
    (3,) array
        Unit axis in {b}.
    """
    ca_, sa = ops.cos(elevation), ops.sin(elevation)
    return ops.vec([ca_ * ops.cos(azimuth), -ca_ * ops.sin(azimuth), sa])


def angles_from_direction(direction: Array) -> tuple[float, float]:
    """Elevation and azimuth of a thrust axis, the inverse of :func:`direction_from_angles` (NumPy).

    Parameters
    ----------
    direction : (3,) array
        Thrust axis in {b} (normalised here).

    Returns
    -------
    elevation : float
        rad, in [-pi/2, pi/2].
    azimuth : float
        rad, in (-pi, pi] (0 for a vertical axis, where it is undefined).
    """
    t = np.asarray(direction, dtype=float).reshape(3)
    t = t / np.linalg.norm(t)
    elevation = float(np.arcsin(np.clip(t[2], -1.0, 1.0)))
    azimuth = float(np.arctan2(-t[1], t[0])) if np.hypot(t[0], t[1]) > 1e-12 else 0.0
    return elevation, azimuth


def configuration_matrix(thrusters: Sequence[ThrusterParams]) -> np.ndarray:
    """Thruster configuration matrix ``B = [t_j ; p_j x t_j]`` (spec 03, "Geometry").

    Parameters
    ----------
    thrusters : sequence of ThrusterParams
        n thrusters (positions in {b} relative to the CoM, m).

    Returns
    -------
    (6, n) array
        Rows X, Y, Z (N per N of thrust) and K, M, N (N m per N); column j belongs to thruster j.
    """
    if len(thrusters) == 0:
        raise ParameterError("a configuration matrix needs at least one thruster", key="thrusters")
    t = np.array([th.direction for th in thrusters])
    p = np.array([th.position for th in thrusters])
    B: np.ndarray = np.vstack([t.T, np.cross(p, t).T])
    return B


def lines_of_action(B: Array, offsets: Array | None = None) -> LinesOfAction:
    """Recover thruster positions and axes from a configuration matrix (inverse of ``configuration_matrix``).

    Column j = ``[f_j ; m_j]``: the axis is ``t_j = f_j / |f_j|`` and, with ``m_j`` scaled by the same factor,
    the point on the line of action closest to the origin is ``p0_j = t_j x m_j`` (``t x m / |t|^2`` for the
    raw column). **Not unique**: every ``p0_j + s t_j`` has the same column, so the matrix determines the line
    of action but not where on it the thruster sits; ``offsets[j] = s_j`` (m, along ``t_j``) picks the point.
    Any moment along the axis (``t_j . m_j``) is not reproducible by a position and is returned as
    ``axial_moment``.

    Parameters
    ----------
    B : (6, n) array
        Configuration matrix (force rows first).
    offsets : (n,) array, optional
        Signed distances along each axis from the minimal-norm point, m (default zeros).

    Returns
    -------
    LinesOfAction
        ``positions`` (n, 3) m, ``directions`` (n, 3), ``axial_moment`` (n,) m.
    """
    mat = np.asarray(B, dtype=float)
    if mat.ndim != 2 or mat.shape[0] != 6 or not np.all(np.isfinite(mat)):
        raise ParameterError("a configuration matrix must be a finite 6 x n array", key="configuration")
    n = mat.shape[1]
    s = np.zeros(n) if offsets is None else np.asarray(offsets, dtype=float).reshape(-1)
    if s.shape != (n,):
        raise ParameterError(f"'offsets' must have {n} entries", key="offsets")
    f = mat[0:3, :].T
    m = mat[3:6, :].T
    norm = np.linalg.norm(f, axis=1)
    if np.any(norm < 1e-12):
        bad = int(np.argmin(norm))
        raise ParameterError(f"column {bad + 1} has no force part: no line of action", key="configuration")
    t = f / norm[:, None]
    m_unit = m / norm[:, None]
    p0 = np.cross(t, m_unit)
    positions = p0 + s[:, None] * t
    axial = np.einsum("ij,ij->i", t, m_unit)
    return LinesOfAction(positions=positions, directions=t, axial_moment=axial)


def shift_origin(thrusters: Sequence[ThrusterParams], r_g: Array) -> tuple[ThrusterParams, ...]:
    """Express thruster positions relative to a new body origin at ``r_g`` (e.g. the CoM; spec 07).

    ``p_j' = p_j - r_g``; axes are unchanged (the frames are parallel). Use it when a layout is given about a
    body origin that is not the CoM (BlueROV2 Heavy, Wu 2018: ``r_g = [0, 0, 0.02]`` m).

    Parameters
    ----------
    thrusters : sequence of ThrusterParams
        Positions relative to the old origin, m.
    r_g : (3,) array
        New origin (CoM) in the old body frame, m.

    Returns
    -------
    tuple of ThrusterParams
        The same thrusters with shifted positions.
    """
    shift = np.asarray(r_g, dtype=float).reshape(-1)
    if shift.shape != (3,) or not np.all(np.isfinite(shift)):
        raise ParameterError("'r_g' must be 3 finite numbers", key="r_g")
    return tuple(dataclasses.replace(th, position=th.position - shift) for th in thrusters)


def inflow_speeds(ops: Ops, nu: Array, v_c_b: Array, thrusters: Sequence[ThrusterParams]) -> Array:
    """Axial inflow of each thruster, ``u_a,j = t_j^T (v + omega x p_j - v_c_b)`` (spec 03).

    Since ``t . (omega x p) = omega . (p x t)``, all inflows together are ``B^T [v - v_c_b ; omega]`` with the
    configuration matrix B: the inflow is the velocity relative to the water projected on each column.

    Parameters
    ----------
    ops : backend
    nu : (6,) array
        Body velocity ``[v_nb_b, omega_nb_b]``, m/s and rad/s.
    v_c_b : (3,) array
        Current velocity expressed in {b}, m/s.
    thrusters : sequence of ThrusterParams
        Positions and axes.

    Returns
    -------
    (n,) array
        Inflow speed along each axis, m/s (positive when the thruster advances along its axis).
    """
    B_T = ops.mat(configuration_matrix(thrusters).T.tolist())
    nu_r = ops.vec([nu[0:3] - v_c_b, nu[3:6]])
    return B_T @ nu_r


def thruster_thrusts(
    ops: Ops,
    pwm_us: Array,
    nu: Array,
    v_c_b: Array,
    thrusters: Sequence[ThrusterParams],
    rho: float,
    voltage_V: Array | float | None = None,
) -> Array:
    """Thrust of each thruster from its PWM and its axial inflow (spec 03, whole chain; static).

    When all thrusters share one thrust model (the usual case) the chain is evaluated once on the vector.
    The module's supply voltage reaches the voltage-dependent maps (:class:`PowerLawMap`); the source's
    laws have no voltage dependence and ignore it.

    Parameters
    ----------
    ops : backend
    pwm_us : (n,) array
        Commands, us (not clamped here; saturate before calling).
    nu : (6,) array
        Body velocity, m/s and rad/s.
    v_c_b : (3,) array
        Current velocity in {b}, m/s.
    thrusters : sequence of ThrusterParams
        Layout and thrust models.
    rho : float
        Water density, kg/m^3.
    voltage_V : float or CasADi scalar, optional
        Supply voltage of the module, V (default each map's nominal voltage).

    Returns
    -------
    (n,) array
        Thrusts along the axes, N.
    """
    commands = thruster_commands(ops, pwm_us, thrusters, rho, voltage_V)
    return thrusts_from_commands(ops, commands, nu, v_c_b, thrusters)


def _shared_model(thrusters: Sequence[ThrusterParams]) -> bool:
    """Whether all thrusters share one thrust model (the chain is then evaluated once on the vector)."""
    model = thrusters[0].model
    return all(th.model == model for th in thrusters)


def thruster_commands(
    ops: Ops,
    pwm_us: Array,
    thrusters: Sequence[ThrusterParams],
    rho: float,
    voltage_V: Array | float | None = None,
) -> Array:
    """The command-only part of every thruster's thrust, stacked in one vector (decision 026).

    :func:`murkit.propulsion.thrust.thrust_command` of each thruster: with one shared model its entries
    for all thrusters, entry after entry (``[omega (n); quadratic (n); loss (n)]`` for the propeller map),
    else thruster after thruster. It depends on the PWMs and the supply voltage only, so a simulation step
    evaluates it once; :func:`thrusts_from_commands` completes the thrust at each stage's inflow.

    Parameters
    ----------
    ops : backend
    pwm_us : (n,) array
        Commands, us.
    thrusters : sequence of ThrusterParams
        Layout and thrust models.
    rho : float
        Water density, kg/m^3.
    voltage_V : float or CasADi scalar, optional
        Supply voltage of the module, V.

    Returns
    -------
    (sum_j command_size(model_j),) array
    """
    if _shared_model(thrusters):
        return ops.vec(list(thrust_command(ops, pwm_us, thrusters[0].model, rho, voltage_V)))
    return ops.vec(
        [
            c
            for j, th in enumerate(thrusters)
            for c in thrust_command(ops, pwm_us[j], th.model, rho, voltage_V)
        ]
    )


def commands_size(thrusters: Sequence[ThrusterParams]) -> int:
    """Length of :func:`thruster_commands` for a layout."""
    return sum(command_size(th.model) for th in thrusters)


def thrusts_from_commands(
    ops: Ops, commands: Array, nu: Array, v_c_b: Array, thrusters: Sequence[ThrusterParams]
) -> Array:
    """Thrust of each thruster from :func:`thruster_commands` and its axial inflow (spec 03).

    Parameters
    ----------
    ops : backend
    commands : (commands_size(thrusters),) array
        From :func:`thruster_commands`.
    nu : (6,) array
        Body velocity, m/s and rad/s.
    v_c_b : (3,) array
        Current velocity in {b}, m/s.
    thrusters : sequence of ThrusterParams
        Layout and thrust models.

    Returns
    -------
    (n,) array
        Thrusts along the axes, N.
    """
    u_a = inflow_speeds(ops, nu, v_c_b, thrusters)
    n = len(thrusters)
    if _shared_model(thrusters):
        model = thrusters[0].model
        parts = [commands[k * n : (k + 1) * n] for k in range(command_size(model))]
        return thrust_from_command(ops, parts, u_a, model)
    out, off = [], 0
    for j, th in enumerate(thrusters):
        k = command_size(th.model)
        out.append(thrust_from_command(ops, [commands[off + e] for e in range(k)], u_a[j], th.model))
        off += k
    return ops.vec(out)


def wrench_from_thrusts(ops: Ops, thrusts: Array, thrusters: Sequence[ThrusterParams]) -> Array:
    """Body wrench ``tau_b = sum_j [t_j tau_j ; p_j x t_j tau_j] = B tau`` (spec 03, "Geometry").

    Parameters
    ----------
    ops : backend
    thrusts : (n,) array
        Thrusts, N.
    thrusters : sequence of ThrusterParams
        Layout.

    Returns
    -------
    (6,) array
        Force (N) and moment about the CoM (N m) in {b}.
    """
    return ops.mat(configuration_matrix(thrusters).tolist()) @ thrusts


def thruster_wrench(
    ops: Ops, pwm_us: Array, nu: Array, v_c_b: Array, thrusters: Sequence[ThrusterParams], rho: float
) -> Array:
    """Body wrench of all thrusters of a module from PWMs and motion (spec 03).

    :func:`thruster_thrusts` (with inflow ``u_a,j = t_j^T (v + omega x p_j - v_c_b)``) followed by
    :func:`wrench_from_thrusts`.

    Parameters
    ----------
    ops : backend
    pwm_us : (n,) array
        Commands, us.
    nu : (6,) array
        Body velocity, m/s and rad/s.
    v_c_b : (3,) array
        Current velocity in {b}, m/s.
    thrusters : sequence of ThrusterParams
        Layout and thrust models.
    rho : float
        Water density, kg/m^3.

    Returns
    -------
    (6,) array
        Force (N) and moment about the CoM (N m) in {b}.
    """
    return wrench_from_thrusts(ops, thruster_thrusts(ops, pwm_us, nu, v_c_b, thrusters, rho), thrusters)


def _layout(
    positions: Sequence[Sequence[float]],
    directions: Sequence[Sequence[float]],
    model: PropellerMap | StaticPwmMap | PowerLawMap | None,
    pwm_min_us: float,
    pwm_max_us: float,
) -> tuple[ThrusterParams, ...]:
    mdl = PropellerMap() if model is None else model
    return tuple(
        ThrusterParams(
            name=f"t{k + 1}",
            position=np.array(p),
            direction=np.array(d),
            model=mdl,
            pwm_min_us=pwm_min_us,
            pwm_max_us=pwm_max_us,
        )
        for k, (p, d) in enumerate(zip(positions, directions, strict=True))
    )


def heavy_layout(
    model: PropellerMap | StaticPwmMap | PowerLawMap | None = None,
    *,
    pwm_min_us: float = 1100.0,
    pwm_max_us: float = 1900.0,
) -> tuple[ThrusterParams, ...]:
    """Build the BlueROV2 Heavy layout: four horizontal thrusters at +-45 deg, four vertical ones (spec 07).

    Positions are relative to the body origin of the spec-07 matrix (shift them with :func:`shift_origin`
    for a preset whose CoM is elsewhere). :func:`configuration_matrix` of this layout reproduces the spec-07
    table to its printed precision; column signs (propeller handedness) are kept.

    Parameters
    ----------
    model : PropellerMap or StaticPwmMap, optional
        Thrust model of every thruster (default: ``PropellerMap()``, the T200 maps of table P6 with symmetric
        reverse thrust; pass ``PropellerMap(reverse_ratio=0.7)`` for the T200's weaker reverse).
    pwm_min_us, pwm_max_us : float
        Command limits, us.

    Returns
    -------
    tuple of 8 ThrusterParams
        Named ``t1`` ... ``t8`` in the column order of spec 07.
    """
    return _layout(
        _BLUEROV2_HORIZONTAL_POSITIONS + _HEAVY_VERTICAL_POSITIONS,
        _BLUEROV2_HORIZONTAL_DIRECTIONS + _HEAVY_VERTICAL_DIRECTIONS,
        model,
        pwm_min_us,
        pwm_max_us,
    )


def standard_layout(
    model: PropellerMap | StaticPwmMap | PowerLawMap | None = None,
    *,
    pwm_min_us: float = 1100.0,
    pwm_max_us: float = 1900.0,
) -> tuple[ThrusterParams, ...]:
    """Build the standard BlueROV2 layout: the Heavy's four horizontal thrusters, two vertical ones (spec 07).

    The vertical positions are an **assumption** (the source does not give them): x = 0, y = +-0.11 m, z = 0
    relative to the body origin (on the side panels, level with the origin), axes -z (starboard, ``t5``) and
    +z (port, ``t6``), the handedness pattern of the Heavy's front vertical pair. With x = 0 the verticals
    give no pitch moment, so this layout's configuration matrix has rank 5 (pitch moment is tied to surge
    force through the horizontal thrusters' height).

    Parameters
    ----------
    model : PropellerMap or StaticPwmMap, optional
        Thrust model of every thruster (default ``PropellerMap()``).
    pwm_min_us, pwm_max_us : float
        Command limits, us.

    Returns
    -------
    tuple of 6 ThrusterParams
        ``t1`` ... ``t4`` horizontal (as in :func:`heavy_layout`), ``t5``, ``t6`` vertical.
    """
    return _layout(
        _BLUEROV2_HORIZONTAL_POSITIONS + _STANDARD_VERTICAL_POSITIONS,
        _BLUEROV2_HORIZONTAL_DIRECTIONS + _STANDARD_VERTICAL_DIRECTIONS,
        model,
        pwm_min_us,
        pwm_max_us,
    )
