"""Communication graphs of cooperating vehicles (spec 05, "Graphs").

Vehicles are vertices and cooperation links are edges. An undirected link is stored with a fixed orientation
``(tail, head)`` (the order it was given in), so every coupling constraint ``y_tail - y_head = 0`` has a
definite sign: ``A_{tail,e} = +I`` and ``A_{head,e} = -I``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, kw_only=True, slots=True)
class Graph:
    """An undirected graph with a fixed orientation per edge.

    Parameters
    ----------
    vertices : tuple of str
        Vertex names (vehicle names), in a fixed order (the row order of the incidence matrix).
    edges : tuple of (str, str)
        Edges as ``(tail, head)`` pairs; the pair order is the edge's orientation. No self-loops, no
        duplicates (in either orientation).
    """

    vertices: tuple[str, ...]
    edges: tuple[tuple[str, str], ...]

    def __post_init__(self) -> None:
        if len(set(self.vertices)) != len(self.vertices):
            raise ValueError("graph vertices must be unique")
        seen: set[frozenset[str]] = set()
        for tail, head in self.edges:
            if tail not in self.vertices or head not in self.vertices:
                raise ValueError(f"edge ({tail}, {head}) names an unknown vertex")
            if tail == head:
                raise ValueError(f"edge ({tail}, {head}) is a self-loop")
            key = frozenset((tail, head))
            if key in seen:
                raise ValueError(f"edge ({tail}, {head}) is given twice")
            seen.add(key)

    def index(self, vertex: str) -> int:
        """Row index of a vertex."""
        return self.vertices.index(vertex)

    def neighbours(self, vertex: str) -> tuple[str, ...]:
        """Neighbour set ``N_i`` of a vertex (in edge order)."""
        out: list[str] = []
        for tail, head in self.edges:
            if tail == vertex:
                out.append(head)
            elif head == vertex:
                out.append(tail)
        return tuple(out)

    def edges_of(self, vertex: str) -> tuple[int, ...]:
        """Edge set ``E_i``: indices of the edges incident to a vertex."""
        return tuple(e for e, (tail, head) in enumerate(self.edges) if vertex in (tail, head))

    def sign(self, vertex: str, edge: int) -> int:
        """Orientation sign ``A_{i,e} = sign · I``: +1 for the tail, -1 for the head, 0 if not incident."""
        tail, head = self.edges[edge]
        return 1 if vertex == tail else -1 if vertex == head else 0

    def edge_name(self, edge: int) -> str:
        """Name ``tail-head`` of an edge (used in result columns)."""
        tail, head = self.edges[edge]
        return f"{tail}-{head}"

    def incidence(self) -> np.ndarray:
        """Oriented incidence matrix ``B`` (n_vertices x n_edges): ``B[tail, e] = 1``, ``B[head, e] = -1``."""
        B = np.zeros((len(self.vertices), len(self.edges)))
        for e, (tail, head) in enumerate(self.edges):
            B[self.index(tail), e] = 1.0
            B[self.index(head), e] = -1.0
        return B

    def laplacian(self) -> np.ndarray:
        """Graph Laplacian ``L = B Bᵀ = D - Adj`` (n_vertices x n_vertices), orientation-independent."""
        B = self.incidence()
        L: np.ndarray = B @ B.T
        return L

    def is_connected(self) -> bool:
        """Whether every vertex can be reached from the first one."""
        if not self.vertices:
            return True
        seen = {self.vertices[0]}
        stack = [self.vertices[0]]
        while stack:
            v = stack.pop()
            for w in self.neighbours(v):
                if w not in seen:
                    seen.add(w)
                    stack.append(w)
        return len(seen) == len(self.vertices)
