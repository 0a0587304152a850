"""The simulator's observer hook (``Simulation(observer=...)``, :data:`murkit.sim.recorder.SampleObserver`).

Contract checked (what the live view relies on): the observer is handed every recorded sample exactly once, in
time order, with the values the result rows hold (pose and body velocity of every module), across chunk
boundaries, a connect event and a streamed run's block flushes; and observing changes nothing in the run
(the rows equal those of the same run without an observer, bit for bit).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from murkit.scenario.morphology import load_scenario
from murkit.sim.options import Event
from murkit.sim.simulation import Simulation

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _run(observer: object = None, stream_to: Path | None = None) -> tuple[np.ndarray, tuple[str, ...]]:
    sc = load_scenario(EXAMPLES / "bluerov-pair-straight.yaml")
    sim = Simulation(sc.morphology, sc.X0, env=sc.env, inputs=sc.inputs, options=sc.options,
                     stream_to=stream_to, observer=observer)  # type: ignore[arg-type]  # fmt: skip
    sim.disconnect("bracket", "starboard_rov")
    sim.schedule(Event(t=2.0, kind="connect", a="bracket", b="starboard_rov"))
    sim.run_until(6.0)
    traj = sim.trajectory("observed")
    sim.close()
    if stream_to is not None:
        data = np.genfromtxt(stream_to / "trajectory.csv", delimiter=",", skip_header=1)
        return data, traj.module_names
    return traj.data, traj.module_names


def test_observer_sees_every_recorded_row_once_in_order(tmp_path: Path) -> None:
    seen_t: list[np.ndarray] = []
    seen_x: list[np.ndarray] = []

    def observer(t: np.ndarray, X: np.ndarray) -> None:
        seen_t.append(np.array(t))
        seen_x.append(np.array(X))

    data, names = _run(observer, stream_to=tmp_path / "run")
    t = np.concatenate(seen_t)
    X = np.vstack(seen_x)
    assert len(seen_t) > 10, "handed over chunk by chunk, not once at the end"
    assert t.shape[0] == data.shape[0] and np.all(np.diff(t) > 0.0)
    np.testing.assert_allclose(t, data[:, 0], rtol=1e-9, atol=1e-12)  # the CSV holds 10 digits
    header = (tmp_path / "run" / "trajectory.csv").read_text(encoding="utf-8").splitlines()[0].split(",")
    for i, m in enumerate(names):
        for j, f in enumerate(("x", "y", "z", "qw", "qx", "qy", "qz", "u", "v", "w", "p", "q", "r")):
            column = data[:, header.index(f"{m}.{f}")]
            np.testing.assert_allclose(X[:, 13 * i + j], column, rtol=1e-9, atol=1e-12, err_msg=f"{m}.{f}")


def test_observing_changes_nothing() -> None:
    observed, _ = _run(lambda t, X: None)
    plain, _ = _run()
    np.testing.assert_array_equal(observed, plain)
