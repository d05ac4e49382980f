"""The decoder's fast level meshes (codec/levels.py): one build of the finest level, local removals
down; every level must equal a from-scratch rebuild (the builders' level_simplices) and the encoder's
mesh, the fallback must take over where a precondition of the local removal fails."""

import numpy as np
import pytest

from hdmesh.codec import canonical_hierarchy, decode, decode_stream, encode, read_info
from hdmesh.codec.levels import (CDT2DDeriver, NotDerivable, get_deriver, level_paths, rebuild_only,
                                 reference_simplices)
from hdmesh.mesh import Frame, Hierarchy, Level, canonical_simplices

from ._codec_synth import sphere_shell as _sphere, synthetic_2d, synthetic_grid_2d
from ._images import texture


@pytest.fixture(autouse=True)
def _local_paths_on():
    """2D local paths are off by default (slower than the kernel at 10^6 nodes): test them on."""
    with level_paths(cdt2d=True, alpha3d=True, incremental3d=False):
        yield


def _mask_components_and_holes():
    m = np.zeros((60, 80), bool)
    m[4:56, 4:44] = True
    m[18:34, 14:30] = False  # a hole
    yy, xx = np.mgrid[:60, :80]
    m |= (xx - 62) ** 2 + (yy - 20) ** 2 < 13 ** 2  # a second component (a disc)
    m[44:56, 52:76] = True  # a third
    return m


def _check_levels(h, *, modes=None, levels=None):
    """Decode the lean stream; each level equals the rebuild from scratch and the encoder's mesh."""
    data = encode(h, metadata=False, modes=modes)
    ds = decode_stream(data, levels=levels)
    g = ds.hierarchy
    c = canonical_hierarchy(h)
    name = read_info(data)["rebuild"]
    for lv, ref in zip(g.levels, c.levels[c.n_levels - g.n_levels:]):
        n = len(lv.node_ids)
        assert np.array_equal(lv.node_ids, np.arange(n))
        assert np.array_equal(lv.simplices, reference_simplices(name, g.points, n, lv.loops, lv.info))
        assert np.array_equal(lv.simplices, canonical_simplices(ref.simplices))
        assert np.array_equal(lv.is_boundary, ref.is_boundary)
    assert len(ds.level_sources) == ds.levels_decoded
    # the finest decoded level: built once (or rebuilt where its insertion did not apply), or
    # inserted into the coarser one (2D triangle mode)
    assert ds.level_sources[-1] in ("built", "inserted", "rebuilt")
    return data, ds


@pytest.fixture(scope="module")
def h2d():
    m = _mask_components_and_holes()
    from hdmesh.image2d.hierarchy import mesh2d

    h = mesh2d(texture(*m.shape, seed=4), mask=m, nodes=260)
    assert h.n_levels >= 4 and len(h.levels[0].loops) >= 4
    return h


@pytest.mark.parametrize("modes", [None, ["morton"], ["kd"], ["children"]])
def test_2d_components_holes_boundary_removals(h2d, modes):
    # the builder removes boundary nodes on most levels: the derivation must handle them
    loop_nodes = [sum(len(lp) for lp in lv.loops) for lv in h2d.levels]
    assert sum(a > b for a, b in zip(loop_nodes, loop_nodes[1:])) >= 2
    _, ds = _check_levels(h2d, modes=modes)
    if modes is not None:  # no layer predicts from the coarse triangles: all but the finest derived
        assert ds.level_sources == ("derived",) * (h2d.n_levels - 1) + ("built",)


def test_2d_triangle_mode_levels_are_inserted(h2d):
    data, ds = _check_levels(h2d, modes=["triangles"])
    # a layer in triangle mode needs its coarser level's triangles before its positions: that level
    # is built (the base) or inserted, and so is the layer's own level (its nodes located by the coder)
    layer_modes = [row["coder"] for row in read_info(data)["layers"][::-1]]
    assert layer_modes[1:] == ["triangles"] * (h2d.n_levels - 1)
    assert ds.level_sources == ("built",) + ("inserted",) * (h2d.n_levels - 1)


