"""Figures drawn by a child process that imports matplotlib while the run goes on (issue 17, decision 020).

Importing matplotlib costs about a second of CPU, more than the whole 120 s run it draws. ``murkit simulate``
therefore starts a :class:`FigureWorker` before it loads the scenario: a child process
(``python -m murkit.report.figure_worker``, in its own session, so a Ctrl-C at the terminal reaches only the
parent) that imports the figure code, on the machine's other core while the parent loads, builds and steps,
and, still before the job, forks one helper per further group of :data:`FIGURE_GROUPS` (the fork shares
the imports and happens before any thread exists in the child) after drawing a small throw-away figure
(fonts and caches, shared with the helpers), and each process makes the empty panels of its group's time
grids (:func:`murkit.report.figures.prepare_figures`). The figures are drawn once the result files are
whole: :meth:`FigureWorker.draw` sends the folder on the child's stdin with, when the run made them, the
trajectory rows already reduced for display while they were written
(:meth:`murkit.sim.simulation.Simulation.display_rows`, equal to what reading ``trajectory.csv`` back gives:
reading the 120 s pair's file took as long as drawing a figure); the child reads the rest once (decimated:
:func:`murkit.report.result_data.load_result`), hands the helpers the data through a pipe, draws its own
group, and replies with the files written (or the error, which :meth:`FigureWorker.draw` raises again).
Every PNG is written atomically (:func:`murkit.results.atomic_write_bytes`), so ending the child
(:meth:`FigureWorker.close`: SIGTERM, which the child and its helpers turn into ``SystemExit``, removing a
temporary file being written) leaves no half-written file. A child that cannot start, or that ends without a
reply, is reported as :class:`WorkerLost` and the caller draws in its own process.
"""

from __future__ import annotations

import gc
import json
import os
import pickle
import signal
import subprocess
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from types import FrameType
from typing import IO, TYPE_CHECKING, Any

if TYPE_CHECKING:
    from murkit.results.decimate import DecimatedTable

FIGURE_GROUPS: tuple[tuple[str, ...], ...] = (
    ("velocities", "north_east", "bearings", "bands"),
    ("positions", "attitude", "thrusters", "metrics"),
)
"""How the figures (:data:`murkit.report.figures.FIGURE_NAMES`) are shared between the child (the first
group; it also reads the files not sent with the job) and its forked helper, balanced on the CPU of each part
in the issue's run (benchmarks/figure_speed.py): the velocity (six panels) and north-east figures against the
position and attitude ones, once the trajectory comes with the job instead of being read back (a read of the
120 s run's file was as long as a figure). Where ``os.fork`` does not exist the child draws them all."""

CLOSE_TIMEOUT_S: float = 10.0
"""Longest wait for the child to end after SIGTERM before it is killed, s."""


class WorkerLost(RuntimeError):
    """The figure worker could not start, or ended without replying (the caller draws in-process)."""


