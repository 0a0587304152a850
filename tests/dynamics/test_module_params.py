"""ModuleParams and Environment validation (spec 06: positive magnitudes, positive mass, SPD inertia and mass
matrix; issue 2: every refusal names the key) and the flattening used by identification and MPC."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from murkit.errors import MurkitInputError, ParameterError
from murkit.params.vehicle import (
    ADDED_MASS_NAMES,
    LINEAR_DAMPING_NAMES,
    QUADRATIC_DAMPING_NAMES,
    Environment,
    ModuleParams,
)

GOOD: dict[str, Any] = {
    "mass": 14.3,
    "inertia": [0.13, 0.16, 0.02],
    "added_mass": [6.49, 8.1, 7.41, 0.0074, 0.0317, 0.0453],
    "linear_damping": [0.61, 3.0, 1.9, 0.05, 0.0353, 0.0764],
    "quadratic_damping": [3.8, 18.9, 12.1, 0.0082, 0.05, 0.108],
    "r_b": [0.0, 0.0, -0.0114],
    "volume": 0.0143,
}


def _make(**changes: Any) -> ModuleParams:
    values = dict(GOOD)
    values.update(changes)
    return ModuleParams(**values)


def test_good_parameters_build_the_spec_mass_matrix() -> None:
    """M = blockdiag(m I3, I_g) + diag(added mass) (spec 01), and B = rho g V, W = m g."""
    p = _make()
    expected = np.diag([14.3 + 6.49, 14.3 + 8.1, 14.3 + 7.41, 0.13 + 0.0074, 0.16 + 0.0317, 0.02 + 0.0453])
    np.testing.assert_allclose(p.M, expected, rtol=1e-15)
    env = Environment()
    assert p.weight(env) == pytest.approx(14.3 * 9.81, rel=1e-15)
    assert p.buoyancy(env) == pytest.approx(1000.0 * 9.81 * 0.0143, rel=1e-15)
    assert _make(volume=None).buoyancy(env) == p.weight(env)  # None means neutrally buoyant


REFUSALS = [
    ("mass", {"mass": 0.0}),
    ("mass", {"mass": -1.0}),
    ("mass", {"mass": float("nan")}),
    ("mass", {"mass": float("inf")}),
    ("inertia", {"inertia": [0.1, -0.1, 0.1]}),
    ("inertia", {"inertia": [0.1, 0.0, 0.1]}),
    (
        "inertia",
        {"inertia": [[0.1, 0.2, 0.0], [0.2, 0.1, 0.0], [0.0, 0.0, 0.1]]},
    ),  # symmetric, eigenvalue < 0
    ("inertia", {"inertia": [[0.1, 0.01, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.1]]}),  # not symmetric
    ("inertia", {"inertia": [0.1, float("nan"), 0.1]}),
    ("inertia", {"inertia": [0.1, 0.1]}),
    ("inertia", {"inertia": np.eye(2)}),
    ("volume", {"volume": 0.0}),
    ("volume", {"volume": -0.01}),
    ("volume", {"volume": float("nan")}),
    ("r_b", {"r_b": [0.0, 0.0]}),
    ("r_b", {"r_b": [0.0, float("inf"), 0.0]}),
]
for _key in ("added_mass", "linear_damping", "quadratic_damping"):
    REFUSALS += [
        (_key, {_key: [1.0, 1.0, 1.0, 1.0, 1.0, -0.1]}),
        (_key, {_key: [1.0] * 5}),
        (_key, {_key: [1.0] * 7}),
        (_key, {_key: [1.0, float("nan"), 1.0, 1.0, 1.0, 1.0]}),
    ]


@pytest.mark.parametrize(("key", "change"), REFUSALS, ids=[f"{k}-{i}" for i, (k, _) in enumerate(REFUSALS)])
def test_module_params_refusals_name_the_key(key: str, change: dict[str, Any]) -> None:
    """Each invalid field raises ParameterError (a MurkitInputError: CLI exit 2) whose key is that field."""
    with pytest.raises(ParameterError) as info:
        _make(**change)
    assert isinstance(info.value, MurkitInputError)
    assert info.value.key == key
    assert key in str(info.value)


def test_negative_magnitude_message_names_the_axis_and_convention() -> None:
    """A Fossen-style negative derivative is refused with axis and positive-magnitude rule (spec 06)."""
    with pytest.raises(ParameterError, match="heave") as info:
        _make(linear_damping=[0.61, 3.0, -1.9, 0.05, 0.0353, 0.0764])
    assert "positive magnitudes" in str(info.value)


@pytest.mark.parametrize(
    ("key", "change"),
    [
        ("g", {"g": 0.0}),
        ("g", {"g": -9.81}),
        ("g", {"g": float("nan")}),
        ("rho", {"rho": 0.0}),
        ("rho", {"rho": float("inf")}),
        ("current_n", {"current_n": [0.1, 0.2]}),
        ("current_n", {"current_n": [0.1, float("nan"), 0.0]}),
    ],
)
def test_environment_refusals_name_the_key(key: str, change: dict[str, Any]) -> None:
    """Non-positive or non-finite g or rho and a malformed current raise ParameterError naming the key."""
    with pytest.raises(ParameterError) as info:
        Environment(**change)
    assert info.value.key == key


def test_parameters_are_frozen_and_read_only() -> None:
    """Frozen dataclass with read-only arrays (style habit 1): no hidden mutation of shared parameters."""
    p = _make()
    with pytest.raises((AttributeError, TypeError)):
        p.mass = 1.0  # type: ignore[misc]
    with pytest.raises(ValueError):
        p.added_mass[0] = 0.0


def test_names_order() -> None:
    """names(): added mass, linear, quadratic damping (SNAME, surge..yaw), then r_b, 21 unique entries."""
    names = ModuleParams.names()
    assert names == (
        *ADDED_MASS_NAMES,
        *LINEAR_DAMPING_NAMES,
        *QUADRATIC_DAMPING_NAMES,
        "r_b_x",
        "r_b_y",
        "r_b_z",
    )
    assert names[:3] == ("X_udot", "Y_vdot", "Z_wdot") and names[12] == "X_uabsu"
    assert len(set(names)) == 21


def test_to_vector_layout_hand_checked() -> None:
    """to_vector() places each field where names() says (hand-checked entries)."""
    v = _make().to_vector()
    names = ModuleParams.names()
    assert v[names.index("Y_vdot")] == 8.1
    assert v[names.index("N_r")] == 0.0764
    assert v[names.index("Z_wabsw")] == 12.1
    assert v[names.index("r_b_z")] == -0.0114


@settings(max_examples=40, deadline=None)
@given(
    arrays(np.float64, 18, elements=st.floats(0.0, 50.0, allow_nan=False)),
    arrays(np.float64, 3, elements=st.floats(-0.5, 0.5, allow_nan=False)),
)
def test_vector_round_trip(magnitudes: np.ndarray, r_b: np.ndarray) -> None:
    """from_vector(v).to_vector() == v, and from_vector(to_vector()) reproduces every field (inverse maps)."""
    v = np.concatenate([magnitudes, r_b])
    p = _make().from_vector(v)
    np.testing.assert_array_equal(p.to_vector(), v)
    assert p.mass == GOOD["mass"] and p.volume == GOOD["volume"]
    q = p.from_vector(p.to_vector())
    for key in ("added_mass", "linear_damping", "quadratic_damping", "r_b", "inertia"):
        np.testing.assert_array_equal(getattr(q, key), getattr(p, key))


def test_from_vector_refusals() -> None:
    """A parameter vector of the wrong length, or one with a negative magnitude, is refused with its key."""
    p = _make()
    with pytest.raises(ParameterError) as info:
        p.from_vector(np.zeros(20))
    assert info.value.key == "param_vec"
    bad = p.to_vector()
    bad[ModuleParams.names().index("M_q")] = -1.0
    with pytest.raises(ParameterError) as info:
        p.from_vector(bad)
    assert info.value.key == "linear_damping"
