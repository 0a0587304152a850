"""The free-decay rig, two hulls on a rod, and its pendulum equation (spec 03 item 6, 02 case A, 06 P3).

The rig (as ``examples/sphere-pair-hydrostatic.yaml``): two identical hulls of one preset (default
``sphere-hull``, table P3) welded to the ends of a rod of length ``l`` (0.596 m) that lies along hull A's body
y axis; hull B is mounted rolled by ``alpha`` (90 deg) about its x axis relative to hull A; the rod's midpoint
is the common connection point. The rod's own mass (0.5 kg) is not modelled, as in the example. A run is
released at rest with hull A at roll ``phi0`` and the measured roll is hull A's (hull B's is ``phi + alpha``).

What ``theta = [r_b,y, r_b,z, D_|v|v, D_v]`` sets (the hulls are identical, so it sets both):

- ``r_b = [r_b,x (the preset's), r_b,y, r_b,z]``: the CoB in each hull's own body frame, m;
- the quadratic and linear damping (positive magnitudes, kg/m and kg/s) of the translational axes
  :attr:`DecayRig.damping_axes`, default all three: the sphere's drag is isotropic (table P3 lists one value
  for surge, sway and heave), and in the swing hull A moves along its body z while hull B moves along its
  body y, so the source's "sway" drag is, for the sphere pair, the drag of every translational axis. The
  rotational damping, masses and added masses stay the preset's.

The rig is simulated by murkit's morphology simulator in :mod:`murkit.sysid.decay_simulation` (which also
runs the fit); this module holds its description and the closed-form results below.

The one-degree-of-freedom pendulum of spec 02, case A (:func:`pendulum_roll`), extended with the hulls' own
roll inertia and roll damping, is exact for this rig whenever both hulls move along body principal axes
(``alpha`` a multiple of 90 deg): the CoM of the pair stays put and the pair turns about it. With the
restoring moment of the two CoB offsets (spec 01, ``r_b x (R^T f_b)``; weights and the buoyancy at the CoMs
cancel about the common CoM for identical hulls)

    I phi_ddot = -B (s_y cos phi - s_z sin phi) - c_L phi_dot - c_Q |phi_dot| phi_dot,
    s = r + R_x(alpha) r  (r = [r_b,y, r_b,z], in hull A's y-z plane),
    I = sum_i (I_xx + K_pdot) + sum_i (m + m_a,i) (l / 2)^2,
    c_L = 2 K_p + (l / 2)^2 sum_i D_L,i,   c_Q = 2 K_|p|p + (l / 2)^3 sum_i D_Q,i,

where ``m_a,i``, ``D_L,i``, ``D_Q,i`` are hull i's coefficients along its direction of motion. Spec 02's
combined offset ``(r_b,A + r_b,B) / 2`` in the rotating frame is ``s / 2``. The equilibrium (zero moment,
CoB above CoM) is ``phi_eq = -pi/2 - atan2(s_z, s_y)`` and the small-angle stiffness ``B |s|``. It gives the
initial guess of the simulation-based fit (:func:`initial_guess`) and an independent check of the simulator in
the tests.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy import optimize
from scipy.integrate import solve_ivp

from murkit.errors import MurkitInputError
from murkit.params.preset import load_preset
from murkit.params.vehicle import DOF_NAMES, Environment, ModuleParams

DEFAULT_HULL = "sphere-hull"
"""Preset of both hulls (spec 06, P3)."""
DEFAULT_ROD_LENGTH = 0.596
"""Distance between the hulls' CoMs, m (spec 06, P3)."""
DEFAULT_MOUNT_ROLL = math.pi / 2.0
"""Roll of hull B relative to hull A about its x axis, rad (spec 06, P3: 90 deg)."""
DEFAULT_DT = 0.1
"""Largest integration step of the simulation-based fit, s (:mod:`murkit.sysid.decay_simulation`: the roll
error is 2e-6 rad over 30 s)."""
TRANSLATIONAL = ("surge", "sway", "heave")
"""Axes ``theta``'s damping may be applied to."""
PENDULUM_TOLERANCE = 1e-10
"""``rtol`` and ``atol`` of the pendulum's ODE solution (rad, rad/s)."""
MOUNT_DEGENERATE_COS = 0.05
"""``|cos(alpha / 2)|`` below this: the two CoB offsets (nearly) cancel, no restoring moment to identify."""


