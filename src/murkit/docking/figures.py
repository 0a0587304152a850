"""The figures of a docking run (spec 05): trajectories with camera cones, bearings, formation timeline.

North–East trajectories with the camera cones (and the hulls at the end), bearings against time, and for a
target morphology the formation timeline (issue 18).

Drawn with matplotlib's Agg backend (no display needed) and written atomically as PNG.
"""

from __future__ import annotations

import io
import os

import numpy as np

from murkit.docking.run import DockingResult
from murkit.results import atomic_write_bytes

CONE_SNAPSHOTS = 6
"""Number of instants at which the camera cones are drawn."""


def _figure(width: float, height: float):  # type: ignore[no-untyped-def]
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), dpi=110, layout="constrained")


def _save(fig, path: str | os.PathLike[str]) -> None:  # type: ignore[no-untyped-def]
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    atomic_write_bytes(path, buf.getvalue())


def plot_trajectories(result: DockingResult, path: str | os.PathLike[str]) -> None:
    """North–East paths of every vehicle with its camera cones drawn at intervals (East right, North up).

    Parameters
    ----------
    result : DockingResult
    path : PNG file to write
    """
    from matplotlib.patches import Circle, Wedge

    sc = result.scenario
    fig = _figure(7.0, 6.0)
    ax = fig.add_subplot(1, 1, 1)
    colours = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown"]
    n = result.t.size
    snaps = np.unique(np.linspace(0, n - 1, CONE_SNAPSHOTS).round().astype(int))
    all_pts = [np.array(list(sc.objects.values())).reshape(-1, 2)] if sc.objects else []
    for i, v in enumerate(sc.vehicles):
        X = result.states[v.name]
        all_pts.append(X[:, 0:2])
        col = colours[i % len(colours)]
        ax.plot(X[:, 1], X[:, 0], color=col, lw=1.5, label=v.name)
        ax.plot(X[0, 1], X[0, 0], "o", color=col, ms=5)
        ax.plot(X[-1, 1], X[-1, 0], "s", color=col, ms=5)
    span = np.ptp(np.vstack(all_pts), axis=0).max() if all_pts else 1.0
    radius = max(0.15 * span, 0.3)
    for i, v in enumerate(sc.vehicles):
        X = result.states[v.name]
        col = colours[i % len(colours)]
        for k in snaps:
            N_, E_, psi = X[k, 0], X[k, 1], X[k, 2]
            ax.annotate(
                "",
                xy=(E_ + 0.25 * radius * np.sin(psi), N_ + 0.25 * radius * np.cos(psi)),
                xytext=(E_, N_),
                arrowprops={"arrowstyle": "->", "color": col, "lw": 1.0},
            )
            for cam in v.cameras:
                xi = np.degrees(psi + cam.mounting_angle)
                a = np.degrees(cam.half_angle)
                ax.add_patch(
                    Wedge((E_, N_), radius, 90.0 - xi - a, 90.0 - xi + a, color=col, alpha=0.12, lw=0)
                )
    for i, v in enumerate(sc.vehicles):
        if v.hull_radius is not None:  # the hull at the end of the run
            X = result.states[v.name]
            col = colours[i % len(colours)]
            ax.add_patch(Circle((X[-1, 1], X[-1, 0]), v.hull_radius, fill=False, color=col, lw=0.8))
    for name, p in sc.objects.items():
        ax.plot(p[1], p[0], "k*", ms=10)
        ax.annotate(name, (p[1], p[0]), textcoords="offset points", xytext=(5, 5))
    for v in sc.vehicles:
        for lim in v.distance_limits:
            p = sc.objects[lim.target]
            ax.add_patch(Circle((p[1], p[0]), lim.d_max, fill=False, ls="--", color="0.5", lw=0.8))
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("East (m)")
    ax.set_ylabel("North (m)")
    status = f"docked at {result.docking_time:.2f} s" if result.docking_time is not None else "not docked"
    ax.set_title(f"{sc.name}: trajectories ({result.controller}; {status})")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best")
    _save(fig, path)


