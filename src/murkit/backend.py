"""Array backends: one physics definition, evaluated numerically (NumPy) or symbolically (CasADi).

Every physics function in murkit takes a backend ``ops`` as its first argument and builds its result only
through the operations below. ``NUMPY`` evaluates on ``numpy.ndarray`` (vectors are 1-D, matrices 2-D);
``CASADI`` builds ``casadi.SX``/``casadi.MX`` graphs (vectors are n x 1 columns). The same source code
therefore yields the simulator's numbers and the optimiser's expression graph, and a test asserts that the
two agree (see ``docs/decisions/001-backend-strategy.md``).

Operations that both array types already support with the same meaning (``+ - *`` elementwise, ``@`` matrix
product, indexing ``x[i]`` and slicing ``x[a:b]`` of vectors) are used directly.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Final

import casadi as ca
import numpy as np

Array = Any
"""A vector or matrix of either backend (``numpy.ndarray`` or ``casadi.SX``/``MX``/``DM``)."""


class NumpyOps:
    """NumPy backend: float64 arrays, vectors 1-D."""

    name: Final = "numpy"

    @staticmethod
    def vec(entries: Sequence[Any]) -> Array:
        """Stack scalars or vectors into one vector."""
        return np.hstack([np.ravel(np.asarray(e, dtype=float)) for e in entries])

    @staticmethod
    def mat(rows: Sequence[Sequence[Any]]) -> Array:
        """Build a matrix from rows of scalar entries."""
        return np.array(rows, dtype=float)

    @staticmethod
    def blocks(rows: Sequence[Sequence[Array]]) -> Array:
        """Assemble a block matrix from rows of 2-D blocks."""
        return np.block([[np.atleast_2d(b) for b in row] for row in rows])

    @staticmethod
    def zeros(n: int, m: int | None = None) -> Array:
        """Zero vector (``m`` is None) or matrix."""
        return np.zeros(n) if m is None else np.zeros((n, m))

    @staticmethod
    def eye(n: int) -> Array:
        """Identity matrix."""
        return np.eye(n)

    @staticmethod
    def diag(v: Array) -> Array:
        """Diagonal matrix from a vector."""
        return np.diag(np.ravel(v))

    @staticmethod
    def transpose(a: Array) -> Array:
        """Matrix transpose."""
        return np.transpose(a)

    @staticmethod
    def solve(a: Array, b: Array) -> Array:
        """Solve ``a x = b``."""
        return np.linalg.solve(a, b)

    @staticmethod
    def dot(a: Array, b: Array) -> Array:
        """Inner product of two vectors (a scalar)."""
        return np.dot(np.ravel(a), np.ravel(b))

    @staticmethod
    def cross(a: Array, b: Array) -> Array:
        """Cross product of two 3-vectors."""
        return np.cross(a, b)

    @staticmethod
    def norm(a: Array) -> Array:
        """Euclidean norm of a vector."""
        return np.linalg.norm(a)

    sin = staticmethod(np.sin)
    cos = staticmethod(np.cos)
    tan = staticmethod(np.tan)
    sqrt = staticmethod(np.sqrt)
    exp = staticmethod(np.exp)
    fabs = staticmethod(np.abs)
    arctan2 = staticmethod(np.arctan2)
    arcsin = staticmethod(np.arcsin)
    tanh = staticmethod(np.tanh)
    sign = staticmethod(np.sign)

    @staticmethod
    def clip(a: Array, lo: Array, hi: Array) -> Array:
        """Clamp elementwise."""
        return np.clip(a, lo, hi)

    @staticmethod
    def where(cond: Array, a: Array, b: Array) -> Array:
        """Elementwise choice."""
        return np.where(cond, a, b)

    @staticmethod
    def power(a: Array, p: float) -> Array:
        """Elementwise power."""
        return np.power(a, p)


class CasadiOps:
    """CasADi backend: symbolic (``SX``/``MX``) or numeric (``DM``) column vectors."""

    name: Final = "casadi"

    @staticmethod
    def vec(entries: Sequence[Any]) -> Array:
        """Stack scalars or column vectors into one column vector."""
        parts: list[Any] = [ca.vec(e) if isinstance(e, (ca.SX, ca.MX, ca.DM)) else e for e in entries]
        return ca.vertcat(*parts)

    @staticmethod
    def mat(rows: Sequence[Sequence[Any]]) -> Array:
        """Build a matrix from rows of scalar entries."""
        return ca.vertcat(*[ca.horzcat(*row) for row in rows])

    @staticmethod
    def blocks(rows: Sequence[Sequence[Array]]) -> Array:
        """Assemble a block matrix from rows of 2-D blocks."""
        return ca.vertcat(*[ca.horzcat(*row) for row in rows])

    @staticmethod
    def zeros(n: int, m: int | None = None) -> Array:
        """Zero vector (``m`` is None) or matrix."""
        return ca.DM.zeros(n, 1 if m is None else m)

    @staticmethod
    def eye(n: int) -> Array:
        """Identity matrix."""
        return ca.DM.eye(n)

    @staticmethod
    def diag(v: Array) -> Array:
        """Diagonal matrix from a vector."""
        if isinstance(v, np.ndarray):
            return ca.DM(np.diag(np.ravel(v)))
        return ca.diag(v)

    @staticmethod
    def transpose(a: Array) -> Array:
        """Matrix transpose."""
        return a.T if isinstance(a, (ca.SX, ca.MX, ca.DM)) else np.transpose(a)

    @staticmethod
    def solve(a: Array, b: Array) -> Array:
        """Solve ``a x = b`` (symbolic-friendly)."""
        return ca.solve(a, b)

    @staticmethod
    def dot(a: Array, b: Array) -> Array:
        """Inner product of two vectors (a scalar)."""
        return ca.dot(a, b)

    @staticmethod
    def cross(a: Array, b: Array) -> Array:
        """Cross product of two 3-vectors."""
        return ca.cross(a, b)

    @staticmethod
    def norm(a: Array) -> Array:
        """Euclidean norm of a vector."""
        return ca.norm_2(a)

    sin = staticmethod(ca.sin)
    cos = staticmethod(ca.cos)
    tan = staticmethod(ca.tan)
    sqrt = staticmethod(ca.sqrt)
    exp = staticmethod(ca.exp)
    fabs = staticmethod(ca.fabs)
    arctan2 = staticmethod(ca.atan2)
    arcsin = staticmethod(ca.asin)
    tanh = staticmethod(ca.tanh)
    sign = staticmethod(ca.sign)

    @staticmethod
    def clip(a: Array, lo: Array, hi: Array) -> Array:
        """Clamp elementwise."""
        return ca.fmin(ca.fmax(a, lo), hi)

    @staticmethod
    def where(cond: Array, a: Array, b: Array) -> Array:
        """Elementwise choice."""
        return ca.if_else(cond, a, b)

    @staticmethod
    def power(a: Array, p: float) -> Array:
        """Elementwise power."""
        return a**p


Ops = type[NumpyOps] | type[CasadiOps]
"""Type of a backend argument."""

NUMPY: Final = NumpyOps
CASADI: Final = CasadiOps
