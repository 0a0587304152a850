"""The two array backends of ``murkit.backend`` mean the same thing: every operation evaluated through
``CASADI`` (on symbols, then evaluated) gives NumPy's result (independent implementation: NumPy itself)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import casadi as ca
import numpy as np
import pytest

from murkit.backend import CASADI, NUMPY

#: Both sides do the same few float64 operations, possibly in another order.
ROUNDING_TOL = 1e-13

RNG = np.random.default_rng(7)
A3 = RNG.normal(size=(3, 3)) + 3 * np.eye(3)
V3 = RNG.normal(size=3)
W3 = RNG.normal(size=3)


def _through_casadi(op: Callable[..., Any], *values: np.ndarray) -> np.ndarray:
    """Build op on SX symbols of the values' shapes, wrap in a Function, evaluate on the values."""
    syms = [ca.SX.sym(f"a{i}", *(v.shape if v.ndim == 2 else (v.size, 1))) for i, v in enumerate(values)]
    f = ca.Function("f", syms, [op(CASADI, *syms)])
    args = [v if v.ndim == 2 else v.reshape(-1, 1) for v in values]
    return np.array(f(*args), dtype=float)


CASES: list[tuple[str, Callable[..., Any], tuple[np.ndarray, ...]]] = [
    ("vec", lambda o, a, b: o.vec([a, b[0], b[1:3]]), (V3, W3)),
    ("mat", lambda o, a: o.mat([[a[0], 0.0, a[1]], [a[2], 1.0, a[0] * a[1]]]), (V3,)),
    ("blocks", lambda o, A: o.blocks([[A, o.zeros(3, 2)], [o.eye(2) @ o.zeros(2, 3), o.eye(2)]]), (A3,)),
    ("diag", lambda o, a: o.diag(a), (V3,)),
    ("transpose", lambda o, A: o.transpose(A), (A3,)),
    ("solve", lambda o, A, b: o.solve(A, b), (A3, V3)),
    ("matvec", lambda o, A, b: A @ b, (A3, V3)),
    ("dot", lambda o, a, b: o.dot(a, b), (V3, W3)),
    ("cross", lambda o, a, b: o.cross(a, b), (V3, W3)),
    ("norm", lambda o, a: o.norm(a), (V3,)),
    ("trig", lambda o, a: o.vec([o.sin(a[0]), o.cos(a[1]), o.tan(a[2])]), (V3,)),
    ("sqrt_fabs", lambda o, a: o.sqrt(o.fabs(a)), (V3,)),
    ("arctan2_arcsin", lambda o, a: o.vec([o.arctan2(a[0], a[1]), o.arcsin(o.tanh(a[2]))]), (V3,)),
    ("sign", lambda o, a: o.sign(a), (V3,)),
    ("clip", lambda o, a: o.clip(a, -0.5, 0.5), (V3,)),
    ("where", lambda o, a, b: o.where(a > b, a, b), (V3, W3)),
    ("power", lambda o, a: o.power(o.fabs(a), 1.5), (V3,)),
    ("elementwise", lambda o, a, b: a * b - 2.0 * a + b, (V3, W3)),
]


@pytest.mark.parametrize(("name", "op", "values"), CASES, ids=[c[0] for c in CASES])
def test_casadi_ops_match_numpy(name: str, op: Callable[..., Any], values: tuple[np.ndarray, ...]) -> None:
    """Each backend operation gives the same numbers symbolically (CasADi graph) and numerically (NumPy).

    Vectors are 1-D in NumPy and n x 1 columns in CasADi, so results are compared after ravel.
    """
    expected = np.asarray(op(NUMPY, *values), dtype=float)
    got = _through_casadi(op, *values)
    assert got.size == expected.size
    np.testing.assert_allclose(got.reshape(expected.shape), expected, atol=ROUNDING_TOL, rtol=ROUNDING_TOL)


def test_numeric_inputs_to_casadi_ops_give_dm() -> None:
    """The CASADI backend also accepts plain numbers (DM constants), as the model's parameter arrays are."""
    got = CASADI.diag(np.array([1.0, 2.0]))
    assert isinstance(got, ca.DM)
    np.testing.assert_array_equal(np.array(got), np.diag([1.0, 2.0]))
    np.testing.assert_array_equal(np.array(CASADI.zeros(2)), np.zeros((2, 1)))
    np.testing.assert_array_equal(np.array(CASADI.eye(3)), np.eye(3))