@dataclass(frozen=True, kw_only=True, slots=True)
class DecayRig:
    """Two identical hulls on a rod, hull B mounted rolled about x (module docstring).

    Attributes
    ----------
    hull : ModuleParams
        Parameters of each hull (the preset's).
    hull_name : str
        The preset's name (for reports).
    rod_length : float
        CoM-to-CoM distance along hull A's body y axis, m.
    mount_roll : float
        Roll of hull B relative to hull A, rad.
    damping_axes : tuple of str
        Translational axes whose damping ``theta[2:]`` sets.
    env : Environment
        Water and gravity.
    dt : float
        Largest integration step, s.
    """

    hull: ModuleParams
    hull_name: str = DEFAULT_HULL
    rod_length: float = DEFAULT_ROD_LENGTH
    mount_roll: float = DEFAULT_MOUNT_ROLL
    damping_axes: tuple[str, ...] = TRANSLATIONAL
    env: Environment = field(default_factory=Environment)
    dt: float = DEFAULT_DT

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rod_length) and self.rod_length > 0.0):
            raise MurkitInputError(f"rod length must be positive, got {self.rod_length}", key="rod_length")
        if not (math.isfinite(self.dt) and self.dt > 0.0):
            raise MurkitInputError(f"step must be positive, got {self.dt}", key="dt")
        if not math.isfinite(self.mount_roll) or abs(math.cos(self.mount_roll / 2.0)) < MOUNT_DEGENERATE_COS:
            raise MurkitInputError(
                f"mount roll {math.degrees(self.mount_roll):.6g} deg: hull B upside down relative to hull A "
                "cancels the two CoB offsets, so the decay cannot identify them",
                key="mount_roll",
            )
        bad = [a for a in self.damping_axes if a not in TRANSLATIONAL]
        if bad or not self.damping_axes or len(set(self.damping_axes)) != len(self.damping_axes):
            raise MurkitInputError(
                f"damping axes must be distinct translational axes ({', '.join(TRANSLATIONAL)}), "
                f"got {', '.join(self.damping_axes) or 'none'}",
                key="damping_axes",
            )

    @property
    def buoyancy(self) -> float:
        """Buoyancy of one hull, N."""
        return self.hull.buoyancy(self.env)


def _axes_index(rig: DecayRig) -> list[int]:
    return [DOF_NAMES.index(a) for a in rig.damping_axes]


def hull_params(rig: DecayRig, theta: np.ndarray) -> ModuleParams:
    """Parameters of each hull with ``theta`` applied (module docstring).

    Parameters
    ----------
    rig : DecayRig
    theta : (4,) array
        ``[r_b,y (m), r_b,z (m), D_|v|v (kg/m), D_v (kg/s)]``.

    Returns
    -------
    ModuleParams
    """
    ry, rz, dq, dl = (float(v) for v in np.asarray(theta, dtype=float).reshape(4))
    lin = np.array(rig.hull.linear_damping, dtype=float)
    quad = np.array(rig.hull.quadratic_damping, dtype=float)
    idx = _axes_index(rig)
    lin[idx] = dl
    quad[idx] = dq
    r_b = np.array([float(rig.hull.r_b[0]), ry, rz])
    return dataclasses.replace(rig.hull, r_b=r_b, linear_damping=lin, quadratic_damping=quad)


