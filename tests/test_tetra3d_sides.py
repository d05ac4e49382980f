"""The inside test carried through the mesh (hdmesh.tetra3d.sides): hole caps, the side walk against the
exact winding number, the lattice walk, the local removal of lost nodes and the O(m) mask order."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hdmesh.geometry.topology3d import face_neighbors
from hdmesh.kernel import delaunay3d
from hdmesh.kernel.canonical import lexicographic_order
from hdmesh.tetra3d.alpha import _sorted_frame, mask_order
from hdmesh.tetra3d.interior import bcc_lattice, bcc_neighbors
from hdmesh.tetra3d.pruning import without_nodes
from hdmesh.tetra3d.sides import SurfaceSides, hole_caps
from hdmesh.tetra3d.solid import canonical_faces
from hdmesh.tetra3d.winding import exact_winding_numbers
from tests._solids import cube, icosphere


def _net_edges(f):
    """Edges whose two orientations do not cancel: {(a, b): uses a->b less uses b->a}."""
    net = {}
    for a, b, c in f.tolist():
        for u, v in ((a, b), (b, c), (c, a)):
            key, sgn = ((u, v), 1) if u < v else ((v, u), -1)
            net[key] = net.get(key, 0) + sgn
    return {k: m for k, m in net.items() if m}


def _surface(v, f, scale=1000.0):
    """An integer-frame canonical surface, as the solid keeps it."""
    q = np.rint(np.asarray(v) * scale).astype(np.int64) + 4 * int(scale)
    return canonical_faces(q, f)


def _open_sphere(subdiv=2, holes=3):
    v, f = icosphere(subdiv)
    return _surface(v, f[holes:])  # a few faces gone: holes of one triangle, or a larger one


def test_hole_caps_close_the_chain():
    v, f = _open_sphere(2, holes=5)
    assert _net_edges(f)  # open
    cen, caps = hole_caps(v, f)
    assert len(cen) >= 1 and len(caps) == sum(abs(m) for m in _net_edges(f).values())
    assert not _net_edges(np.concatenate([f, caps]))  # S + C is closed
    closed_v, closed_f = _surface(*icosphere(2))
    cen, caps = hole_caps(closed_v, closed_f)
    assert len(cen) == 0 and len(caps) == 0


def _random_tets(v, n_inner, seed):
    """The Delaunay tetrahedralization of the surface's vertices plus random points in its box."""
    rng = np.random.default_rng(seed)
    lo, hi = v.min(axis=0) - 50, v.max(axis=0) + 50
    pts = np.concatenate([v, rng.integers(lo, hi, size=(n_inner, 3))]).astype(np.int64)
    pts = np.unique(pts, axis=0)
    return pts, np.asarray(delaunay3d(pts), np.int64)


def _check_against_exact(v, f, pts, tets, min_decided=0.9):
    sides = SurfaceSides(v, f)
    side = np.zeros(len(tets), np.int64)
    known = np.zeros(len(tets), bool)
    todo = np.arange(len(tets))
    decided, inside = sides.decide(pts, tets, face_neighbors(tets), side, known, todo)
    cen = pts[tets].astype(float).mean(axis=1)
    w = exact_winding_numbers(v, f, cen)
    clear = np.abs(w - 0.5) > 1e-6  # the exact sum in floats: leave true ties out
    assert np.array_equal(inside[decided & clear], (w >= 0.5)[decided & clear])
    assert decided.mean() >= min_decided
    return decided


@pytest.mark.parametrize("surface", ["closed", "open", "inward", "two shells"])
def test_walk_decides_as_the_exact_winding_number(surface):
    if surface == "closed":
        v, f = _surface(*icosphere(2))
    elif surface == "open":
        v, f = _open_sphere(2, holes=7)
    elif surface == "inward":
        v, f = icosphere(2)
        v, f = _surface(v, f[:, [0, 2, 1]])  # w = -1 inside: nothing is inside
    else:
        v1, f1 = icosphere(2)
        v2, f2 = icosphere(1, 0.4)  # a cavity, facing in
        v, f = _surface(np.concatenate([v1, v2]), np.concatenate([f1, f2[:, [0, 2, 1]] + len(v1)]))
    pts, tets = _random_tets(v, 300, seed=len(surface))
    _check_against_exact(v, f, pts, tets)


