"""Result folders (spec 00, "Result folder"): creation without clobbering, atomic writes, CSV and JSON files.

Every writer writes to a temporary file in the same folder and renames it into place, so an interrupted run
never leaves a half-written file behind.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from murkit.errors import MurkitInputError

MODULE_FIELDS: tuple[str, ...] = (
    "x", "y", "z", "qw", "qx", "qy", "qz", "roll", "pitch", "yaw", "u", "v", "w", "p", "q", "r",
)  # fmt: skip
"""Per-module trajectory columns, in file order (SI units, rad)."""


def prepare_out_dir(path: str | os.PathLike[str], *, force: bool = False) -> Path:
    """Create a result folder, refusing to reuse a non-empty one unless ``force`` is set.

    Parameters
    ----------
    path : folder to create
    force : bool
        Replace the folder's previous murkit results. Even then, only a folder that looks like a murkit result
        folder (it holds a ``summary.json`` or ``trajectory.csv``) or is empty is cleared.

    Raises
    ------
    MurkitInputError
        If the folder exists, is not empty and ``force`` is not set (nothing is touched).
    """
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise MurkitInputError(f"output path '{out}' exists and is not a folder")
    if out.exists() and any(out.iterdir()):
        if not force:
            raise MurkitInputError(
                f"output folder '{out}' already exists and is not empty; choose another --out or pass --force "
                "to replace its results"
            )
        if not ((out / "summary.json").exists() or (out / "trajectory.csv").exists()):
            raise MurkitInputError(
                f"output folder '{out}' does not look like a murkit result folder; refusing to clear it even "
                "with --force"
            )
        shutil.rmtree(out)
    out.mkdir(parents=True, exist_ok=True)
    return out


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write bytes to ``path`` via a temporary file and a rename (atomic on POSIX)."""
    target = Path(path)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write UTF-8 text atomically."""
    atomic_write_bytes(path, text.encode("utf-8"))


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        value = float(obj)
        return value if math.isfinite(value) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def write_json(path: str | os.PathLike[str], data: Mapping[str, Any]) -> None:
    """Write a JSON document atomically (NumPy types converted; NaN/Inf written as null)."""
    atomic_write_text(path, json.dumps(_jsonable(data), indent=2, allow_nan=False) + "\n")


def module_columns(name: str) -> list[str]:
    """Trajectory column names of one module, ``<name>.<field>``."""
    return [f"{name}.{f}" for f in MODULE_FIELDS]


def write_csv(path: str | os.PathLike[str], columns: Sequence[str], rows: np.ndarray) -> None:
    """Write a numeric table with a header row atomically (``%.10g``; NaN as empty)."""
    rows = np.atleast_2d(np.asarray(rows, dtype=float))
    if rows.size and rows.shape[1] != len(columns):
        raise ValueError(f"{len(columns)} columns but rows have {rows.shape[1]} entries")
    lines = [",".join(columns)]
    for row in rows:
        lines.append(",".join("" if not math.isfinite(v) else f"{v:.10g}" for v in row))
    atomic_write_text(path, "\n".join(lines) + "\n")


def read_csv(path: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """Read a numeric CSV with a header into columns (empty cells become NaN)."""
    with open(path, encoding="utf-8") as fh:
        header = fh.readline().strip().split(",")
        data = np.genfromtxt(fh, delimiter=",", dtype=float, ndmin=2)
    if data.size == 0:
        data = np.zeros((0, len(header)))
    return {name: data[:, i] for i, name in enumerate(header)}


def append_csv_rows(fh: Any, rows: Iterable[Sequence[float]]) -> None:
    """Append complete rows to an open CSV stream and flush (streaming writers for long runs)."""
    for row in rows:
        fh.write(",".join("" if not math.isfinite(v) else f"{v:.10g}" for v in row) + "\n")
    fh.flush()
