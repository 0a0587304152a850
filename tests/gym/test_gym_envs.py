"""The Gymnasium environments: gymnasium's own checker, and the stepping against the simulator run on its own.

Reference for the stepping: the same scenario with the PWM given as a scenario ``inputs:`` entry, simulated
by :class:`murkit.sim.Simulation` and written to trajectory.csv by the simulator (its result files), read back
here. The environment must reach the same state after the same time: that checks the action -> PWM map and
the number of steps per control period.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("gymnasium", reason="murkit.gym needs the optional dependency gymnasium (murkit[gym])")

from gymnasium.utils.env_checker import check_env

from murkit.errors import MurkitInputError
from murkit.gym import DOCKING_SCENARIO, DockingEnv, StationKeepingEnv, make_vector_env
from murkit.params.preset import load_preset
from murkit.results import read_csv
from murkit.scenario.morphology import scenario_from_dict
from murkit.sim import Simulation

PAIR: dict = {
    "murkit": 1,
    "name": "gym-pair",
    "modules": {
        "v1": {"preset": "bluerov-tank", "position": [0, 0, 1.0]},
        "v2": {"preset": "bluerov-tank", "position": [0, 0.338, 1.0]},
    },
    "connections": [{"between": ["v1", "v2"], "ports": ["starboard", "port"]}],
    "simulation": {"duration": 5.0, "dt": 0.01},
}
STATE_TOL = 1e-8  # m, m/s: the CSV's 10 significant digits on values of order 1
ACTION = 0.25  # -> PWM 1100 + 0.625 * 800 = 1600 us on the presets' 1100..1900 range
PWM = 1600.0
FLOAT32_TOL = 1e-6  # observations are float32


@pytest.mark.filterwarnings("ignore:.*infinity.*:UserWarning", "ignore:.*spec.*:UserWarning")
@pytest.mark.parametrize(
    "make", [lambda: StationKeepingEnv(PAIR, max_steps=10), lambda: DockingEnv(max_steps=10)]
)
def test_gymnasium_env_checker_passes(make: object) -> None:
    check_env(make())  # type: ignore[operator]


def test_station_keeping_follows_the_simulator_csv(tmp_path: Path) -> None:
    """Ten steps of a constant action equal the scenario run with that PWM as input (trajectory.csv)."""
    env = StationKeepingEnv(PAIR, period=0.1, max_steps=10)
    obs, _ = env.reset(seed=0, options={"offset": [0.0, 0.0, 0.0]})
    np.testing.assert_allclose(obs[0:3], 0.0)
    action = np.full(env.action_space.shape, ACTION, dtype=np.float32)
    for _ in range(10):
        obs, reward, terminated, truncated, info = env.step(action)
    assert not terminated and truncated and "fault" not in info
    data = copy.deepcopy(PAIR)
    data["inputs"] = {m: {"pwm": [PWM] * 6} for m in ("v1", "v2")}
    sc = scenario_from_dict(data)
    sim = Simulation(sc.morphology, sc.X0, sc.env, sc.inputs, sc.options, stream_to=tmp_path / "ref")
    sim.step(100)
    sim.close()
    csv = read_csv(tmp_path / "ref" / "trajectory.csv")
    assert csv["t"][-1] == pytest.approx(1.0)
    for i, m in enumerate(("v1", "v2")):
        p = np.array([csv[f"{m}.{a}"][-1] for a in "xyz"]) - sc.X0[i, 0:3]
        q = [csv[f"{m}.q{a}"][-1] for a in "wxyz"]
        nu = [csv[f"{m}.{a}"][-1] for a in "uvwpqr"]
        np.testing.assert_allclose(obs[13 * i : 13 * i + 13], np.r_[p, q, nu], atol=STATE_TOL)
        assert csv[f"{m}.pwm1"][-1] == PWM
    assert abs(float(np.linalg.norm(obs[0:3]))) > 1e-3  # the thrusters did move it
    assert reward < 0.0


def test_docking_welds_when_the_ports_meet() -> None:
    """From the default start the port gap is the presets' geometry; moved onto the port, it docks."""
    ports = load_preset("bluerov-tank").ports
    start = {
        m: np.array(DOCKING_SCENARIO["modules"][m]["position"], dtype=float) for m in ("chaser", "target")
    }
    gap = (start["target"] + ports["port"].position) - (start["chaser"] + ports["starboard"].position)
    env = DockingEnv(max_steps=5)
    obs, _ = env.reset(seed=0, options={"offset": [0.0, 0.0, 0.0]})
    np.testing.assert_allclose(obs[0:3], gap, atol=FLOAT32_TOL)  # identity attitudes: body axes = NED
    np.testing.assert_allclose(obs[3:7], [1.0, 0.0, 0.0, 0.0], atol=FLOAT32_TOL)
    obs, reward, terminated, _, info = env.step(np.zeros(6, dtype=np.float32))
    assert not terminated and not info["docked"] and info["distance"] > 0.5
    obs, _ = env.reset(seed=0, options={"offset": list(gap)})
    np.testing.assert_allclose(obs[0:3], 0.0, atol=FLOAT32_TOL)
    obs, reward, terminated, _, info = env.step(np.zeros(6, dtype=np.float32))
    assert terminated and info["docked"] and reward > 90.0
    assert env.sim is not None and len(env.sim.connections) == 1


def test_vector_env_and_seeding() -> None:
    """Two copies step together; the same seed gives the same start."""
    vec = make_vector_env("murkit/StationKeeping-v0", 2, scenario=PAIR, max_steps=3)
    obs_a, _ = vec.reset(seed=7)
    obs_b, _ = vec.reset(seed=7)
    assert obs_a.shape == (2, 26)
    np.testing.assert_array_equal(obs_a, obs_b)
    assert not np.array_equal(obs_a[0], obs_a[1])  # each copy draws its own offset
    obs, reward, *_ = vec.step(vec.action_space.sample())
    assert obs.shape == (2, 26) and reward.shape == (2,)
    vec.close()


def test_bad_input_is_refused() -> None:
    with pytest.raises(MurkitInputError, match="no port 'bow'"):
        DockingEnv(chaser_port="bow")
    with pytest.raises(MurkitInputError, match="free modules"):
        DockingEnv(PAIR, chaser="v1", target="v2")
    with pytest.raises(MurkitInputError, match="unknown environment"):
        make_vector_env("murkit/Nothing-v0", 2)
    env = StationKeepingEnv(PAIR)
    with pytest.raises(MurkitInputError, match="offset"):
        env.reset(options={"offset": [1.0, 2.0]})
    assert DOCKING_SCENARIO["modules"]["chaser"]["preset"] == "bluerov-tank"
