"""Density (local) alpha, the optimal single alpha, ``remove`` fractions, and the sparse-cloud error.

The oracle for "the best single alpha" is an independent bisection over the exact circumradius test
(``circumradius_within``) and a face-connectivity check written here with scipy-free union-find
(``_solid``), not the walk :func:`optimal_alpha` uses.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import hdmesh
from hdmesh.errors import OptionError, SparseCloudError
from hdmesh.tetra3d import level_simplices, mesh3d
from hdmesh.tetra3d.alpha import alpha_description_problem, circumradius_within, keep_mask
from hdmesh.tetra3d.hierarchy import _delaunay3d_with_neighbors
from hdmesh.tetra3d.octree import density_regions, leaf_count, octree_splits
from hdmesh.tetra3d.optimal import optimal_alpha
from hdmesh.tetra3d.simplify3d import removal_target


def _cloud(n=700, seed=3):
    """A sampled surface with uneven density: a torus, 4x denser on one side (a point cloud of one object)."""
    rng = np.random.default_rng(seed)
    u = rng.random(4 * n) * 2 * np.pi
    keep = rng.random(4 * n) < np.where(np.cos(u) > 0, 1.0, 0.25)
    u = u[keep][:n]
    v = rng.random(len(u)) * 2 * np.pi
    r = 1.0 + rng.normal(0, 0.01, len(u))
    return np.stack([(3 + r * np.cos(v)) * np.cos(u), (3 + r * np.cos(v)) * np.sin(u), r * np.sin(v)], 1)


def _find(parent, a):
    while parent[a] != a:
        a = parent[a]
    return a


def _solid(tets, keep, n):
    """(components by shared faces, nodes in no kept tet): a plain dict-of-faces union-find oracle."""
    kept = [tuple(t) for t in np.asarray(tets)[keep].tolist()]
    parent = list(range(len(kept)))
    seen = {}
    for i, t in enumerate(kept):
        for j in range(4):
            f = tuple(sorted(t[:j] + t[j + 1:]))
            if f in seen:
                a, b = _find(parent, i), _find(parent, seen[f])
                parent[max(a, b)] = min(a, b)
            else:
                seen[f] = i
    comps = len({_find(parent, i) for i in range(len(kept))})
    used = {v for t in kept for v in t}
    return comps, n - len(used)


def _volume(points, tets):
    p = np.asarray(points, dtype=np.float64)
    a = p[tets[:, 0]]
    return float(np.abs(np.einsum("ij,ij->i", p[tets[:, 1]] - a, np.cross(p[tets[:, 2]] - a, p[tets[:, 3]] - a))).sum()) / 6


def _bisection_alpha(pts, tets):
    """The test's own best single alpha: bisection keeping ``lo`` not solid and ``hi`` solid."""
    def ok(a):
        return _solid(tets, circumradius_within(pts, tets, a), len(pts)) == (1, 0)

    lo, hi = 0.0, 1.0
    while not ok(hi):
        hi *= 2
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if ok(mid) else (mid, hi)
    return hi


@pytest.fixture(scope="module")
def cloud_h():
    return mesh3d(_cloud(), alpha="density", levels=3)


def test_optimal_alpha_is_the_first_solid_alpha():
    h = mesh3d(_cloud(400, seed=5), levels=1)
    pts = h.points[h.levels[0].node_ids]
    tets, nb = _delaunay3d_with_neighbors(pts)
    a = optimal_alpha(pts, tets, neighbors=nb)
    assert _solid(tets, circumradius_within(pts, tets, a), len(pts)) == (1, 0)
    below = float(np.nextafter(a, 0))
    assert _solid(tets, circumradius_within(pts, tets, below), len(pts)) != (1, 0)
    assert a <= _bisection_alpha(pts, tets)


