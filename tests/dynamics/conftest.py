"""Shared helpers of the single-vehicle dynamics tests: a tiny RK4 (the simulator's integrators are tested
elsewhere) and a parameter set with the numbers of spec 06, table P2."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from murkit.params.vehicle import ModuleParams

Rhs = Callable[[np.ndarray], np.ndarray]
Integrator = Callable[[Rhs, np.ndarray, float, int], np.ndarray]


def rk4(f: Rhs, x0: np.ndarray, dt: float, steps: int) -> np.ndarray:
    """Classical fixed-step Runge-Kutta 4 of an autonomous x_dot = f(x); returns (steps + 1, n) states."""
    out = np.empty((steps + 1, x0.size))
    out[0] = x = np.asarray(x0, dtype=float)
    for i in range(steps):
        k1 = f(x)
        k2 = f(x + 0.5 * dt * k1)
        k3 = f(x + 0.5 * dt * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        out[i + 1] = x
    return out


@pytest.fixture
def integrate() -> Integrator:
    """The RK4 helper as a fixture."""
    return rk4


def p2_params(**changes: object) -> ModuleParams:
    """Spherical module with thruster, spec 06 table P2 (hand-typed; CoB 0.0114 m above the CoM)."""
    values: dict[str, object] = {
        "mass": 14.3,
        "inertia": [0.13, 0.16, 0.02],
        "added_mass": [6.49, 8.1, 7.41, 0.0074, 0.0317, 0.0453],
        "quadratic_damping": [3.8, 18.9, 12.1, 0.0082, 0.05, 0.108],
        "linear_damping": [0.61, 3.0, 1.9, 0.05, 0.0353, 0.0764],
        "r_b": [0.0, 0.0, -0.0114],
    }
    values.update(changes)
    return ModuleParams(**values)  # type: ignore[arg-type]


@pytest.fixture
def p2() -> Callable[..., ModuleParams]:
    """Factory of P2-like parameter sets, fields overridable."""
    return p2_params


def upright_state(**entries: float) -> np.ndarray:
    """13-state at the origin, upright (q = [1, 0, 0, 0]), with named velocity entries u v w p q r set."""
    x = np.zeros(13)
    x[3] = 1.0
    for name, value in entries.items():
        x[7 + "uvwpqr".index(name)] = value
    return x


@pytest.fixture
def upright() -> Callable[..., np.ndarray]:
    """Factory of upright states."""
    return upright_state