def test_walk_on_a_grid_of_coplanar_faces():
    # a cube's six flat faces (12 triangles) and nodes on an integer grid through their planes: many
    # centroids in the faces' planes (the unsure signs must stop the walk there, not mislead it)
    v, f = cube()
    v, f = _surface(v, f, scale=8)
    g = np.stack(np.meshgrid(*[np.arange(24, 41, 4)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    pts = np.unique(np.concatenate([v.astype(np.int64), g]), axis=0)
    tets = np.asarray(delaunay3d(pts), np.int64)
    _check_against_exact(v, f, pts, tets, min_decided=0.5)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10 ** 6), st.integers(0, 6))
def test_walk_on_random_polyhedra(seed, holes):
    rng = np.random.default_rng(seed)
    v, f = icosphere(1)
    v = v * rng.uniform(0.5, 1.5, size=3) + rng.normal(scale=0.05, size=v.shape)  # a bumpy ellipsoid
    v, f = _surface(v, f[holes:], scale=200.0)
    pts, tets = _random_tets(v, 60, seed)
    _check_against_exact(v, f, pts, tets, min_decided=0.8)


def test_inside_points_on_a_lattice():
    v, f = _open_sphere(2, holes=4)
    lo, hi = v.min(axis=0), v.max(axis=0)
    s = float((hi - lo).max()) / 9
    lat = bcc_lattice(lo, hi, s)
    inside = SurfaceSides(v, f).inside_points(lat, bcc_neighbors(lo, hi, s))
    w = exact_winding_numbers(v, f, lat)
    clear = np.abs(w - 0.5) > 1e-6
    assert np.array_equal(inside[clear], (w >= 0.5)[clear]) and inside.any() and not inside.all()


def test_without_nodes_equals_a_rebuild():
    rng = np.random.default_rng(3)
    pts = np.unique(rng.integers(0, 200, size=(400, 3)), axis=0)
    tets = np.asarray(delaunay3d(pts), np.int64)
    # neighbours of one another (not an independent set): removed in rounds
    lost = np.unique(tets[:6].ravel())[:12]
    keep = np.setdiff1d(np.arange(len(pts)), lost)
    assert np.array_equal(without_nodes(pts, tets, lost), np.asarray(delaunay3d(pts[keep]), np.int64))


def test_mask_order_fast_path_equals_the_general_one():
    rng = np.random.default_rng(5)
    p = np.unique(rng.integers(0, 300, size=(2000, 3)), axis=0)
    p = p[lexicographic_order(p)]
    s = np.asarray(delaunay3d(p), np.int64)
    assert _sorted_frame(p, s)
    perm = rng.permutation(len(p))
    inv = np.argsort(perm)
    assert not _sorted_frame(p[perm], inv[s])
    assert np.array_equal(mask_order(p, s), mask_order(p[perm], inv[s]))


def test_walk_in_threads_gives_the_same_sides(monkeypatch):
    """Above THREADS_MIN items the walk runs in ranges, one thread each, then over all: the same sides
    (W is exact whichever path reaches an item) as one sweep."""
    import numba

    import hdmesh.tetra3d.sides as sides_mod

    if numba.get_num_threads() < 2:
        pytest.skip("one numba thread: no ranges to compare")
    v, f = _open_sphere(2, holes=7)
    pts, tets = _random_tets(v, 2000, seed=4)
    nb = face_neighbors(tets)
    runs = []
    for threads_min in (10 ** 9, len(tets) // 3):
        monkeypatch.setattr(sides_mod, "THREADS_MIN", threads_min)
        side = np.zeros(len(tets), np.int64)
        known = np.zeros(len(tets), bool)
        decided, inside = SurfaceSides(v, f).decide(pts, tets, nb, side, known, np.arange(len(tets)))
        runs.append((side.copy(), known.copy(), decided, inside))
    for a, b in zip(*runs):
        assert np.array_equal(a, b)
    assert runs[0][1].mean() > 0.9
