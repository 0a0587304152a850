"""Interruptions (Ctrl-C, SIGTERM) that leave a consistent result folder (issue 9, item 3).

:func:`signal_handlers` installs handlers for SIGINT and SIGTERM that raise :class:`Interrupted` (a
:class:`KeyboardInterrupt`, so code written for Ctrl-C handles SIGTERM the same way). Work that must not be cut
in the middle (one chunk of integration steps with its recording, one docking sample, writing the result
files) runs inside :func:`deferred_interrupts`: a signal arriving there is remembered and raised when the
outermost such block ends, so the simulation, the controller logs and the streamed files are always at a
consistent point when the interrupt propagates. Without the handlers (the default Python SIGINT handler),
:func:`deferred_interrupts` defers nothing.

Exit statuses follow the shell convention ``128 + signal number``: 130 for SIGINT, 143 for SIGTERM.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any

HANDLED_SIGNALS = (signal.SIGINT, signal.SIGTERM)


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


_local = _State()
_pending: list[int] = []


def _handler(signum: int, frame: FrameType | None) -> None:
    """Raise :class:`Interrupted` now, or remember it while a deferred block runs (main thread only)."""
    if _local.depth > 0:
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
