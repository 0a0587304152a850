"""The figure child process of ``murkit simulate`` (issue 17, session 6; decision 020).

Reference: the figures drawn in the calling process by ``write_figures`` (the path without the child), pixel
for pixel; the contract of the result folder (spec 00: the same PNG names; decision 010: a file is written
whole or not at all) for a child ended while it draws; and the caller's own drawing when the child is lost.
"""

from __future__ import annotations

import shutil
import signal
import threading
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from murkit.report.figure_worker import FigureWorker, WorkerLost, draw_figures
from murkit.report.figures import FIGURE_MAX_ROWS, write_figures
from murkit.results.decimate import is_pose_column, read_decimated

WAIT_S = 60.0  # longest a test waits for the child (it starts in about a second on an idle machine)


def _pixels(path: Path) -> np.ndarray:
    return np.asarray(Image.open(path).convert("RGBA"))


def _started() -> FigureWorker:
    worker = FigureWorker.start()
    assert worker is not None
    return worker


def test_the_child_draws_the_figures_the_caller_would(circle_result: Path, tmp_path: Path) -> None:
    """Same files, same order, same pixels as write_figures in this process (six figures of a dock folder,
    shared between the child and its helper)."""
    here = tmp_path / "here"
    shutil.copytree(circle_result, here)
    expected = write_figures(here)
    worker = _started()
    try:
        written = worker.draw(circle_result)
    finally:
        worker.close()
    assert [p.name for p in written] == [p.name for p in expected]
    assert all(p.parent == (circle_result / "figures").resolve() for p in written)
    for got, want in zip(written, expected, strict=True):
        np.testing.assert_array_equal(_pixels(got), _pixels(want), err_msg=got.name)
    assert worker.process.poll() is not None


def test_the_child_draws_from_the_trajectory_rows_sent_with_the_job(
    circle_result: Path, tmp_path: Path
) -> None:
    """The trajectory rows a run reduced while writing them (here: the read of its file, which they equal,
    tests/sim/test_display_rows.py) come with the job: the same pixels as write_figures reading the folder;
    and they are what is drawn (rows moved 1 m north give another positions.png; the folder is not read)."""
    here = tmp_path / "here"
    shutil.copytree(circle_result, here)
    expected = {p.name: p for p in write_figures(here)}
    rows = read_decimated(circle_result / "trajectory.csv", FIGURE_MAX_ROWS, exact=is_pose_column)
    worker = _started()
    try:
        written = worker.draw(circle_result, rows)
    finally:
        worker.close()
    assert [p.name for p in written] == list(expected)
    for got in written:
        np.testing.assert_array_equal(_pixels(got), _pixels(expected[got.name]), err_msg=got.name)
    moved = dict(rows.columns)
    moved["A.x"] = moved["A.x"] + 1.0
    worker = _started()
    try:
        (positions,) = [
            p for p in worker.draw(circle_result, replace(rows, columns=moved)) if p.stem == "positions"
        ]
    finally:
        worker.close()
    assert not np.array_equal(_pixels(positions), _pixels(expected["positions.png"]))


def test_closing_before_a_job_ends_the_child_and_writes_nothing(circle_result: Path) -> None:
    worker = _started()
    worker.close()
    assert worker.process.returncode is not None
    assert not (circle_result / "figures").exists()


def test_a_child_ended_while_drawing_leaves_only_whole_files(circle_result: Path) -> None:
    """SIGTERM at some point of the drawing (after the job is sent): the child and its helper are gone when
    close() returns, and every file in figures/ is a whole PNG (no temporary file left)."""
    worker = _started()
    errors: list[BaseException] = []

    def send() -> None:
        try:
            worker.draw(circle_result)
        except (WorkerLost, OSError, ValueError) as err:  # the child is ended under it
            errors.append(err)

    thread = threading.Thread(target=send)
    thread.start()
    time.sleep(0.05)
    worker.close()
    thread.join(WAIT_S)
    assert not thread.is_alive()
    assert worker.process.returncode is not None
    folder = circle_result / "figures"
    leftovers = [p.name for p in folder.iterdir() if not p.name.endswith(".png")] if folder.exists() else []
    assert leftovers == []
    for path in folder.glob("*.png") if folder.exists() else []:
        assert _pixels(path).size > 0


def test_a_lost_child_is_replaced_by_drawing_here(circle_result: Path, tmp_path: Path) -> None:
    worker = _started()
    worker.process.send_signal(signal.SIGKILL)
    worker.process.wait(WAIT_S)
    written = draw_figures(circle_result, worker)
    worker.close()
    here = tmp_path / "here"
    shutil.copytree(circle_result, here, ignore=shutil.ignore_patterns("figures"))
    assert [p.name for p in written] == [p.name for p in write_figures(here)]


def test_an_error_in_the_child_is_raised_here(tmp_path: Path) -> None:
    """A folder without a trajectory or sweep table: the child's MurkitInputError comes back as a ValueError
    naming the folder (the CLI reports "figures/MCAP not written" and the folder stays valid)."""
    empty = tmp_path / "empty"
    empty.mkdir()
    worker = _started()
    try:
        with pytest.raises(ValueError, match=r"holds no trajectory\.csv"):
            worker.draw(empty)
    finally:
        worker.close()
