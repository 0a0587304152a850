"""Hostile data files for ``murkit compare`` (``murkit.validation.readers.read_run_csv``) and ``murkit identify``
(``murkit.sysid.data``): every defective CSV is refused with a :class:`~murkit.errors.DataError` naming the
file and the column (spec 00: exit status 2; spec 03/04: the same code must accept a user's files).

Reference: the column contracts in the two readers' module docstrings. Each property test starts from a valid
table (checked to load) and applies one defect whose expected outcome follows from those contracts: a cell
that is not a finite number, a duplicated or missing column, time that is not strictly increasing, too few
samples; a file that is not text, not UTF-8, not a regular file or not well-formed CSV.
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest
from hostile import CLI_SETTINGS, SETTINGS, expect_main_refusal, expect_refusal, work_folder, write
from hypothesis import given
from hypothesis import strategies as st

from murkit.sysid.data import read_bollard_runs, read_decay_runs, read_tow_runs
from murkit.validation.readers import read_run_csv


@dataclass(frozen=True)
class Reader:
    """A reader, a valid table for it, and what each defect must be reported as."""

    area: str
    read: Callable[[str | os.PathLike[str]], object]
    header: tuple[str, ...]
    rows: tuple[tuple[float, ...], ...]
    required: tuple[str, ...]
    missing_key: dict[str, tuple[str, ...]]  # dropped column -> keys the refusal may name
    min_rows: int

    def text(self, header=None, rows=None) -> str:
        out = io.StringIO()
        w = csv.writer(out, lineterminator="\n")
        w.writerow(self.header if header is None else header)
        w.writerows(self.rows if rows is None else rows)
        return out.getvalue()


def _t(i: int) -> float:
    return round(0.1 * i, 10)


READERS = [
    Reader(
        "compare CSV",
        read_run_csv,
        ("t", "A.x", "A.y", "A.yaw", "A.u"),
        tuple((_t(i), 0.01 * i, 0.02 * i, 0.1, 0.1) for i in range(30)),
        ("t",),
        {"t": ("t",)},
        3,
    ),
    Reader(
        "identify tow CSV",
        read_tow_runs,
        ("t", "speed", "f_total"),
        tuple((_t(i), 0.5, 3.0 + 0.01 * (i % 3)) for i in range(40)),
        ("t", "speed", "f_total"),
        {"t": ("t",), "speed": ("speed",), "f_total": ("f_total", "f_m1")},
        20,
    ),
    Reader(
        "identify bollard CSV",
        read_bollard_runs,
        ("t", "pwm_us", "thrust"),
        tuple((_t(i), 1500.0 + 10 * i, 0.1 * i) for i in range(40)),
        ("t", "pwm_us", "thrust"),
        {"t": ("t",), "pwm_us": ("pwm_us",), "thrust": ("thrust",)},
        20,
    ),
    Reader(
        "identify decay CSV",
        read_decay_runs,
        ("t", "roll_deg", "roll0_deg"),
        tuple((_t(i), 10.0 * 0.9**i, 10.0) for i in range(40)),
        ("t", "roll_deg"),
        {"t": ("t",), "roll_deg": ("roll", "roll_deg")},
        20,
    ),
]
IDS = [r.area for r in READERS]


work = work_folder("hostile-data")


@pytest.mark.parametrize("reader", READERS, ids=IDS)
def test_base_tables_are_valid(work, reader):
    """Each starting table loads, so each refusal below is caused by its defect."""
    reader.read(write(work, "ok.csv", reader.text()))


BAD_CELLS = ["abc", "--1", "1e400", "-1e400", "inf", "-inf", "nan", "NaN", "Infinity", "0x10", "1.2.3", "", " ",
             "☃", "1e", "+", "TRUE", "1,5"]  # fmt: skip
"""Cells that are not finite numbers (``1,5``: a decimal comma, quoted so it stays one cell)."""


@SETTINGS
@given(reader=st.sampled_from(READERS), data=st.data())
def test_bad_cell(work, reader, data):
    """A cell that is not a finite number is refused, naming the column."""
    r = data.draw(st.integers(0, len(reader.rows) - 1))
    c = data.draw(st.integers(0, len(reader.header) - 1))
    cell = data.draw(st.sampled_from(BAD_CELLS))
    rows = [list(row) for row in reader.rows]
    rows[r][c] = cell
    p = write(work, "cell.csv", reader.text(rows=rows))
    expect_refusal(reader.area, lambda: reader.read(p), file=p, key=reader.header[c], exact=True)


@SETTINGS
@given(reader=st.sampled_from(READERS), data=st.data())
def test_duplicate_column(work, reader, data):
    """A column name given twice is refused naming it (which of the two is meant is unknown)."""
    i, j = data.draw(st.lists(st.integers(0, len(reader.header) - 1), min_size=2, max_size=2, unique=True))
    header = list(reader.header)
    header[j] = header[i]
    p = write(work, "dup.csv", reader.text(header=header))
    expect_refusal(reader.area, lambda: reader.read(p), file=p, key=header[i], exact=True)


@SETTINGS
@given(reader=st.sampled_from(READERS), data=st.data())
def test_missing_column(work, reader, data):
    """A required column missing is refused naming it (for the tow file: f_total or the sensor columns)."""
    col = data.draw(st.sampled_from(reader.required))
    k = reader.header.index(col)
    header = [h for i, h in enumerate(reader.header) if i != k]
    rows = [[v for i, v in enumerate(row) if i != k] for row in reader.rows]
    p = write(work, "missing.csv", reader.text(header=header, rows=rows))
    err = expect_refusal(reader.area, lambda: reader.read(p), file=p)
    assert err.key in reader.missing_key[col], err


@SETTINGS
@given(reader=st.sampled_from(READERS), data=st.data(), how=st.sampled_from(["repeat", "swap", "back"]))
def test_time_not_strictly_increasing(work, reader, data, how):
    """A repeated time stamp, two swapped rows or a step back in time is refused at column t."""
    rows = [list(row) for row in reader.rows]
    r = data.draw(st.integers(1, len(rows) - 1))
    if how == "repeat":
        rows[r][0] = rows[r - 1][0]
    elif how == "swap":
        rows[r - 1], rows[r] = rows[r], rows[r - 1]
    else:
        rows[r][0] = rows[r - 1][0] - 0.05
    p = write(work, "time.csv", reader.text(rows=rows))
    expect_refusal(reader.area, lambda: reader.read(p), file=p, key="t", exact=True)


@SETTINGS
@given(reader=st.sampled_from(READERS), data=st.data())
def test_too_few_samples(work, reader, data):
    """Fewer rows than the reader needs (none included) are refused at column t."""
    n = data.draw(st.integers(0, reader.min_rows - 1))
    p = write(work, "few.csv", reader.text(rows=reader.rows[:n]))
    expect_refusal(reader.area, lambda: reader.read(p), file=p, key="t")


@pytest.mark.parametrize("reader", READERS, ids=IDS)
@pytest.mark.parametrize(
    "content",
    [b"", b"\n\n  \n", b"t\n", b"t;A.x\n0;1\n", b"t\tA.x\n0\t1\n", b'"t,"A.x\n1,2\n', b"\x00\x01\x02\n"],
    ids=["empty", "blank", "header-only", "semicolons", "tabs", "unterminated-quote", "control-bytes"],
)
def test_files_without_usable_columns(work, reader, content):
    """Empty files, header-only files, other separators and broken quoting are refused naming the file."""
    p = write(work, "odd.csv", content)
    expect_refusal(reader.area, lambda: reader.read(p), file=p)


@pytest.mark.parametrize("reader", READERS, ids=IDS)
def test_ragged_short_row(work, reader):
    """A row with fewer fields than the header is refused."""
    text = reader.text().splitlines()
    text[5] = text[5].rsplit(",", 1)[0]
    p = write(work, "short.csv", "\n".join(text) + "\n")
    expect_refusal(reader.area, lambda: reader.read(p), file=p)


_SYSID = [r for r in READERS if r.area.startswith("identify")]


@pytest.mark.parametrize("reader", _SYSID, ids=[r.area for r in _SYSID])
def test_ragged_long_row_sysid(work, reader):
    """A row with more fields than the header is refused (a decimal comma, 0,5 for 0.5, would shift the columns
    and give wrong numbers silently)."""
    lines = reader.text().splitlines()
    lines[7] += ",7"  # one more field than the header
    p = write(work, "long.csv", "\n".join(lines) + "\n")
    expect_refusal(reader.area, lambda: reader.read(p), file=p)


def test_ragged_long_row_compare(work):
    """read_run_csv refuses a row with more fields than the header (a decimal comma would shift columns)."""
    reader = READERS[0]
    lines = reader.text().splitlines()
    t, rest = lines[7].split(",", 1)
    lines[7] = f"{t},0,{rest}"
    p = write(work, "long.csv", "\n".join(lines) + "\n")
    expect_refusal(reader.area, lambda: reader.read(p), file=p)


@SETTINGS
@given(blob=st.binary(min_size=1, max_size=2000))
def test_binary_garbage_compare(work, blob):
    """Random bytes are never a run (refused naming the file)."""
    p = write(work, "garbage.csv", blob)
    expect_refusal("compare CSV", lambda: read_run_csv(p), file=p)


@pytest.mark.parametrize("reader", _SYSID, ids=[r.area for r in _SYSID])
@pytest.mark.parametrize("content", [bytes(range(256)) * 4, "t,speed,f_total\n0,é,1\n".encode("latin-1")],
                         ids=["binary", "latin-1"])  # fmt: skip
def test_non_utf8_sysid(work, reader, content):
    """Bytes that are not UTF-8 (binary data, a Latin-1 export) are refused naming the file, not a traceback."""
    p = write(work, "latin.csv", content)
    expect_refusal(reader.area, lambda: reader.read(p), file=p)


@pytest.mark.parametrize("reader", READERS, ids=IDS)
def test_huge_field(work, reader):
    """A cell longer than the csv module's field limit (131072 characters) is refused naming the file."""
    rows = [list(row) for row in reader.rows]
    rows[3][1] = "9" * 200_000
    p = write(work, "bigfield.csv", reader.text(rows=rows))
    expect_refusal(reader.area, lambda: reader.read(p), file=p)


