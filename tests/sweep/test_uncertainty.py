"""The ``uncertainties:`` section: seeds, draws and their statistics, how draws enter a sample's scenario, and
strict validation (every refusal names the file and the dotted key). No Dask here."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from sweep_cases import DAMPING_STD, MASS_KG, MASS_SPREAD, SEED, murkit, surge_doc, write_doc

from murkit.errors import ScenarioError
from murkit.scenario.morphology import scenario_from_dict
from murkit.sweep import draw_values, plan_from_dict, sample_document, sample_scenario, sample_seed

FILE = "scenario.yaml"
EXACT = 1e-12  # draws enter the scenario unchanged; only float round-off separates them
# Statistical bounds: 4 standard errors of the estimator (a fixed seed makes the test deterministic; a
# correct sampler would fail such a bound with probability ~6e-5 for a random seed).
N_STAT = 4000
Z_BOUND = 4.0


def _plan(doc: dict[str, Any]) -> Any:
    return plan_from_dict(doc, file=FILE)


def test_sample_seeds_are_numpy_spawned_children() -> None:
    """Reference: NumPy's documented ``SeedSequence(seed).spawn(N)[k]``. Sample k's damping draw equals the first
    normal variate of that child's generator, scaled by the relative rule value = nominal (1 + std z); its mass
    draw is the following uniform variate. Independent of N (sample 3 is the same in sweeps of 4 and 10)."""
    plan = _plan(surge_doc())
    children = np.random.SeedSequence(SEED).spawn(10)
    for k in (0, 3, 9):
        rng = np.random.default_rng(children[k])
        z = rng.normal(0.0, DAMPING_STD)
        x = rng.uniform(-MASS_SPREAD, MASS_SPREAD)
        values = draw_values(plan.spec, k)
        assert values["A.linear_damping[0]"] == pytest.approx(5.0 * (1.0 + z), abs=EXACT)
        assert values["A.mass"] == pytest.approx(MASS_KG * (1.0 + x), abs=EXACT)
        assert sample_seed(SEED, k).spawn_key == (k,)
    assert np.random.SeedSequence(SEED).spawn(4)[3].generate_state(4).tolist() == (
        children[3].generate_state(4).tolist()
    )


def test_same_seed_same_draws_other_seed_or_sample_differ() -> None:
    """Reproducibility: the same seed and sample give identical draws (a second plan from the same document);
    another sample index or another base seed gives different ones."""
    a, b = _plan(surge_doc()), _plan(surge_doc())
    assert draw_values(a.spec, 5) == draw_values(b.spec, 5)
    assert draw_values(a.spec, 5) != draw_values(a.spec, 6)
    other = _plan(surge_doc(seed=SEED + 1))
    assert draw_values(other.spec, 5) != draw_values(a.spec, 5)


def test_normal_relative_draws_have_the_stated_mean_and_std() -> None:
    """mass ~ 20 kg (1 + N(0.02, 0.1)): over 4000 samples the mean is within 4 standard errors
    (sigma / sqrt(n)) of 20 * 1.02 kg and the sample std within 4 standard errors (sigma / sqrt(2n)) of 2 kg."""
    doc = surge_doc(
        parameters=[
            {
                "key": "mass",
                "modules": ["A"],
                "distribution": "normal",
                "mean": 0.02,
                "std": 0.1,
                "relative": True,
            }
        ]
    )
    spec = _plan(doc).spec
    m = np.array([draw_values(spec, k)["A.mass"] for k in range(N_STAT)])
    sigma = MASS_KG * 0.1
    assert abs(m.mean() - MASS_KG * 1.02) < Z_BOUND * sigma / np.sqrt(N_STAT)
    assert abs(m.std(ddof=1) - sigma) < Z_BOUND * sigma / np.sqrt(2 * N_STAT)


def test_uniform_absolute_draws_cover_the_interval_with_the_stated_moments() -> None:
    """X_u = 5 + U(-2, 3) kg/s: every draw lies in [3, 8]; the mean is within 4 standard errors of 5.5 and the
    variance within 4 standard errors of (b - a)^2 / 12 (the variance of a uniform variance estimator is
    (mu4 - sigma^4) / n with mu4 = (b - a)^4 / 80)."""
    doc = surge_doc(
        parameters=[
            {"key": "linear_damping[0]", "modules": ["A"], "distribution": "uniform", "low": -2.0, "high": 3.0,
             "relative": False}
        ]
    )  # fmt: skip
    spec = _plan(doc).spec
    d = np.array([draw_values(spec, k)["A.linear_damping[0]"] for k in range(N_STAT)])
    assert d.min() >= 3.0 and d.max() <= 8.0
    var = 25.0 / 12.0
    assert abs(d.mean() - 5.5) < Z_BOUND * np.sqrt(var / N_STAT)
    assert abs(d.var(ddof=1) - var) < Z_BOUND * np.sqrt((625.0 / 80.0 - var**2) / N_STAT)
    assert d.min() < 3.1 and d.max() > 7.9  # the whole interval is reached


def _pair_doc(shared: bool) -> dict[str, Any]:
    doc = surge_doc(
        parameters=[
            {"key": "mass", "modules": ["A", "B"], "distribution": "normal", "std": 0.1, "relative": True,
             "shared": shared}
        ]
    )  # fmt: skip
    doc["modules"]["B"] = {"preset": "test-module", "position": [0, 3, 0]}
    return doc


def test_shared_draws_scale_every_module_alike_per_module_draws_differ() -> None:
    """shared: one relative draw for A and B, so their masses stay equal (both nominal 20 kg); per module: two
    independent draws, so they differ."""
    shared, own = _plan(_pair_doc(True)).spec, _plan(_pair_doc(False)).spec
    for k in range(5):
        s, o = draw_values(shared, k), draw_values(own, k)
        assert s["A.mass"] == s["B.mass"] != MASS_KG
        assert o["A.mass"] != o["B.mass"]


def test_sample_scenario_carries_the_draws_and_keeps_the_rest_nominal() -> None:
    """Reference: table P1 (spec 06) for the nominal values. Sample k's module has the drawn X_u and mass, the
    other damping entries and the inertia of table P1; an initial-velocity and a wrench draw land in X0 and the
    inputs; nothing else changes."""
    params = [
        {"key": "linear_damping[0]", "modules": ["A"], "distribution": "normal", "std": 0.2, "relative": True},
        {"key": "mass", "modules": ["A"], "distribution": "uniform", "low": -0.1, "high": 0.1, "relative": True},
        {"key": "initial.velocity[1]", "modules": ["A"], "distribution": "normal", "std": 0.05, "relative": False},
        {"key": "input.wrench[5]", "modules": ["A"], "distribution": "uniform", "low": -0.2, "high": 0.2,
         "relative": False},
    ]  # fmt: skip
    plan = _plan(surge_doc(parameters=params))
    values, scenario = sample_scenario(plan, 2)
    assert values == draw_values(plan.spec, 2)
    p = scenario.morphology.modules[0].params
    assert p.linear_damping[0] == pytest.approx(values["A.linear_damping[0]"], abs=EXACT)
    assert p.linear_damping[1:].tolist() == [5.0, 5.0, 0.001, 0.001, 0.001]
    assert p.mass == pytest.approx(values["A.mass"], abs=EXACT)
    np.testing.assert_array_equal(p.inertia, np.diag([0.001, 0.001, 0.001]))
    assert p.added_mass.tolist() == [2.5, 2.5, 2.5, 0.0005, 0.0005, 0.0005]
    assert scenario.X0[0, 7:13].tolist() == pytest.approx([0.0, values["A.initial.velocity[1]"], 0, 0, 0, 0])
    assert scenario.inputs["A"].wrench.tolist() == pytest.approx([1, 0, 0, 0, 0, values["A.input.wrench[5]"]])
    assert plan.scenario.morphology.modules[0].params.mass == MASS_KG  # the nominal plan is untouched


def test_preset_draws_on_a_shifted_body_origin_keep_the_com_inertia() -> None:
    """wu2018 states r_b, r_g = [0, 0, 0.02] m and the inertia about its body origin (spec 07). A mass draw must
    leave the inertia about the CoM at its nominal value (the parallel-axis shift uses the nominal mass), and an
    absolute r_b[2] draw d moves the CoB in the CoM frame by exactly d - r_b_file[2]."""
    doc = surge_doc(
        parameters=[
            {"key": "mass", "modules": ["A"], "distribution": "normal", "std": 0.1, "relative": True},
            {"key": "r_b[2]", "modules": ["A"], "distribution": "normal", "std": 0.01, "relative": False},
        ]
    )
    doc["modules"]["A"] = {"preset": "bluerov2-heavy-wu2018"}
    plan = _plan(doc)
    nominal = plan.scenario.morphology.modules[0].params
    r_b_file = plan.spec.parameters[1].nominal[0]
    assert r_b_file == pytest.approx(nominal.r_b[2] + 0.02, abs=EXACT)
    values, scenario = sample_scenario(plan, 0)
    p = scenario.morphology.modules[0].params
    assert p.mass != nominal.mass
    np.testing.assert_allclose(p.inertia, nominal.inertia, rtol=0, atol=EXACT)
    assert p.r_b[2] - nominal.r_b[2] == pytest.approx(values["A.r_b[2]"] - r_b_file, abs=EXACT)
    assert p.r_b[:2].tolist() == nominal.r_b[:2].tolist()


def test_a_sample_drawn_at_the_nominal_values_is_the_nominal_scenario() -> None:
    """Writing the nominal values back (mass, r_b, damping, velocity on wu2018 with its shifted origin and 8
    thrusters) and loading the sample document, presets inlined, reproduces the nominal scenario exactly:
    parameters, thrusters, ports, initial state and inputs."""
    params = [
        {"key": "mass", "modules": ["A", "B"], "distribution": "normal", "std": 0.1, "relative": True},
        {"key": "r_b[2]", "modules": ["A"], "distribution": "normal", "std": 0.01, "relative": False},
        {"key": "quadratic_damping[3]", "modules": ["B"], "distribution": "normal", "std": 0.1, "relative": True},
        {"key": "initial.velocity[0]", "modules": ["A"], "distribution": "normal", "std": 0.1, "relative": False},
    ]  # fmt: skip
    doc = surge_doc(parameters=params)
    doc["modules"] = {
        "A": {"preset": "bluerov2-heavy-wu2018", "velocity": [0.1, 0, 0, 0, 0, 0]},
        "B": {"preset": "bluerov-tank", "position": [0, 2, 0], "overrides": {"mass": 11.0}},
    }
    plan = _plan(doc)
    nominal = {label: v for p in plan.spec.parameters for label, v in zip(p.labels(), p.nominal, strict=True)}
    sample = sample_document(plan, nominal)
    assert "preset" not in sample["modules"]["A"] and sample["modules"]["B"]["overrides"]["mass"] == 11.0
    scenario = scenario_from_dict(sample, file=FILE)
    for got, want in zip(scenario.morphology.modules, plan.scenario.morphology.modules, strict=True):
        assert got.params.mass == want.params.mass and got.params.volume == want.params.volume
        np.testing.assert_allclose(got.params.inertia, want.params.inertia, rtol=0, atol=EXACT)
        np.testing.assert_allclose(got.params.to_vector(), want.params.to_vector(), rtol=0, atol=EXACT)
        assert [t.name for t in got.thrusters] == [t.name for t in want.thrusters] and got.thrusters
        for tg, tw in zip(got.thrusters, want.thrusters, strict=True):
            assert tg.model == tw.model and (tg.pwm_min_us, tg.pwm_max_us) == (tw.pwm_min_us, tw.pwm_max_us)
            np.testing.assert_array_equal(tg.position, tw.position)
            np.testing.assert_array_equal(tg.direction, tw.direction)
        assert set(got.ports) == set(want.ports)
        for name in got.ports:
            np.testing.assert_array_equal(got.ports[name].position, want.ports[name].position)
    np.testing.assert_array_equal(scenario.X0, plan.scenario.X0)
    assert scenario.inputs["A"].wrench.tolist() == plan.scenario.inputs["A"].wrench.tolist()


def test_attitude_and_pwm_draws() -> None:
    """A free module given by a quaternion (identity): a yaw draw psi in degrees gives the quaternion
    [cos(psi/2), 0, 0, sin(psi/2)] (rotation about z, hand-computed); a constant-PWM draw replaces that
    thruster's command and leaves the others at 1500 us."""
    params = [
        {"key": "initial.euler_deg[2]", "modules": ["A"], "distribution": "normal", "std": 20.0, "relative": False},
        {"key": "input.pwm[0]", "modules": ["A"], "distribution": "normal", "std": 40.0, "relative": False},
    ]  # fmt: skip
    doc = surge_doc(parameters=params)
    doc["modules"]["A"] = {"preset": "bluerov-tank", "quaternion": [1, 0, 0, 0]}
    doc["inputs"]["A"] = {"pwm": [1500.0] * 6}
    values, scenario = sample_scenario(_plan(doc), 1)
    psi = np.radians(values["A.initial.euler_deg[2]"])
    assert scenario.X0[0, 3:7].tolist() == pytest.approx([np.cos(psi / 2), 0, 0, np.sin(psi / 2)], abs=1e-12)
    pwm = scenario.inputs["A"].pwm_values
    assert pwm is not None and pwm[0, 0] == values["A.input.pwm[0]"] and pwm[0, 1:].tolist() == [1500.0] * 5


