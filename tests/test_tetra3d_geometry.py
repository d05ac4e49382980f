"""Topology, exact alpha test, solid-angle boundary and IP on small hand-made and kernel meshes."""

from __future__ import annotations

import itertools
from fractions import Fraction

import numpy as np
import pytest

from hdmesh.tetra3d.alpha import (circumradius_within, describe_alpha, global_alpha, keep_mask, region_grid,
                                  vertex_regions)
from hdmesh.tetra3d.boundary import FOUR_PI, boundary_vertices, solid_angle_sums, solid_angles
from hdmesh.tetra3d.importance import importance, vertex_volumes
from hdmesh.geometry.topology3d import (boundary_faces, face_components, face_neighbors, unique_edges,
                                     unique_faces)

# a point inside a big tetrahedron, joined to its four faces: 4 tets, vertex 4 interior
STAR_PTS = np.array([[0, 0, 0], [9, 0, 0], [0, 9, 0], [0, 0, 9], [2, 2, 2]])
STAR = np.array([[4, 1, 2, 3], [0, 4, 2, 3], [0, 1, 4, 3], [0, 1, 2, 4]])


def _orient(p, t):
    m = np.array([p[t[1]] - p[t[0]], p[t[2]] - p[t[0]], p[t[3]] - p[t[0]]], dtype=object)
    return (m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]))


def _kernel_mesh(n=80, seed=0, span=1000):
    from hdmesh.kernel.api import delaunay3d

    rng = np.random.default_rng(seed)
    pts = np.unique(rng.integers(0, span, (n, 3)), axis=0)
    return pts, delaunay3d(pts)


def _brute_R2(p, t):
    a = [int(v) for v in p[t[0]]]
    b, c, d = ([int(v) - a[i] for i, v in enumerate(p[j])] for j in t[1:])
    m = [b, c, d]
    rhs = [Fraction(sum(x * x for x in v), 2) for v in m]

    def det3(r):
        return (r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1]) - r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0])
                + r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0]))

    dt = det3(m)
    centre = []
    for k in range(3):
        mk = [list(row) for row in m]
        for i in range(3):
            mk[i][k] = rhs[i]
        centre.append(Fraction(det3(mk)) / dt)
    return sum(x * x for x in centre)


def test_star_is_positively_oriented_fixture():
    assert all(_orient(STAR_PTS, t) > 0 for t in STAR)


def test_face_neighbors_and_faces_brute_force():
    pts, tets = _kernel_mesh()
    nb = face_neighbors(tets)
    owner = {}
    for t, row in enumerate(tets):
        for i in range(4):
            owner.setdefault(frozenset(np.delete(row, i).tolist()), []).append((t, i))
    for key, holders in owner.items():
        assert len(holders) in (1, 2)
        if len(holders) == 1:
            assert nb[holders[0]] == -1
        else:
            (t1, i1), (t2, i2) = holders
            assert nb[t1, i1] == t2 and nb[t2, i2] == t1
    faces, counts = unique_faces(tets, neighbors=nb)
    assert {frozenset(f) for f in faces.tolist()} == set(owner)
    assert sorted(counts.tolist()) == sorted(len(h) for h in owner.values())
    bf = boundary_faces(tets)
    assert {frozenset(f) for f in bf.tolist()} == {k for k, h in owner.items() if len(h) == 1}
    # outward: the fourth vertex of the owning tet lies on the negative side of each boundary face
    for f in bf:
        t = next(t for t, row in enumerate(tets) if set(f) <= set(row))
        other = (set(tets[t]) - set(f)).pop()
        assert _orient(pts, [f[0], f[1], f[2], other]) < 0
    edges = {frozenset(e) for t in tets.tolist() for e in itertools.combinations(t, 2)}
    got = unique_edges(tets)
    assert {frozenset(e) for e in got.tolist()} == edges and len(got) == len(edges)
    assert np.all(got[:, 0] < got[:, 1]) and np.all(np.diff(got[:, 0] * 10 ** 6 + got[:, 1]) > 0)


def test_face_components_counts_pieces():
    two = np.array([[0, 1, 2, 3], [4, 5, 6, 7], [1, 2, 3, 8]])
    count, labels = face_components(two)
    assert count == 2 and labels.tolist() == [0, 1, 0]
    assert face_components(np.zeros((0, 4), np.int64))[0] == 0


def test_solid_angles_cube_corner_and_closed_star():
    corner = solid_angles([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], [[0, 1, 2, 3]])[0, 0]
    assert corner == pytest.approx(np.pi / 2, rel=1e-12)
    sums = solid_angle_sums(STAR_PTS, STAR, 5)
    assert sums[4] == pytest.approx(FOUR_PI, rel=1e-12)
    assert np.all(sums[:4] < FOUR_PI - 1e-3)


def test_boundary_by_solid_angles_equals_faces_of_one_tet():
    """On alpha-filtered kernel meshes: exact classification == float solid-angle sums == one-tet faces."""
    for seed in range(4):
        pts, tets = _kernel_mesh(120, seed)
        for scale in (0.6, 1.0, 1.5, None):
            desc = {"mode": "hull"} if scale is None else {"mode": "fixed",
                                                           "value": scale * global_alpha(pts, tets)}
            kept = tets[keep_mask(pts, tets, desc)]
            is_b, isolated, sums = boundary_vertices(pts, kept, len(pts), with_sums=True)
            on_one_tet_face = np.zeros(len(pts), bool)
            on_one_tet_face[boundary_faces(kept).ravel()] = True
            used = np.zeros(len(pts), bool)
            used[kept.ravel()] = True
            assert np.array_equal(is_b[used], on_one_tet_face[used])
            assert np.array_equal(isolated, ~used)
            # the float sums agree with the exact rule (interior: 4 pi to rounding; boundary: clearly less)
            assert np.all(np.abs(sums[used & ~is_b] - FOUR_PI) < 1e-9)
            assert np.all(sums[used & is_b] < FOUR_PI - 1e-9)