@pytest.mark.parametrize("reader", _SYSID, ids=[r.area for r in _SYSID])
def test_byte_order_mark_sysid(work, reader):
    """A UTF-8 byte-order mark (Excel's 'CSV UTF-8') is not part of the data: the file loads."""
    reader.read(write(work, "bom.csv", "\ufeff" + reader.text()))


@pytest.mark.parametrize("newline", ["\r\n", "\r"], ids=["crlf", "cr"])
@pytest.mark.parametrize("reader", READERS, ids=IDS)
def test_other_line_endings_load(work, reader, newline):
    """Windows and old-Mac line endings are line endings: the file loads with the same samples."""
    p = write(work, "eol.csv", reader.text().replace("\n", newline).encode())
    reader.read(p)


def test_byte_order_mark_compare(work):
    """read_run_csv accepts a UTF-8 byte-order mark (and keeps the column name 't')."""
    columns = read_run_csv(write(work, "bom.csv", "\ufeff" + READERS[0].text()))
    assert next(iter(columns)) == "t"


@pytest.mark.parametrize("reader", READERS, ids=IDS)
@pytest.mark.parametrize("kind", ["missing", "folder"])
def test_paths_that_are_not_files(work, reader, kind):
    """A missing file or a folder is refused naming it."""
    p = work / f"not-a-file-{kind}.csv"
    if kind == "folder":
        p.mkdir(exist_ok=True)
    expect_refusal(reader.area, lambda: reader.read(p), file=p)