def test_a_refused_draw_names_the_key() -> None:
    """X_|u|u = 0 + N(0, 1): some draws are negative, which the preset loader refuses (positive magnitudes,
    spec 06): building such a sample raises a ScenarioError naming the module's override key."""
    doc = surge_doc(
        parameters=[
            {"key": "quadratic_damping[0]", "modules": ["A"], "distribution": "normal", "std": 1.0,
             "relative": False}
        ]
    )  # fmt: skip
    plan = _plan(doc)
    k = next(k for k in range(50) if draw_values(plan.spec, k)["A.quadratic_damping[0]"] < 0)
    with pytest.raises(ScenarioError) as err:
        sample_scenario(plan, k)
    key = err.value.key or ""
    # (samples carry their preset inline, so the loader names modules.A.params.overrides.<key>)
    assert (
        err.value.file == FILE
        and key.startswith("modules.A.")
        and key.endswith("overrides.quadratic_damping")
    )


def _par(j: int, **changes: Any) -> Any:
    def edit(unc: dict[str, Any]) -> None:
        unc["parameters"][j].update(changes)
        for key, value in changes.items():
            if value is None:
                del unc["parameters"][j][key]

    return edit


def _set(**changes: Any) -> Any:
    def edit(unc: dict[str, Any]) -> None:
        unc.update(changes)
        for key, value in changes.items():
            if value is None:
                del unc[key]

    return edit


