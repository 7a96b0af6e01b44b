"""Undirected communication graph of the swarm."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Graph:
    """Undirected graph over agent ids.

    Parameters
    ----------
    agent_ids : tuple of int
        The vertices, in the order used for every matrix (sorted ascending).
    edges : tuple of (int, int)
        Undirected edges, each stored once as ``(min, max)``.
    """

    agent_ids: tuple[int, ...]
    edges: tuple[tuple[int, int], ...]
    _neighbours: dict[int, tuple[int, ...]] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        ids = set(self.agent_ids)
        nbrs: dict[int, list[int]] = {i: [] for i in self.agent_ids}
        for i, j in self.edges:
            if i not in ids or j not in ids:
                raise ValueError(f"edge ({i}, {j}) names an agent that does not exist")
            if i == j:
                raise ValueError(f"edge ({i}, {j}) is a self-loop")
            nbrs[i].append(j)
            nbrs[j].append(i)
        object.__setattr__(self, "_neighbours", {i: tuple(sorted(v)) for i, v in nbrs.items()})

    @classmethod
    def from_edges(cls, agent_ids: list[int] | tuple[int, ...], edges: list[tuple[int, int]] | list[list[int]]) -> Graph:
        """Build a graph, normalising and de-duplicating the edge list."""
        norm = sorted({(min(int(a), int(b)), max(int(a), int(b))) for a, b in edges})
        return cls(tuple(sorted(int(i) for i in agent_ids)), tuple(norm))

    def neighbours(self, agent_id: int) -> tuple[int, ...]:
        """Graph neighbours N_i of ``agent_id`` (sorted)."""
        return self._neighbours[agent_id]

    def laplacian(self) -> np.ndarray:
        """Laplacian L = D - A, shape (M, M), rows in ``agent_ids`` order."""
        index = {a: k for k, a in enumerate(self.agent_ids)}
        lap = np.zeros((len(self.agent_ids), len(self.agent_ids)))
        for i, j in self.edges:
            a, b = index[i], index[j]
            lap[a, b] -= 1.0
            lap[b, a] -= 1.0
            lap[a, a] += 1.0
            lap[b, b] += 1.0
        return lap

    def laplacian_eigenvalues(self) -> np.ndarray:
        """Eigenvalues of L in ascending order, shape (M,)."""
        return np.linalg.eigvalsh(self.laplacian())

    def algebraic_connectivity(self) -> float:
        """lambda_2(L): positive exactly when the graph is connected."""
        eig = self.laplacian_eigenvalues()
        return float(eig[1]) if eig.size > 1 else 0.0

    def is_connected(self) -> bool:
        """Whether every agent reaches every other one (breadth-first search)."""
        if not self.agent_ids:
            return True
        seen = {self.agent_ids[0]}
        frontier = [self.agent_ids[0]]
        while frontier:
            node = frontier.pop()
            for nb in self._neighbours[node]:
                if nb not in seen:
                    seen.add(nb)
                    frontier.append(nb)
        return len(seen) == len(self.agent_ids)
