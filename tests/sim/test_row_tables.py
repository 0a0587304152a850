"""The in-memory result tables (murkit.sim.row_tables, decision 028): rows written in place, grown by remap or copy.

The reference is the plain join of the same blocks (``np.vstack``, what the recorder did before) and, for a
simulation, the same run asked for its trajectory once at the end: asking for it after every chunk, and holding
the earlier trajectories, must give the same rows, and must not change the rows of a trajectory handed out
earlier.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

from murkit.dynamics.fossen import state_vector
from murkit.multibody import Module, Morphology, connection_from_poses
from murkit.params.preset import load_preset
from murkit.sim import SimOptions, Simulation, row_tables
from murkit.sim.row_tables import RowTables

WIDTHS = (7, 5, 3)


def _fill(tables: RowTables, blocks: list[list[np.ndarray]], rng: np.random.Generator, m: int) -> None:
    """Append m random rows to every table and keep a copy of them for the reference join."""
    views = tables.extend(m)
    for j, (v, w) in enumerate(zip(views, WIDTHS, strict=True)):
        rows = rng.normal(size=(m, w))
        v[:] = rows
        blocks[j].append(rows)
    tables.commit(m)


@pytest.mark.parametrize("maps", [True, False], ids=["memory-maps", "numpy-arrays"])
@pytest.mark.parametrize("hold", [False, True], ids=["remap", "views-held"])
def test_rows_equal_the_join_of_the_blocks_across_growths(
    maps: bool, hold: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Blocks of 1..97 rows through several growths: the views equal ``np.vstack`` of the blocks, bit for bit.

    With ``hold`` every earlier view is kept (so a remap is refused and the tables grow by a copy) and each
    must still hold exactly the rows it had when it was taken.
    """
    if maps:  # every table a memory map, however small
        monkeypatch.setattr(row_tables, "MAP_MIN_BYTES", 0)
    else:
        monkeypatch.setattr(row_tables, "_mapping", lambda nbytes: None)
    rng = np.random.default_rng(7)
    tables = RowTables(WIDTHS, capacity=4)
    blocks: list[list[np.ndarray]] = [[] for _ in WIDTHS]
    held: list[tuple[tuple[np.ndarray, ...], list[np.ndarray]]] = []
    for m in [1, 3, 97, 2, 40, 1, 64, 5, 300]:
        _fill(tables, blocks, rng, m)
        views = tables.views()
        ref = [np.vstack(b) for b in blocks]
        for v, r in zip(views, ref, strict=True):
            assert v.shape == r.shape
            np.testing.assert_array_equal(v, r)
            assert not v.flags.writeable
        if hold:
            held.append((views, [r.copy() for r in ref]))
    assert tables.count == 513 and tables.capacity >= 513
    for views, ref in held:
        for v, r in zip(views, ref, strict=True):
            np.testing.assert_array_equal(v, r)


def test_growth_without_views_keeps_the_map(monkeypatch: pytest.MonkeyPatch) -> None:
    """With nothing viewing the tables they grow by a remap of the same memory map (no copy of the rows)."""
    monkeypatch.setattr(row_tables, "MAP_MIN_BYTES", 0)
    tables = RowTables((4,), capacity=8)
    first = tables._maps[0]
    if sys.platform != "linux":
        pytest.skip("mremap (the growth in place) is Linux's; elsewhere the tables grow by copies")
    assert first is not None
    tables.extend(8)[0][:] = 1.5
    tables.commit(8)
    tables.extend(100)[0][:] = 2.5
    tables.commit(100)
    assert tables._maps[0] is first, "grown by a copy instead of a remap of the same map"
    v = tables.views()[0]
    np.testing.assert_array_equal(v[:8], 1.5)
    np.testing.assert_array_equal(v[8:], 2.5)


