"""CSV rows of result tables (``murkit.results.format_rows``, decision 017), against a per-value formatter.

The reference is the file format's definition written out value by value: ``%.10g`` for a finite number and an
empty cell for NaN and +-inf (spec 00, result files), comma-separated, one newline per row. Blocks with whole
columns that are never finite (the PWM and thrust columns of a wrench-driven module, which the formatter no
longer formats) must give exactly the same text.
"""

from __future__ import annotations

import numpy as np
import pytest

from murkit.results.files import FORMAT_BLOCK_ROWS, format_rows


def reference(rows: np.ndarray) -> str:
    """The file format, one value at a time."""
    return "".join(",".join(f"{v:.10g}" if np.isfinite(v) else "" for v in row) + "\n" for row in rows)


def _block(rng: np.random.Generator, m: int, k: int) -> np.ndarray:
    rows = rng.normal(scale=10.0, size=(m, k)) * 10.0 ** rng.integers(-12, 12, size=(m, k))
    rows[:, 0] = np.arange(m) * 0.005
    return rows


@pytest.mark.parametrize("m", [1, 7, FORMAT_BLOCK_ROWS + 3])
def test_rows_with_dead_columns_equal_the_per_value_format(m: int) -> None:
    rng = np.random.default_rng(m)
    rows = _block(rng, m, 12)
    rows[:, [3, 4, 11]] = np.nan  # columns never finite (a module without PWM)
    rows[:, 5] = np.inf  # a column of infinities only
    rows[rng.random((m, 12)) < 0.05] = -np.inf  # scattered non-finite cells in live columns
    rows[rng.random((m, 12)) < 0.05] = np.nan
    assert format_rows(rows) == reference(rows)


def test_finite_rows_and_all_dead_rows_equal_the_per_value_format() -> None:
    rng = np.random.default_rng(3)
    rows = _block(rng, 50, 9)
    assert format_rows(rows) == reference(rows)
    dead = np.full((4, 3), np.nan)
    assert format_rows(dead) == ",,\n" * 4 == reference(dead)
