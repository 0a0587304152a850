"""Buoyancy of the immersed part of a hull box cut by a flat water surface (issue 18, item 4).

The hull is a box of half extents ``(a, b, c)`` along the body axes, centred at the centre of buoyancy ``r_b``,
whose displaced volume ``V`` (the preset's ``volume``, ``B = rho g V``) is spread uniformly through the box (a
"porous" box: the hull's outer envelope, of which the displaced volume is a fixed fraction). The water fills
``z > surface_z`` (NED, z down). Fully immersed, buoyancy and its centre are today's ``B`` at ``r_b``
(spec 01, "Kinetics"); partly immersed, they are ``F B`` at the centroid of the immersed part, with ``F`` the
immersed fraction of the box.

The box is integrated as columns along the body z axis at the nodes of a 4 x 4 Gauss-Legendre rule over its
``x y`` face (:data:`GAUSS_NODES`). The depths of the points of a column are taken as uniform over
``[d - delta, d + delta]`` about its centre depth ``d``, with ``delta^2 = (n_z c)^2 + EPS^2 ((n_x a)^2 +
(n_y b)^2)`` (``n = R^T e_z``, the down direction in {b}): along the column this is exact (a line has uniformly
spread depths, half-width ``|n_z| c``); the small ``EPS`` term keeps ``delta > 0`` when the column lies
horizontal (a module on its side). Then, per column, the immersed fraction is ``f = clip(1/2 + (d - z_s) /
(2 delta), 0, 1)`` and the centroid of its immersed part lies ``(1 - f) / delta [n_x EPS^2 a^2, n_y EPS^2 b^2,
n_z c^2]`` from the column centre (the regression of the body coordinates on depth; its depth is
``(1 - f) delta`` below the centre, the mean depth of the immersed interval).

Accuracy (docs/theory/free-surface.md): while the waterline crosses only the box's side walls (the wall-sided
case, any heel up to where the top or bottom face reaches the water), the immersed length of a column is
linear over the face, the Gauss rule integrates it exactly, and volume, centroid and hence the metacentric
heights ``BM = I_wp / V`` of the box are exact up to the ``EPS`` terms: ``delta`` is exact at zero tilt and
off by a relative ``EPS^2 tan^2(tilt) / 2``, and the restoring moment's slope at zero tilt ``W GM`` is
stiffer by ``B f (1 - f) EPS^2 b^2 / c`` (roll; ``a`` for pitch): at most
:data:`METACENTRE_RELATIVE_ERROR` (``6 f (1 - f) EPS^2``) of its waterplane part ``W BM``. Where the top or bottom face cuts the water, the
immersed length has a kink inside the face and the 4-point rule is an approximation.

The model is conservative: its force and moment are the gradient of :func:`buoyancy_potential` (per column
``E = D`` immersed, ``(D + delta)^2 / (4 delta)`` in between, ``0`` dry, ``D = d - z_s``), so the energy
balance closes with it. Buoyancy is Lipschitz in the pose (C0 kinks only where a column's end crosses the
surface, as for the physical box whose face meets the water), smooth enough for RK4.

Every function takes the backend ``ops`` first and is evaluated alike by NumPy and CasADi.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.polynomial.legendre import leggauss

from murkit.backend import Array, Ops
from murkit.errors import ParameterError

GAUSS_POINTS = 4
"""Gauss-Legendre nodes per horizontal body axis of the hull box (4 x 4 columns; 2 already integrate the
wall-sided case exactly, 4 resolve a face that cuts the water)."""

_XI, _W = leggauss(GAUSS_POINTS)
GAUSS_NODES: tuple[tuple[float, float, float], ...] = tuple(
    (float(xi), float(eta), float(wx * wy / 4.0))
    for xi, wx in zip(_XI, _W, strict=True)
    for eta, wy in zip(_XI, _W, strict=True)
)
"""Columns ``(xi, eta, weight)``: node at ``(a xi, b eta)`` on the box's face, weights summing to 1."""

EPS = 0.02
"""Regularising spread of a column across its width, relative to the box's half extents (dimensionless):
keeps the depth spread ``delta`` of a horizontal column at ``EPS`` times the half width."""

METACENTRE_RELATIVE_ERROR = 6.0 * 0.25 * EPS**2
"""Largest error of the hydrostatic roll/pitch stiffness at zero tilt due to :data:`EPS`, relative to its
waterplane part ``W BM`` (``6 f (1 - f) EPS^2`` at ``f = 1/2``)."""


@dataclass(frozen=True, kw_only=True, slots=True)
class HullWater:
    """The hull box of one module and the water it swims in (plain numbers, constants for both backends).

    Attributes
    ----------
    half_extents : (3,) tuple of float
        Half length, width, height ``(a, b, c)`` of the hull box along the body axes, m (> 0); the box is
        centred at the centre of buoyancy.
    surface_z : float
        Depth of the flat water surface in {n} (z down), m; the water fills ``z > surface_z``.
    """

    half_extents: tuple[float, float, float]
    surface_z: float

    def __post_init__(self) -> None:
        h = tuple(float(v) for v in self.half_extents)
        if len(h) != 3 or not all(np.isfinite(v) and v > 0.0 for v in h):
            raise ParameterError(f"hull half extents must be 3 positive numbers, got {h}", key="size")
        if not np.isfinite(self.surface_z):
            raise ParameterError(f"'surface_z' must be finite, got {self.surface_z}", key="surface_z")
        object.__setattr__(self, "half_extents", h)
        object.__setattr__(self, "surface_z", float(self.surface_z))

    @classmethod
    def of_size(cls, size: np.ndarray | tuple[float, float, float], surface_z: float) -> HullWater:
        """From a hull box (the box's full dimensions, not its half extents).

        Parameters
        ----------
        size : (3,) array or tuple
            Length, width, height of the box, m (:attr:`murkit.multibody.morphology.Module.size`).
        surface_z : float
            Depth of the water surface in {n}, m.

        Returns
        -------
        HullWater
        """
        s = np.asarray(size, dtype=float).reshape(-1)
        if s.shape != (3,):
            raise ParameterError(f"hull size must have 3 entries, got {s.size}", key="size")
        return cls(half_extents=(0.5 * s[0], 0.5 * s[1], 0.5 * s[2]), surface_z=surface_z)