def test_density_alpha_is_one_solid_with_no_more_volume_than_the_best_single_alpha(cloud_h):
    for lv in cloud_h.levels:
        pts = cloud_h.points[lv.node_ids]
        tets, _ = _delaunay3d_with_neighbors(pts)
        desc = lv.info["alpha"]
        assert desc["mode"] == "density" and alpha_description_problem(desc) is None
        keep = keep_mask(pts, tets, desc)
        assert _solid(tets, keep, len(pts)) == (1, 0)
        assert lv.info["components"] == 1 and lv.info["isolated_nodes"] == 0
        best = _bisection_alpha(pts, tets)
        v_local = _volume(pts, tets[keep])
        v_single = _volume(pts, tets[circumradius_within(pts, tets, best)])
        assert v_local <= v_single
        vals = np.asarray(desc["values"])[np.asarray(desc["counts"]) > 0]
        assert (vals >= desc["alpha_min"]).all() and (vals <= desc["alpha_max"]).all()
        assert len(set(vals.tolist())) > 1  # regions differ: it is local, not one value
    # the global alpha of level 0 leaves the same cloud in pieces (the gaps of the paper's Fig. 3)
    g = mesh3d(_cloud(), alpha="global", levels=1)
    assert g.levels[0].info["components"] > 1 or g.levels[0].info["isolated_nodes"] > 0


def test_levels_equal_level_simplices_and_the_description_survives_json(cloud_h):
    for lv in cloud_h.levels:
        info = json.loads(json.dumps(lv.info))
        assert np.array_equal(level_simplices(cloud_h.points, lv.node_ids, info), lv.simplices)


def _world_tets(h, lv):
    w = h.world_points()
    return sorted(tuple(sorted(map(tuple, w[t].tolist()))) for t in lv.simplices)


def test_regions_and_kept_set_depend_on_positions_only(cloud_h):
    x = _cloud()
    perm = np.random.default_rng(11).permutation(len(x))
    hp = mesh3d(x[perm], alpha="density", levels=3)
    assert len(hp.levels) == len(cloud_h.levels)
    for a, b in zip(cloud_h.levels, hp.levels):
        assert a.info["alpha"] == b.info["alpha"]
        assert _world_tets(cloud_h, a) == _world_tets(hp, b)
        w_a = cloud_h.points[a.node_ids]
        w_b = hp.points[b.node_ids]
        ra = dict(zip(map(tuple, w_a.tolist()), density_regions(w_a, a.info["alpha"]).tolist()))
        rb = dict(zip(map(tuple, w_b.tolist()), density_regions(w_b, b.info["alpha"]).tolist()))
        assert ra == rb


@pytest.mark.parametrize("metadata", ["full", "lean"])
def test_density_hierarchy_round_trips_through_the_stream(cloud_h, metadata):
    back = hdmesh.decode(hdmesh.encode(cloud_h, metadata=metadata))
    if metadata == "full":
        assert back == cloud_h
    for a, b in zip(cloud_h.levels, back.levels):
        # lean metadata: the binary block (format 1.2) carries what the rebuild reads
        carried = ("mode", "lo", "size", "splits", "values")
        assert {k: b.info["alpha"][k] for k in carried} == {k: a.info["alpha"][k] for k in carried}
        if metadata == "full":
            assert b.info["alpha"] == a.info["alpha"]
        assert _world_tets(cloud_h, a) == _world_tets(back, b)


def test_octree_regions_by_hand():
    # 9 points in a 4-cube, cap 4: the root is cut; octant 0 holds 5 points and is cut again
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 1], [0, 0, 1], [3, 3, 3], [2, 0, 0], [0, 3, 0], [3, 0, 3]])
    lo, size, splits = octree_splits(p, 4)
    assert (lo, size) == ([0, 0, 0], 4)
    assert splits == [1, 1] + [0] * 8 + [0] * 7
    assert leaf_count(splits) == 15
    # leaves: octant 0's 8 children are leaves 0..7 (side 1), then the root's octants 1..7 are leaves 8..14
    reg = density_regions(p, {"lo": lo, "size": size, "splits": splits})
    assert reg.tolist() == [0, 1, 2, 7, 4, 14, 8, 9, 12]