def plot_bearings(result: DockingResult, path: str | os.PathLike[str]) -> None:
    """Bearing of every camera's target against time, with the field-of-view limits (degrees).

    Parameters
    ----------
    result : DockingResult
    path : PNG file to write
    """
    sc = result.scenario
    cams = sc.cameras()
    fig = _figure(7.0, 1.8 + 1.6 * max(len(cams), 1))
    axes = fig.subplots(max(len(cams), 1), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (v, cam) in zip(axes, cams, strict=False):
        key = f"{v.name}.{cam.name}"
        ax.plot(result.t, np.degrees(result.bearings[key]), lw=1.3, label="bearing")
        lim = np.degrees(cam.half_angle)
        ax.axhline(lim, color="r", ls="--", lw=0.9, label="limit")
        ax.axhline(-lim, color="r", ls="--", lw=0.9)
        if sc.controller.cone_margin > 0:
            m = np.degrees(cam.half_angle - sc.controller.cone_margin)
            ax.axhline(m, color="0.5", ls=":", lw=0.8, label="limit - margin")
            ax.axhline(-m, color="0.5", ls=":", lw=0.8)
        if result.docking_time is not None:
            ax.axvline(result.docking_time, color="g", ls="-.", lw=0.9, label="docked")
        ax.set_ylabel("deg")
        ax.set_title(f"{key} → {cam.target}", fontsize=9)
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("t (s)")
    _save(fig, path)


def _port_distance(result: DockingResult, a: str, port_a: str, b: str, port_b: str) -> np.ndarray:
    """Distance between two ports over the run (n+1,), m."""
    from murkit.docking.model import dock_pose_np

    sc = result.scenario
    qa = dock_pose_np(result.states[a], sc.vehicle(a).port(port_a).position)
    qb = dock_pose_np(result.states[b], sc.vehicle(b).port(port_b).position)
    return np.asarray(np.hypot(qa[:, 0] - qb[:, 0], qa[:, 1] - qb[:, 1]))


def plot_formation(result: DockingResult, path: str | os.PathLike[str]) -> None:
    """Draw the formation timeline of a target morphology (issue 18).

    Top: each pair's port distance with its capture (weld) time; bottom: the hull gaps of the vehicles that
    are not pairs, against the clearance.

    Parameters
    ----------
    result : DockingResult
        Of a scenario with a target.
    path : PNG file to write
    """
    from murkit.docking.clearance import hull_gaps

    sc = result.scenario
    fig = _figure(7.0, 6.0)
    top, bottom = fig.subplots(2, 1, sharex=True)
    for pair in sc.target:
        d = _port_distance(result, pair.a, pair.a_port, pair.b, pair.b_port)
        (line,) = top.plot(result.t, d, lw=1.3, label=pair.label)
        t_cap = result.docked_at.get(pair.between)
        if t_cap is not None:
            top.axvline(t_cap, color=line.get_color(), ls="--", lw=0.9)
            top.annotate("weld" if sc.weld else "capture", (t_cap, float(np.max(d))), fontsize=7, rotation=90)
    top.set_ylabel("port distance (m)")
    top.set_title(f"{sc.name}: formation timeline (dashed: capture)")
    top.grid(True, alpha=0.3)
    top.legend(loc="upper right", fontsize=8)
    for key, gap in hull_gaps(sc, result.states).items():
        if sc.pair_of(*key.split("~")) is None:
            bottom.plot(result.t, gap, lw=1.0, label=key)
    bottom.axhline(sc.clearance, color="r", ls="--", lw=0.9, label="clearance")
    bottom.axhline(0.0, color="k", lw=0.6)
    bottom.set_ylabel("hull gap (m)")
    bottom.set_xlabel("t (s)")
    bottom.grid(True, alpha=0.3)
    bottom.legend(loc="upper right", fontsize=8)
    _save(fig, path)
