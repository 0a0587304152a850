"""``murkit demo [--out DIR] [--vehicles 4]``: docking, then the docked pair flown as one morphology (spec 00).

With ``--vehicles 4`` the demo is four vehicles assembling a target morphology instead
(:mod:`murkit.demo_four`).
"""

from __future__ import annotations

import argparse
import sys
import textwrap
from pathlib import Path
from typing import TYPE_CHECKING, Any

from murkit.cli.common import (
    add_live_arguments,
    add_mcap_arguments,
    add_out_arguments,
    closing_live,
    live_options,
    mcap_options,
    start_live,
)

if TYPE_CHECKING:
    from murkit.results import RunFolder

DESCRIPTION = (
    "The embedded demo: two BlueROVs rendezvous and dock under distributed MPC, the docked pair is flown as "
    "one vehicle, and they undock. Writes a result folder (a new murkit-demo folder unless --out is given) "
    "with the trajectories, figures and report.html. With --live the run is shown in Foxglove while it runs. "
    "With --vehicles 4, four vehicles assemble a 2x2 block (or, with --formation line, a line) from scattered "
    "starts instead, and the capture times, docking time and smallest hull clearance are printed."
)
"""What ``murkit demo --help`` says."""


def register(sub: Any) -> None:
    """Add the ``demo`` subcommand."""
    parser = sub.add_parser("demo", help="the embedded demo: dock two BlueROVs, fly the pair, undock",
                            description=DESCRIPTION)  # fmt: skip
    add_out_arguments(parser, default=None)
    add_mcap_arguments(parser)
    add_live_arguments(parser)
    parser.add_argument(
        "--docking-samples", type=int, default=None, help="cap the docking phase at N samples (quick looks)"
    )
    parser.add_argument(
        "--vehicles",
        type=int,
        choices=(2, 4),
        default=2,
        help="2: dock a pair, fly it, undock (default); 4: four vehicles assemble a target morphology",
    )
    parser.add_argument(
        "--formation", choices=("block", "line"), default=None,
        help="with --vehicles 4: the 2x2 block (default, about 10 s simulated) or the line of four (about 21 s)",
    )  # fmt: skip
    parser.set_defaults(func=run)


def _default_out() -> Path:
    base = Path("murkit-demo")
    if not base.exists():
        return base
    k = 2
    while Path(f"murkit-demo-{k}").exists():
        k += 1
    return Path(f"murkit-demo-{k}")


def run(args: argparse.Namespace) -> int:
    """Run the demo and write the result folder (a new ``murkit-demo[-k]`` folder unless ``--out`` is given).

    Ctrl-C (SIGINT) or SIGTERM ends it early with the results reached so far written (``summary.json``
    ``"status": "interrupted"``), exit status 130 / 143; a numerical fault gives ``"failed"`` and exit status 1.
    """
    from murkit.interrupt import Interrupted, exit_status, signal_handlers

    try:
        with signal_handlers():
            return _run(args)
    except KeyboardInterrupt as err:
        name = err.args[0] if isinstance(err, Interrupted) and err.args else "SIGINT"
        sys.stderr.write(f"murkit demo: interrupted ({name}); the results reached so far are written\n")
        return exit_status(err)


def _run(args: argparse.Namespace) -> int:
    from murkit.errors import MurkitInputError
    from murkit.results import RunFolder

    args.mcap_options = mcap_options(args)
    args.live_options = live_options(args)
    if args.formation is not None and args.vehicles != 4:
        raise MurkitInputError("--formation chooses what four vehicles assemble: give it with --vehicles 4",
                               key="--formation")  # fmt: skip
    if args.docking_samples is not None and args.docking_samples < 1:
        raise MurkitInputError(
            f"expected at least 1 sample, got {args.docking_samples}", key="--docking-samples"
        )
    if args.live_options is not None:
        args.live_server = start_live(args.live_options, "demo", _names(args))
    else:
        args.live_server = None
    with (
        closing_live(args.live_server),
        RunFolder.create(args.out or _default_out(), command="demo", force=args.force) as folder,
    ):
        code = _demo(args, folder)
        folder.finish(None, code)
        return code


def _names(args: argparse.Namespace) -> tuple[str, ...]:
    """The vehicles the demo shows."""
    if args.vehicles == 4:
        from murkit.demo_four import FORMATIONS

        return tuple(FORMATIONS[args.formation or "block"]["vehicles"])
    from murkit.demo import DOCKING_PORTS

    return tuple(DOCKING_PORTS)


