"""Coverage of the 95 % intervals of the drag and thruster fits with repeated runs (issue 16 item 5), many trials.

``python -m benchmarks.coverage [--quick]`` prints the table; :func:`run` gives it as benchmark metrics. The
data are made here with NumPy from a known law ``F = d_q u|u| + d_l u`` (``d_q = 35 kg/m``, ``d_l = 8 kg/s``,
speeds 0.2 ... 0.8 m/s in 5 steps), independently of murkit's generator:

* **points**: each run reduced to its steady mean ``F (1 + e) + w`` (``e ~ N(0, noise)`` the run-to-run
  scatter, ``w ~ N(0, 0.03 N)`` the run's own noise) and a variance estimate with 40 degrees of freedom;
* **time series**: each run a 12 s, 20 Hz record (carriage ramp, 8.5 s at speed), force
  ``F(u(t)) (1 + e) + bracket drag + N(0, 0.3 N)`` white noise, speed with 0.5 mm/s noise, through the whole
  chain (steady segment, bracket subtraction, fusion, fit);
* **additive**: as *points* but the run-to-run scatter a constant ``noise * F(0.8 m/s)`` instead of
  proportional to the drag (the model murkit assumes is proportional: this measures what a wrong scatter model
  costs).

* **thruster map**: the forward power law of a T200-class thruster (:class:`murkit.propulsion.power_law.PowerLaw`,
  7 N 100 us beyond a 15 us edge at 16 V, gain, edge and exponent varying with the voltage), steady points at
  40 ... 400 us and 12, 16, 20 V, each run the thrust times ``1 + e``; the nine coefficients of
  :func:`murkit.sysid.power_law_fit.fit_direction`, against the plain unweighted fit of every row (before).

* **free decay**: an analytic stand-in for the rig's simulation, ``phi(t) = th0 + (phi0 - th0) exp(-th3 t)
  cos(th1 t + th2)``, each run released from its own angle with its parameters scattered by the run effect and
  2 mrad roll noise; :func:`murkit.sysid.free_decay.identify_free_decay_runs` (interval over runs) against the
  one-run interval of :func:`murkit.sysid.free_decay.fit_decay_run` (before).

For each the share of trials whose interval contains the truth, per coefficient, now and with the method of
murkit before issue 16 (per-speed PDG scale factor, :func:`murkit.sysid.fusion.fuse_runs`, the fit's scale
from the fused points alone) on the same data; and the share of fits that dropped a point (all are good) at
the outlier rule's level 0.01. The target of a coverage is the lower end of the central 99.9 % range of
Binomial(trials, 0.95) (the note gives both ends).
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from functools import partial

import numpy as np
from scipy import stats

from benchmarks.common import Metric
from murkit.propulsion.power_law import PowerLaw
from murkit.sysid.data import TowRun
from murkit.sysid.drag_fit import DragFit, fit_drag
from murkit.sysid.drag_pipeline import default_bracket, drag_run_records, fit_drag_runs
from murkit.sysid.free_decay import DecayRecord, fit_decay_run, identify_free_decay_runs
from murkit.sysid.fusion import RunPoint, fuse_runs
from murkit.sysid.power_law_fit import fit_direction

SPEEDS = (0.2, 0.35, 0.5, 0.65, 0.8)
TRUTH = np.array([35.0, 8.0])
SD_WITHIN = 0.03
WHITE_N = 0.3
FS_HZ = 20.0
BAND = 0.999
CONFIGS = [(n, noise) for n in (2, 3) for noise in (0.01, 0.03, 0.05)]


def drag(u: np.ndarray | float) -> np.ndarray:
    """The true law, N."""
    u = np.asarray(u, dtype=float)
    return np.asarray(TRUTH[0] * np.abs(u) * u + TRUTH[1] * u)


def points(rng: np.random.Generator, n_runs: int, noise: float, additive: bool = False) -> list[RunPoint]:
    """Run points (module docstring)."""
    out = []
    for u in SPEEDS:
        F = float(drag(u))
        for i in range(n_runs):
            scatter = noise * float(drag(SPEEDS[-1])) if additive else noise * F
            mean = F + rng.normal(0.0, scatter) + rng.normal(0.0, SD_WITHIN)
            var = SD_WITHIN**2 * rng.chisquare(40) / 40
            out.append(RunPoint(label=f"{u:g}#{i}", speed=u, mean=mean, variance=float(var)))
    return out


def time_series(rng: np.random.Generator, n_runs: int, noise: float) -> list[TowRun]:
    """Towing runs as time series (module docstring)."""
    t = np.arange(0.0, 12.0, 1.0 / FS_HZ)
    br = default_bracket("surge")
    out = []
    for u0 in SPEEDS:
        shape = np.minimum(np.clip((t - 1.0) / 1.5, 0.0, 1.0), np.clip((11.5 - t) / 1.0, 0.0, 1.0))
        u = u0 * shape
        for i in range(n_runs):
            f = drag(u) * (1.0 + rng.normal(0.0, noise)) + br.quadratic * np.abs(u) * u + br.linear * u
            out.append(
                TowRun(
                    label=f"{u0:g}#{i}",
                    file="numpy",
                    t=t,
                    speed=u + rng.normal(0.0, 5e-4, t.size),
                    force=f + rng.normal(0.0, WHITE_N, t.size),
                )
            )
    return out


def old_fit(pts: Sequence[RunPoint]) -> DragFit:
    """The fit as murkit made it before issue 16 (per-speed scale factor, no pure error)."""
    fused = fuse_runs(pts)
    return fit_drag(
        np.array([p.speed for p in fused]),
        np.array([p.mean for p in fused]),
        variances=np.array([p.variance for p in fused]),
    )


def new_fit(pts: Sequence[RunPoint]) -> DragFit:
    """The fit of :func:`murkit.sysid.drag_pipeline.fit_drag_runs`."""
    return fit_drag_runs(pts, axis="surge")[1]


def _series_points(rng: np.random.Generator, n_runs: int, noise: float) -> list[RunPoint]:
    """Time series (module docstring) through steady segments and bracket subtraction to run points."""
    recs = drag_run_records(time_series(rng, n_runs, noise), bracket=default_bracket("surge"))
    return [
        RunPoint(label=r.label, speed=float(r.speed), mean=float(r.value), variance=float(r.variance))
        for r in recs
        if r.used and r.speed is not None and r.value is not None and r.variance is not None
    ]


def study(
    make: Callable[[np.random.Generator], list[RunPoint]], trials: int, seed: int
) -> dict[str, np.ndarray]:
    """Coverage per coefficient and share of fits dropping a point, new and old, over ``trials`` data sets."""
    rng = np.random.default_rng(seed)
    cover = {"new": np.zeros(2), "old": np.zeros(2)}
    dropped = {"new": 0.0, "old": 0.0}
    for _ in range(trials):
        pts = make(rng)
        for name, fit in (("new", new_fit(pts)), ("old", old_fit(pts))):
            cover[name] += (fit.fit.ci_low <= TRUTH) & (TRUTH <= fit.fit.ci_high)
            dropped[name] += bool(fit.fit.exclusions)
    return {
        "cover_new": cover["new"] / trials,
        "cover_old": cover["old"] / trials,
        "drop_new": np.array(dropped["new"] / trials),
        "drop_old": np.array(dropped["old"] / trials),
    }


THRUSTER_TRUTH = PowerLaw(gain=7.0, gain_per_V=0.08, gain_per_V2=-0.004, edge_us=15.0, edge_per_V=-0.8,
                          exponent=1.5, exponent_per_V=0.02)  # fmt: skip
THRUSTER_VECTOR = np.array([np.log(7.0), 0.08, -0.004, 15.0, -0.8, 0.0, 1.5, 0.02, 0.0])
THRUSTER_NAMES = ("log k", "log k /V", "log k /V^2", "e", "e /V", "e /V^2", "n", "n /V", "n /V^2")


def thruster_points(rng: np.random.Generator, n_runs: int, noise: float) -> tuple[np.ndarray, ...]:
    """``(|dPWM| us, dv V, thrust N)`` of ``n_runs`` runs per point (module docstring, *thruster map*)."""
    rows = []
    for dv in (-4.0, 0.0, 4.0):
        k, e, n = THRUSTER_TRUTH.at(dv)
        for x in np.arange(40.0, 401.0, 40.0):
            thrust = k * ((x - e) / 100.0) ** n
            rows.extend((x, dv, thrust * (1.0 + rng.normal(0.0, noise))) for _ in range(n_runs))
    return tuple(np.array(c) for c in zip(*rows, strict=True))


def thruster_study(n_runs: int, noise: float, trials: int, seed: int) -> dict[str, np.ndarray]:
    """Coverage of the nine coefficients and share of fits dropping a point, pooled and plain fit."""
    rng = np.random.default_rng(seed)
    cover = {"new": np.zeros(9), "old": np.zeros(9)}
    dropped = {"new": 0.0, "old": 0.0}
    for _ in range(trials):
        x, dv, y = thruster_points(rng, n_runs, noise)
        for name, pool in (("new", True), ("old", False)):
            fit = fit_direction(
                x, dv, y, direction="forward", quantity="thrust", degree=2, pool_replicates=pool
            ).fit
            cover[name] += (fit.ci_low <= THRUSTER_VECTOR) & (THRUSTER_VECTOR <= fit.ci_high)
            dropped[name] += bool(fit.exclusions)
    return {
        "cover_new": cover["new"] / trials,
        "cover_old": cover["old"] / trials,
        "drop_new": np.array(dropped["new"] / trials),
        "drop_old": np.array(dropped["old"] / trials),
    }


DECAY_TRUTH = np.array([0.05, 2.0, 0.3, 0.1])
DECAY_NAMES = ("equilibrium", "frequency", "phase", "decay rate")
DECAY_LOWER = np.array([-np.inf, 0.1, -np.inf, 0.0])
DECAY_T = np.arange(0.0, 10.0, 0.05)


def _decay_stand_in(phi0: float) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    def simulate_roll(theta: np.ndarray, t: np.ndarray) -> np.ndarray:
        return np.asarray(
            theta[0] + (phi0 - theta[0]) * np.exp(-theta[3] * t) * np.cos(theta[1] * t + theta[2])
        )

    return simulate_roll


def decay_study(n_runs: int, noise: float, trials: int, seed: int) -> dict[str, np.ndarray]:
    """Coverage of the four stand-in parameters: over runs (new) and one run's own interval (old)."""
    rng = np.random.default_rng(seed)
    cover = {"new": np.zeros(4), "old": np.zeros(4)}
    truth = DECAY_TRUTH
    for _ in range(trials):
        recs = []
        for i in range(n_runs):
            sim = _decay_stand_in(0.3 + 0.05 * i)
            roll = sim(truth * (1.0 + rng.normal(0.0, noise, 4)), DECAY_T) + rng.normal(
                0.0, 0.002, DECAY_T.size
            )
            recs.append(DecayRecord(label=f"run{i}", t=DECAY_T, roll=roll, simulate_roll=sim))
        opts = {"theta0": 1.1 * truth, "lower": DECAY_LOWER, "typical": np.abs(truth)}
        est = identify_free_decay_runs(recs, **opts)
        one = fit_decay_run(DECAY_T, recs[0].roll, recs[0].simulate_roll, **opts)
        cover["new"] += (est.ci_low <= truth) & (truth <= est.ci_high)
        cover["old"] += (one.ci_low <= truth) & (truth <= one.ci_high)
    zero = np.array(0.0)
    return {
        "cover_new": cover["new"] / trials,
        "cover_old": cover["old"] / trials,
        "drop_new": zero,
        "drop_old": zero,
    }