def _hier2d(pts, level_nodes, level_loops):
    from hdmesh.image2d.hierarchy import level_simplices

    pts = np.asarray(pts, dtype=np.int64)
    levels = []
    for k, (ids, loops) in enumerate(zip(level_nodes, level_loops)):
        ids = np.asarray(ids, dtype=np.int64)
        loops = tuple(np.asarray(lp, dtype=np.int64) for lp in loops)
        levels.append(Level(k, ids, level_simplices(pts, ids, loops), np.isin(ids, np.concatenate(loops)), loops, {}))
    return Hierarchy("2d", pts, levels, Frame.identity(2))


SQUARE = [[0, 0], [16, 0], [16, 16], [0, 16]]
INSERT_CASES = {
    # a node on the (cocircular) square's diagonal: it splits two triangles
    "on-edge": ([[8, 8]], [[0, 1, 2, 3]]),
    # a loop node outside the coarse domain (a bump: one triangle more)
    "bump": ([[8, -3]], [[0, 4, 1, 2, 3]]),
    # a loop node inside the coarse triangle on its segment (a dent)
    "dent": ([[15, 8]], [[0, 1, 4, 2, 3]]),
    # a deep dent reaching past the triangle on its segment (the polygon path)
    "deep-dent": ([[9, 8]], [[0, 1, 2, 3, 4]]),
    # an interior node and a bump together
    "mixed": ([[5, 9], [8, 19]], [[0, 1, 2, 5, 3]]),
}


@pytest.mark.parametrize("name", sorted(INSERT_CASES))
def test_2d_insertion_cases(name):
    extra, fine_loops = INSERT_CASES[name]
    pts = SQUARE + extra
    h = _hier2d(pts, [np.arange(len(pts)), np.arange(4)], [fine_loops, [[0, 1, 2, 3]]])
    _, ds = _check_levels(h, modes=["triangles"])
    assert ds.level_sources == ("built", "inserted")


def test_2d_insertion_falls_back_when_two_new_nodes_share_a_triangle():
    # random removals (not independent): some coarse triangle holds two new nodes
    h = synthetic_grid_2d(3, g=12, n_levels=3)
    _, ds = _check_levels(h, modes=["triangles"])
    assert "rebuilt" in ds.level_sources


def test_2d_synthetic_hole_derived():
    h = synthetic_2d(6, holes=True, n_levels=5)
    _, ds = _check_levels(h, modes=["kd"])
    assert ds.level_sources == ("derived",) * 4 + ("built",)


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_first_k_levels_are_the_coarsest(h2d, k):
    data = encode(h2d, metadata=False, modes=["morton"])
    full = decode(data)
    ds = decode_stream(data, levels=k)
    assert ds.levels_decoded == k and ds.level_sources[-1] == "built"
    for a, b in zip(ds.hierarchy.levels, full.levels[full.n_levels - k:]):
        assert np.array_equal(a.node_ids, b.node_ids)
        assert np.array_equal(a.simplices, b.simplices)
        assert [lp.tolist() for lp in a.loops] == [lp.tolist() for lp in b.loops]
    _check_levels(h2d, modes=["morton"], levels=k)


def test_truncated_stream_builds_its_finest_complete_level(h2d):
    data = encode(h2d, metadata=False, modes=["kd"])
    rows = read_info(data)["layers"][::-1]
    cut = read_info(data)["header_bytes"] + sum(r["layer_bytes"] for r in rows[:3]) + 3
    ds = decode_stream(data[:cut], partial=True)
    assert ds.levels_decoded == 3 and ds.level_sources == ("derived", "derived", "built")
    c = canonical_hierarchy(h2d)
    for a, b in zip(ds.hierarchy.levels, c.levels[c.n_levels - 3:]):
        assert np.array_equal(a.simplices, canonical_simplices(b.simplices))


def test_2d_fallback_where_removed_sets_are_not_independent():
    # random quarters of the interior: removed nodes share edges, the local removal does not apply
    h = synthetic_grid_2d(3, g=12, n_levels=4)
    _, ds = _check_levels(h, modes=["morton"])
    assert "rebuilt" in ds.level_sources


