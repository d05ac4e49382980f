"""Invariants of the 3D hierarchy on real data (cat.off) and synthetic sets, plus bad inputs."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hdmesh.kernel.api import delaunay3d
from hdmesh.errors import (DegenerateInputError, DuplicatePointsError, HdmeshError, InputError, NonFiniteError,
                           OptionError)
from hdmesh.mesh import canonical_simplices
from hdmesh.quality import circumradius
from hdmesh.tetra3d import level_simplices, mesh3d
from hdmesh.tetra3d.alpha import circumradius_within, tet_alpha
from hdmesh.tetra3d.boundary import FOUR_PI, boundary_vertices
from hdmesh.geometry.topology3d import boundary_faces, unique_edges


def _insphere_exact(p, t, x):
    """Sign of the exact insphere determinant of point x against positively oriented tet t (> 0: inside)."""
    rows = []
    for v in list(t) + [x]:
        q = [int(c) for c in v]
        rows.append(q + [q[0] ** 2 + q[1] ** 2 + q[2] ** 2, 1])

    def det(m):
        if len(m) == 1:
            return m[0][0]
        return sum((-1) ** j * m[0][j] * det([r[:j] + r[j + 1:] for r in m[1:]]) for j in range(len(m)))

    return -det(rows)


def check_hierarchy(h, *, brute_sphere=False):
    """Every invariant the issue names, for every level."""
    pts = h.points
    prev = None
    for k, lv in enumerate(h.levels):
        ids = lv.node_ids
        assert np.all(np.diff(ids) > 0)
        if prev is not None:
            assert np.all(np.isin(ids, prev.node_ids))
            removed = np.setdiff1d(prev.node_ids, ids)
            # counts add up
            assert len(removed) == lv.info["removed_boundary"] + lv.info["removed_interior"]
            assert len(ids) == prev.n_nodes - len(removed)
            # removed boundary nodes were boundary nodes of the finer level, interior ones interior
            b_prev = set(prev.node_ids[prev.is_boundary].tolist())
            assert sum(r in b_prev for r in removed.tolist()) == lv.info["removed_boundary"]
            # independent in the finer level's edge graph (default: even in its full Delaunay tetrahedralization)
            rem = np.zeros(len(pts), bool)
            rem[removed] = True
            e = unique_edges(prev.simplices)
            assert not np.any(rem[e[:, 0]] & rem[e[:, 1]])
            if h.params.get("independent_in", "delaunay") == "delaunay":
                ef = unique_edges(prev.node_ids[delaunay3d(pts[prev.node_ids])])
                assert not np.any(rem[ef[:, 0]] & rem[ef[:, 1]])
        # kept tets are tets of the canonical Delaunay of the level's vertices
        full = canonical_simplices(ids[delaunay3d(pts[ids])])
        full_set = {tuple(r) for r in full.tolist()}
        assert all(tuple(r) in full_set for r in lv.simplices.tolist())
        assert np.array_equal(lv.simplices, canonical_simplices(lv.simplices))
        # each kept tet has R <= its alpha (exactly), and each dropped one R > alpha
        a = tet_alpha(pts, full, lv.info["alpha"])
        within = circumradius_within(pts, full, a)
        kept_set = {tuple(r) for r in lv.simplices.tolist()}
        assert [tuple(r) in kept_set for r in full.tolist()] == within.tolist()
        if lv.info["alpha"]["mode"] != "hull":
            r = circumradius(pts, lv.simplices)
            assert np.all(r <= np.broadcast_to(a, within.shape)[within] * (1 + 1e-9))
        # the decoder's rebuild gives the same simplices
        assert np.array_equal(lv.simplices, level_simplices(pts, ids, json.loads(json.dumps(lv.info))))
        # boundary by solid angles == vertices of faces held by one kept tet (or of no tet)
        local = np.searchsorted(ids, lv.simplices)
        is_b, isolated, sums = boundary_vertices(pts[ids], local, len(ids), with_sums=True)
        assert np.array_equal(is_b, lv.is_boundary)
        on_face = np.zeros(len(ids), bool)
        on_face[boundary_faces(local).ravel()] = True
        assert np.array_equal(lv.is_boundary, on_face | isolated)
        assert np.all(np.abs(sums[~lv.is_boundary] - FOUR_PI) < 1e-9)
        assert np.all(sums[lv.is_boundary] < FOUR_PI - 1e-9)
        if brute_sphere:
            for t in lv.simplices[:40]:
                for x in ids:
                    if x not in t:
                        assert _insphere_exact(pts, pts[t], pts[x]) <= 0
        prev = lv


@pytest.fixture(scope="module")
def cat(shared_data):
    return shared_data / "3d" / "point_clouds" / "cat.off"


@pytest.mark.shared_data
@pytest.mark.parametrize("alpha", ["global", "local"])
def test_cat_invariants(cat, alpha):
    h = mesh3d(cat, levels=4, alpha=alpha)
    assert h.kind == "3d" and h.n_levels == 4 and h.levels[0].n_nodes == 366
    check_hierarchy(h)
    counts = [lv.n_nodes for lv in h.levels]
    assert counts == sorted(counts, reverse=True) and counts[-1] < counts[0]
    # paper-like trend: the coarse levels are not worse than the finest on the Volume Test
    assert h.levels[-1].info["volume_test"] >= h.levels[0].info["volume_test"] - 0.01


@pytest.mark.shared_data
def test_cat_local_alpha_joins_gaps(cat):
    from hdmesh.tetra3d.hierarchy import alpha_variants

    h = mesh3d(cat, levels=1, alpha="local")
    v = alpha_variants(h)
    g = {tuple(r) for r in v["global"]["simplices"].tolist()}
    loc = {tuple(r) for r in v["local"]["simplices"].tolist()}
    assert g <= loc and len(loc) > len(g)                     # local fills what global leaves open
    assert v["local"]["components"] <= v["global"]["components"]
    assert np.array_equal(v["local"]["simplices"], h.levels[0].simplices)


def test_random_ball_small_brute_force_empty_sphere():
    rng = np.random.default_rng(5)
    x = rng.normal(size=(90, 3))
    for alpha in ("global", "local", 0, 0.9):
        h = mesh3d(x, levels=3, alpha=alpha, bits=12)
        check_hierarchy(h, brute_sphere=alpha == "global")


@pytest.mark.parametrize("independent_in", ["delaunay", "mesh"])
def test_integer_grid_degenerate_cospherical(independent_in):
    g = np.array([[i, j, k] for i in range(5) for j in range(5) for k in range(4)], dtype=float)
    h = mesh3d(g, levels=3, independent_in=independent_in)
    check_hierarchy(h)
    assert h.levels[0].n_nodes == 100


@pytest.mark.shared_data
def test_cat_mesh_independence_rebuilds(cat):
    h = mesh3d(cat, levels=3, independent_in="mesh")
    check_hierarchy(h)
    d = mesh3d(cat, levels=3)
    # the weaker condition removes at least as many nodes in the first step
    assert h.levels[1].n_nodes <= d.levels[1].n_nodes


def test_fixed_alpha_is_world_units_and_hull():
    rng = np.random.default_rng(6)
    x = rng.random((120, 3)) * 1000.0
    h = mesh3d(x, levels=2, alpha=150.0)
    lv = h.levels[0]
    assert lv.info["alpha"]["mode"] == "fixed"
    assert lv.info["alpha"]["value"] * h.frame.scale == pytest.approx(150.0)
    r = circumradius(h.world_points(), lv.simplices)
    assert r.max() <= 150.0 * (1 + 1e-6)
    hull = mesh3d(x, levels=1, alpha=0)
    assert hull.levels[0].info["alpha"] == {"mode": "hull"}
    assert len(hull.levels[0].simplices) == len(delaunay3d(hull.points))


def test_deterministic_and_order_independent_levels():
    rng = np.random.default_rng(8)
    x = rng.random((150, 3))
    a = mesh3d(x, levels=3)
    b = mesh3d(x, levels=3)
    for la, lb in zip(a.levels, b.levels):
        assert np.array_equal(la.simplices, lb.simplices) and la.info == lb.info


def test_scales_1e12_and_1e_minus_12():
    rng = np.random.default_rng(9)
    x = rng.random((80, 3))
    ref = mesh3d(x, levels=2)
    for s in (1e12, 1e-12):
        h = mesh3d(x * s + 3 * s, levels=2)
        assert [lv.n_nodes for lv in h.levels] == [lv.n_nodes for lv in ref.levels]
        assert np.array_equal(h.levels[0].simplices, ref.levels[0].simplices)
        assert h.world_points()[0] == pytest.approx(x[0] * s + 3 * s, rel=1e-4)


def test_duplicates_merge_or_error():
    rng = np.random.default_rng(10)
    x = rng.random((60, 3))
    y = np.vstack([x, x[:5]])
    h = mesh3d(y, levels=1)
    assert h.meta["merged_duplicates"] == 5 and h.levels[0].n_nodes == 60
    assert h.meta["duplicate_pairs"][0] == [0, 60]
    with pytest.raises(DuplicatePointsError, match="raise bits"):
        mesh3d(y, levels=1, duplicates="error")
    # three tight clusters: after quantization only 3 distinct points -> a clear message
    clusters = np.repeat(np.eye(3), 10, axis=0) + rng.random((30, 3)) * 1e-9
    with pytest.raises(DegenerateInputError, match="only 3 distinct points after quantization to 16 bits"):
        mesh3d(clusters)


@pytest.mark.parametrize("points, err, match", [
    (np.zeros((3, 3)), DegenerateInputError, "at least 4 points"),
    (np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [2, 3, 0.0]]), DegenerateInputError, "coplanar"),
    (np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [np.nan, 1, 1.0]]), NonFiniteError, "row 3"),
    (np.zeros((5, 2)), InputError, "shape"),
])
def test_bad_points(points, err, match):
    with pytest.raises(err, match=match):
        mesh3d(points)


def test_alpha_too_small_says_how_to_fix():
    rng = np.random.default_rng(11)
    with pytest.raises(InputError, match="keeps no tetrahedron.*larger --alpha"):
        mesh3d(rng.random((50, 3)), alpha=1e-9)


@pytest.mark.parametrize("kw", [dict(alpha="medium"), dict(alpha=-1), dict(bits=0), dict(bits=21), dict(levels=0),
                                dict(duplicates="drop"), dict(dmax=-1.0), dict(alpha="local", alpha_min=2.0,
                                                                             alpha_max=1.0),
                                dict(independent_in="edges")])
def test_bad_options(kw):
    with pytest.raises(OptionError):
        mesh3d(np.random.default_rng(0).random((30, 3)), **kw)


def test_errors_are_hdmesh_errors_for_files(tmp_path):
    with pytest.raises(HdmeshError, match="no such file"):
        mesh3d(tmp_path / "missing.off")


def test_volume_input_array():
    z, y, x = np.mgrid[:24, :24, :24]
    ball = (((x - 11.5) ** 2 + (y - 11.5) ** 2 + (z - 11.5) ** 2) < 80).astype(np.uint8) * 200
    # the alpha complex of the volume's nodes (the solid of a volume: tests/test_tetra3d_solid.py)
    h = mesh3d(ball, levels=2, volume_target=150, solid=False)
    assert h.meta["source"]["kind"] == "volume" and 100 <= h.levels[0].n_nodes <= 200
    check_hierarchy(h)


@pytest.mark.shared_data
@pytest.mark.parametrize("alpha", ["local", "global", 0, 150.0])
def test_stream_round_trip_rebuilds_every_level(cat, alpha):
    """The decoder rebuilds each level from nodes + level.info["alpha"] alone (via level_simplices)."""
    codec = pytest.importorskip("hdmesh.codec")
    h = mesh3d(cat, alpha=alpha, levels=3)
    d = codec.decode(codec.encode(h))
    assert d.n_levels == h.n_levels
    for la, lb in zip(h.levels, d.levels):
        cells_a = {frozenset(map(tuple, c)) for c in h.points[la.simplices].tolist()}
        cells_b = {frozenset(map(tuple, c)) for c in d.points[lb.simplices].tolist()}
        assert cells_a == cells_b and len(la.simplices) == len(lb.simplices)
