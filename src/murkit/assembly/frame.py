"""The reference frame of a welded assembly: origin at the combined CoM, axes of a reference module (spec 02).

A connected component of a morphology moves as one rigid body while its welds hold. Its 12 rigid-body
coordinates are the pose and twist of a frame {a} whose origin is the combined centre of mass (rigid-body masses,
``p_a = sum_i m_i p_i / sum_i m_i``) and whose axes are those of a reference module. Module i sits at the
constant offset ``r_i`` (in {a}) with the constant relative rotation ``C_i = R_a^T R_i`` (module -> {a}), so
its twist follows from the frame's (spec 02, "The same weld in body-frame velocities"):

``omega_i = C_i^T omega_a``, ``v_i = C_i^T (v_a + omega_a x r_i)``, i.e. ``nu_stack = G nu_a`` with
``G_i = [[C_i^T, -C_i^T S(r_i)], [0, C_i^T]]``.

``G^T`` maps stacked module wrenches (each about its own CoM, in its own axes) to the assembly wrench about the
combined CoM in {a} (power conjugate: ``nu_stack^T w = nu_a^T G^T w``); constraint forces, which do no work
on the motions the welds allow, drop out of ``G^T f_c``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from murkit.backend import NUMPY
from murkit.errors import ScenarioError
from murkit.kinematics.rotations import R_from_quat, quat_conj, quat_mult, skew
from murkit.multibody.morphology import Morphology


@dataclass(frozen=True, kw_only=True)
class AssemblyFrame:
    """Geometry of one welded component in its frame {a} (see the module docstring).

    Attributes
    ----------
    names : tuple of str
        Modules of the component, in morphology (state) order.
    indices : tuple of int
        Their rows in the morphology state array.
    reference : str
        The module whose body axes {a} takes.
    masses : (k,) array
        Rigid-body masses of the modules, kg.
    r : (k, 3) array
        Module CoM positions relative to the combined CoM, in {a}, m.
    C : (k, 3, 3) array
        Constant rotations module -> {a}, ``C_i = R_a^T R_i``.
    q_rel : (k, 4) array
        Quaternions of ``C_i`` (``q_a* (x) q_i``), scalar first.
    G : (6k, 6) array
        Stacked module twists from the frame twist, ``nu_stack = G nu_a``.
    G_pinv : (6, 6k) array
        Left inverse of G (``G_pinv @ G = I``).
    """

    names: tuple[str, ...]
    indices: tuple[int, ...]
    reference: str
    masses: np.ndarray
    r: np.ndarray
    C: np.ndarray
    q_rel: np.ndarray
    G: np.ndarray
    G_pinv: np.ndarray

    @property
    def mass(self) -> float:
        """Total rigid-body mass, kg."""
        return float(self.masses.sum())

    @property
    def k(self) -> int:
        """Number of modules."""
        return len(self.names)

    def pose(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Frame pose from the morphology state.

        Parameters
        ----------
        X : (n, 13) array
            Morphology state (all modules).

        Returns
        -------
        p_a_n : (3,) combined CoM in {n}, m
        q_a : (4,) attitude of {a} (body -> NED), scalar first
        """
        rows = X[list(self.indices)]
        p = (self.masses[:, None] * rows[:, 0:3]).sum(axis=0) / self.mass
        i_ref = self.names.index(self.reference)
        q = np.asarray(quat_mult(NUMPY, rows[i_ref, 3:7], quat_conj(NUMPY, self.q_rel[i_ref])))
        return p, q / np.linalg.norm(q)

    def twist(self, X: np.ndarray) -> np.ndarray:
        """Frame twist ``nu_a = [v_a, omega_a]`` in {a} (6,), the least-squares fit ``G^+ nu_stack``."""
        rows = X[list(self.indices)]
        return np.asarray(self.G_pinv @ rows[:, 7:13].reshape(-1))

    def module_states(self, p_a_n: np.ndarray, q_a: np.ndarray, nu_a: np.ndarray) -> np.ndarray:
        """Module states (k, 13) of the rigid assembly at a frame pose and twist (the inverse of pose/twist)."""
        R_a = np.asarray(R_from_quat(NUMPY, q_a))
        out = np.zeros((self.k, 13))
        nu = self.G @ np.asarray(nu_a, dtype=float)
        for i in range(self.k):
            out[i, 0:3] = p_a_n + R_a @ self.r[i]
            out[i, 3:7] = np.asarray(quat_mult(NUMPY, q_a, self.q_rel[i]))
            out[i, 7:13] = nu[6 * i : 6 * i + 6]
        return out


def twist_map(r: np.ndarray, C: np.ndarray) -> np.ndarray:
    """Block ``G_i = [[C^T, -C^T S(r)], [0, C^T]]`` (6 x 6): module twist from frame twist (module docstring).

    Parameters
    ----------
    r : (3,) module CoM in {a}, m
    C : (3, 3) rotation module -> {a}
    """
    Ct = C.T
    G = np.zeros((6, 6))
    G[0:3, 0:3] = Ct
    G[0:3, 3:6] = -Ct @ np.asarray(skew(NUMPY, r))
    G[3:6, 3:6] = Ct
    return G


def assembly_frame(
    morphology: Morphology, X: np.ndarray, names: Sequence[str], reference: str | None = None
) -> AssemblyFrame:
    """Frame of the component made of ``names``, from the current module poses.

    Parameters
    ----------
    morphology : Morphology
        The whole morphology (modules and their masses).
    X : (n, 13) array
        Current morphology state; the offsets and relative rotations are read from it (welds keep them
        constant, so any instant gives the same frame up to the simulator's drift residual).
    names : sequence of str
        The component's modules.
    reference : str, optional
        Module whose axes {a} takes; default the first module of ``names`` (in state order) with thrusters,
        else the first.
    """
    order = [n for n in morphology.names if n in set(names)]
    if not order:
        raise ScenarioError("an assembly needs at least one module")
    mods = [morphology.module(n) for n in order]
    if reference is None:
        reference = next((m.name for m in mods if m.thrusters), order[0])
    if reference not in order:
        raise ScenarioError(f"reference module '{reference}' is not part of the assembly {order}")
    idx = tuple(morphology.index(n) for n in order)
    rows = X[list(idx)]
    masses = np.array([m.params.mass for m in mods], dtype=float)
    p_c = (masses[:, None] * rows[:, 0:3]).sum(axis=0) / masses.sum()
    q_a = rows[order.index(reference), 3:7]
    R_a = np.asarray(R_from_quat(NUMPY, q_a))
    r = np.array([R_a.T @ (row[0:3] - p_c) for row in rows])
    q_rel = np.array([np.asarray(quat_mult(NUMPY, quat_conj(NUMPY, q_a), row[3:7])) for row in rows])
    q_rel /= np.linalg.norm(q_rel, axis=1, keepdims=True)
    C = np.array([np.asarray(R_from_quat(NUMPY, q)) for q in q_rel])
    G = np.vstack([twist_map(r[i], C[i]) for i in range(len(order))])
    return AssemblyFrame(
        names=tuple(order),
        indices=idx,
        reference=reference,
        masses=masses,
        r=r,
        C=C,
        q_rel=q_rel,
        G=G,
        G_pinv=np.linalg.pinv(G),
    )


def components_with_thrusters(morphology: Morphology) -> list[list[str]]:
    """Connected components (module names, state order) that contain at least one thruster."""
    out = []
    for comp in morphology.components():
        names = [n for n in morphology.names if n in set(comp)]
        if any(morphology.module(n).thrusters for n in names):
            out.append(names)
    return out