def test_2d_deriver_refuses_broken_preconditions():
    pts = np.array([[0, 0], [8, 0], [8, 8], [0, 8], [3, 4], [5, 4], [4, 1]])
    loop = np.array([0, 1, 2, 3])
    from hdmesh.image2d.hierarchy import level_simplices

    fine = level_simplices(pts, np.arange(7), [loop])
    d = CDT2DDeriver()
    with pytest.raises(NotDerivable, match="share an edge"):  # 4, 5 and 6 are mutually adjacent
        d.derive(pts, 4, 7, fine, [loop], [loop], {})
    got, _ = d.derive(pts, 6, 7, fine, [loop], [loop], {})  # removing 6 alone: fine
    assert np.array_equal(got, level_simplices(pts, np.arange(6), [loop]))
    # a removed boundary node whose loop triangle holds another node
    pts2 = np.array([[0, 0], [8, 0], [8, 8], [0, 8], [4, -6], [4, -1], [4, 4]])
    loop2 = np.array([0, 4, 1, 2, 3])
    with pytest.raises(NotDerivable, match="loop triangle"):
        d._check_boundary_triangles(pts2, [loop2], np.array([4]))
    # the loops change in number
    with pytest.raises(NotDerivable, match="loops"):
        d.derive(pts, 6, 7, fine, [loop, loop], [loop], {})


def test_registered_rebuilders_have_no_deriver():
    assert get_deriver("test-cdt2d") is None and get_deriver("nonsense") is None
    assert get_deriver("cdt2d") is not None and get_deriver("alpha3d") is not None
    with rebuild_only():
        assert get_deriver("cdt2d") is None and get_deriver("alpha3d") is None
    with level_paths(cdt2d=False):
        assert get_deriver("cdt2d") is None and get_deriver("alpha3d") is not None
    with pytest.raises(ValueError):
        with level_paths(nonsense=True):
            pass


def test_default_paths_and_rebuild_only_give_the_same_hierarchy(h2d):
    from hdmesh.codec.levels import DEFAULT_PATHS

    data = encode(h2d, metadata=False)
    fast = decode(data)
    with rebuild_only():
        ds = decode_stream(data)
    assert ds.level_sources == ("built",) * h2d.n_levels
    for a, b in zip(fast.levels, ds.hierarchy.levels):
        assert np.array_equal(a.simplices, b.simplices)
    assert DEFAULT_PATHS == {"cdt2d": False, "alpha3d": True, "incremental2d": True, "incremental3d": True}


# ---------------------------------------------------------------- 3D


@pytest.mark.parametrize("alpha", ["global", "local", "density", 150.0, 0])
def test_3d_alpha_modes_derived(alpha):
    from hdmesh.tetra3d import mesh3d

    h = mesh3d(_sphere(900, seed=1), alpha=alpha, levels=4, quality=False)
    assert h.n_levels >= 3
    # the format 1.0 modes: a layer in mode 4 (faces) needs its coarser level built before it, so that
    # level is "built", not derived (tests/test_codec_mode4.py)
    modes = ["children", "morton", "kd"]
    _, ds = _check_levels(h, modes=modes)
    assert ds.level_sources == ("derived",) * (h.n_levels - 1) + ("built",)
    _, ds2 = _check_levels(h, levels=2, modes=modes)
    assert ds2.level_sources == ("derived", "built")


def test_3d_independent_in_mesh_falls_back_where_needed():
    from hdmesh.tetra3d import mesh3d

    h = mesh3d(_sphere(700, seed=2), alpha="global", levels=4, independent_in="mesh", quality=False)
    _check_levels(h)


def test_3d_fallback_where_removed_sets_are_not_independent():
    from hdmesh.codec.layers import tets_boundary
    from hdmesh.tetra3d import level_simplices

    rng = np.random.default_rng(3)
    p = np.unique(_sphere(500, seed=3), axis=0)
    ids, levels, info = np.arange(len(p)), [], {"alpha": {"mode": "hull"}}
    for k in range(3):
        simp = level_simplices(p, ids, info)
        levels.append(Level(k, ids, simp, tets_boundary(ids, simp), (), info))
        ids = np.sort(ids[rng.random(len(ids)) >= 0.3])  # random removal: neighbours go together
    h = Hierarchy("3d", p, levels, Frame.identity(3))
    _, ds = _check_levels(h)
    assert ds.level_sources == ("rebuilt", "rebuilt", "built")
