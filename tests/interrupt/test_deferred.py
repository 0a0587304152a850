"""The signal machinery and partial rows (issue 9, item 3), in process: a SIGTERM or SIGINT inside a deferred
block is raised when the block ends (so a chunk of steps and its rows are never cut), outside one at once;
exit statuses follow the shell's 128 + N; the previous handlers come back; and a partial last CSV line, as a
kill in the middle of a write leaves, is not a row."""

from __future__ import annotations

import os
import signal

import numpy as np
import pytest

from murkit.interrupt import Interrupted, deferred_interrupts, exit_status, signal_handlers
from murkit.results import read_csv, trim_partial_line, write_csv


@pytest.mark.parametrize(
    ("sig", "status"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)], ids=["INT", "TERM"]
)
def test_signal_inside_a_deferred_block_is_raised_when_it_ends(sig, status):
    """The block runs to its end after the signal (the work after os.kill happens), then Interrupted carries
    the signal and the exit status 128 + N."""
    done = []
    with signal_handlers():
        with pytest.raises(Interrupted) as err:
            with deferred_interrupts():
                os.kill(os.getpid(), sig)
                with deferred_interrupts():  # nested: only the outermost block raises
                    done.append("inner")
                done.append("outer")
            done.append("after")  # not reached
    assert done == ["inner", "outer"]
    assert err.value.signum == sig and exit_status(err.value) == status
    assert isinstance(err.value, KeyboardInterrupt)  # code written for Ctrl-C handles SIGTERM too


def test_signal_outside_a_deferred_block_is_raised_at_once_and_handlers_are_restored():
    before = signal.getsignal(signal.SIGTERM)
    with signal_handlers():
        with pytest.raises(Interrupted):
            os.kill(os.getpid(), signal.SIGTERM)
            pytest.fail("not interrupted")
    assert signal.getsignal(signal.SIGTERM) == before
    assert exit_status(KeyboardInterrupt()) == 130  # a plain Ctrl-C


def test_a_block_that_raises_keeps_its_error():
    """A fault raised inside the deferred block is not replaced by the pending signal."""
    with signal_handlers():
        with pytest.raises(ZeroDivisionError):
            with deferred_interrupts():
                os.kill(os.getpid(), signal.SIGINT)
                _ = 1 / 0


def test_partial_last_line_is_not_a_row(tmp_path):
    """write_csv's rows, then a cut row without its newline: read_csv returns the complete rows only, and
    trim_partial_line removes exactly the partial bytes (a file that ends with a newline is left alone)."""
    path = tmp_path / "t.csv"
    rows = np.array([[0.0, 1.0, np.nan], [0.1, 2.0, 3.0]])
    write_csv(path, ["t", "a", "b"], rows)
    whole = path.read_bytes()
    assert trim_partial_line(path) == 0 and path.read_bytes() == whole
    path.write_bytes(whole + b"0.2,4.")
    got = read_csv(path)
    assert np.array_equal(got["t"], rows[:, 0]) and np.isnan(got["b"][0]) and got["b"][1] == 3.0
    assert trim_partial_line(path) == len(b"0.2,4.") and path.read_bytes() == whole
    header_only = tmp_path / "h.csv"
    header_only.write_text("t,a\n0.0,")
    assert read_csv(header_only)["t"].size == 0