@pytest.mark.parametrize("bad, what", [
    ({"lo": [0, 0], "size": 4, "splits": [0], "values": [1.0]}, "'lo'"),
    ({"lo": [0, 0, 0], "size": 6, "splits": [0], "values": [1.0]}, "power of two"),
    ({"lo": [0, 0, 0], "size": 4, "splits": [1, 0, 0], "values": [1.0]}, "complete octree"),
    ({"lo": [0, 0, 0], "size": 1, "splits": [1] + [0] * 8, "values": [1.0] * 8}, "deeper"),
    ({"lo": [0, 0, 0], "size": 4, "splits": [0], "values": [float("nan")]}, "'values'"),
    ({"lo": [0, 0, 0], "size": 4, "splits": [1] + [0] * 8, "values": [1.0]}, "8 finite numbers"),
    ({"lo": [0, 0, 0], "size": 4, "splits": [0, 2], "values": [1.0]}, "0/1 flags"),
])
def test_bad_density_descriptions_are_named(bad, what):
    msg = alpha_description_problem({"mode": "density", **bad})
    assert msg is not None and what in msg


def test_remove_fraction_per_level_is_exact_within_the_rules():
    rng = np.random.default_rng(2)
    ball = rng.normal(size=(3000, 3))
    ball /= np.linalg.norm(ball, axis=1, keepdims=True) / rng.random((3000, 1)) ** (1 / 3)
    fr = [0.03, 0.05, 0.08]
    h = mesh3d(ball, levels=4, remove=fr)
    for k in range(1, len(h.levels)):
        target = removal_target(h.levels[k - 1].n_nodes, fr[k - 1])
        i = h.levels[k].info
        assert i["removed_boundary"] + i["removed_interior"] == target
        assert h.levels[k].n_nodes == h.levels[k - 1].n_nodes - target
    # a cap above what the rules allow removes exactly what the uncapped step removes
    free = mesh3d(ball, levels=2)
    capped = mesh3d(ball, levels=2, remove=0.9)
    fi, ci = free.levels[1].info, capped.levels[1].info
    assert (ci["removed_boundary"], ci["removed_interior"]) == (fi["removed_boundary"], fi["removed_interior"])
    assert np.array_equal(free.levels[1].node_ids, capped.levels[1].node_ids)


@pytest.mark.parametrize("remove", [0, 1, 1.5, -0.1, [0.1, 1.0], float("nan")])
def test_remove_outside_the_open_unit_interval_is_refused(remove):
    with pytest.raises(OptionError, match=r"remove fractions must be in \(0, 1\)"):
        mesh3d(_cloud(100), levels=2, remove=remove)


def test_a_cloud_too_sparse_for_the_bounds_says_which_alpha_it_needs():
    x = _cloud(300)
    h = mesh3d(x, alpha="density", levels=1)
    need = h.levels[0].info["alpha"]["optimal"] * h.frame.scale
    with pytest.raises(SparseCloudError, match=r"needs alpha >= [0-9.e+-]+ world units") as exc:
        mesh3d(x, alpha="density", alpha_max=0.5 * need, levels=1)
    assert exc.value.needed == pytest.approx(need, rel=1e-12)
    assert "\n" not in str(exc.value)


