"""scipy's names for one level: Hierarchy.mesh(k) -> LevelMesh (points, simplices, neighbors)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.spatial import Delaunay

from hdmesh.errors import InvalidShapeError, OptionError
from hdmesh.geometry.neighbors import simplex_neighbors
from hdmesh.mesh import Frame, Hierarchy
from tests._codec_synth import synthetic_2d, synthetic_3d
from tests._interop import small_mesh2d, small_mesh3d


@pytest.fixture(scope="module", params=["2d", "3d", "synthetic-2d-holes", "synthetic-3d"])
def hier(request):
    return {"2d": small_mesh2d, "3d": small_mesh3d, "synthetic-2d-holes": lambda: synthetic_2d(2, holes=True),
            "synthetic-3d": lambda: synthetic_3d(4)}[request.param]()


def brute_force_neighbors(simplices):
    """neighbors[i, j]: the other simplex holding every vertex of simplex i but its j-th (O(m^2))."""
    s = [set(row) for row in simplices.tolist()]
    out = np.full(simplices.shape, -1, dtype=np.int64)
    for i, j in itertools.product(range(len(s)), range(simplices.shape[1])):
        face = s[i] - {int(simplices[i, j])}
        hits = [t for t in range(len(s)) if t != i and face <= s[t]]
        assert len(hits) <= 1
        out[i, j] = hits[0] if hits else -1
    return out


def test_points_and_simplices_index_each_other(hier):
    for k, lv in enumerate(hier.levels):
        m = hier.mesh(k)
        assert m.level == lv.level and m.points.shape == (lv.n_nodes, hier.dim) and m.points.dtype == np.float64
        assert np.array_equal(m.points, hier.frame.to_world(hier.points[lv.node_ids]))
        assert m.simplices.shape == lv.simplices.shape and m.simplices.dtype == np.int64
        assert np.array_equal(m.node_ids[m.simplices], lv.simplices)  # same rows, same corner order
        assert np.array_equal(m.points[m.simplices], hier.world_points()[lv.simplices])
        assert np.array_equal(m.is_boundary, lv.is_boundary) and np.array_equal(m.node_ids, lv.node_ids)


def test_neighbors_match_a_brute_force_face_match(hier):
    for k in (0, -1):
        m = hier.mesh(k)
        assert np.array_equal(m.neighbors, brute_force_neighbors(m.simplices))


def test_neighbors_follow_scipy_delaunay():
    """On generic points scipy's own simplices give scipy's own neighbors, exactly."""
    rng = np.random.default_rng(0)
    for d, n in ((2, 200), (3, 120)):
        tri = Delaunay(rng.random((n, d)))
        assert np.array_equal(simplex_neighbors(tri.simplices), tri.neighbors)


def test_derived_arrays_are_cached_and_read_only(hier):
    m = hier.mesh(0)
    assert hier.mesh(0) is m and m.neighbors is m.neighbors
    for a in (m.points, m.simplices, m.neighbors, m.node_ids, m.is_boundary, m.coarsest_level):
        assert not a.flags.writeable
    with pytest.raises(ValueError):
        m.neighbors[0, 0] = 5


def test_coarsest_level_is_the_last_level_holding_the_node(hier):
    for k, lv in enumerate(hier.levels):
        want = [max(c.level for c in hier.levels if i in set(c.node_ids.tolist())) for i in lv.node_ids]
        assert hier.mesh(k).coarsest_level.tolist() == want


def test_world_units_with_a_frame():
    h = synthetic_3d(4)
    h = Hierarchy("3d", h.points, h.levels, Frame(np.array([1.5, -2.0, 0.25]), 0.125))
    m = h.mesh(-1)
    assert np.allclose(m.points, [1.5, -2.0, 0.25] + 0.125 * h.points[m.node_ids])


def test_level_positions_are_checked():
    h = synthetic_2d(1)
    assert h.mesh(-1).level == h.levels[-1].level and h.mesh(np.int64(1)).level == 1
    for bad in (h.n_levels, -h.n_levels - 1, 1.0, True, "0", None):
        with pytest.raises(OptionError, match="k must be a level position"):
            h.mesh(bad)


def test_the_global_id_arrays_are_unchanged():
    """Level keeps global ids; the view's simplices are local (they differ once ids are not 0..n-1)."""
    h = synthetic_2d(1)
    lv = h.levels[1]
    assert np.isin(lv.simplices, lv.node_ids).all() and lv.simplices.max() >= lv.n_nodes
    assert np.array_equal(lv.local_simplices(), h.mesh(1).simplices)
    assert not np.array_equal(lv.simplices, h.mesh(1).simplices)


def test_simplex_neighbors_checks_its_input():
    with pytest.raises(InvalidShapeError, match="simplices must have shape"):
        simplex_neighbors(np.zeros((3, 2), dtype=int))
    assert simplex_neighbors(np.zeros((0, 4), dtype=int)).shape == (0, 4)