def _demo(args: argparse.Namespace, folder: RunFolder) -> int:
    from tqdm import tqdm

    from murkit.errors import SolverError

    out = folder.path
    bar = tqdm(total=100, desc="murkit demo", unit="%", disable=not sys.stderr.isatty(), leave=False)
    state = {"last": 0}
    four = args.vehicles == 4

    def progress(phase: str, fraction: float) -> None:
        base, span = (0, 100) if four else (0 if phase == "docking" else 50, 50)
        value = int(base + span * min(1.0, fraction))
        if value > state["last"]:
            bar.update(value - state["last"])
            state["last"] = value
        bar.set_postfix_str(phase)

    def log(msg: str) -> None:
        bar.write(msg) if not bar.disable else print(msg, flush=True)

    try:
        if four:
            from murkit.demo_four import FORMATION_TITLES, run_demo_four

            formation = args.formation or "block"
            log(
                f"murkit demo: four vehicles assemble the {FORMATION_TITLES[formation]} from scattered starts"
            )
            result: Any = run_demo_four(out, formation=formation, progress=progress, log=log, folder=folder,
                                        docking_samples=args.docking_samples, live=args.live_server)  # fmt: skip
        else:
            from murkit.demo import run_demo

            log("murkit demo: two BlueROVs rendezvous and dock, fly as one morphology, and undock")
            result = run_demo(out, progress=progress, log=log, docking_samples=args.docking_samples,
                              folder=folder, live=args.live_server)  # fmt: skip
    except SolverError as err:
        sys.stderr.write(textwrap.fill(f"murkit demo: failed: {err}", width=110) + "\n")
        print(f"  partial results in {out}/")
        return 1
    finally:
        bar.close()
    _outputs(args, out, result, four=four)
    return 0


def _outputs(args: argparse.Namespace, out: Path, result: Any, *, four: bool) -> None:
    """Figures, report (and MCAP) of a completed demo, and its closing lines."""
    from murkit.report.figures import write_figures
    from murkit.report.html import write_report

    figures = write_figures(out)
    report = write_report(out)
    if args.mcap:
        from murkit.cli.common import write_mcap_file

        write_mcap_file(out, out / "run.mcap", args.mcap_options)
    if four:
        for line in four_vehicle_lines(result.summary):
            print(line)
        files = "trajectory.csv, summary.json, bearings.csv, formation.png"
    else:
        docked = f"at t = {result.t_capture:.2f} s" if result.captured else "not captured"
        print(f"murkit demo: done in {result.wall_time:.0f} s wall; docking {docked}")
        if result.tracking_max is not None:
            print(f"  docked pair under the assembly LQR: largest tracking error {result.tracking_max:.3f} m")
        files = "trajectory.csv, summary.json, bearings.csv, docking/"
    print(f"  results:  {out}/ ({files}, {len(figures)} figures)")
    print(f"  report:   {report}")


def four_vehicle_lines(summary: dict[str, Any]) -> list[str]:
    """The closing lines of ``murkit demo --vehicles 4``: captures in time order, docking time, clearance.

    Parameters
    ----------
    summary : dict
        The demo's ``summary.json`` (``formation``, ``docking_time``, ``hull_gaps``, ``min_clearance``).
    """
    docked = summary.get("docking_time")
    when = (
        f"every pair welded at t = {docked:.2f} s" if isinstance(docked, float) else "not every pair captured"
    )
    lines = [f"murkit demo: done in {summary['wall_time']:.0f} s wall; {when}"]
    rows = summary.get("formation", [])
    if rows:
        steps = [
            f"{r['pair']} at {r['t']:.2f} s" if r.get("t") is not None else f"{r['pair']} open" for r in rows
        ]
        lines.append("  captures: " + ", ".join(steps))
    clearance = summary.get("min_clearance")
    if isinstance(clearance, float):
        lines.append(
            f"  smallest clearance between the hulls of vehicles that are not pairs: {clearance:.3f} m "
            f"(required {summary.get('clearance', 0.0):g} m)"
        )
    gaps = [g for k, g in summary.get("hull_gaps", {}).items() if _is_pair(rows, k)]
    if gaps:
        lines.append(
            f"  smallest gap between the hulls of a pair: {round(min(gaps), 3) + 0.0:.3f} m (pairs dock hull to hull)"
        )
    return lines


def _is_pair(rows: list[dict[str, Any]], key: str) -> bool:
    """Whether the ``"a~b"`` key of ``hull_gaps`` names a pair of the formation."""
    return set(key.split("~")) in [set(r.get("between", ())) for r in rows]
