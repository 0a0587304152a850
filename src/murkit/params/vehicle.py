"""Frozen, validated parameter sets of one module (a vehicle or a passive body) and of the environment.

Conventions (spec 01, 06; ``docs/notation.md``): SI units; body origin at the centre of mass (``r_g = 0``);
hydrodynamic coefficients stored as **positive magnitudes** in the order surge, sway, heave, roll, pitch, yaw
(Fossen's ``X_udot = -5.5`` is stored as ``5.5``). Presets that use another body origin are converted on loading.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from murkit.errors import ParameterError

DOF_NAMES: tuple[str, ...] = ("surge", "sway", "heave", "roll", "pitch", "yaw")
ADDED_MASS_NAMES: tuple[str, ...] = ("X_udot", "Y_vdot", "Z_wdot", "K_pdot", "M_qdot", "N_rdot")
LINEAR_DAMPING_NAMES: tuple[str, ...] = ("X_u", "Y_v", "Z_w", "K_p", "M_q", "N_r")
QUADRATIC_DAMPING_NAMES: tuple[str, ...] = ("X_uabsu", "Y_vabsv", "Z_wabsw", "K_pabsp", "M_qabsq", "N_rabsr")

#: Eigenvalue floor (relative to the largest) below which a mass matrix counts as not positive definite.
SPD_RELATIVE_TOLERANCE = 1e-12
#: Slack of the triangle inequality of principal moments, relative to the largest moment. Equality holds for a
#: planar body (a thin plate, ``I_z = I_x + I_y``), and tabulated moments rounded to three significant digits
#: are each off by up to 0.5 %: the shipped bracket (a plate, table P5 geometry) exceeds it by 0.05 % after
#: rounding. 1 % admits that and still refuses a typo or a swapped axis, which are off by far more.
TRIANGLE_RELATIVE_TOLERANCE = 1e-2


def _vector(name: str, value: Any, n: int) -> np.ndarray:
    arr = np.array(value, dtype=float).reshape(-1)
    if arr.shape != (n,):
        raise ParameterError(f"'{name}' must have {n} entries, got {arr.size}", key=name)
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"'{name}' contains NaN or Inf", key=name)
    arr.setflags(write=False)
    return arr


def _check_spd(name: str, matrix: np.ndarray, key: str | None) -> None:
    if not np.allclose(matrix, matrix.T, rtol=0.0, atol=1e-12 * max(1.0, float(np.abs(matrix).max()))):
        raise ParameterError(f"'{name}' must be symmetric", key=key)
    eig = np.linalg.eigvalsh(matrix)
    if eig.min() <= 0.0:
        raise ParameterError(
            f"'{name}' must be positive definite (smallest eigenvalue {eig.min():.3g})", key=key
        )
    if eig.min() <= SPD_RELATIVE_TOLERANCE * eig.max():
        raise ParameterError(
            f"'{name}' must be positive definite to working precision: its smallest eigenvalue "
            f"{eig.min():.3g} is below {SPD_RELATIVE_TOLERANCE:g} times its largest {eig.max():.3g} "
            "(numerically singular; are the units SI?)",
            key=key,
        )


def check_rigid_body_inertia(inertia: np.ndarray, *, key: str = "inertia") -> None:
    """Refuse principal moments that no rigid body has: the triangle inequality ``I_1 <= I_2 + I_3``.

    For any mass distribution ``I_x + I_y - I_z = 2 * integral(z^2 dm) >= 0`` in the principal frame (and
    cyclically), so the largest principal moment is at most the sum of the other two; equality holds for a
    planar body. Checked on the eigenvalues of the tensor, so a rotated (full) matrix is judged alike; slack
    :data:`TRIANGLE_RELATIVE_TOLERANCE` times the largest moment (spec 01, rigid-body inertia ``I_g``).

    Parameters
    ----------
    inertia : (3, 3) array
        Symmetric positive definite inertia tensor about the CoM in {b}, kg m^2.
    key : str
        Key named by the error.

    Raises
    ------
    ParameterError
        When the largest principal moment exceeds the sum of the other two.
    """
    moments = np.sort(np.linalg.eigvalsh(np.asarray(inertia, dtype=float)))
    excess = float(moments[2] - moments[0] - moments[1])
    if excess > TRIANGLE_RELATIVE_TOLERANCE * float(moments[2]):
        raise ParameterError(
            f"'inertia' has principal moments {', '.join(f'{m:.4g}' for m in moments)} kg m^2: the largest "
            f"exceeds the sum of the other two by {excess:.3g}, which no rigid body can (I1 <= I2 + I3 for any "
            "mass distribution); check the values and their axes",
            key=key,
        )


@dataclass(frozen=True, kw_only=True, slots=True)
class Environment:
    """Water and gravity.

    Attributes
    ----------
    g : float
        Gravitational acceleration, m/s^2.
    rho : float
        Water density, kg/m^3 (fresh 1000, sea 1025).
    current_n : (3,) array
        Constant ocean current velocity in {n}, m/s (damping and thrust loss act on the relative velocity).
    surface_z : float or None
        Depth of a flat water surface in {n} (z down), m: buoyancy then follows the immersed part of each hull
        (:mod:`murkit.dynamics.immersion`) and a module above it is reported. None: water everywhere.
    floor_z : float or None
        Depth of a flat sea floor in {n}, m (below ``surface_z``): a hull reaching it is reported. None: none.
    """

    g: float = 9.81
    rho: float = 1000.0
    current_n: np.ndarray = field(default_factory=lambda: np.zeros(3))
    surface_z: float | None = None
    floor_z: float | None = None

    def __post_init__(self) -> None:
        for key in ("g", "rho"):
            value = getattr(self, key)
            if not np.isfinite(value) or value <= 0.0:
                raise ParameterError(f"'{key}' must be a positive finite number, got {value}", key=key)
        object.__setattr__(self, "current_n", _vector("current_n", self.current_n, 3))
        for key in ("surface_z", "floor_z"):
            value = getattr(self, key)
            if value is not None and not np.isfinite(value):
                raise ParameterError(f"'{key}' must be a finite depth in m, got {value}", key=key)
        if self.surface_z is not None and self.floor_z is not None and self.floor_z <= self.surface_z:
            raise ParameterError(
                f"'floor_z' ({self.floor_z} m) must be deeper than 'surface_z' ({self.surface_z} m): z points down",
                key="floor_z",
            )


@dataclass(frozen=True, kw_only=True, slots=True)
class ModuleParams:
    """Rigid-body and hydrodynamic parameters of one module, body origin at its centre of mass.

    Attributes
    ----------
    mass : float
        Dry mass m, kg (> 0).
    inertia : (3, 3) array
        Inertia tensor about the CoM in {b}, kg m^2 (symmetric positive definite). A 3-vector is read as the
        diagonal.
    added_mass : (6,) array
        Added-mass magnitudes ``[X_udot, Y_vdot, Z_wdot, K_pdot, M_qdot, N_rdot]`` (kg, kg m^2), >= 0.
    linear_damping : (6,) array
        ``[X_u, Y_v, Z_w, K_p, M_q, N_r]`` (kg/s, kg m^2/s), >= 0.
    quadratic_damping : (6,) array
        ``[X_|u|u, ..., N_|r|r]`` (kg/m, kg m^2), >= 0.
    r_b : (3,) array
        Centre of buoyancy in {b}, m (z down: a CoB above the CoM has ``r_b[2] < 0``).
    volume : float or None
        Displaced volume, m^3; buoyancy ``B = rho g volume``. ``None`` means neutrally buoyant (``B = W``).
    rigid_body_inertia : bool
        Also require the principal moments of ``inertia`` to satisfy the rigid-body triangle inequality
        (:func:`check_rigid_body_inertia`). The preset loader sets it for all user input (preset files,
        scenario parameters and overrides) unless the preset declares ``inertia_triangle_waiver``; it is off
        by default so that tabulated numbers used directly in code (spec 06 table P2, whose inertia violates
        the inequality) keep working. Kept by :func:`dataclasses.replace`, so varied copies are checked too.
    """

    mass: float
    inertia: np.ndarray
    added_mass: np.ndarray = field(default_factory=lambda: np.zeros(6))
    linear_damping: np.ndarray = field(default_factory=lambda: np.zeros(6))
    quadratic_damping: np.ndarray = field(default_factory=lambda: np.zeros(6))
    r_b: np.ndarray = field(default_factory=lambda: np.zeros(3))
    volume: float | None = None
    rigid_body_inertia: bool = False

    VECTOR_FIELDS: ClassVar[tuple[tuple[str, tuple[str, ...]], ...]] = (
        ("added_mass", ADDED_MASS_NAMES),
        ("linear_damping", LINEAR_DAMPING_NAMES),
        ("quadratic_damping", QUADRATIC_DAMPING_NAMES),
        ("r_b", ("r_b_x", "r_b_y", "r_b_z")),
    )

    def __post_init__(self) -> None:
        if not np.isfinite(self.mass) or self.mass <= 0.0:
            raise ParameterError(f"'mass' must be positive, got {self.mass}", key="mass")
        inertia = np.array(self.inertia, dtype=float)
        if inertia.shape == (3,):
            inertia = np.diag(inertia)
        if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
            raise ParameterError(
                "'inertia' must be 3 finite numbers (diagonal) or a 3x3 matrix", key="inertia"
            )
        _check_spd("inertia", inertia, "inertia")
        if self.rigid_body_inertia:
            check_rigid_body_inertia(inertia)
        inertia.setflags(write=False)
        object.__setattr__(self, "inertia", inertia)
        for key, _ in self.VECTOR_FIELDS:
            n = 3 if key == "r_b" else 6
            arr = _vector(key, getattr(self, key), n)
            if key != "r_b" and np.any(arr < 0.0):
                bad = DOF_NAMES[int(np.argmax(arr < 0.0))]
                raise ParameterError(
                    f"'{key}' entries are positive magnitudes (spec 06); the {bad} entry is negative. "
                    "If your source writes Fossen-style negative derivatives, give the preset "
                    "'sign_convention: fossen-negative' so they are converted",
                    key=key,
                )
            object.__setattr__(self, key, arr)
        if self.volume is not None and (not np.isfinite(self.volume) or self.volume <= 0.0):
            raise ParameterError(f"'volume' must be positive, got {self.volume}", key="volume")
        _check_spd("mass matrix M_RB + M_A (mass, inertia, added_mass)", self.M, None)

    @property
    def M_RB(self) -> np.ndarray:
        """Rigid-body mass matrix ``blockdiag(m I3, I_g)`` (6 x 6), origin at the CoM."""
        out = np.zeros((6, 6))
        out[:3, :3] = self.mass * np.eye(3)
        out[3:, 3:] = self.inertia
        return out

    @property
    def M_A(self) -> np.ndarray:
        """Added-mass matrix ``diag(X_udot, ..., N_rdot)`` (6 x 6)."""
        return np.diag(self.added_mass)

    @property
    def M(self) -> np.ndarray:
        """Total mass matrix ``M_RB + M_A`` (6 x 6)."""
        return np.asarray(self.M_RB + self.M_A)

    def weight(self, env: Environment) -> float:
        """Weight ``W = m g``, N."""
        return self.mass * env.g

    def buoyancy(self, env: Environment) -> float:
        """Buoyancy ``B = rho g V``, N (``B = W`` when neutrally buoyant)."""
        if self.volume is None:
            return self.weight(env)
        return env.rho * env.g * self.volume

    # --- flattening for identification and MPC (fixed order) -------------------------------------------------
    @classmethod
    def names(cls) -> tuple[str, ...]:
        """Names of the flattened hydrodynamic parameters, in :meth:`to_vector` order."""
        return tuple(n for _, names in cls.VECTOR_FIELDS for n in names)

    def to_vector(self) -> np.ndarray:
        """Flatten added mass, damping and CoB into one vector (order of :meth:`names`)."""
        return np.asarray(np.concatenate([getattr(self, key) for key, _ in self.VECTOR_FIELDS]))

    def from_vector(self, param_vec: np.ndarray) -> ModuleParams:
        """Return a copy with the flattened parameters replaced (inverse of :meth:`to_vector`)."""
        param_vec = np.asarray(param_vec, dtype=float)
        if param_vec.shape != (len(self.names()),):
            raise ParameterError(f"parameter vector must have {len(self.names())} entries", key="param_vec")
        changes: dict[str, Any] = {}
        i = 0
        for key, names in self.VECTOR_FIELDS:
            changes[key] = param_vec[i : i + len(names)]
            i += len(names)
        return dataclasses.replace(self, **changes)