# --- the command line, in-process ----------------------------------------------------------------------------


def _with_bad_cell(work: Path, reader: Reader, data, name: str) -> tuple[Path, str]:
    """``reader``'s table with one cell drawn from :data:`BAD_CELLS`, written to ``work/name``; and its column."""
    rows = [list(row) for row in reader.rows]
    c = data.draw(st.integers(0, len(reader.header) - 1))
    rows[data.draw(st.integers(0, len(rows) - 1))][c] = data.draw(st.sampled_from(BAD_CELLS))
    return write(work, name, reader.text(rows=rows)), reader.header[c]


@CLI_SETTINGS
@given(data=st.data())
def test_cli_compare_exit_status_2(work, data):
    """``murkit compare`` returns 2, naming the file and the column, for a defective measured run."""
    bad, column = _with_bad_cell(work, READERS[0], data, "measured.csv")
    good, out = write(work, "sim.csv", READERS[0].text()), work / "cmp"
    args = ["compare", str(good), str(bad), "--out", str(out)]
    expect_main_refusal("compare CLI", args, file=str(bad), key=column, out=out)


@CLI_SETTINGS
@given(data=st.data())
def test_cli_identify_exit_status_2(work, data):
    """``murkit identify drag`` returns 2, naming the file and the column, for a defective tow file."""
    bad, column = _with_bad_cell(work, READERS[1], data, "tow.csv")
    out = work / "idf"
    args = ["identify", "drag", "--axis", "surge", str(bad), "--out", str(out)]
    expect_main_refusal("identify CLI", args, file=str(bad), key=column, out=out)
