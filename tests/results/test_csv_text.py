"""The C-level CSV text of result rows (``murkit.results.format_block``, ``parse_block``; decision 020).

References, each independent of polars:

- **round trip**: every finite cell read back by Python's ``float()`` (a correctly rounded decimal parser) is
  the same double bit for bit (full round-trip precision), and every non-finite value is an empty cell, as in
  the ``%.10g`` files (spec 00: columns and units, empty where a value does not exist);
- **the reader**: polars' parse of a block equals NumPy's ``loadtxt``/``genfromtxt`` path
  (``_parse_lines``), the reader the files were read with before, on the same text, empty cells included;
- **the writer thread**: a write that fails in the thread is raised in the caller's thread, and the files it
  leaves end with complete rows.
"""

from __future__ import annotations

import errno
from pathlib import Path

import numpy as np
import pytest

from murkit.results import format_block, iter_csv_blocks, read_csv, write_table
from murkit.results.files import _parse_lines
from murkit.sim import recorder as recorder_module
from murkit.sim.recorder import StreamWriter
from murkit.sim.rows import RESULT_FILES


def _values(rng: np.random.Generator, m: int, k: int) -> np.ndarray:
    """Doubles over the whole range: normal, tiny, huge, subnormal, signed zeros, integers, short decimals."""
    rows = rng.normal(size=(m, k)) * 10.0 ** rng.integers(-300, 300, size=(m, k))
    rows.flat[::7] = rng.integers(-1000, 1000, size=rows.flat[::7].shape)  # integer-valued
    rows.flat[1::11] = np.round(rng.normal(size=rows.flat[1::11].shape), 3)  # short decimals (0.005)
    rows.flat[2::13] = 5e-324 * rng.integers(1, 1000, size=rows.flat[2::13].shape)  # subnormal
    rows.flat[3::17] = -0.0
    return rows


def test_every_finite_cell_reads_back_as_the_same_double() -> None:
    rng = np.random.default_rng(17)
    rows = _values(rng, 500, 9)
    rows[rng.random(rows.shape) < 0.05] = np.nan
    rows[rng.random(rows.shape) < 0.02] = np.inf
    rows[rng.random(rows.shape) < 0.02] = -np.inf
    rows[:, 4] = np.nan  # a column never finite (a module without PWM)
    lines = format_block(rows).decode().split("\n")
    assert lines[-1] == "" and len(lines) == rows.shape[0] + 1  # one newline per row, the last included
    for line, row in zip(lines, rows, strict=False):
        cells = line.split(",")
        assert len(cells) == rows.shape[1]
        for cell, value in zip(cells, row, strict=True):
            if np.isfinite(value):
                back = float(cell)
                assert back == value and np.signbit(back) == np.signbit(value), (cell, value)
            else:
                assert cell == ""


def test_empty_blocks_and_rows_of_one_empty_cell() -> None:
    assert format_block(np.zeros((0, 3))) == b""
    assert format_block(np.full((3, 1), np.nan)) == b"\n\n\n"
    assert format_block(np.full((2, 3), np.nan)) == b",,\n,,\n"


def test_polars_parse_equals_the_numpy_parse(tmp_path: Path) -> None:
    """A file of the new writer read through iter_csv_blocks equals NumPy's parse of the same lines."""
    rng = np.random.default_rng(5)
    rows = _values(rng, 3000, 6)
    rows[rng.random(rows.shape) < 0.1] = np.nan
    rows[:, 0] = np.arange(rows.shape[0]) * 0.005
    path = tmp_path / "table.csv"
    write_table(path, ["t", "a", "b", "c", "d", "e"], rows)
    header, blocks = iter_csv_blocks(path, block_rows=700)
    got = np.vstack(list(blocks))
    lines = path.read_text().splitlines(keepends=True)[1:]
    numpy_parse = _parse_lines(lines)
    assert header == ["t", "a", "b", "c", "d", "e"]
    np.testing.assert_array_equal(got, numpy_parse)  # NaN where NaN, every other value bit for bit
    np.testing.assert_array_equal(got, np.where(np.isfinite(rows), rows, np.nan))


