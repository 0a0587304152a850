"""Module parameters as an input of the compiled step (issue 17, build item 3; decision 021).

The graphs of :mod:`murkit.sim.codegen.graph` do not bake the numbers of a morphology (mass matrices, damping,
restoring, the matrices of the spanning-tree elimination and of the composite bodies, all of which follow from
the modules' parameters) into their code: each such constant is *lifted* into a parameter vector ``P``, an
input of the step, the outputs and the drift projection. The generated C then depends only on the *morphology
kind* (topology and weld geometry, thruster layout, water model, environment, integrator, step and options, and
the sparsity pattern of each lifted constant), so one library serves every sample of a sweep, and the graphs are
built once per kind in a process (:func:`cached_stepper`).

A constant is lifted by a :class:`Lift`: in ``"symbolic"`` mode it becomes a CasADi symbol with the constant's
sparsity pattern (structural zeros stay zeros, so the code is as small as the baked one), in ``"numeric"``
mode its nonzeros are collected (the values of ``P`` for a system, without building any graph), and in
``"baked"`` mode it stays a constant (the code of murkit before issue 17.3, kept as the reference of the tests).
The graph builder and :func:`parameter_values` lift the same constants in the same order: the values of a system
are read by running only the lifting part, and the build checks that both agree.

**Where it applies.** Inside :func:`parameters_as_inputs` (the sweep's workers, decision 021) and where
:func:`murkit.sim.codegen.graph.build_stepper` is asked with ``baked=False``. Elsewhere a simulation keeps the
baked graphs: CasADi folds baked constants into each other when it expands the step, which rounds differently
from the same products evaluated at run time (~1e-14 per step on a welded pair), and the project's chaotic
reference runs (a fault located to the step on a pair spun up to breaking) pin the baked rounding.
"""

from __future__ import annotations

import hashlib
import pickle
from collections import OrderedDict
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from typing import Any

import casadi as ca
import numpy as np

from murkit.dynamics.fossen import HydroTerms
from murkit.multibody.sparse import eliminate
from murkit.sim.system import MorphologySystem

LIFT_MODES = ("symbolic", "numeric", "baked")

#: Morphology kinds whose graphs a process keeps (a sweep uses one or a few; connect events add some).
TEMPLATES_MAX = 32


class Lift:
    """Turns the constants of a graph into parameters (module docstring).

    Parameters
    ----------
    mode : ``"symbolic"``, ``"numeric"`` or ``"baked"``

    Attributes
    ----------
    values : list of (k,) arrays
        The nonzeros (column-major) of each lifted constant, in lifting order.
    patterns : list of tuple
        The shape and nonzero pattern of each lifted constant (part of the morphology kind).
    symbols : list of casadi.SX
        Symbolic mode: the symbol of each lifted constant.
    """

    def __init__(self, mode: str) -> None:
        if mode not in LIFT_MODES:
            raise ValueError(f"mode must be one of {LIFT_MODES}")
        self.mode = mode
        self.values: list[np.ndarray] = []
        self.patterns: list[tuple[Any, ...]] = []
        self.symbols: list[Any] = []

    def __call__(self, a: Any, dense: bool = False) -> Any:
        """The constant ``a`` as a parameter (symbol), itself (numeric) or a CasADi constant (baked).

        Parameters
        ----------
        a : scalar, (k,) or (r, c) array
        dense : bool
            Lift every entry (zeros included), so the parameter is a dense (r, c) block.

        Returns
        -------
        casadi.SX, the array itself, or casadi.DM / float
        """
        arr = np.asarray(a, dtype=float)
        if self.mode == "baked":
            return float(arr) if arr.ndim == 0 else ca.sparsify(ca.DM(arr))
        m = arr.reshape(1, 1) if arr.ndim == 0 else arr.reshape(arr.shape[0], -1)
        mask = np.ones(m.shape, dtype=bool) if dense else m != 0.0
        self.values.append(m.T[mask.T])
        self.patterns.append((arr.shape, np.flatnonzero(mask.T).tobytes()))
        if self.mode == "numeric":
            return a
        cols, rows = np.nonzero(mask.T)  # column-major order of the nonzeros
        sp = ca.Sparsity.triplet(m.shape[0], m.shape[1], rows.tolist(), cols.tolist())
        sym = ca.SX.sym(f"p{len(self.symbols)}", sp)
        self.symbols.append(sym)
        return sym

    @property
    def size(self) -> int:
        """Number of parameters lifted so far."""
        return int(sum(v.size for v in self.values))

    def vector(self) -> Any:
        """Symbolic mode: the parameters as one SX column (a valid function input; empty when none)."""
        nz = [e for s in self.symbols for e in s.nonzeros()]
        return ca.vertcat(*nz) if nz else ca.SX(0, 1)

    def concatenated(self) -> np.ndarray:
        """The collected values as one vector (the parameter vector's section)."""
        return np.concatenate(self.values) if self.values else np.zeros(0)