def _metrics(
    kind: str,
    n_runs: int,
    noise: float,
    trials: int,
    res: dict[str, np.ndarray],
    names: Sequence[str] = ("d_q", "d_l"),
) -> list[Metric]:
    lo, hi = (x / trials for x in stats.binom.interval(BAND, trials, 0.95))
    drop_hi = float(stats.binom.ppf(BAND, trials, 0.01)) / trials
    tag = f"{kind}, {n_runs} runs/point, {100 * noise:g} % scatter"
    out = []
    for k, name in enumerate(names):
        out.append(
            Metric(
                name=f"{tag}: coverage of {name}",
                value=float(res["cover_new"][k]),
                baseline=float(res["cover_old"][k]),
                target=(">=", lo),
                note=f"{trials} trials; 99.9 % band [{lo:.3f}, {hi:.3f}]; baseline: the fit before issue 16",
            )
        )
    out.append(
        Metric(
            name=f"{tag}: fits dropping a good point",
            value=float(res["drop_new"]),
            baseline=float(res["drop_old"]),
            target=("<=", drop_hi),
            note=f"outlier rule at 0.01; {trials} trials",
        )
    )
    return out


def run(quick: bool) -> list[Metric]:
    """The coverage table (module docstring): thousands of trials, a few hundred with ``quick``."""
    n_pts, n_ts = (200, 20) if quick else (2000, 200)
    metrics: list[Metric] = []
    for i, (n_runs, noise) in enumerate(CONFIGS):
        res = study(partial(points, n_runs=n_runs, noise=noise), n_pts, 16_000 + i)
        metrics += _metrics("points", n_runs, noise, n_pts, res)
    for i, (n_runs, noise) in enumerate(CONFIGS):
        res = study(partial(_series_points, n_runs=n_runs, noise=noise), n_ts, 16_100 + i)
        metrics += _metrics("time series", n_runs, noise, n_ts, res)
    for i, n_runs in enumerate((2, 3)):
        res = study(partial(points, n_runs=n_runs, noise=0.03, additive=True), n_pts, 16_200 + i)
        metrics += _metrics("additive", n_runs, 0.03, n_pts, res)
    n_thr = 100 if quick else 1000  # 0.15 s per trial (two fits of nine coefficients)
    for i, (n_runs, noise) in enumerate(CONFIGS):
        res = thruster_study(n_runs, noise, n_thr, 16_300 + i)
        metrics += _metrics("thruster map", n_runs, noise, n_thr, res, THRUSTER_NAMES)
    for i, (n_runs, noise) in enumerate(CONFIGS):
        res = decay_study(n_runs, noise, n_thr, 16_400 + i)
        metrics += _metrics("free decay", n_runs, noise, n_thr, res, DECAY_NAMES)[:-1]  # no outlier rule
    return metrics


def main(argv: Sequence[str]) -> int:
    """Print the table as Markdown."""
    rows = ["| metric | now | before | target | met | note |", "| --- | --- | --- | --- | --- | --- |"]
    for m in run("--quick" in argv):
        target = "-" if m.target is None else f"{m.target[0]} {m.target[1]:.3f}"
        rows.append(
            f"| {m.name} | {m.value:.4f} | {m.baseline:.4f} | {target} | {'yes' if m.met else 'no'} | {m.note} |"
        )
    sys.stdout.write("\n".join(rows) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