def test_circumradius_within_matches_exact_fractions():
    pts, tets = _kernel_mesh(60, 7)
    r2 = np.array([float(_brute_R2(pts, t)) for t in tets])
    for alpha in np.quantile(np.sqrt(r2), [0.1, 0.5, 0.9]):
        ref = [(_brute_R2(pts, t) <= Fraction(float(alpha)) ** 2) for t in tets]
        assert circumradius_within(pts, tets, alpha).tolist() == ref


def test_circumradius_equality_is_inclusive_and_exact():
    # right-corner tet with centre (1, 2, 2): R = 3 exactly
    pts = np.array([[0, 0, 0], [2, 0, 0], [0, 4, 0], [0, 0, 4]])
    tet = [[0, 1, 2, 3]]
    assert circumradius_within(pts, tet, 3.0).tolist() == [True]
    assert circumradius_within(pts, tet, np.nextafter(3.0, 0)).tolist() == [False]
    big = pts * 2 ** 18 + 5  # large integers: R = 3 * 2**18
    assert circumradius_within(big, tet, 3.0 * 2 ** 18).tolist() == [True]
    assert circumradius_within(big, tet, np.nextafter(3.0 * 2 ** 18, 0)).tolist() == [False]


def test_local_regions_are_integer_cells_and_tets_take_the_largest_alpha():
    pts = np.array([[0, 0, 0], [9, 0, 0], [0, 9, 0], [0, 0, 9], [9, 9, 9], [4, 4, 4], [5, 5, 5]])
    grid = region_grid(pts, 2)
    assert grid == {"grid": 2, "lo": [0, 0, 0], "extent": [10, 10, 10]}
    assert vertex_regions(pts, grid).tolist() == [0, 1, 2, 4, 7, 0, 7]
    values = [1.0] * 8
    values[7] = 100.0
    desc = {"mode": "local", **grid, "values": values}
    tet_in_0 = [[0, 1, 2, 3]]
    assert keep_mask(pts, tet_in_0, desc).tolist() == [False]   # R > 1 with all vertices in alpha-1 regions
    tet_touching_7 = [[0, 1, 2, 4]]
    assert _orient(pts, tet_touching_7[0]) != 0
    row = tet_touching_7[0] if _orient(pts, tet_touching_7[0]) > 0 else [0, 2, 1, 4]
    assert keep_mask(pts, [row], desc).tolist() == [True]       # one vertex in the alpha-100 region


def test_describe_alpha_modes():
    pts, tets = _kernel_mesh(50, 1)
    ga = global_alpha(pts, tets)
    assert describe_alpha(pts, tets, "global") == {"mode": "global", "value": ga}
    assert describe_alpha(pts, tets, 0) == {"mode": "hull"}
    assert describe_alpha(pts, tets, 12.5) == {"mode": "fixed", "value": 12.5}
    loc = describe_alpha(pts, tets, "local", grid=region_grid(pts, 2))
    vals = np.array(loc["values"])
    assert np.all((vals >= ga) & (vals <= 2 * ga)) and loc["alpha_min"] == ga
    # the default clamp makes local keep a superset of global
    assert np.all(keep_mask(pts, tets, loc) >= keep_mask(pts, tets, {"mode": "global", "value": ga}))
    from hdmesh.errors import OptionError

    with pytest.raises(OptionError):
        describe_alpha(pts, tets, "medium")
    with pytest.raises(OptionError):
        describe_alpha(pts, tets, -1.0)


def test_importance_equation_4_by_hand():
    ip = importance(STAR_PTS, STAR)
    vol = vertex_volumes(STAR_PTS, STAR, 5)
    assert vol[4] == pytest.approx(9 ** 3 / 6)
    # vertex 4: degree 4, neighbours' volumes sum to 3 x total
    assert ip[4] == pytest.approx(12.0)
    # vertex 0: degree 4 (1, 2, 3, 4)
    nbr = vol[1] + vol[2] + vol[3] + vol[4]
    assert ip[0] == pytest.approx(4 * nbr / vol[0])
    assert importance(STAR_PTS, STAR[:1], 5)[0] == np.inf   # vertex 0 in no tet


from hypothesis import given
from hypothesis import strategies as st


@given(st.lists(st.integers(-40, 40), min_size=12, max_size=12), st.integers(0, 2 ** 20), st.integers(1, 64))
def test_alpha_test_property_exact_against_fractions(coords, shift, den):
    """R <= alpha decided exactly, for small and shifted tets and alphas near R (including R itself)."""
    p = np.array(coords, dtype=np.int64).reshape(4, 3) + shift
    t = [0, 1, 2, 3]
    o = _orient(p, t)
    if o == 0:
        return
    if o < 0:
        t = [0, 1, 3, 2]
    r2 = _brute_R2(p, t)
    import math

    base = math.sqrt(float(r2))
    for alpha in (base, np.nextafter(base, 0), np.nextafter(base, np.inf), base * (1 + 1 / den), base / (1 + 1 / den)):
        assert circumradius_within(p, [t], float(alpha)).tolist() == [r2 <= Fraction(float(alpha)) ** 2]