def lift_terms(t: HydroTerms, lift: Lift) -> HydroTerms:
    """A module's hydrodynamic terms with ``M, M_inv, D_L, D_Q, r_b, W, B`` lifted (current and water stay).

    Parameters
    ----------
    t : HydroTerms
        NumPy terms of the module (:func:`murkit.dynamics.fossen.terms_from_params`).
    lift : Lift
    """
    return HydroTerms(
        M=lift(t.M),
        M_inv=lift(t.M_inv),
        D_L=lift(t.D_L),
        D_Q=lift(t.D_Q),
        r_b=lift(t.r_b),
        W=lift(t.W),
        B=lift(t.B),
        v_c_n=ca.DM(t.v_c_n),
        water=t.water,
    )


def lift_masses(system: MorphologySystem, lift: Lift) -> list[Any]:
    """Each module's mass matrix ``M`` (for the recorded constraint wrenches ``f_c = M (a_c - a_u)``)."""
    return [lift(t.M) for t in system.terms]


def lift_projection(system: MorphologySystem, lift: Lift) -> None:
    """The constants of the stage's projection ``a_u -> a_c``, in the order the builder lifts them.

    The composite ``G_i`` of each component's members, the spanning-tree elimination's blocks, or the dense
    ``P`` (nothing without connections).

    Parameters
    ----------
    system : MorphologySystem
    lift : Lift
    """
    comps = system.components
    if comps is not None:
        for c in range(comps.n_components):
            for i in comps.members(c):
                lift(comps.G[i])
    elif system.morphology.connections and system.tree is not None:
        eliminate(system.tree, [np.zeros(6)] * system.n, mat=lift)
    elif system.morphology.connections:
        lift(system.P_body)


def lift_drift(system: MorphologySystem, lift: Lift) -> None:
    """The constants of the drift projection (pose Newton step, then velocities), in the builder's order.

    Nothing where the builder makes no projection function (no pose tree, a dense fallback, composite bodies).

    Parameters
    ----------
    system : MorphologySystem
    lift : Lift
    """
    if system.components is not None:  # checked first: a composite system never needs its pose tree
        return
    tree, vtree = system.projection_tree, system.tree
    if tree is None or vtree is None:
        return
    n, m = system.n, len(system.morphology.connections)
    eliminate(tree, [np.zeros(6)] * n, [np.zeros(6)] * m, mat=lift)
    eliminate(vtree, [np.zeros(6)] * n, mat=lift)


def lift_composite(system: MorphologySystem, lift: Lift, groups: list[tuple[int, list[int]]]) -> list[Any]:
    """The composite step's ``G_i`` (dense): per (component, modules) group, then per component's members.

    Parameters
    ----------
    system : MorphologySystem
        With :attr:`~MorphologySystem.components`.
    lift : Lift
    groups : list of (component, modules)
        The contribution groups of :func:`murkit.sim.codegen.composite_graph.composite_step`, in its order.

    Returns
    -------
    list
        The lifted ``G_i`` of the groups' modules, then of each component's members, in lifting order.
    """
    comps = system.components
    if comps is None:
        return []
    out = [lift(comps.G[i], dense=True) for _, mods in groups for i in mods]
    out += [lift(comps.G[i], dense=True) for c in range(comps.n_components) for i in comps.members(c)]
    return out


