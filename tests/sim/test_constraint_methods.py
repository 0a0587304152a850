"""The reference variants of spec 02 as strategy objects (issue 14): the options pick a constraint form and an
Udwadia–Kalaba solver once per system, and the variants agree where they must."""

import numpy as np
import pytest

from murkit.dynamics.fossen import state_vector
from murkit.multibody import Module, Morphology, connection_from_poses
from murkit.params.preset import load_preset
from murkit.params.vehicle import Environment
from murkit.sim.constraint_methods import (
    BodyForm,
    CholeskySolve,
    CompositeSolve,
    ConstantProjection,
    NedForm,
    PinvSolve,
    SparseNedSolve,
    TreeSolve,
)
from murkit.sim.system import ConstraintOptions, MorphologySystem

#: Cholesky and the pseudo-inverse of the same independent rows: rounding of two 12x12 solves.
SOLVE_ATOL = 1e-10


def system(**options):
    p = load_preset("bluerov-tank")
    mods = tuple(Module(name=n, params=p.params, thrusters=p.thrusters) for n in ("A", "B"))
    X = np.array([state_vector((0, 0, 0)), state_vector((0, 0.5, 0))])
    conn = connection_from_poses("A", "B", X[0, :3], X[0, 3:7], X[1, :3], X[1, 3:7], np.array([0, 0.25, 0]))
    mor = Morphology(modules=mods, connections=(conn,))
    return MorphologySystem(morphology=mor, env=Environment(), options=ConstraintOptions(**options)), X


@pytest.mark.parametrize(
    ("options", "form", "solver"),
    [
        ({}, BodyForm, CompositeSolve),
        ({"method": "udwadia-kalaba"}, BodyForm, ConstantProjection),
        ({"method": "cholesky"}, BodyForm, CholeskySolve),
        ({"method": "pinv"}, BodyForm, PinvSolve),
        ({"method": "sparse"}, BodyForm, TreeSolve),
        ({"method": "composite"}, BodyForm, CompositeSolve),
        ({"form": "ned"}, NedForm, CholeskySolve),
        ({"form": "ned", "orientation": "quaternion"}, NedForm, PinvSolve),
        ({"form": "ned", "method": "sparse"}, NedForm, SparseNedSolve),
        ({"form": "ned", "orientation": "quaternion", "method": "sparse"}, NedForm, PinvSolve),
        ({"baumgarte": (5.0, 5.0)}, BodyForm, CholeskySolve),
    ],
)
def test_options_pick_the_form_and_solver_once(options, form, solver):
    sys_, _ = system(**options)
    assert isinstance(sys_.constraint_form, form)
    assert isinstance(sys_.uk_solver, solver)
    assert sys_.uk_solver is sys_.uk_solver  # chosen once, kept with the system


def test_ned_cholesky_equals_pinv_and_baumgarte_only_moves_the_right_hand_side():
    chol, X = system(form="ned", method="cholesky")
    pinv, _ = system(form="ned", method="pinv")
    X = X.copy()
    X[:, 7:13] = np.random.default_rng(3).normal(size=(2, 6))
    a_u = np.arange(12.0)
    assert np.allclose(
        chol.constrained(X, a_u).nu_dot, pinv.constrained(X, a_u).nu_dot, atol=SOLVE_ATOL, rtol=0
    )
    plain, _ = system(form="ned")
    stab, _ = system(form="ned", baumgarte=(5.0, 5.0))
    X[1, 0] += 1e-3  # a 1 mm gap: Baumgarte pulls it closed
    Phi0, b0 = plain.ned_constraints(X)
    Phi1, b1 = stab.ned_constraints(X)
    assert np.array_equal(Phi0, Phi1)
    assert not np.allclose(b0, b1)