BAD = [
    (_set(sed=1), "uncertainties.sed", "unknown key"),
    (_set(seed=None), "uncertainties.seed", "missing"),
    (_set(seed="7"), "uncertainties.seed", "integer"),
    (_set(seed=-1), "uncertainties.seed", "greater than"),
    (_set(parameters=[]), "uncertainties.parameters", "at least 1"),
    (_par(0, stdev=0.1), "uncertainties.parameters[0].stdev", "unknown key"),
    (_par(0, std=-0.1), "uncertainties.parameters[0].std", "greater than 0"),
    (_par(0, std=None), "uncertainties.parameters[0].std", "needs 'std'"),
    (_par(0, distribution="lognormal"), "uncertainties.parameters[0].distribution", "normal"),
    (_par(0, low=0.0), "uncertainties.parameters[0].low", "uniform"),
    (_par(0, relative="yes"), "uncertainties.parameters[0].relative", "boolean"),
    (_par(1, low=0.1, high=0.1), "uncertainties.parameters[1].high", "less than"),
    (_par(1, std=0.1), "uncertainties.parameters[1].std", "normal"),
    (_par(0, modules=["C"]), "uncertainties.parameters[0].modules[0]", "unknown module 'C'"),
    (_par(0, modules=["A", "A"]), "uncertainties.parameters[0].modules[1]", "twice"),
    (_par(0, key="drag[0]"), "uncertainties.parameters[0].key", "unknown uncertain key"),
    (_par(0, key="linear_damping[6]"), "uncertainties.parameters[0].key", "out of range"),
    (_par(0, key="linear_damping"), "uncertainties.parameters[0].key", "give one as"),
    (_par(1, key="mass[0]"), "uncertainties.parameters[1].key", "scalar"),
    (_par(0, key="quadratic_damping[0]"), "uncertainties.parameters[0].relative", "is 0"),
    (_par(0, key="volume"), "uncertainties.parameters[0].key", "neutrally buoyant"),
    (_par(0, key="input.pwm[0]"), "uncertainties.parameters[0].key", "no thrusters"),
    (_par(1, key="linear_damping[0]"), "uncertainties.parameters[1].key", "already uncertain"),
    (_set(bands=["A.speed"]), "uncertainties.bands[0]", "unknown trajectory signal"),
    (_set(metrics=["median.A.u"]), "uncertainties.metrics[0]", "stat one of"),
    (_set(metrics=["final.B.u"]), "uncertainties.metrics[0]", "unknown trajectory signal"),
]


