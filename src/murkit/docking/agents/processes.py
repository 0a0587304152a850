"""Starting and stopping agent processes without orphans (issue 8, item 3).

Every agent runs in its own session and process group (``start_new_session``), so a Ctrl-C at the terminal
reaches only the coordinator, which then stops the agents in order: a stop message, then ``SIGTERM`` to the
group, then ``SIGKILL``, each with a grace period, and always a ``wait`` so nothing is left as a zombie. An
``atexit`` hook kills any group still registered when the coordinator's interpreter exits. From the other
side, an agent asks the kernel for ``SIGTERM`` when its parent dies (Linux ``PR_SET_PDEATHSIG``) and watches
its parent pid, so a coordinator killed with ``SIGKILL`` does not leave agents behind either.
"""

from __future__ import annotations

import atexit
import contextlib
import ctypes
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import IO, Any

_LIVE: dict[int, subprocess.Popen[bytes]] = {}
_LIVE_LOCK = threading.Lock()
PR_SET_PDEATHSIG = 1
"""``prctl`` option: signal to deliver when the parent dies (Linux)."""


def spawn(
    cmd: Sequence[str], stdin_data: bytes, log: IO[bytes], env: dict[str, str] | None = None
) -> subprocess.Popen[bytes]:
    """Start ``cmd`` in a new process group, feed it ``stdin_data``, send its output to ``log``.

    Parameters
    ----------
    cmd : sequence of str
    stdin_data : bytes
        Written to the child's standard input, which is then closed.
    log : binary file
        Receives the child's standard output and error.
    env : mapping, optional
        Environment (the parent's by default).

    Returns
    -------
    subprocess.Popen
        Registered for the ``atexit`` clean-up until :func:`stop_group` has reaped it.
    """
    proc = subprocess.Popen(
        list(cmd),
        stdin=subprocess.PIPE,
        stdout=log,
        stderr=subprocess.STDOUT,
        start_new_session=True,
        close_fds=True,
        env=env,
    )
    with _LIVE_LOCK:
        _LIVE[proc.pid] = proc
    assert proc.stdin is not None
    try:
        proc.stdin.write(stdin_data)
        proc.stdin.close()
    except BrokenPipeError:  # the child died at once; its exit status tells why
        pass
    return proc


def _signal_group(proc: subprocess.Popen[bytes], sig: int) -> None:
    """Signal the group of ``proc`` while its leader is not reaped (so the group id cannot be reused)."""
    if proc.returncode is not None:
        return
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(proc.pid, sig)


def has_exited(proc: subprocess.Popen[bytes]) -> bool:
    """Whether the process has exited, without reaping it (``waitid`` with ``WNOWAIT``)."""
    if proc.returncode is not None:
        return True
    try:
        info = os.waitid(os.P_PID, proc.pid, os.WEXITED | os.WNOHANG | os.WNOWAIT)
    except ChildProcessError:
        return True
    return info is not None


def exit_status(proc: subprocess.Popen[bytes]) -> int | None:
    """Exit status of an exited process without reaping it (negative: killed by that signal); None if running."""
    if proc.returncode is not None:
        return int(proc.returncode)
    try:
        info = os.waitid(os.P_PID, proc.pid, os.WEXITED | os.WNOHANG | os.WNOWAIT)
    except ChildProcessError:
        return None
    if info is None:
        return None
    return int(info.si_status) if info.si_code == os.CLD_EXITED else -int(info.si_status)


def _wait_exited(proc: subprocess.Popen[bytes], timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while not has_exited(proc):
        if time.monotonic() >= deadline:
            return False
        time.sleep(0.01)
    return True


def _reap(proc: subprocess.Popen[bytes]) -> int:
    code = proc.wait()
    with _LIVE_LOCK:
        _LIVE.pop(proc.pid, None)
    return int(code)


def stop_group(proc: subprocess.Popen[bytes], *, grace: float = 3.0) -> int:
    """Stop a process group: wait ``grace`` s for the process, then ``SIGTERM`` the group, then ``SIGKILL``.

    Whatever the leader did, the group gets a final ``SIGKILL`` before the leader is reaped, so nothing it
    started survives. Returns the exit status (negative: killed by that signal).
    """
    if not _wait_exited(proc, grace):
        _signal_group(proc, signal.SIGTERM)
        _wait_exited(proc, grace)
    _signal_group(proc, signal.SIGKILL)
    return _reap(proc)


def kill_group(proc: subprocess.Popen[bytes]) -> int:
    """``SIGKILL`` a process group at once and reap the process; returns its exit status."""
    _signal_group(proc, signal.SIGKILL)
    return _reap(proc)


@atexit.register
def _kill_leftovers() -> None:
    """Kill every group still registered (an interpreter exit that skipped the orderly stop)."""
    with _LIVE_LOCK:
        procs = list(_LIVE.values())
        _LIVE.clear()
    for proc in procs:
        _signal_group(proc, signal.SIGKILL)
        with contextlib.suppress(Exception):
            proc.wait(timeout=5.0)


def live_pids() -> list[int]:
    """Pids of the agent processes started here and not yet reaped."""
    with _LIVE_LOCK:
        return sorted(_LIVE)


def describe_exit(code: int | None) -> str:
    """``"exited with status 1"``, ``"killed by signal SIGKILL"`` or ``"still running"``."""
    if code is None:
        return "still running"
    if code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = str(-code)
        return f"killed by signal {name}"
    return f"exited with status {code}"


def log_tail(path: str | os.PathLike[str], lines: int = 12) -> str:
    """The last lines of a log file ('' if unreadable)."""
    try:
        text = Path(path).read_text(encoding="utf-8", errors="replace")
    except OSError:
        return ""
    return "\n".join(text.rstrip().splitlines()[-lines:])


def set_parent_death_signal(sig: int) -> bool:
    """Ask the kernel to send ``sig`` to this process when its parent dies (Linux only; False elsewhere)."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return int(libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0)) == 0
    except (OSError, AttributeError):
        return False


def wait_pid_gone(pid: int, timeout: float) -> bool:
    """Wait until no process ``pid`` exists (or it is a zombie); True if it is gone in time."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if not pid_running(pid):
            return True
        time.sleep(0.02)
    return not pid_running(pid)


def pid_running(pid: int) -> bool:
    """Whether a process ``pid`` exists and is not a zombie (reads ``/proc`` on Linux)."""
    stat = Path(f"/proc/{pid}/stat")
    if stat.parent.parent.is_dir() and Path("/proc/self").exists():
        try:
            text = stat.read_text()
        except OSError:
            return False
        state = text.rsplit(")", 1)[-1].split()[0]
        return state not in ("Z", "X")
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def install_shutdown_signals(handler: Any, *, interrupt: bool = False) -> dict[int, Any]:
    """Route ``SIGTERM`` and ``SIGHUP`` (and ``SIGINT`` if ``interrupt``) to ``handler`` (main thread only).

    Returns the previous handlers (for :func:`restore_signals`).
    """
    previous: dict[int, Any] = {}
    sigs = (signal.SIGTERM, signal.SIGHUP) + ((signal.SIGINT,) if interrupt else ())
    for sig in sigs:
        with contextlib.suppress(ValueError, OSError):
            previous[sig] = signal.signal(sig, handler)
    return previous


def restore_signals(previous: dict[int, Any]) -> None:
    """Undo :func:`install_shutdown_signals`."""
    for sig, h in previous.items():
        with contextlib.suppress(ValueError, OSError):
            signal.signal(sig, h)