def _pair(output_every: int) -> Simulation:
    """Two welded BlueROV modules under different constant wrenches (NumPy engine)."""
    p = load_preset("bluerov-tank").params
    X = np.array([state_vector((0.0, 0.0, 0.0)), state_vector((0.0, 0.338, 0.0))])
    conn = connection_from_poses("a", "b", X[0, :3], X[0, 3:7], X[1, :3], X[1, 3:7], (0.0, 0.169, 0.0))
    morph = Morphology(modules=(Module(name="a", params=p), Module(name="b", params=p)), connections=(conn,))
    sim = Simulation(morph, X, options=SimOptions(dt=0.01, backend="numpy", output_every=output_every))
    sim.set_wrench("a", [2.0, 0.5, 0.0, 0.0, 0.0, 0.3])
    sim.set_wrench("b", [1.0, 0.0, -0.4, 0.1, 0.0, 0.0])
    return sim


def test_trajectory_asked_for_after_every_chunk_equals_one_asked_at_the_end(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The rows of a run do not depend on how often its trajectory is read (reference: read once at the end)."""
    monkeypatch.setattr(row_tables, "INITIAL_ROWS", 16)  # growths within a short run
    once = _pair(1)
    once.step(150)
    ref = once.trajectory()
    often = _pair(1)
    earlier = []
    for k in (1, 2, 70, 3, 74):  # through the tables' growths from 16 rows
        often.step(k)
        earlier.append(often.trajectory())
    last = earlier[-1]
    for name in ("data", "residuals", "constraint_forces"):
        np.testing.assert_array_equal(getattr(last, name), getattr(ref, name))
        for traj in earlier:  # the rows handed out earlier are the prefix of the run, untouched by later rows
            part = getattr(traj, name)
            np.testing.assert_array_equal(part, getattr(ref, name)[: part.shape[0]])
    assert [t.data.shape[0] for t in earlier] == [2, 4, 74, 77, 151]
    assert often._rec.store is not None and often._rec.store.capacity >= 151 > 4 * 16  # grown at least twice


def test_small_tables_are_arrays_and_large_ones_maps() -> None:
    """Tables under MAP_MIN_BYTES take no memory map (the process's map count); a table that grows past it does."""
    big_rows = row_tables.MAP_MIN_BYTES // (8 * 16) + 1
    tables = RowTables((16, 2), capacity=8)
    assert tables._maps == [None, None]
    tables.extend(big_rows)[0][:] = 3.0
    tables.commit(big_rows)
    if sys.platform == "linux":  # anonymous private maps (elsewhere: NumPy arrays only)
        assert tables._maps[0] is not None and tables._maps[1] is None
    np.testing.assert_array_equal(tables.views()[0], 3.0)


def test_a_growth_that_cannot_be_had_whole_asks_for_less(monkeypatch: pytest.MonkeyPatch) -> None:
    """Overcommit refuses a 4x reservation larger than the machine's memory while the rows themselves fit:
    the growth then asks for a quarter more than needed, then for exactly what is needed, before giving up."""
    tables = RowTables((3,), capacity=8)
    asked: list[int] = []
    grow = RowTables._grow

    def refusing(self: RowTables, size: int) -> None:
        asked.append(size)
        if size > 200:
            raise MemoryError(f"cannot reserve {size} rows")
        grow(self, size)

    monkeypatch.setattr(RowTables, "_grow", refusing)
    for m, value in ((8, 1.0), (96, 2.0), (40, 3.0)):
        tables.extend(m)[0][:] = value
        tables.commit(m)
    # 8 rows fit; 104: 4 x 8 is too few, so 104; 144: 4 x 104 = 416 refused, 144 + 36 = 180 granted
    assert asked == [104, 416, 180] and tables.capacity == 180
    np.testing.assert_array_equal(tables.views()[0][:, 0], [1.0] * 8 + [2.0] * 96 + [3.0] * 40)
    with pytest.raises(MemoryError):
        tables.extend(60)  # 204 rows: 720, 255 and 204 all refused
    assert asked[3:] == [720, 255, 204] and tables.count == 144
