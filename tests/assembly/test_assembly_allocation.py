"""Assembly allocation: the configuration matrix about the combined CoM, what each morphology can actuate, and
the two allocators (exact for feasible wrenches, sensible saturation, bounds, rate limits, weights)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from assembly_morphologies import WIDTH, build

from murkit.assembly.allocation import (
    DOF_NAMES,
    QpAllocator,
    actuation_report,
    allocate_pinv,
    assembly_layout,
)
from murkit.assembly.frame import assembly_frame
from murkit.propulsion.geometry import configuration_matrix

#: Matrix identities on O(1) entries: round-off.
MATRIX_ATOL = 1e-12
#: OSQP with polishing, tolerances 1e-9: the equality-constrained solution to ~1e-6 N.
QP_WRENCH_ATOL = 1e-6
#: Height of the horizontal thrusters below the CoM in the bluerov-tank layout (spec 07 column 1), m.
Z_HORIZONTAL = 0.085


def _layout(name):
    morph, X = build(name)
    frame = assembly_frame(morph, X, morph.names)
    return morph, frame, assembly_layout(frame, morph)


@pytest.mark.parametrize("name", ["side-pair", "l-triple", "ring4"])
def test_assembly_matrix_is_the_power_conjugate_of_the_twist_map(name):
    """``B_a = G^T blockdiag(B_i)``: moving each thruster into {a} equals summing module wrenches with G^T
    (independent formulas; spec 02 body-form kinematics)."""
    morph, frame, layout = _layout(name)
    B_blk = scipy.linalg.block_diag(*[configuration_matrix(morph.module(n).thrusters) for n in frame.names])
    np.testing.assert_allclose(layout.B, frame.G.T @ B_blk, atol=MATRIX_ATOL)


def test_one_thruster_wrench_about_the_combined_com_by_hand():
    """Side-by-side pair: thruster t5 of v1 (vertical, axis -z, at y = 0.11 m in v1) sits at
    y = 0.169 + 0.11 m from the combined CoM: 1 N gives Z = -1 N and K = -(0.279)(-1)... = y t_z x ... by hand."""
    _, _, layout = _layout("side-pair")
    j = next(k for k, th in enumerate(layout.thrusters) if (th.module, th.index) == ("v1", 4))
    y = WIDTH / 2 + 0.11
    # p x t with p = (0, y, 0), t = (0, 0, -1): (y * -1 - 0, 0 - 0, 0) = (-y, 0, 0)
    np.testing.assert_allclose(layout.B[:, j], [0, 0, -1, -y, 0, 0], atol=MATRIX_ATOL)


def test_single_bluerov_cannot_actuate_pitch_alone():
    """Standard BlueROV2 (spec 07 layout, verticals assumed at x = 0): rank 5; every attainable wrench has
    M = 0.085 X (the horizontal thrusters sit 0.085 m below the CoM, the verticals give no pitch)."""
    _, _, layout = _layout("single")
    rep = actuation_report(layout)
    assert rep.rank == 5
    n = rep.unactuated[:, 0] * np.sign(rep.unactuated[4, 0])
    expected = np.array([-Z_HORIZONTAL, 0, 0, 0, 1.0, 0]) / np.hypot(Z_HORIZONTAL, 1.0)
    np.testing.assert_allclose(n, expected, atol=1e-9)
    assert rep.dof == {
        "X": "coupled",
        "Y": "independent",
        "Z": "independent",
        "K": "independent",
        "M": "coupled",
        "N": "independent",
    }
    assert rep.coupled_with["M"] == ("X",)


@pytest.mark.parametrize(
    ("name", "rank", "pitch"),
    [
        ("side-pair", 5, "coupled"),  # verticals still all at x = 0 about the combined CoM: no pitch lever
        ("side-triple", 5, "coupled"),
        ("nose-pair", 6, "independent"),  # verticals at x = +-0.25 m: pitch through their lever arms
        ("l-triple", 6, "independent"),  # the rotated vehicle's verticals lie off the y axis
        ("ring4", 6, "independent"),
    ],
)
def test_docked_bluerovs_actuate_what_the_geometry_says(name, rank, pitch):
    """Two and three docked BlueROVs (and a ring of four): side by side, every vertical thruster stays at x = 0
    about the combined CoM, so pitch stays tied to surge (rank 5, M = 0.085 X still); nose to tail or with a
    vehicle turned 90 deg the verticals gain x lever arms and the assembly is fully actuated (rank 6). The side
    pair's roll authority grows through the verticals' larger y lever arms (0.279 m vs 0.11 m)."""
    _, _, layout = _layout(name)
    rep = actuation_report(layout)
    assert rep.rank == rank
    assert rep.dof["M"] == pitch
    if rank == 5:
        n = rep.unactuated[:, 0] * np.sign(rep.unactuated[4, 0])
        np.testing.assert_allclose(n[[0, 4]] / n[4], [-Z_HORIZONTAL, 1.0], atol=1e-9)
    if name == "side-pair":
        single = actuation_report(_layout("single")[2])
        assert rep.capacity["K"][1] > 2.0 * single.capacity["K"][1]


@pytest.mark.parametrize("name", ["single", "side-pair", "l-triple"])
def test_qp_reproduces_every_feasible_wrench(name):
    """Wrenches B t0 with t0 strictly inside the bounds are feasible: the QP's thrusts reproduce them to the
    solver tolerance, within the bounds; through the PWM map the error is at most the dead-zone rounding
    (thrusts below the 0.24 N edge thrust cannot be produced)."""
    rng = np.random.default_rng(7)
    _, _, layout = _layout(name)
    alloc = QpAllocator(layout)
    for _ in range(15):
        t0 = rng.uniform(0.6 * layout.lo, 0.6 * layout.hi)
        wrench = layout.B @ t0
        res = alloc.allocate(wrench)
        assert res.method == "qp" and not res.saturated
        np.testing.assert_allclose(layout.B @ res.thrust_wanted, wrench, atol=QP_WRENCH_ATOL)
        assert np.all(res.thrust_wanted >= layout.lo - 1e-9) and np.all(res.thrust_wanted <= layout.hi + 1e-9)
        gap = np.maximum(np.abs(layout.edge_lo), layout.edge_hi)
        bound = np.abs(layout.B) @ gap
        assert np.all(np.abs(res.wrench_error) <= bound + QP_WRENCH_ATOL)


def test_pinv_is_exact_inside_and_keeps_the_direction_when_saturated():
    """Baseline: a small wrench is reproduced exactly (pseudo-inverse); a wrench four times the pair's surge
    capacity is scaled as a whole, so the achieved wrench is parallel to the desired one with a thruster at
    its bound."""
    _, _, layout = _layout("side-pair")
    rep = actuation_report(layout)
    small = rep.actuated @ np.array([5.0, -3.0, 2.0, 0.5, 1.0])
    res = allocate_pinv(layout, small)
    assert res.scale == 1.0
    np.testing.assert_allclose(layout.B @ res.thrust_wanted, small, atol=1e-9)
    big = np.array([4 * 200.0, 0, 0, 0, 4 * 200.0 * Z_HORIZONTAL, 0])  # attainable direction (M = 0.085 X)
    res = allocate_pinv(layout, big)
    assert res.saturated and 0.0 < res.scale < 0.5
    achieved = layout.B @ res.thrust_wanted
    np.testing.assert_allclose(achieved, res.scale * big, atol=1e-9)
    assert np.any(np.isclose(res.thrust_wanted, layout.hi) | np.isclose(res.thrust_wanted, layout.lo))


def test_qp_saturation_is_no_worse_than_the_baseline_and_respects_bounds():
    """An infeasible wrench: the QP gives the least wrench error (in its force/moment metric) under the bounds,
    so its error is no larger than the direction-preserving baseline's, and every thrust is within bounds."""
    _, _, layout = _layout("side-pair")
    wrench = np.array([300.0, 150.0, 0.0, 0.0, 25.0, 30.0])
    qp = QpAllocator(layout)
    res_qp = qp.allocate(wrench)
    res_pi = allocate_pinv(layout, wrench)
    assert res_qp.method == "qp-lsq" and res_qp.saturated
    t = res_qp.thrust_wanted
    assert np.all(t >= layout.lo - 1e-9) and np.all(t <= layout.hi + 1e-9)
    e_qp = layout.B @ t - wrench
    e_pi = layout.B @ res_pi.thrust_wanted - wrench
    assert e_qp @ qp.Q @ e_qp <= e_pi @ qp.Q @ e_pi + 1e-6