def test_words_ragged_rows_and_blank_lines_read_as_before(tmp_path: Path) -> None:
    """Blocks polars refuses or that are not rectangular take the NumPy path: same values as before."""
    path = tmp_path / "odd.csv"
    path.write_text("t,a,b\n0,1,2\n\n0.5,word,3\n1,,4\n1.5,5,6\n2,7")  # blank line, a word, a cut last row
    header, blocks = iter_csv_blocks(path)
    assert header == ["t", "a", "b"]
    got = np.vstack(list(blocks))
    expected = np.array([[0, 1, 2], [0.5, np.nan, 3], [1, np.nan, 4], [1.5, 5, 6]])
    np.testing.assert_array_equal(got, expected)
    assert read_csv(path)["b"].tolist() == [2.0, 3.0, 4.0, 6.0]


def test_a_write_failing_in_the_writer_thread_is_raised_in_the_caller(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """ENOSPC in the thread's second block: flush raises it, nothing after it is written, the files hold the
    first block's complete rows."""
    calls = {"n": 0}
    real = recorder_module.format_block

    def failing(rows: np.ndarray) -> bytes:
        calls["n"] += 1
        if calls["n"] > 3:  # the three files of the first block pass, then the disk is full
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(rows)

    monkeypatch.setattr(recorder_module, "format_block", failing)
    monkeypatch.setattr(recorder_module, "WRITE_ROWS", 1)  # every append is handed over at once
    headers = (["t", "x"], ["t", "r"], ["t", "f"])
    writer = StreamWriter(tmp_path, headers)
    block = np.array([[0.0, 1.0], [0.005, 2.0]])
    writer.append((block, block, block))
    writer.flush()
    writer.append((block + 1, block + 1, block + 1))
    with pytest.raises(OSError, match="No space"):
        writer.flush()
    writer.append(
        (block + 2, block + 2, block + 2)
    )  # accepted, never written: the files end where they failed
    writer.close()
    for name in RESULT_FILES:
        np.testing.assert_array_equal(np.column_stack(list(read_csv(tmp_path / name).values())), block)
        assert (tmp_path / name).read_text().endswith("\n")


def test_the_text_is_that_of_the_decision_020_writer_byte_for_byte() -> None:
    """Session 6 builds the frame with NaN as null in one pass; the files must not change by a byte.

    Reference: the frame as decision 020 built it (non-finite values to NaN, ``from_numpy``, then
    ``fill_nan(None)`` on every column), on doubles over the whole range with NaN, infinities and columns
    that are never finite, in blocks of the shapes the recorder writes.
    """
    import polars as pl

    rng = np.random.default_rng(29)
    for m, k in ((1, 1), (3, 57), (4096, 57), (1000, 5), (777, 13)):
        rows = _values(rng, m, k)
        rows[rng.random(rows.shape) < 0.05] = np.nan
        rows[rng.random(rows.shape) < 0.01] = rng.choice([np.inf, -np.inf])
        rows[:, k // 2 :: 3] = np.nan  # thruster columns of modules without PWM
        old = pl.from_numpy(np.where(np.isfinite(rows), rows, np.nan), schema=[f"c{j}" for j in range(k)],
                            orient="row").fill_nan(None)  # fmt: skip
        text = old.write_csv(None, include_header=False, line_terminator="\n", null_value="").encode()
        assert format_block(rows) == text


def test_a_polars_keyboard_interrupt_on_a_writer_thread_formats_the_block_again(monkeypatch) -> None:
    """polars raises KeyboardInterrupt in any thread running it when SIGINT arrives (its own signal hook); murkit's
    handler raises the interruption in the main thread, so on a writer thread the block is formatted again (the
    same bytes), while on the main thread the KeyboardInterrupt is the user's and goes on. The real signal on a
    real run is tests/interrupt/test_signals.py (which failed about half the time on an idle machine before)."""
    import threading

    import polars

    rows = np.array([[0.005, 1.0, np.nan], [-3.2373814009029056e-05, 2.5, 7.0]])
    expected = format_block(rows)
    real = polars.DataFrame.write_csv
    calls = {"n": 0}

    def interrupted_once(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 1:
            raise KeyboardInterrupt
        return real(self, *args, **kwargs)

    monkeypatch.setattr(polars.DataFrame, "write_csv", interrupted_once)
    out: list[bytes] = []
    worker = threading.Thread(target=lambda: out.append(format_block(rows)))
    worker.start()
    worker.join()
    assert out == [expected] and calls["n"] == 2
    calls["n"] = 0
    with pytest.raises(KeyboardInterrupt):
        format_block(rows)
