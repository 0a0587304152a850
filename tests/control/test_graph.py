"""Graph incidence matrix, Laplacian and neighbour sets against a hand-built small graph (spec 05,

"Graphs").
"""

from __future__ import annotations

import numpy as np
import pytest

from murkit.control.graph import Graph

# Hand-built: a triangle a-b-c with a pendant vertex d on c; edges oriented as listed.
#   e0 = (a, b), e1 = (b, c), e2 = (c, a), e3 = (c, d)
GRAPH = Graph(vertices=("a", "b", "c", "d"), edges=(("a", "b"), ("b", "c"), ("c", "a"), ("c", "d")))
B_HAND = np.array(
    [
        [+1, 0, -1, 0],  # a: tail of e0, head of e2
        [-1, +1, 0, 0],  # b: head of e0, tail of e1
        [0, -1, +1, +1],  # c: head of e1, tail of e2, tail of e3
        [0, 0, 0, -1],  # d: head of e3
    ],
    dtype=float,
)
L_HAND = np.array(  # degree matrix minus adjacency, written out
    [
        [2, -1, -1, 0],
        [-1, 2, -1, 0],
        [-1, -1, 3, -1],
        [0, 0, -1, 1],
    ],
    dtype=float,
)


def test_incidence_matches_hand_built() -> None:
    """Oriented incidence: +1 at the tail, -1 at the head of every edge."""
    np.testing.assert_array_equal(GRAPH.incidence(), B_HAND)


def test_laplacian_matches_degree_minus_adjacency() -> None:
    """L = B Bᵀ equals D - Adj of the hand-built graph, independent of the edge orientation."""
    np.testing.assert_array_equal(GRAPH.laplacian(), L_HAND)
    flipped = Graph(vertices=GRAPH.vertices, edges=tuple((h, t) for t, h in GRAPH.edges))
    np.testing.assert_array_equal(flipped.laplacian(), L_HAND)
    assert np.allclose(L_HAND @ np.ones(4), 0.0)  # rows sum to zero: consensus is in the null space


def test_neighbour_and_edge_sets() -> None:
    """N_i and E_i read off the drawing."""
    assert set(GRAPH.neighbours("c")) == {"a", "b", "d"}
    assert GRAPH.neighbours("d") == ("c",)
    assert GRAPH.edges_of("a") == (0, 2)
    assert GRAPH.sign("a", 0) == 1 and GRAPH.sign("b", 0) == -1 and GRAPH.sign("d", 0) == 0
    assert GRAPH.is_connected()
    assert not Graph(vertices=("a", "b", "c"), edges=(("a", "b"),)).is_connected()


@pytest.mark.parametrize(
    "edges",
    [(("a", "a"),), (("a", "b"), ("b", "a")), (("a", "x"),)],
    ids=["self-loop", "duplicate", "unknown vertex"],
)
def test_bad_graphs_refused(edges) -> None:
    """Self-loops, duplicate edges (either orientation) and unknown vertices are refused."""
    with pytest.raises(ValueError):
        Graph(vertices=("a", "b"), edges=edges)