class Columns(NamedTuple):
    """Per-column depths and immersed fractions of a hull at one pose (either backend).

    Attributes
    ----------
    n : (3,) down direction ``R^T e_z`` in {b}
    xs, ys : (16,) body x and y of the column nodes relative to the box centre, m
    weights : (16,) column weights (sum 1)
    D : (16,) depth of each column centre below the surface, m (negative above it)
    H2 : (3,) squared half spreads ``(EPS^2 a^2, EPS^2 b^2, c^2)``, m^2
    delta : depth half-spread of a column, m (> 0)
    f : (16,) immersed fraction of each column
    """

    n: Array
    xs: Array
    ys: Array
    weights: Array
    D: Array
    H2: tuple[float, float, float]
    delta: Array
    f: Array


def columns(ops: Ops, R_nb: Array, p_n: Array, r_b: Array, water: HullWater) -> Columns:
    """The columns of a hull box at a pose (module docstring).

    Parameters
    ----------
    ops : backend
        Array backend, ``NUMPY`` or ``CASADI`` (:mod:`murkit.backend`).
    R_nb : (3, 3) rotation body -> NED
    p_n : (3,) position of the body origin (CoM) in {n}, m
    r_b : (3,) centre of buoyancy (the box centre) in {b}, m
    water : HullWater

    Returns
    -------
    Columns
    """
    a, b, c = water.half_extents
    n = ops.transpose(R_nb) @ ops.vec([0.0, 0.0, 1.0])
    z_centre = p_n[2] + ops.dot(n, r_b)
    xs = ops.vec([a * xi for xi, _, _ in GAUSS_NODES])
    ys = ops.vec([b * eta for _, eta, _ in GAUSS_NODES])
    D = (z_centre - water.surface_z) + n[0] * xs + n[1] * ys
    H2 = (EPS * EPS * a * a, EPS * EPS * b * b, c * c)
    delta = ops.sqrt(n[0] * n[0] * H2[0] + n[1] * n[1] * H2[1] + n[2] * n[2] * H2[2])
    f = ops.clip(0.5 + D / (2.0 * delta), 0.0, 1.0)
    weights = ops.vec([w for _, _, w in GAUSS_NODES])
    return Columns(n=n, xs=xs, ys=ys, weights=weights, D=D, H2=H2, delta=delta, f=f)


def immersed_moments(
    ops: Ops, R_nb: Array, p_n: Array, r_b: Array, water: HullWater
) -> tuple[Array, Array, Array]:
    """Immersed fraction, first moment of the immersed part, and the dry share of a hull at a pose.

    Parameters
    ----------
    ops : backend
        Array backend, ``NUMPY`` or ``CASADI`` (:mod:`murkit.backend`).
    R_nb : (3, 3) rotation body -> NED
    p_n : (3,) position of the body origin (CoM) in {n}, m
    r_b : (3,) centre of buoyancy (the box centre) in {b}, m
    water : HullWater

    Returns
    -------
    F : scalar
        Immersed volume fraction of the box, in ``[0, 1]`` (buoyancy ``F B``).
    S : (3,) vector
        ``F`` times the centroid of the immersed part in {b}, m (``r_b`` when fully immersed).
    dry : scalar
        ``sum w (1 - f)`` over the columns: exactly 0 when every column is fully immersed.
    """
    col = columns(ops, R_nb, p_n, r_b, water)
    w, f, n = col.weights, col.f, col.n
    F = ops.dot(w, f)
    # sum of w f (1 - f) / delta: the columns' immersed centroids off their centres, per unit H2 n
    lever = ops.dot(w, f * (1.0 - f)) / col.delta
    S = ops.vec(
        [
            F * r_b[0] + ops.dot(w * f, col.xs) + lever * n[0] * col.H2[0],
            F * r_b[1] + ops.dot(w * f, col.ys) + lever * n[1] * col.H2[1],
            F * r_b[2] + lever * n[2] * col.H2[2],
        ]
    )
    dry = ops.dot(w, 1.0 - f)
    return F, S, dry


def buoyancy_potential(ops: Ops, R_nb: Array, p_n: Array, r_b: Array, B: Array, water: HullWater) -> Array:
    """Potential of the buoyancy of the immersed part, J: ``B (z_s + sum w E)`` (module docstring).

    Equals today's ``B z_CoB`` when the hull is fully immersed, and its negative gradient is the buoyancy
    force and moment of :func:`immersed_moments`.

    Parameters
    ----------
    ops : backend
    R_nb : (3, 3) rotation body -> NED
    p_n : (3,) body origin in {n}, m
    r_b : (3,) centre of buoyancy in {b}, m
    B : buoyancy of the fully immersed hull, N
    water : HullWater

    Returns
    -------
    scalar
        Potential energy, J.
    """
    col = columns(ops, R_nb, p_n, r_b, water)
    D, delta = col.D, col.delta
    mid = (D + delta) * (D + delta) / (4.0 * delta)
    E = ops.where(D >= delta, D, ops.where(D <= -delta, 0.0 * D, mid))
    return B * (water.surface_z + ops.dot(col.weights, E))