def test_cli_remove_and_sparse_errors_are_one_line(tmp_path, capsys):
    from hdmesh.cli import main

    pts = tmp_path / "c.xyz"
    np.savetxt(pts, _cloud(200))
    for extra, text in ((["--remove", "1.2"], "--remove fractions must be in (0, 1)"),
                        (["--remove", "0.1,x"], "--remove must be comma-separated numbers"),
                        (["--alpha", "density", "--alpha-max", "1e-6"], "too sparse for one solid")):
        rc = main(["mesh3d", str(pts), "-o", str(tmp_path / "out"), *extra])
        err = capsys.readouterr().err.strip()
        assert rc != 0 and text in err and len(err.splitlines()) == 1
        assert not (tmp_path / "out").exists()
    assert main(["mesh3d", str(pts), "-o", str(tmp_path / "ok"), "--alpha", "density", "--remove", "0.1",
                 "--levels", "2", "--no-pictures", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["levels"][0]["components"] == 1 and doc["levels"][0]["isolated_nodes"] == 0
    assert doc["levels"][0]["alpha_mode"] == "density"
    assert max(doc["levels"][0]["alpha"]) <= doc["levels"][0]["alpha_optimal"]
    assert set(doc["alpha_comparison"]) == {"global", "density"}


@pytest.mark.shared_data
def test_density_alpha_on_real_point_clouds(shared_data):
    for name in ("cat.off", "bunny-500.off"):
        h = mesh3d(shared_data / "3d" / "point_clouds" / name, alpha="density", levels=2)
        for lv in h.levels:
            assert (lv.info["components"], lv.info["isolated_nodes"]) == (1, 0)
            pts = h.points[lv.node_ids]
            tets, _ = _delaunay3d_with_neighbors(pts)
            keep = keep_mask(pts, tets, lv.info["alpha"])
            assert _volume(pts, tets[keep]) <= _volume(pts, tets[circumradius_within(pts, tets, _bisection_alpha(pts, tets))])


@pytest.mark.parametrize("start", [1e-3, 1.0, 3 ** 0.5, 3.0, 1e6])
def test_the_critical_alpha_is_the_smallest_float_at_or_above_the_exact_radius(start):
    from hdmesh.tetra3d.optimal import _smallest_float_within

    p = np.array([[0, 0, 0], [2, 0, 0], [0, 2, 0], [0, 0, 2]])   # R = sqrt(3), irrational
    a = _smallest_float_within(p, [0, 1, 2, 3], start)          # from a float radius far off, too
    assert circumradius_within(p, [[0, 1, 2, 3]], a).tolist() == [True]
    assert circumradius_within(p, [[0, 1, 2, 3]], float(np.nextafter(a, 0))).tolist() == [False]


@pytest.mark.parametrize("bad, what", [({"splits": [1, 0, 0], "values": [1.0] * 8}, "complete octree"),
                                       ({"size": 3}, "power of two"), ({"values": "negative"}, "finite"),
                                       ({"splits": [1] + [0] * 8, "values": []}, "end early"),
                                       ({"size": 1, "splits": [1] + [0] * 8, "values": [1.0] * 8}, "deeper")])
def test_a_stream_with_a_broken_density_block_is_refused_in_one_line(cloud_h, bad, what):
    from hdmesh.codec.coders.alpha_params import pack_alpha
    from hdmesh.codec.format import _varint
    from hdmesh.errors import StreamCorruptError

    from ._fuzz import assemble, split

    p = split(hdmesh.encode(cloud_h, metadata="lean"))
    base = p.layers[0]  # the coarsest level's layer: mode, n_new, the alpha block, the nodes
    pos = 1
    for _ in range(2):  # n_new, then the block's length
        start = pos
        while base[pos] & 0x80:
            pos += 1
        pos += 1
    n = 0
    for k, byte in enumerate(base[start:pos]):
        n |= (byte & 0x7F) << (7 * k)
    desc = {**cloud_h.levels[-1].info["alpha"], **bad}
    if desc["values"] == "negative":
        desc["values"] = [-1.0] * len(cloud_h.levels[-1].info["alpha"]["values"])
    block = pack_alpha(desc)
    p.layers[0] = base[:start] + _varint(len(block)) + block + base[pos + n:]
    with pytest.raises(StreamCorruptError, match=what) as exc:
        hdmesh.decode(assemble(p))
    assert "\n" not in str(exc.value)