class FigureWorker:
    """The parent's handle on the figure child process (see the module docstring).

    Parameters
    ----------
    process : subprocess.Popen
        ``python -m murkit.report.figure_worker`` with pipes on stdin and stdout.
    """

    def __init__(self, process: subprocess.Popen[bytes]) -> None:
        self._process = process
        self._replied = False

    @property
    def process(self) -> subprocess.Popen[bytes]:
        """The child process."""
        return self._process

    @classmethod
    def start(cls) -> FigureWorker | None:
        """Start the child (it imports matplotlib at once); None where a process cannot be started."""
        import murkit

        package_root = str(Path(murkit.__file__).resolve().parent.parent)  # the child imports this murkit
        path = os.pathsep.join([package_root, *filter(None, [os.environ.get("PYTHONPATH")])])
        try:
            process = subprocess.Popen(
                [sys.executable, "-m", "murkit.report.figure_worker"], env={**os.environ, "PYTHONPATH": path},
                stdin=subprocess.PIPE, stdout=subprocess.PIPE, start_new_session=True,
            )  # fmt: skip
        except OSError:
            return None
        return cls(process)

    def draw(self, folder: str | Path, trajectory: DecimatedTable | None = None) -> list[Path]:
        """Have the child draw the figures of a completed result folder; returns the files written.

        Parameters
        ----------
        folder : str or Path
            The result folder (its files complete); every figure of
            :data:`murkit.report.figures.FIGURE_NAMES` whose data exist is drawn.
        trajectory : DecimatedTable, optional
            The run's trajectory rows already reduced for display (:func:`draw_figures`), sent to the child
            with the job so it does not read ``trajectory.csv`` back.

        Returns
        -------
        list of Path
            In the order of :data:`murkit.report.figures.FIGURE_NAMES`.

        Raises
        ------
        WorkerLost
            If the child is gone or ends without a reply.
        OSError, ValueError, RuntimeError
            What drawing raised in the child (a data error as ValueError).
        """
        stdin, stdout = self._process.stdin, self._process.stdout
        assert stdin is not None and stdout is not None
        payload = b"" if trajectory is None else pickle.dumps(trajectory, protocol=pickle.HIGHEST_PROTOCOL)
        job = {"folder": str(Path(folder).resolve()), "trajectory_bytes": len(payload)}
        try:
            stdin.write((json.dumps(job) + "\n").encode() + payload)
            stdin.close()
        except OSError as err:  # BrokenPipeError: the child is gone
            raise WorkerLost(f"the figure worker is gone ({err})") from err
        line = stdout.readline()
        if not line:
            raise WorkerLost(f"the figure worker ended without a reply (exit status {self._process.wait()})")
        self._replied = True
        return _result(json.loads(line))

    def close(self) -> None:
        """End the child (SIGTERM, then SIGKILL after :data:`CLOSE_TIMEOUT_S`) and wait for it."""
        process = self._process
        if process.stdin is not None and not process.stdin.closed:
            try:
                process.stdin.close()
            except OSError:
                pass
        if self._replied:  # it exits by itself once it has replied
            try:
                process.wait(CLOSE_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                pass
        if process.poll() is None:
            process.terminate()
            try:
                process.wait(CLOSE_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        if process.stdout is not None:
            process.stdout.close()


@contextmanager
def figure_worker(enabled: bool) -> Iterator[FigureWorker | None]:
    """A :class:`FigureWorker` for the block, closed after it.

    None when not ``enabled``, when it cannot start, and in a process that has imported matplotlib already
    (a test session, a notebook calling ``murkit.cli.main``): the child exists to pay that import beside the
    run; where it is paid, drawing here costs less than a second interpreter.

    Parameters
    ----------
    enabled : bool
        False for ``--no-figures``.
    """
    worker = FigureWorker.start() if enabled and "matplotlib.figure" not in sys.modules else None
    try:
        yield worker
    finally:
        if worker is not None:
            worker.close()


def draw_figures(
    folder: str | Path, worker: FigureWorker | None, trajectory: DecimatedTable | None = None
) -> list[Path]:
    """The figures of a completed result folder: by ``worker`` when there is one, else in this process.

    A worker that is lost (:class:`WorkerLost`) is replaced by drawing here; a signal while it draws ends it
    (and its helpers) before the signal goes on to the caller, so no figure is written after the caller has
    recorded the interruption.

    Parameters
    ----------
    folder : str or Path
        The result folder, its files complete.
    worker : FigureWorker or None
        Started before the run (:func:`figure_worker`).
    trajectory : DecimatedTable, optional
        ``trajectory.csv``'s rows reduced for display while the run wrote them
        (:meth:`murkit.sim.simulation.Simulation.display_rows`), equal to what reading the finished file gives:
        the figures are drawn from it instead of a read-back (the other files are read).

    Returns
    -------
    list of Path
        The files written (:func:`murkit.report.figures.write_figures`'s order).
    """
    if worker is not None:
        try:
            return worker.draw(folder, trajectory)
        except WorkerLost:
            pass
        except BaseException:
            from murkit.interrupt import deferred_interrupts

            with deferred_interrupts():
                worker.close()
            raise
    from murkit.report.figures import FIGURE_MAX_ROWS, FIGURE_TABLES, write_figures
    from murkit.report.result_data import load_result

    data = load_result(folder, max_rows=FIGURE_MAX_ROWS, tables=FIGURE_TABLES, trajectory=trajectory)
    return write_figures(folder, data=data)


def _result(reply: dict[str, Any]) -> list[Path]:
    """The files of a reply, or its error raised again."""
    if "error" not in reply:
        return [Path(p) for p in reply["written"]]
    kind, message = reply["error"], reply.get("message", "")
    if kind == "OSError":
        raise OSError(message)
    if kind == "ValueError":
        raise ValueError(message)
    raise RuntimeError(message)


def _error(err: BaseException) -> dict[str, str]:
    """A reply naming an error as the parent raises it again (a data error is a ValueError there)."""
    from murkit.errors import MurkitInputError

    kind = "OSError" if isinstance(err, OSError) else "ValueError"
    if not isinstance(err, (OSError, ValueError, MurkitInputError)):
        kind = "RuntimeError"
    return {"error": kind, "message": f"{type(err).__name__}: {err}"}


def _terminate(signum: int, frame: FrameType | None) -> None:
    raise SystemExit(128 + signum)


def _warm_up() -> None:
    """Draw and encode a small figure with every kind of artist the figures use, and throw it away.

    Run once in the child before it forks its helpers (during the parent's start-up): it pays the first use of
    the fonts and caches, which the helpers then share. Not again after the fork: there a throw-away figure
    cost 0.06 s of CPU per process and saved 0.01 s of the drawing (the copy-on-write of the pages drawing
    writes to is that cheap), and on a 2-core machine the child's start-up already competes with the
    parent's for the CPU (session 8).
    """
    import numpy as np

    from murkit.report.figures import _figure, png_bytes, render
    from murkit.report.light_axis import light_axes

    fig = _figure(2.0, 2.0, rows=2)
    axes = fig.subplots(2, 1, sharex=True, squeeze=False)[:, 0]
    t = np.linspace(0.0, 1.0, 50)
    for ax in axes:
        ax.plot(t, np.sin(t), label="a", linewidth=1.0)
        ax.axvline(0.5, color="0.5", linestyle="--", linewidth=0.8)
        ax.set_ylabel("warm-up")
        light_axes(ax, x_labels=ax is axes[-1])
    axes[0].legend(loc="best", fontsize="small")
    axes[0].set_title("warm-up")
    png_bytes(render(fig))


def _helper(group: Sequence[str], data_in: int, reply_out: int) -> None:
    """A forked helper: make its panels, take the data from the pipe, draw its group, reply; never returns."""
    code = 1
    try:
        from murkit.report.figures import prepare_figures, write_figures

        prepare_figures(group)
        with os.fdopen(data_in, "rb") as fh:
            payload = fh.read()
        reply: dict[str, Any] = {"written": []}
        if payload:  # nothing when the child failed to read the folder or had no job
            data = pickle.loads(payload)
            try:
                reply = {"written": [str(p) for p in write_figures(data.folder, group, data=data)]}
            except Exception as err:  # reported to the parent, which says the figures failed
                reply = _error(err)
        with os.fdopen(reply_out, "w") as fh:
            fh.write(json.dumps(reply))
        code = 0
    finally:
        os._exit(code)


_Helper = tuple[int, IO[bytes], IO[str]]  # pid, the pipe its data goes into, the pipe it replies on


def _fork_helper(group: Sequence[str], inherited: Sequence[IO[Any]]) -> _Helper:
    """Fork a helper for ``group``; ``inherited`` (the earlier helpers' pipes) are closed in it.

    A helper holding another's data pipe open would keep that one waiting for the end of its data.
    """
    data_in, data_out = os.pipe()
    reply_in, reply_out = os.pipe()
    pid = os.fork()
    if pid == 0:
        os.close(data_out)
        os.close(reply_in)
        for fh in inherited:
            os.close(fh.fileno())
        _helper(group, data_in, reply_out)
    os.close(data_in)
    os.close(reply_out)
    return pid, os.fdopen(data_out, "wb"), os.fdopen(reply_in, "r")


def _end_helpers(helpers: Sequence[_Helper]) -> None:
    """Close the helpers' pipes, end them (SIGTERM) and wait for them."""
    for pid, data_pipe, replies in helpers:
        for fh in (data_pipe, replies):
            try:
                fh.close()
            except OSError:
                pass
        try:
            os.kill(pid, signal.SIGTERM)
            os.waitpid(pid, 0)
        except (ProcessLookupError, ChildProcessError):
            pass


def _draw(
    folder: Path, own: Sequence[str], helpers: list[_Helper], trajectory: DecimatedTable | None = None
) -> dict[str, Any]:
    """The job: read the folder once, hand it to the helpers, draw ``own``, gather the replies.

    ``trajectory``: the parent's reduced trajectory rows (then only the other files are read). The helpers that
    replied are removed from ``helpers`` (the caller ends the others).
    """
    from murkit.report.figures import FIGURE_MAX_ROWS, FIGURE_NAMES, FIGURE_TABLES, write_figures
    from murkit.report.result_data import load_result

    written: list[str] = []
    failure: dict[str, Any] | None = None
    try:
        data = load_result(folder, max_rows=FIGURE_MAX_ROWS, tables=FIGURE_TABLES, trajectory=trajectory)
    except Exception as err:
        failure = _error(err)
    payload = b"" if failure is not None else pickle.dumps(data, protocol=pickle.HIGHEST_PROTOCOL)
    for _, data_pipe, _ in helpers:
        try:
            with data_pipe:
                data_pipe.write(payload)
        except OSError:  # the helper is gone: its empty reply below says so
            pass
    if failure is None:
        try:
            written += [str(p) for p in write_figures(folder, own, data=data)]
        except Exception as err:
            failure = _error(err)
    while helpers:
        pid, _, replies = helpers[0]
        with replies:
            text = replies.read()
        os.waitpid(pid, 0)
        helpers.pop(0)
        reply = json.loads(text) if text else {"error": "RuntimeError", "message": "a figure helper died"}
        if "error" in reply:
            failure = failure or reply
        else:
            written += reply["written"]
    if failure is not None:
        return failure
    order = {name: i for i, name in enumerate(FIGURE_NAMES)}
    return {"written": sorted(written, key=lambda p: order.get(Path(p).stem, len(order)))}


def _job(own: Sequence[str], helpers: list[_Helper]) -> dict[str, Any] | None:
    """Wait for the job on stdin (a JSON line, then the pickled trajectory rows it announces) and do it."""
    stdin = sys.stdin.buffer
    line = stdin.readline()
    if not line:
        return None  # the parent closed the pipe without a job (--no-figures after all, or it ended)
    job = json.loads(line)
    size = int(job.get("trajectory_bytes", 0))
    payload = stdin.read(size) if size else b""
    if len(payload) != size:
        return None  # the parent died while sending
    trajectory = pickle.loads(payload) if payload else None
    return _draw(Path(job["folder"]), own, helpers, trajectory)


def main() -> int:
    """The child: import and warm up, fork the helpers, wait for one job on stdin, draw it, reply on stdout."""
    signal.signal(signal.SIGTERM, _terminate)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides; it ends this process with SIGTERM
    own: Sequence[str] = [name for group in FIGURE_GROUPS for name in group]
    helpers: list[_Helper] = []
    try:
        _warm_up()  # the imports, the fonts and caches: shared with the helpers
        if hasattr(os, "fork"):
            gc.freeze()  # the collector would otherwise touch (and so copy) every object after the fork
            own = FIGURE_GROUPS[0]
            for group in FIGURE_GROUPS[1:]:
                pipes: list[IO[Any]] = [
                    fh for _, data_pipe, replies in helpers for fh in (data_pipe, replies)
                ]
                helpers.append(_fork_helper(group, pipes))
        from murkit.report.figures import prepare_figures

        prepare_figures(own)
        reply = _job(own, helpers)
    finally:
        _end_helpers(helpers)
    if reply is not None:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)  # done: a late SIGTERM just ends the process
        try:
            sys.stdout.write(json.dumps(reply) + "\n")
            sys.stdout.flush()
        except OSError:  # the parent is gone (killed): nobody to tell
            pass
    os._exit(0)  # nothing left to clean up (matplotlib's exit hooks only close pyplot windows)


if __name__ == "__main__":
    sys.exit(main())