def theta_of(rig: DecayRig) -> np.ndarray:
    """The hull preset's own ``theta`` (its CoB and the mean damping of the damping axes), shape (4,)."""
    idx = _axes_index(rig)
    return np.array(
        [
            float(rig.hull.r_b[1]),
            float(rig.hull.r_b[2]),
            float(np.mean(rig.hull.quadratic_damping[idx])),
            float(np.mean(rig.hull.linear_damping[idx])),
        ]
    )


def rot_x(angle: float) -> np.ndarray:
    """Rotation matrix (3, 3) about x by ``angle`` (rad)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def quat_x(angle: float) -> np.ndarray:
    """Quaternion (4,), scalar first, of a rotation about x by ``angle`` (rad)."""
    return np.array([math.cos(angle / 2.0), math.sin(angle / 2.0), 0.0, 0.0])


# --- the one-degree-of-freedom pendulum (module docstring) --------------------------------------------------


@dataclass(frozen=True, kw_only=True, slots=True)
class PendulumTerms:
    """Coefficients of the rig's pendulum equation (module docstring).

    Attributes
    ----------
    inertia : float
        ``I`` about the common CoM, kg m^2.
    buoyancy : float
        ``B`` of one hull, N.
    s : (2,) array
        ``[s_y, s_z]``, sum of the two CoB offsets in hull A's y-z plane, m.
    c_lin : float
        Linear damping moment coefficient ``c_L``, N m s/rad.
    c_quad : float
        Quadratic damping moment coefficient ``c_Q``, N m s^2/rad^2.
    """

    inertia: float
    buoyancy: float
    s: np.ndarray
    c_lin: float
    c_quad: float

    @property
    def equilibrium(self) -> float:
        """Roll of hull A at rest (zero moment, CoB above CoM), rad, in (-pi, pi]."""
        phi = -0.5 * math.pi - math.atan2(float(self.s[1]), float(self.s[0]))
        return math.atan2(math.sin(phi), math.cos(phi))

    @property
    def stiffness(self) -> float:
        """Small-angle restoring stiffness ``B |s|`` about the equilibrium, N m/rad."""
        return self.buoyancy * float(np.hypot(self.s[0], self.s[1]))

    @property
    def period(self) -> float:
        """Undamped small-angle period ``2 pi sqrt(I / (B |s|))``, s (inf without stiffness)."""
        k = self.stiffness
        return 2.0 * math.pi * math.sqrt(self.inertia / k) if k > 0.0 else math.inf


def _directions(rig: DecayRig) -> tuple[np.ndarray, np.ndarray]:
    """Unit directions of motion of hulls A and B in their own body frames (roll about x through the CoM)."""
    d_a = np.array([0.0, 0.0, -1.0])
    d_b = rot_x(rig.mount_roll).T @ np.array([0.0, 0.0, 1.0])
    return d_a, d_b


def pendulum_terms(rig: DecayRig, theta: np.ndarray) -> PendulumTerms:
    """Coefficients of the pendulum equation for ``theta`` (module docstring).

    Parameters
    ----------
    rig : DecayRig
    theta : (4,) array

    Returns
    -------
    PendulumTerms
    """
    p = hull_params(rig, theta)
    half = 0.5 * rig.rod_length
    d_a, d_b = _directions(rig)
    ma = np.asarray(p.added_mass[:3])
    dl, dq = np.asarray(p.linear_damping), np.asarray(p.quadratic_damping)
    inertia = 2.0 * (float(p.inertia[0, 0]) + float(p.added_mass[3]))
    c_lin = 2.0 * float(dl[3])
    c_quad = 2.0 * float(dq[3])
    for d in (d_a, d_b):
        inertia += (p.mass + float(ma @ d**2)) * half**2
        c_lin += half**2 * float(dl[:3] @ d**2)
        c_quad += half**3 * float(dq[:3] @ (np.abs(d) * d**2))
    r = np.array([float(p.r_b[1]), float(p.r_b[2])])
    c, s_ = math.cos(rig.mount_roll), math.sin(rig.mount_roll)
    s = r + np.array([c * r[0] - s_ * r[1], s_ * r[0] + c * r[1]])
    return PendulumTerms(inertia=inertia, buoyancy=rig.buoyancy, s=s, c_lin=c_lin, c_quad=c_quad)


def equilibrium_roll(rig: DecayRig, theta: np.ndarray) -> float:
    """Roll of hull A at rest for ``theta``, rad (module docstring: ``-pi/2 - atan2(s_z, s_y)``)."""
    return pendulum_terms(rig, theta).equilibrium


def pendulum_roll(rig: DecayRig, theta: np.ndarray, phi0: float, t: np.ndarray) -> np.ndarray:
    """Roll of hull A from the pendulum equation (module docstring), released at rest at ``phi0`` at ``t[0]``.

    Parameters
    ----------
    rig : DecayRig
    theta : (4,) array
    phi0 : float
        Release roll, rad.
    t : (n,) array
        Increasing times, s.

    Returns
    -------
    (n,) array, rad
    """
    k = pendulum_terms(rig, theta)
    t = np.asarray(t, dtype=float).reshape(-1)
    B, sy, sz = k.buoyancy, float(k.s[0]), float(k.s[1])

    def rhs(_t: float, x: np.ndarray) -> list[float]:
        phi, w = x
        moment = -B * (sy * math.cos(phi) - sz * math.sin(phi)) - k.c_lin * w - k.c_quad * abs(w) * w
        return [w, moment / k.inertia]

    if t[-1] <= t[0]:
        return np.full(t.size, phi0)
    sol = solve_ivp(
        rhs,
        (t[0], t[-1]),
        [phi0, 0.0],
        t_eval=t,
        method="DOP853",
        rtol=PENDULUM_TOLERANCE,
        atol=PENDULUM_TOLERANCE,
    )
    return np.asarray(sol.y[0])


# --- initial guess ------------------------------------------------------------------------------------------


def _damped_sinusoid(t: np.ndarray, roll: np.ndarray, omega_hint: float) -> tuple[float, float, float, float]:
    """Fit ``phi_eq + exp(-sigma t) (a cos wt + b sin wt)``; returns ``(phi_eq, omega, sigma, amplitude)``."""
    tau = t - t[0]
    tail = roll[tau >= 0.5 * tau[-1]]
    eq0 = float(np.mean(tail))
    x = roll - eq0
    crossings = np.flatnonzero(np.signbit(x[1:]) != np.signbit(x[:-1]))
    omega0 = omega_hint
    if crossings.size >= 3:
        omega0 = math.pi / float(np.mean(np.diff(tau[crossings])))
    a0 = float(roll[0] - eq0)
    sigma0 = 0.05 * omega0

    def model(c: np.ndarray) -> np.ndarray:
        eq, w, sg, a, b = c
        return np.asarray(eq + np.exp(-sg * tau) * (a * np.cos(w * tau) + b * np.sin(w * tau)))

    c0 = np.array([eq0, omega0, sigma0, a0, sigma0 * a0 / omega0])
    sol = optimize.least_squares(
        lambda c: model(c) - roll,
        c0,
        bounds=(
            [-np.inf, 0.2 * omega0, 0.0, -np.inf, -np.inf],
            [np.inf, 5.0 * omega0, np.inf, np.inf, np.inf],
        ),
        x_scale="jac",
        max_nfev=200,
    )
    eq, w, sg, a, b = (float(v) for v in sol.x)
    return eq, w, sg, math.hypot(a, b)


def initial_guess(rig: DecayRig, t: np.ndarray, roll: np.ndarray) -> np.ndarray:
    """Start the simulation-based fit from a damped sinusoid read through the pendulum equation.

    Fitting ``phi_eq + exp(-sigma t) (a cos wt + b sin wt)`` to one record needs no simulation (milliseconds).
    The equilibrium and ``omega^2 + sigma^2 = B |s| / I`` give ``s`` and hence the CoB offset
    (``s = -|s| [sin phi_eq, cos phi_eq]``, ``r = (I + R_x(alpha))^-1 s``); the decay rate gives the damping,
    ``2 sigma I = c_L + (8 / 3 pi) Omega c_Q`` (equivalent linear damping at the mean rate amplitude Omega),
    with the hull preset's damping scaled by one factor. A starting point only (large swings are not
    sinusoidal), but on the shipped data it lies within 10 % of the optimum and the simulator fit converges
    in about eight iterations.

    Parameters
    ----------
    rig : DecayRig
    t : (n,) array
        Time, s.
    roll : (n,) array
        Roll of hull A, rad.

    Returns
    -------
    (4,) array
    """
    base = theta_of(rig)
    k0 = pendulum_terms(rig, base)
    omega_hint = (
        2.0 * math.pi / k0.period if math.isfinite(k0.period) else 4.0 * math.pi / float(t[-1] - t[0])
    )
    eq, w, sigma, amp = _damped_sinusoid(np.asarray(t), np.asarray(roll), omega_hint)
    s_norm = k0.inertia * (w * w + sigma * sigma) / k0.buoyancy
    s = -s_norm * np.array([math.sin(eq), math.cos(eq)])
    c, sn = math.cos(rig.mount_roll), math.sin(rig.mount_roll)
    r = np.linalg.solve(np.array([[1.0 + c, -sn], [sn, 1.0 + c]]), s)
    # damping: c_L(x) + 8/(3 pi) Omega c_Q(x) = 2 sigma I, with the damping axes' values scaled by x
    duration = float(t[-1] - t[0])
    mean_amp = amp * (1.0 - math.exp(-sigma * duration)) / max(sigma * duration, 1e-9)
    omega_amp = w * mean_amp
    zero = pendulum_terms(rig, np.array([r[0], r[1], 0.0, 0.0]))
    unit_q = base[2] if base[2] > 0.0 else 0.0
    unit_l = base[3] if base[3] > 0.0 or unit_q > 0.0 else 1.0
    unit = pendulum_terms(rig, np.array([r[0], r[1], unit_q, unit_l]))
    fixed = zero.c_lin + 8.0 / (3.0 * math.pi) * omega_amp * zero.c_quad
    per_x = (unit.c_lin - zero.c_lin) + 8.0 / (3.0 * math.pi) * omega_amp * (unit.c_quad - zero.c_quad)
    x = max((2.0 * sigma * k0.inertia - fixed) / per_x, 0.05) if per_x > 0.0 else 1.0
    return np.array([r[0], r[1], x * unit_q, x * unit_l])


# --- a rig from a preset -----------------------------------------------------------------------------------


def load_rig(
    hull: str | Path = DEFAULT_HULL,
    *,
    rod_length: float = DEFAULT_ROD_LENGTH,
    mount_roll: float = DEFAULT_MOUNT_ROLL,
    damping_axes: Sequence[str] = TRANSLATIONAL,
    dt: float = DEFAULT_DT,
    env: Environment | None = None,
) -> DecayRig:
    """Build a rig whose hulls are a preset (shipped name or ``.yaml`` path, as ``load_preset`` takes).

    Parameters
    ----------
    hull : str or Path
        Preset of both hulls.
    rod_length : float
        m.
    mount_roll : float
        rad.
    damping_axes : sequence of str
        Translational axes ``theta``'s damping sets.
    dt : float
        Largest integration step, s.
    env : Environment, optional
        Default fresh water, g = 9.81 m/s^2.

    Returns
    -------
    DecayRig

    Raises
    ------
    MurkitInputError
        Unknown preset or invalid rig values.
    """
    preset = load_preset(hull)
    return DecayRig(
        hull=preset.params,
        hull_name=preset.name,
        rod_length=float(rod_length),
        mount_roll=float(mount_roll),
        damping_axes=tuple(damping_axes),
        dt=float(dt),
        env=env or Environment(),
    )
