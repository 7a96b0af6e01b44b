import numpy as np
import pytest

from swarm.graph import Graph


def test_ring_and_line_laplacian_eigenvalues():
    ring = Graph.from_edges([1, 2, 3, 4], [[1, 2], [2, 3], [3, 4], [4, 1]])
    line = Graph.from_edges([1, 2, 3, 4], [[1, 2], [2, 3], [3, 4]])
    assert np.allclose(ring.laplacian_eigenvalues(), [0, 2, 2, 4])
    assert line.algebraic_connectivity() == pytest.approx(2 - np.sqrt(2))
    assert ring.neighbours(1) == (2, 4)
    assert np.allclose(ring.laplacian().sum(axis=1), 0)


def test_disconnected_graph():
    g = Graph.from_edges([1, 2, 3, 4], [[1, 2], [3, 4]])
    assert not g.is_connected()
    assert g.algebraic_connectivity() == pytest.approx(0, abs=1e-12)


def test_bad_edges_raise():
    with pytest.raises(ValueError, match="does not exist"):
        Graph.from_edges([1, 2], [[1, 3]])
    with pytest.raises(ValueError, match="self-loop"):
        Graph.from_edges([1, 2], [[1, 1]])
