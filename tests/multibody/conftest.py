import pytest

from murkit.params import ModuleParams


@pytest.fixture
def p1() -> ModuleParams:
    """Table P1 (spec 06): the test module of the verification cases."""
    return ModuleParams(
        mass=20.0,
        inertia=[0.001, 0.001, 0.001],
        added_mass=[2.5, 2.5, 2.5, 5e-4, 5e-4, 5e-4],
        linear_damping=[5, 5, 5, 0.001, 0.001, 0.001],
        r_b=[0, 0, -0.1],
    )