def test_rate_limits_and_preference_weights():
    """Rate limit: successive QP thrusts change by at most rate * period. Weights: a thruster weighted 100x is
    spared (less thrust) while the wrench is still met."""
    _, _, layout = _layout("side-pair")
    qp = QpAllocator(layout, rate_limit=20.0, period=0.05)  # at most 1 N per call
    qp.allocate(np.zeros(6))
    before = qp.previous.copy()
    res = qp.allocate(np.array([40.0, 0, 0, 0, 40.0 * Z_HORIZONTAL, 0]))
    assert np.max(np.abs(res.thrust_wanted - before)) <= 1.0 + 1e-6
    assert res.saturated  # 40 N needs more than 1 N per thruster from rest
    wrench = np.array([20.0, 5.0, 0.0, 0.0, 20.0 * Z_HORIZONTAL, 1.0])
    plain = QpAllocator(layout).allocate(wrench)
    w = np.ones(layout.size)
    w[0] = 100.0
    spared = QpAllocator(layout, weights=w).allocate(wrench)
    np.testing.assert_allclose(layout.B @ spared.thrust_wanted, wrench, atol=QP_WRENCH_ATOL)
    assert abs(spared.thrust_wanted[0]) < 0.5 * abs(plain.thrust_wanted[0])


def test_report_names_every_dof():
    """The report describes all six DOFs, and excluding a thruster changes the layout, not the frame."""
    morph, frame, layout = _layout("side-pair")
    rep = actuation_report(layout)
    text = "\n".join(rep.describe())
    for d in DOF_NAMES:
        assert f"{d}:" in text
    fewer = assembly_layout(frame, morph, excluded={("v0", 0)})
    assert fewer.size == layout.size - 1
    assert actuation_report(fewer).rank == 5