@pytest.mark.parametrize(("edit", "key", "fragment"), BAD, ids=[b[1] + ":" + b[2] for b in BAD])
def test_bad_sections_are_refused_naming_file_and_key(edit: Any, key: str, fragment: str) -> None:
    """Each malformed section is a ScenarioError with the scenario file and the dotted key of the mistake."""
    doc = surge_doc()
    edit(doc["uncertainties"])
    with pytest.raises(ScenarioError) as err:
        _plan(doc)
    assert err.value.file == FILE
    assert err.value.key == key
    assert fragment in err.value.message


def test_structural_refusals() -> None:
    """No section, a list instead of a mapping, a pose draw on a module welded at t = 0, a closed-loop
    (``faults:``) scenario, and a relative PWM uncertainty are refused with their keys."""
    doc = surge_doc()
    del doc["uncertainties"]
    with pytest.raises(ScenarioError, match="declares no uncertainties") as err:
        _plan(doc)
    assert err.value.key == "uncertainties"
    doc["uncertainties"] = [{"seed": 1}]
    with pytest.raises(ScenarioError, match="must be a mapping") as err:
        _plan(doc)
    assert err.value.key == "uncertainties"
    welded = _pair_doc(False)
    welded["modules"]["B"]["position"] = [0, 1, 0]
    welded["connections"] = [{"between": ["A", "B"], "point_A": [0, 0.5, 0], "point_B": [0, -0.5, 0]}]
    welded["uncertainties"]["parameters"] = [
        {
            "key": "initial.position[0]",
            "modules": ["B"],
            "distribution": "normal",
            "std": 0.1,
            "relative": False,
        }
    ]
    with pytest.raises(ScenarioError, match="connected at t = 0") as err:
        _plan(welded)
    assert err.value.key == "uncertainties.parameters[0].modules[0]"
    closed = surge_doc()  # closed loop over the thruster-less test module: nothing to control
    closed["controller"] = {"type": "lqr"}
    with pytest.raises(ScenarioError, match="no module has thrusters") as err:
        _plan(closed)
    assert err.value.key == "controller"
    pwm = copy.deepcopy(surge_doc())
    pwm["modules"]["A"] = {"preset": "bluerov-tank"}
    pwm["inputs"]["A"] = {"pwm": [1500.0] * 6}
    pwm["uncertainties"]["parameters"] = [
        {"key": "input.pwm[2]", "modules": ["A"], "distribution": "normal", "std": 0.1, "relative": True}
    ]
    with pytest.raises(ScenarioError, match="absolute") as err:
        _plan(pwm)
    assert err.value.key == "uncertainties.parameters[0].relative"


def test_cli_refuses_bad_sections_with_exit_2(tmp_path: Path) -> None:
    """``murkit sweep`` on a bad section exits 2 before starting any cluster, with a one-paragraph message naming
    the file and the key and no traceback; so does a missing --samples."""
    doc = surge_doc()
    doc["uncertainties"]["parameters"][0]["std"] = "0.2"
    path = write_doc(tmp_path / "bad.yaml", doc)
    proc = murkit("sweep", str(path), "--samples", "4", "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert str(path) in proc.stderr and "uncertainties.parameters[0].std" in proc.stderr
    assert "Traceback" not in proc.stderr and not (tmp_path / "out").exists()
    good = write_doc(tmp_path / "good.yaml", surge_doc())
    proc = murkit("sweep", str(good), "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert proc.returncode == 2 and "--samples" in proc.stderr and "Traceback" not in proc.stderr
