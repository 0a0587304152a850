"""The source's verification cases (spec 02, "Reference scenarios") and the spec-02 invariants."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.signal import find_peaks

from murkit.dynamics.fossen import state_vector as free_state
from murkit.multibody import Module, Morphology, connection_from_poses
from murkit.params import ModuleParams
from murkit.sim import SimOptions, simulate

Q_ROLL90 = np.array([np.sqrt(0.5), np.sqrt(0.5), 0.0, 0.0])


def case_a(p1: ModuleParams, l: float, duration: float, **opts):
    A, B = Module(name="A", params=p1), Module(name="B", params=p1)
    xa = free_state()
    xb = free_state((0, l, 0), Q_ROLL90)
    conn = connection_from_poses("A", "B", xa[:3], xa[3:7], xb[:3], xb[3:7], np.array([0, l / 2, 0]))
    mor = Morphology(modules=(A, B), connections=(conn,))
    return simulate(mor, np.vstack([xa, xb]), duration, options=SimOptions(**opts))


def test_case_a_pendulum_heads_to_plus_minus_45(p1):
    """Case A: only restoring forces act; the pair swings about its common CoM so that the combined CoB
    (midway between the two CoBs) ends up straight above the common CoM: A at -45 deg roll, B at +45 deg
    (spec 02), and the weld makes B's sway velocity equal minus A's heave velocity (B is rolled 90 deg)."""
    tr = case_a(p1, 1.0, 60.0, dt=0.02)
    assert np.degrees(tr.column("A.roll")[-1]) == pytest.approx(-45.0, abs=0.5)
    assert np.degrees(tr.column("B.roll")[-1]) == pytest.approx(45.0, abs=0.5)
    assert np.max(np.abs(tr.column("B.v") + tr.column("A.w"))) < 1e-9


def _first_peak_time(t, roll):
    """Time of the first local maximum of the roll (after the initial swing towards -45 and back)."""
    peaks, _ = find_peaks(roll)
    return t[peaks[0]]


def pendulum_first_peak(p1: ModuleParams, l: float) -> float:
    """Independent 1-DOF model of spec 02: theta_ddot = -(g/l1^2)(r_y cos th - r_z sin th)
    - (D_Q l1 |th_dot| th_dot + D_L th_dot)/m with l1 = l/2.

    Mass assumptions: the modules' own rotational inertia (0.001 kg m^2) is ignored, as in the spec; the
    restoring torque comes from the buoyancy B = W = m g of the dry mass m = 20 kg, while the inertia of the
    swinging modules includes their added mass (m_eff = m + 2.5 kg, isotropic in sway/heave), so
    theta_ddot = -(m g / (m_eff l1^2))(...) - (...)/m_eff. (The spec's form with m in both places is the
    m_a = 0 special case; with m_a = 2.5 kg it would be 6 % fast.) r = (r_b,A + r_b,B)/2 in A's frame at rest:
    A's CoB offset [0, 0, -0.1] and B's (rolled 90 deg) [0, 0.1, 0] -> r = [0, 0.05, -0.05]. theta is A's roll.
    """
    g = 9.81
    l1 = l / 2
    r_y, r_z = 0.05, -0.05
    D_L = p1.linear_damping[1]
    D_Q = p1.quadratic_damping[1]
    m = p1.mass
    m_eff = m + p1.added_mass[1]

    def f(t, s):
        th, thd = s
        restoring = -(m * g / (m_eff * l1**2)) * (r_y * np.cos(th) - r_z * np.sin(th))
        return [thd, restoring - (D_Q * l1 * abs(thd) * thd + D_L * thd) / m_eff]

    t = np.linspace(0, 30, 30001)
    sol = solve_ivp(f, (0, 30), [0.0, 0.0], t_eval=t, rtol=1e-10, atol=1e-12)
    return float(_first_peak_time(sol.t, sol.y[0]))


@pytest.mark.parametrize("l", [1.0, 2.0, 3.0])
def test_case_a_first_peak_matches_1dof_pendulum(p1, l):
    """Case A vs the analytic 1-DOF pendulum of spec 02 (independent model): first-peak time within 3 %."""
    tr = case_a(p1, l, 25.0, dt=0.01)
    t_sim = _first_peak_time(tr.t, tr.column("A.roll"))
    assert t_sim == pytest.approx(pendulum_first_peak(p1, l), rel=0.03)


def test_case_a_period_grows_with_length(p1):
    """Case A: the oscillation period grows with the rod length l (spec 02)."""
    times = [
        _first_peak_time(*(lambda tr: (tr.t, tr.column("A.roll")))(case_a(p1, l, 25.0, dt=0.02)))
        for l in (0.5, 1.5, 2.5)
    ]
    assert times[0] < times[1] < times[2]


def case_b(p1: ModuleParams, X_u_b: float, duration: float = 20.0):
    from dataclasses import replace

    pb = replace(p1, linear_damping=np.array([X_u_b, 5, 5, 0.001, 0.001, 0.001]))
    A, B = Module(name="A", params=p1), Module(name="B", params=pb)
    xa, xb = free_state(), free_state((0, 1, 0))
    conn = connection_from_poses("A", "B", xa[:3], xa[3:7], xb[:3], xb[3:7], np.array([0, 0.5, 0]))
    from murkit.sim import ModuleInput

    wrench = ModuleInput(wrench=[1, 0, 0, 0, 0, 0])
    return simulate(
        Morphology(modules=(A, B), connections=(conn,)),
        np.vstack([xa, xb]),
        duration,
        inputs={"A": wrench, "B": wrench},
        options=SimOptions(dt=0.02),
    )


def test_case_b_damping_bends_path_towards_b():
    """Case B: equal damping gives a straight path; more surge damping on B (at +E) turns the pair towards
    B's side (positive yaw in NED turns towards +E), more for X_u = 15 than 10 (spec 02)."""
    p1 = ModuleParams(
        mass=20.0, inertia=[0.001] * 3, added_mass=[2.5, 2.5, 2.5, 5e-4, 5e-4, 5e-4],
        linear_damping=[5, 5, 5, 0.001, 0.001, 0.001], r_b=[0, 0, -0.1],
    )  # fmt: skip
    yaw = {}
    east = {}
    for X_u in (5.0, 10.0, 15.0):
        tr = case_b(p1, X_u)
        yaw[X_u] = tr.column("A.yaw")[-1]
        east[X_u] = tr.column("A.y")[-1]
    assert abs(yaw[5.0]) < 1e-9 and abs(east[5.0]) < 1e-9
    assert 0.0 < yaw[10.0] < yaw[15.0]
    assert 0.0 < east[10.0] < east[15.0]
