"""Local removal of an independent set equals a from-scratch Delaunay build of the remaining points."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from hdmesh.kernel.api import delaunay2d, remove_vertices
from hdmesh.errors import DegenerateInputError, InputError
from hdmesh.mesh import canonical_simplices

from .test_kernel2d_delaunay import grid, lattice_circle, random_unique


def independent_set(tri, n, rng, frac=1.0):
    nb = [set() for _ in range(n)]
    for a, b, c in tri.tolist():
        nb[a] |= {b, c}
        nb[b] |= {a, c}
        nb[c] |= {a, b}
    taken = np.zeros(n, bool)
    blocked = np.zeros(n, bool)
    for v in rng.permutation(n).tolist():
        if not blocked[v] and rng.random() < frac:
            taken[v] = True
            blocked[v] = True
            for w in nb[v]:
                blocked[w] = True
    return np.flatnonzero(taken)


def rebuilt(points, keep_ids):
    return canonical_simplices(keep_ids[delaunay2d(points[keep_ids])])


@pytest.mark.parametrize(
    "pts",
    [grid(30, 30), lattice_circle(5525), np.vstack([lattice_circle(325), [[0, 0], [3, 4], [-7, 2]]]), random_unique(3000, 300, 2), random_unique(3000, 2**26, 3)],
    ids=["grid", "circle", "circle_inside", "random_dense", "random_sparse"],
)
def test_rounds_equal_rebuild(pts):
    rng = np.random.default_rng(0)
    tri = delaunay2d(pts)
    alive = np.arange(len(pts))
    for _ in range(4):
        rem = independent_set(tri, len(pts), rng)
        rem = rem[np.isin(rem, alive)]
        if len(alive) - len(rem) < 8:
            break
        tri = remove_vertices(pts, tri, rem)
        alive = np.setdiff1d(alive, rem)
        assert (canonical_simplices(tri) == rebuilt(pts, alive)).all()


def test_hull_and_collinear_hull_vertices():
    pts = grid(6, 4)
    tri = delaunay2d(pts)
    rem = np.array([0, 3, 8, 14, 20, 23])  # ids 4x + y: all four corners, (2, 0) on a flat hull side, (3, 2)
    tri2 = remove_vertices(pts, tri, rem)
    assert (canonical_simplices(tri2) == rebuilt(pts, np.setdiff1d(np.arange(len(pts)), rem))).all()
    mask = np.zeros(len(pts), bool)
    mask[rem] = True
    assert (canonical_simplices(remove_vertices(pts, tri, mask)) == canonical_simplices(tri2)).all()


def test_bad_input():
    pts = grid(4, 4)
    tri = delaunay2d(pts)
    with pytest.raises(InputError, match="share an edge"):
        remove_vertices(pts, tri, [0, 1])
    with pytest.raises(InputError, match="outside"):
        remove_vertices(pts, tri, [16])
    with pytest.raises(InputError, match="not counter-clockwise"):
        remove_vertices(pts, tri[:, ::-1], [5])
    with pytest.raises(InputError, match="rows outside"):
        remove_vertices(pts, tri + 100, [5])
    line = np.array([[0, 0], [1, 0], [2, 0], [3, 0], [1, 5]])
    with pytest.raises(DegenerateInputError, match="collinear"):
        remove_vertices(line, delaunay2d(line), [4])
    with pytest.raises(DegenerateInputError, match="fewer than 3"):
        remove_vertices(pts[:3].tolist() + [[5, 5]], delaunay2d(pts[:3].tolist() + [[5, 5]]), [0, 3])


@given(st.lists(st.tuples(st.integers(0, 8), st.integers(0, 8)), min_size=5, max_size=40, unique=True), st.integers(0, 10**6))
def test_property_small_degenerate(pts, seed):
    pts = np.array(pts, dtype=np.int64)
    d = pts - pts[0]
    if not np.any(d[:, 0] * d[1, 1] - d[:, 1] * d[1, 0]):
        return
    rng = np.random.default_rng(seed)
    tri = delaunay2d(pts)
    rem = independent_set(tri, len(pts), rng, frac=0.7)
    keep = np.setdiff1d(np.arange(len(pts)), rem)
    kd = pts[keep] - pts[keep][0]
    if len(keep) < 3 or not np.any(kd[:, 0] * kd[1, 1] - kd[:, 1] * kd[1, 0]):
        return
    assert (canonical_simplices(remove_vertices(pts, tri, rem)) == rebuilt(pts, keep)).all()