def _structure(system: MorphologySystem, dt: float, flags: tuple[Any, ...]) -> bytes:
    """Everything but the lifted values that shapes the graphs of a system (the morphology kind)."""
    mods = system.morphology.modules
    parts = (
        system.n,
        float(dt),
        flags,
        float(system.gamma),
        system.options,
        system.env,
        tuple((m.thrusters, system.terms[i].water) for i, m in enumerate(mods)),
        tuple(
            (system.morphology.index(c.a), system.morphology.index(c.b), c.r_a, c.r_b, c.q_rel)
            for c in system.morphology.connections
        ),
        system.tree is None,
        # a composite system's graphs make no drift projection: its pose tree (masses and all) is not built
        system.projection_tree is None if system.components is None else None,
        None if system.components is None else (system.components.component, system.components.t),
    )
    return pickle.dumps(parts)


def kind_key(system: MorphologySystem, i: int) -> bytes:
    """Key of module ``i``'s kind function: thrusters, water model and the patterns of its lifted terms."""
    lift = Lift("numeric")
    lift_terms(system.terms[i], lift)
    water = pickle.dumps(system.terms[i].water) if system.terms[i].water is not None else b""
    return pickle.dumps((lift.patterns, system.morphology.modules[i].thrusters)) + water


def parameter_values(
    system: MorphologySystem, groups: Callable[[MorphologySystem], list[tuple[int, list[int]]]]
) -> tuple[np.ndarray, list[tuple[Any, ...]]]:
    """The parameter vector ``P`` of a system, in the builder's order, and the patterns of its constants.

    Sections: the kind terms of each module (:func:`lift_terms`), the mass matrices (:func:`lift_masses`),
    the stage projection (:func:`lift_projection`), the drift projection (:func:`lift_drift`) and the
    composite step (:func:`lift_composite`). Builds no graph (NumPy only).

    Parameters
    ----------
    system : MorphologySystem
    groups : callable
        ``system -> [(component, modules)]``: the composite step's groups (empty without components).

    Returns
    -------
    P : (n_p,) array
    patterns : list of tuple
    """
    lift = Lift("numeric")
    for t in system.terms:
        lift_terms(t, lift)
    lift_masses(system, lift)
    lift_projection(system, lift)
    lift_drift(system, lift)
    lift_composite(system, lift, groups(system))
    return lift.concatenated(), lift.patterns


def morphology_kind(
    system: MorphologySystem, dt: float, flags: tuple[Any, ...], patterns: list[tuple[Any, ...]]
) -> str:
    """Hash of a morphology kind: :func:`_structure` and the patterns of the lifted constants.

    Parameters
    ----------
    system : MorphologySystem
    dt : float
        Step, s.
    flags : tuple
        Options that shape the graphs: ``(renormalise, energy, per_step, tableau)`` of
        :func:`murkit.sim.codegen.graph.build_stepper`.
    patterns : list of tuple
        From :func:`parameter_values`.
    """
    h = hashlib.sha256(_structure(system, dt, flags))
    h.update(pickle.dumps(patterns))
    return h.hexdigest()[:32]


_LIFTED: ContextVar[bool] = ContextVar("murkit_parameters_as_inputs", default=False)


@contextmanager
def parameters_as_inputs(on: bool = True) -> Iterator[None]:
    """Within this block, simulations build their compiled step with the parameters as an input.

    Parameters
    ----------
    on : bool
        False restores the baked graphs inside an enclosing block.
    """
    token = _LIFTED.set(on)
    try:
        yield
    finally:
        _LIFTED.reset(token)


def lifted() -> bool:
    """Whether :func:`parameters_as_inputs` is in effect here."""
    return _LIFTED.get()


class TemplateCache:
    """The graphs of the morphology kinds built in this process, least recently used dropped first."""

    def __init__(self, limit: int = TEMPLATES_MAX) -> None:
        self.limit = limit
        self._items: OrderedDict[str, Any] = OrderedDict()

    def get(self, key: str) -> Any | None:
        """The template of ``key``, or None."""
        item = self._items.get(key)
        if item is not None:
            self._items.move_to_end(key)
        return item

    def put(self, key: str, item: Any) -> None:
        """Keep ``item`` under ``key``."""
        self._items[key] = item
        self._items.move_to_end(key)
        while len(self._items) > self.limit:
            self._items.popitem(last=False)

    def clear(self) -> None:
        """Forget every template."""
        self._items.clear()


TEMPLATES = TemplateCache()
"""The process's templates (:func:`murkit.sim.codegen.graph.build_stepper`)."""
