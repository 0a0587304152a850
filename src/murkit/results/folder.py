"""The life of a result folder, the same for every command (issue 14; issue 15, items 1 to 3).

A :class:`RunFolder` is made by :meth:`RunFolder.create` (or taken over by :meth:`RunFolder.resume`) and lives
as long as the run:

1. **Marked.** Creating the folder writes :data:`MARKER_NAME`, a small JSON document naming the command, a run
   id, the process id, the host and the start time. Only a folder with this marker is ever cleared, and
   ``--force`` removes only what murkit wrote there: the files the marker lists when the run ended (or, for a
   run that never ended, everything but the entries the marker says were kept), plus what ``murkit report``
   adds. A file that was not murkit's (notes, the scenario being run) stays, and so does every input of the
   new run. ``--force`` also refuses ``/``, the home folder, the working folder and its parents, and any
   folder holding ``.git``; an ``--out`` that is a symbolic link is refused with the link's target named.
2. **Locked.** :data:`LOCK_NAME` in the folder is held with ``fcntl.flock`` for the life of the run; another
   run on the same folder (with or without ``--force``) is refused with a message naming the command, process
   and start time of the run that holds it. The lock file itself is never removed (its inode is the lock).
3. **Status.** :meth:`RunFolder.write_running` writes ``summary.json`` with ``"status": "running"`` before the
   run starts; :meth:`RunFolder.finish` records the final status and exit status in ``summary.json`` (merged
   into the command's own summary) and in the marker. Leaving the ``with`` block on an exception after the run
   began records ``"interrupted"`` (Ctrl-C, SIGTERM), or ``"failed"`` with the message.
4. **Write failures** (full disk, read-only file system, a parent that is a file, no permission) become a
   :class:`ResultWriteError`: one paragraph naming the path and the cause; the CLI exits with
   :data:`WRITE_FAILURE_STATUS`, and the summary says ``"failed"`` where it can still be written.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import os
import shutil
import signal
import socket
import time
import uuid
from collections.abc import Iterable
from pathlib import Path
from types import TracebackType
from typing import Any

import murkit
from murkit.errors import MurkitInputError
from murkit.results.files import write_json

MARKER_NAME = ".murkit-run.json"
"""File that marks a folder as a murkit result folder (written when the folder is made)."""
LOCK_NAME = ".murkit-run.lock"
"""File locked (``fcntl.flock``) for the life of a run; never removed."""
MARKER_FORMAT = 1
"""Version of the marker document (key ``murkit_run``)."""
WRITE_FAILURE_STATUS = 74
"""Exit status when results cannot be written (``EX_IOERR`` of BSD ``sysexits.h``)."""
REPORT_ENTRIES = frozenset({"report.html", "figures", "run.mcap"})
"""What ``murkit report`` adds to a finished folder (cleared by ``--force`` with the run's own files)."""

_CAUSES: dict[int, str] = {
    errno.ENOSPC: "the disk is full",
    errno.EDQUOT: "the disk quota is used up",
    errno.EROFS: "the file system is read-only",
    errno.EACCES: "permission denied",
    errno.EPERM: "operation not permitted",
    errno.ENOTDIR: "a part of the path is a file, not a folder",
    errno.EEXIST: "a file is in the way",
    errno.EIO: "the device reported an input/output error",
    errno.ENAMETOOLONG: "the name is too long",
    errno.ELOOP: "a symbolic link is in the way",
}


class ResultWriteError(Exception):
    """Results could not be written (one paragraph naming the path and the cause).

    Parameters
    ----------
    message : str
        The paragraph to show.
    path : Path
        What could not be written.
    """

    exit_status = WRITE_FAILURE_STATUS

    def __init__(self, message: str, *, path: Path) -> None:
        super().__init__(message)
        self.message = message
        self.path = path


def write_error(err: OSError, where: Path, *, doing: str = "write the results") -> ResultWriteError:
    """The :class:`ResultWriteError` of an ``OSError`` raised while writing into ``where``.

    Parameters
    ----------
    err : OSError
        The error (its ``filename`` is named when it has one).
    where : Path
        The result folder (named when the error has no file name).
    doing : str
        What was being done, for the message (``"create the result folder"``).
    """
    path = Path(os.fsdecode(err.filename)) if err.filename else where
    cause = _CAUSES.get(err.errno or 0, err.strerror or str(err))
    if err.errno == errno.EEXIST and path.exists() and not path.is_dir():
        cause = "a part of the path is a file, not a folder"
    code = errno.errorcode.get(err.errno or 0, type(err).__name__)
    return ResultWriteError(f"cannot {doing}: '{path}': {cause} ({code})", path=path)


def read_marker(folder: Path) -> dict[str, Any] | None:
    """The marker document of a folder, or None when it has none (or it is not murkit's)."""
    try:
        doc = json.loads((folder / MARKER_NAME).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) and doc.get("murkit_run") == MARKER_FORMAT else None


def _unsafe_reason(out: Path) -> str | None:
    """Why ``--force`` must never clear this folder, or None."""
    target = out.resolve()
    if target == Path(target.anchor):
        return "it is the root folder"
    with contextlib.suppress(RuntimeError, KeyError):
        if target == Path.home().resolve():
            return "it is your home folder"
    cwd = Path.cwd().resolve()
    if target == cwd or target in cwd.parents:
        return "it is the working folder or a folder above it"
    if (out / ".git").exists():
        return "it holds a .git repository"
    return None


def _holder(out: Path) -> str:
    """Who holds the lock of a folder, from its marker (for messages)."""
    marker = read_marker(out) or {}
    started = marker.get("started")
    when = f", started {started}" if started else ""
    return f"a running murkit {marker.get('command', 'run')} (pid {marker.get('pid', '?')}{when})"


def _in_use(out: Path) -> MurkitInputError:
    return MurkitInputError(
        f"output folder '{out}' is in use by {_holder(out)}; wait for it to end or choose another --out"
    )


def _probe_lock(out: Path) -> None:
    """Refuse a folder whose lock is held by a live process (touches nothing)."""
    try:
        fd = os.open(out / LOCK_NAME, os.O_RDONLY | os.O_NOFOLLOW | os.O_CLOEXEC)
    except OSError:
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        raise _in_use(out) from None
    except OSError:
        pass
    finally:
        os.close(fd)


def _lock(out: Path) -> int:
    """Open and lock the folder's lock file; refuse when another process holds it."""
    fd = os.open(out / LOCK_NAME, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        raise _in_use(out) from None
    except OSError as err:
        if err.errno not in (
            errno.ENOLCK,
            errno.EOPNOTSUPP,
            errno.EINVAL,
        ):  # else: a file system without locks
            os.close(fd)
            raise
    return fd


def check_out_dir(path: str | os.PathLike[str], *, force: bool = False) -> Path:
    """Refuse an output folder that :meth:`RunFolder.create` would refuse, touching nothing.

    Parameters
    ----------
    path : the folder
    force : bool
        Whether ``--force`` was given.

    Raises
    ------
    MurkitInputError
        The path is a symbolic link or a file, the folder is in use by a live run, it is not empty (without
        ``force``), or ``force`` cannot clear it (not marked as murkit's, or a folder that must never be
        cleared).
    """
    out = Path(path)
    if out.is_symlink():
        raise MurkitInputError(
            f"output folder '{out}' is a symbolic link (to '{os.readlink(out)}'); give the folder itself"
        )
    if not out.exists():
        return out
    if not out.is_dir():
        raise MurkitInputError(f"output path '{out}' exists and is not a folder")
    try:
        names = {p.name for p in out.iterdir()} - {LOCK_NAME}
    except OSError as err:
        raise write_error(err, out, doing="read the output folder") from None
    _probe_lock(out)
    if not names:
        return out
    if not force:
        raise MurkitInputError(
            f"output folder '{out}' already exists and is not empty; choose another --out or pass --force "
            "to replace its results"
        )
    reason = _unsafe_reason(out)
    if reason is not None:
        raise MurkitInputError(f"refusing to clear '{out}' even with --force: {reason}")
    if read_marker(out) is None:
        raise MurkitInputError(
            f"output folder '{out}' is not marked as a murkit result folder (no {MARKER_NAME}); refusing to "
            "clear it even with --force (remove it yourself, or choose another --out)"
        )
    return out


def _overwrite(path: Path, doc: dict[str, Any]) -> bool:
    """Rewrite an existing small JSON file in place (no new blocks needed: the fallback on a full disk)."""
    data = (json.dumps(doc, default=str) + "\n").encode()
    try:
        with open(path, "r+b") as fh:
            fh.write(data)
            fh.truncate()
            fh.flush()
            os.fsync(fh.fileno())
    except OSError:
        return False
    return True


def _inside(path: Path, entry: Path) -> bool:
    return path == entry or entry in path.parents


def _clear(out: Path, inputs: Iterable[Path]) -> list[str]:
    """Remove what murkit wrote in a marked folder (never an input); return the entries kept."""
    names = {p.name for p in out.iterdir()} - {LOCK_NAME, MARKER_NAME}
    marker = read_marker(out) or {}
    if isinstance(marker.get("files"), list):
        owned = {str(n) for n in marker["files"]}
    else:  # a run that never ended: everything it did not find there
        owned = names - {str(n) for n in marker.get("kept", [])}
    owned |= names & REPORT_ENTRIES
    owned |= {n for n in names if n.startswith(".") and n.endswith(".tmp")}
    resolved = [p.resolve() for p in inputs]
    root = out.resolve()
    remove = {n for n in owned & names if not any(_inside(p, root / n) for p in resolved)}
    for name in sorted(remove):
        entry = out / name
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry)
        else:
            entry.unlink()
    return sorted(names - remove)


class RunFolder:
    """A result folder for one run: marked, locked, with its status kept in ``summary.json``.

    Made by :meth:`create` or :meth:`resume`; use it as a context manager (the lock is released at the end).

    Attributes
    ----------
    path : Path
        The folder.
    command : str
        The murkit command of the run (``"simulate"``, ``"dock"``, ...).
    run_id : str
        A fresh id for this run (also in the marker and the summary).
    """

    def __init__(self, path: Path, command: str, fd: int | None, kept: list[str]) -> None:
        self.path = path
        self.command = command
        self.run_id = uuid.uuid4().hex
        self.name: str | None = None
        self._fd = fd
        self._kept = kept
        self._started = time.strftime("%Y-%m-%dT%H:%M:%S%z")
        self._running = False
        self._finished = False

    @classmethod
    def create(
        cls,
        path: str | os.PathLike[str],
        *,
        command: str,
        force: bool = False,
        inputs: Iterable[str | os.PathLike[str]] = (),
    ) -> RunFolder:
        """Make (or, with ``force``, take over and clear) a result folder and lock it.

        Parameters
        ----------
        path : the folder
        command : the murkit command
        force : bool
            Clear a marked folder of what murkit wrote there (see the module docstring).
        inputs : paths
            The run's input files, never removed even when they lie inside the folder.

        Raises
        ------
        MurkitInputError
            See :func:`check_out_dir`; also when another run holds the folder.
        ResultWriteError
            The folder cannot be made or written.
        """
        out = Path(path)
        try:
            return cls._create(out, command, force, [Path(p) for p in inputs])
        except OSError as err:
            raise write_error(err, out, doing="create the result folder") from None

    @classmethod
    def _create(cls, out: Path, command: str, force: bool, inputs: list[Path]) -> RunFolder:
        check_out_dir(out, force=force)
        if not out.exists():
            out.parent.mkdir(parents=True, exist_ok=True)
            with contextlib.suppress(FileExistsError):  # made by another run meanwhile: the lock decides
                out.mkdir()
            check_out_dir(out, force=force)
        fd = _lock(out)
        try:
            kept = _clear(out, inputs) if force else []
            if not force and {p.name for p in out.iterdir()} - {LOCK_NAME}:  # filled while we looked
                raise MurkitInputError(f"output folder '{out}' already exists and is not empty")
            folder = cls(out, command, fd, kept)
            folder._write_marker("running")
        except BaseException:
            os.close(fd)
            raise
        return folder

    @classmethod
    def resume(cls, path: str | os.PathLike[str], *, command: str) -> RunFolder:
        """Take over an existing result folder to continue it (``murkit sweep --resume``); nothing is removed.

        Only the lock is taken: the marker and the summary are rewritten by :meth:`write_running`, so a resume
        refused after this (another scenario, a lost cluster) leaves the folder as it was.

        Raises
        ------
        MurkitInputError
            The path is a link or no folder, or another run holds it.
        ResultWriteError
            The folder cannot be written.
        """
        out = Path(path)
        if out.is_symlink():
            raise MurkitInputError(
                f"output folder '{out}' is a symbolic link (to '{os.readlink(out)}'); give the folder itself"
            )
        if not out.is_dir():
            raise MurkitInputError(f"nothing to resume: '{out}' is not a folder")
        try:
            fd = _lock(out)
            marker = read_marker(out) or {}
            folder = cls(out, command, fd, [str(n) for n in marker.get("kept", [])])
        except OSError as err:
            raise write_error(err, out) from None
        return folder

    # --- status ----------------------------------------------------------------------------------------

    def _write_marker(self, status: str, **extra: Any) -> None:
        doc = {
            "murkit_run": MARKER_FORMAT,
            "command": self.command,
            "run_id": self.run_id,
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "started": self._started,
            "murkit_version": murkit.__version__,
            "status": status,
            "kept": self._kept,
            **extra,
        }
        write_json(self.path / MARKER_NAME, doc)

    def write_running(self, name: str, **extra: Any) -> None:
        """Write ``summary.json`` with ``"status": "running"`` (replaced by the run's own summary at the end).

        Parameters
        ----------
        name : the scenario's name
        **extra : more summary keys (``scenario_file``, ...)
        """
        self.name = name
        self._write_marker("running")
        self.write_status("running", **extra)

    def write_status(self, status: str, **extra: Any) -> None:
        """Write a bare ``summary.json``: kind, name, status, run id and ``extra``."""
        doc = {"kind": self.command, "name": self.name, "status": status, "run_id": self.run_id, **extra}
        self._running = True
        write_json(self.path / "summary.json", doc)

    def _summary(self) -> dict[str, Any]:
        try:
            doc = json.loads((self.path / "summary.json").read_text(encoding="utf-8"))
        except (OSError, ValueError):
            doc = None
        if not isinstance(doc, dict) or doc.get("run_id", self.run_id) != self.run_id:
            return {"kind": self.command, "name": self.name}
        return doc

    def finish(
        self, status: str | None, code: int, message: str | None = None, *, summary: bool = True
    ) -> bool:
        """Record the end of the run in ``summary.json`` and in the marker.

        Parameters
        ----------
        status : str or None
            ``"completed"``, ``"failed"``, ``"interrupted"``, ...; None keeps the summary's own status.
        code : int
            The exit status of the command.
        message : str, optional
            Why the run ended so (kept when the summary already has a message).
        summary : bool
            Update ``summary.json`` (False for commands without one, e.g. ``compare``).

        Returns
        -------
        bool
            False when the files could not be written (a full disk: the marker or summary may be stale).
        """
        self._finished = True
        ok = True
        # every file is written atomically: a signal here leaves the old or the new one
        doc = self._summary()
        status = status or str(doc.get("status") or "completed")
        if summary:
            doc.update({"status": status, "exit_status": code, "run_id": self.run_id})
            if message and status != "completed":
                doc["message"] = message
            try:
                write_json(self.path / "summary.json", doc)
            except OSError:  # a full disk: the short form in the blocks the file already has
                brief = {k: doc.get(k) for k in ("kind", "name", "status", "exit_status", "run_id")}
                ok = _overwrite(self.path / "summary.json", {**brief, "message": message})
        try:
            names = {p.name for p in self.path.iterdir()} - {LOCK_NAME, MARKER_NAME}
            files = sorted(names - set(self._kept))
            self._write_marker(
                status, exit_status=code, finished=time.strftime("%Y-%m-%dT%H:%M:%S%z"), files=files
            )
        except OSError:  # the marker keeps "running": --force then treats the run as unfinished
            ok = ok if summary else False
        return ok

    def close(self) -> None:
        """Release the lock (the folder stays)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> RunFolder:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, err: BaseException | None, tb: TracebackType | None
    ) -> None:
        try:
            if isinstance(err, (OSError, ResultWriteError)) and not isinstance(err, BrokenPipeError):
                failure = write_error(err, self.path) if isinstance(err, OSError) else err
                note = ""
                if self._running and not self._finished:
                    ok = self.finish("failed", WRITE_FAILURE_STATUS, failure.message)
                    note = "; the results written before are kept and " + (
                        'summary.json says "failed"' if ok else "summary.json could not be updated"
                    )
                raise ResultWriteError(failure.message + note, path=failure.path) from err
            if self._running and not self._finished:
                self._record(err)
        finally:
            self.close()

    def _record(self, err: BaseException | None) -> None:
        """Record how a run that did not call :meth:`finish` ended."""
        if err is None or isinstance(err, BrokenPipeError):
            self.finish(None, 0)
        elif isinstance(err, KeyboardInterrupt):
            name = err.args[0] if err.args else "SIGINT"  # murkit.interrupt.Interrupted carries its status
            code = int(getattr(err, "exit_status", 128 + signal.SIGINT))
            self.finish("interrupted", code, f"interrupted by {name}")
        elif isinstance(err, MurkitInputError):
            self.finish("failed", 2, str(err))
        else:
            self.finish("failed", 1, f"{type(err).__name__}: {err}")


def prepare_out_dir(path: str | os.PathLike[str], *, force: bool = False, command: str = "murkit") -> Path:
    """Create a marked result folder (see :meth:`RunFolder.create`) for a command that does not hold it.

    Parameters
    ----------
    path : folder to create
    force : bool
        Clear a marked folder of murkit's earlier results first.
    command : str
        The command named in the marker.

    Raises
    ------
    MurkitInputError
        If the folder exists, is not empty and ``force`` is not set, or cannot be cleared (nothing touched).
    ResultWriteError
        The folder cannot be made.
    """
    folder = RunFolder.create(path, command=command, force=force)
    try:
        folder._write_marker("written")
    except OSError as err:
        raise write_error(err, folder.path) from None
    finally:
        folder.close()
    return folder.path
