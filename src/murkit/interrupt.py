"""Interruptions (Ctrl-C, SIGTERM) that leave a consistent result folder (issue 9, item 3).

:func:`signal_handlers` installs handlers for SIGINT and SIGTERM that raise :class:`Interrupted` (a
:class:`KeyboardInterrupt`, so code written for Ctrl-C handles SIGTERM the same way). Work that must not be cut
in the middle (one chunk of integration steps with its recording, one docking sample, writing the result
files) runs inside :func:`deferred_interrupts`: a signal arriving there is remembered and raised when the
outermost such block ends, so the simulation, the controller logs and the streamed files are always at a
consistent point when the interrupt propagates. Without the handlers (the default Python SIGINT handler),
:func:`deferred_interrupts` defers nothing.

Work that spends its time in C++ which calls back into Python (CasADi building and generating code: its
conversion callbacks can swallow an exception raised by a handler, so the signal was lost) runs inside
:func:`polled_interrupts`: a signal there is only remembered, and :func:`checkpoint` (called after each
step of that work) and the end of the block raise it. Optional work that can be abandoned (the C compiler
child) polls :func:`pending_signal` and stops at once, even inside a deferred block (issue 15, item 8).

A run goes through named phases (:func:`phase`: ``load``, ``build``, ``codegen``, ``compile``,
``stepping``, ``results``, ``figures``); :func:`current_phase` names the one a signal arrived in, a
listener set by :func:`set_phase_listener` hears each one (``murkit simulate --verbose``), and the test
hook :data:`PAUSE_ENV` pauses a process at the start of a phase until a signal arrives, so a test can
signal a real process in a known phase without sleeping and hoping.

Exit statuses follow the shell convention ``128 + signal number``: 130 for SIGINT, 143 for SIGTERM.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any

HANDLED_SIGNALS = (signal.SIGINT, signal.SIGTERM)

PAUSE_ENV = "MURKIT_TEST_PAUSE_AT"
"""Test hook: a process with this variable set to a phase name pauses at the start of that phase (once),
writes ``murkit: paused at phase NAME`` to stderr and waits for a signal (at most :data:`PAUSE_MAX_S`)."""
PAUSE_MAX_S = 600.0
"""Longest pause of the :data:`PAUSE_ENV` hook, s."""


class Interrupted(KeyboardInterrupt):
    """Raised by the handlers of :func:`signal_handlers` for SIGINT or SIGTERM.

    Attributes
    ----------
    signum : int
        The signal received.
    """

    def __init__(self, signum: int = signal.SIGINT) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = int(signum)

    @property
    def exit_status(self) -> int:
        """``128 + signum`` (130 for SIGINT, 143 for SIGTERM)."""
        return 128 + self.signum


def exit_status(err: BaseException) -> int:
    """Exit status of an interruption: ``128 + signum`` of an :class:`Interrupted`, 130 for a plain Ctrl-C.

    Parameters
    ----------
    err : the KeyboardInterrupt caught
    """
    return err.exit_status if isinstance(err, Interrupted) else 128 + int(signal.SIGINT)


class _State(threading.local):
    depth = 0
    polled = 0


_local = _State()
_pending: list[int] = []
_phase: list[str] = [""]
_listener: list[Callable[[str], None] | None] = [None]
_paused: set[str] = set()
_signal_phase: list[str] = [""]


def _handler(signum: int, frame: FrameType | None) -> None:
    """Raise :class:`Interrupted` now, or remember it in a deferred or polled block (main thread only)."""
    if not _pending:
        _signal_phase[0] = _phase[0]
    if _local.depth > 0 or _local.polled > 0:
        if not _pending:
            _pending.append(signum)
        return
    raise Interrupted(signum)


def pending_signal() -> int | None:
    """The signal received during a deferred block and not raised yet, or None."""
    return _pending[0] if _pending else None


def raise_pending() -> None:
    """Raise :class:`Interrupted` for a remembered signal (and forget it); nothing if none."""
    if _pending and threading.current_thread() is threading.main_thread():
        signum = _pending.pop()
        _pending.clear()
        raise Interrupted(signum)


@contextmanager
def deferred_interrupts() -> Iterator[None]:
    """Run a block that a SIGINT/SIGTERM must not cut: the signal is raised when the outermost block ends.

    When the block itself raises, a remembered signal stays pending (see :func:`raise_pending`).
    """
    depth = _local.depth
    _local.depth = depth + 1
    try:
        yield
    except BaseException:
        _local.depth = depth
        raise
    _local.depth = depth
    if depth == 0:
        raise_pending()


def checkpoint() -> None:
    """Raise a signal remembered in a :func:`polled_interrupts` block now (not inside a deferred block).

    Inside :func:`deferred_interrupts` the signal stays pending until the outermost deferred block ends.
    """
    if _local.depth == 0:
        raise_pending()


@contextmanager
def polled_interrupts() -> Iterator[None]:
    """Run work whose C++ callbacks could swallow a raising handler: signals are raised at checkpoints.

    A signal received in the block is remembered; :func:`checkpoint` raises it, and so does the end of the
    block (when it ends normally and no deferred block encloses it).
    """
    _local.polled += 1
    try:
        yield
    finally:
        _local.polled -= 1
    checkpoint()


def current_phase() -> str:
    """The phase of the run entered last (:func:`phase`), ``""`` before the first."""
    return _phase[0]


def signal_phase() -> str:
    """The phase in which the last handled signal arrived (``""`` before any)."""
    return _signal_phase[0]


def set_phase_listener(listener: Callable[[str], None] | None) -> None:
    """Call ``listener(name)`` at the start of every phase (None: no listener).

    Parameters
    ----------
    listener : callable or None
    """
    _listener[0] = listener


@contextmanager
def phase(name: str) -> Iterator[None]:
    """A named phase of a run: announced, named by :func:`current_phase`, the previous phase back after it.

    With :data:`PAUSE_ENV` set to ``name`` the process pauses at the start of the phase (the first time)
    until a signal arrives: outside deferred and polled blocks the handler raises there; inside them the
    phase goes on with the signal pending.

    Parameters
    ----------
    name : str
    """
    before = _phase[0]
    _phase[0] = name
    try:
        listener = _listener[0]
        if listener is not None:
            listener(name)
        if os.environ.get(PAUSE_ENV) == name and name not in _paused:
            _paused.add(name)
            _pause(name)
        yield
    finally:
        _phase[0] = before


def _pause(name: str) -> None:
    """The :data:`PAUSE_ENV` hook: wait for a signal (in short sleeps, where the handler runs)."""
    sys.stderr.write(f"murkit: paused at phase {name} ({PAUSE_ENV})\n")
    sys.stderr.flush()
    deadline = time.monotonic() + PAUSE_MAX_S
    while pending_signal() is None and time.monotonic() < deadline:
        time.sleep(0.01)


@contextmanager
def signal_handlers() -> Iterator[None]:
    """Install the SIGINT and SIGTERM handlers for the block (a no-op outside the main thread)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous: dict[signal.Signals, Any] = {}
    _pending.clear()
    for sig in HANDLED_SIGNALS:
        previous[sig] = signal.signal(sig, _handler)
    try:
        yield
    finally:
        for key, old in previous.items():
            signal.signal(key, old)
        _pending.clear()
