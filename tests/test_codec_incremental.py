"""The decoder's default level paths: one Delaunay triangulation (2D, hdmesh.kernel.incremental2d) or
tetrahedralization (3D, hdmesh.kernel.incremental3d) grown coarse to fine by the kernel's insertion, each
level cut from it (2D: the loops inserted into a copy; 3D: the alpha filter).  Every level must equal a
from-scratch build (the builders' level_simplices) and the encoder's mesh, on every coding mode, on
degenerate (grid, cocircular / cospherical) sets, with holes and several components, and under partial
decoding."""

import numpy as np
import pytest
from scipy import ndimage

from hdmesh import constrained_delaunay2d
from hdmesh.kernel.incremental2d import IncrementalCDT, Unsupported
from hdmesh.codec import canonical_hierarchy, decode_stream, encode, read_info
from hdmesh.codec.levels import get_incremental, level_paths, rebuild_only, reference_simplices
from hdmesh.mesh import canonical_simplices

from ._codec_synth import sphere_shell as _sphere, synthetic_2d, synthetic_grid_2d


def _check(h, *, modes=None, levels=None):
    data = encode(h, metadata=False, modes=modes)
    ds = decode_stream(data, levels=levels)
    c = canonical_hierarchy(h)
    g = ds.hierarchy
    name = read_info(data)["rebuild"]
    assert ds.level_sources == ("incremental",) * ds.levels_decoded
    for lv, ref in zip(g.levels, c.levels[c.n_levels - g.n_levels:]):
        n = len(lv.node_ids)
        assert np.array_equal(lv.simplices, reference_simplices(name, g.points, n, lv.loops, lv.info))
        assert np.array_equal(lv.is_boundary, ref.is_boundary)
        assert np.array_equal(lv.simplices, canonical_simplices(ref.simplices))
    with rebuild_only():
        old = decode_stream(data, levels=levels)
    assert old.level_sources == ("built",) * old.levels_decoded
    for a, b in zip(g.levels, old.hierarchy.levels):
        assert np.array_equal(a.simplices, b.simplices)
    return ds


@pytest.fixture(scope="module")
def h_real():
    from hdmesh.image2d.hierarchy import mesh2d

    m = np.zeros((60, 80), bool)
    m[4:56, 4:44] = True
    m[18:34, 14:30] = False  # a hole
    yy, xx = np.mgrid[:60, :80]
    m |= (xx - 62) ** 2 + (yy - 20) ** 2 < 13 ** 2  # a second component
    rng = np.random.default_rng(4)
    img = ndimage.gaussian_filter(rng.random(m.shape), 3)
    img = ((img - img.min()) / np.ptp(img) * 255).astype(np.uint8)
    return mesh2d(img, mask=m, nodes=260)


@pytest.mark.parametrize("modes", [None, ["triangles"], ["morton"], ["kd"], ["children"]])
def test_every_mode_components_holes(h_real, modes):
    _check(h_real, modes=modes)


@pytest.mark.parametrize("k", [1, 2, 3])
def test_partial_levels(h_real, k):
    ds = _check(h_real, levels=k)
    assert ds.levels_decoded == k


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_jittered_grid_and_holes(seed):
    _check(synthetic_grid_2d(seed=seed, g=16, n_levels=4))
    _check(synthetic_2d(seed=seed, holes=True, n_levels=4))


def _cdt(points, loops):
    seg = np.concatenate([np.column_stack([lp, np.roll(lp, -1)]) for lp in loops])
    return canonical_simplices(constrained_delaunay2d(points, seg))


def test_grows_to_the_from_scratch_cdt_on_cocircular_and_grid_points():
    # a full integer grid (every unit square cocircular) inside its border loop, in random batches,
    # then the points on one circle: every prefix equals the kernel's CDT of that prefix
    g = 12
    x, y = np.meshgrid(np.arange(g), np.arange(g), indexing="ij")
    p = np.column_stack([x.ravel(), y.ravel()])
    border = np.flatnonzero((p[:, 0] % (g - 1) == 0) | (p[:, 1] % (g - 1) == 0))
    ang = np.arctan2(p[border, 1] - 5.5, p[border, 0] - 5.5)
    loop_pts = p[border[np.argsort(ang)]]
    inner = p[np.setdiff1d(np.arange(len(p)), border)]
    rng = np.random.default_rng(0)
    inner = inner[rng.permutation(len(inner))]
    pts = np.concatenate([loop_pts, inner])
    loops = [np.arange(len(loop_pts))]
    inc = IncrementalCDT()
    for hi in (len(loop_pts), len(loop_pts) + 7, len(loop_pts) + 40, len(pts)):
        inc.add(pts[inc.n:hi])
        assert np.array_equal(inc.level(loops), _cdt(pts[:hi], loops))
    # cocircular: 8 points of the circle x^2 + y^2 = 25 (shifted), then its centre
    c = np.array([[5, 0], [4, 3], [3, 4], [0, 5], [-3, 4], [-4, 3], [-5, 0], [-4, -3], [-3, -4], [0, -5],
                  [3, -4], [4, -3]]) + 10
    ang = np.arctan2(c[:, 1] - 10, c[:, 0] - 10)
    c = c[np.argsort(ang)]
    inc = IncrementalCDT()
    inc.add(c[::2])
    lp = [np.arange(6)]
    assert np.array_equal(inc.level(lp), _cdt(c[::2], lp))
    more = np.concatenate([c[::2], [[10, 10]]])
    inc.add(more[6:])
    assert np.array_equal(inc.level(lp), _cdt(more, lp))


def test_translation_and_batches_do_not_change_the_result():
    rng = np.random.default_rng(5)
    loop = np.array([[0, 0], [400, 0], [400, 300], [0, 300]])
    inner = np.unique(rng.integers(1, 300, size=(500, 2)), axis=0)
    pts = np.concatenate([loop, inner[inner[:, 0] < 400]])
    ref = _cdt(pts, [np.arange(4)])
    for shift, cuts in (((0, 0), [4, 100, len(pts)]), ((1 << 20, 17), [4, len(pts)]), ((3, 5), [60, 61, len(pts)])):
        inc = IncrementalCDT()
        for hi in cuts:
            inc.add(pts[inc.n:hi] + np.array(shift))
        assert np.array_equal(inc.level([np.arange(4)], keep=False), ref)


def test_unsupported_inputs_say_so():
    inc = IncrementalCDT()
    with pytest.raises(Unsupported, match="range"):
        inc.add(np.array([[0, 0], [1 << 26, 0], [0, 1]]))
    with pytest.raises(Unsupported):  # collinear: the rebuild names it
        IncrementalCDT().add(np.array([[0, 0], [1, 1], [2, 2]]))
    inc = IncrementalCDT()
    inc.add(np.array([[0, 0], [4, 0], [4, 4], [0, 4], [2, 0]]))
    with pytest.raises(Unsupported):  # point 4 lies on the segment 0-1
        inc.level([np.array([0, 1, 2, 3])])
    with pytest.raises(Unsupported):  # not a closed loop of distinct segments
        inc.level([np.array([0, 1, 0])])
    with pytest.raises(Unsupported):
        IncrementalCDT().level([np.array([0, 1, 2])])


def test_the_decoder_falls_back_when_the_incremental_path_refuses(h_real, monkeypatch):
    from hdmesh.kernel import incremental2d as _incremental2d

    data = encode(h_real, metadata=False)

    def refuse(self, loops, *, keep=True, checked=None):
        raise Unsupported("test")

    monkeypatch.setattr(_incremental2d.IncrementalCDT, "level", refuse)
    ds = decode_stream(data)
    assert set(ds.level_sources) == {"built"}
    c = canonical_hierarchy(h_real)
    for a, b in zip(ds.hierarchy.levels, c.levels):
        assert np.array_equal(a.simplices, canonical_simplices(b.simplices))


def test_paths():
    assert get_incremental("cdt2d") is not None and get_incremental("alpha3d") is not None
    assert get_incremental("test-cdt2d") is None and get_incremental("test-alpha3d") is None
    with rebuild_only():
        assert get_incremental("cdt2d") is None and get_incremental("alpha3d") is None
    with level_paths(cdt2d=True):  # the opt-in Lawson paths take precedence
        assert get_incremental("cdt2d") is None
    with level_paths(incremental3d=False):
        assert get_incremental("alpha3d") is None and get_incremental("cdt2d") is not None
    assert read_info(encode(synthetic_2d(seed=1), metadata=False))["rebuild"] == "cdt2d"


# ---------------------------------------------------------------- 3D


@pytest.mark.parametrize("alpha", ["global", "local", "density", 150.0, 0])
def test_3d_alpha_modes(alpha):
    from hdmesh.tetra3d import mesh3d

    h = mesh3d(_sphere(900, seed=1), alpha=alpha, levels=4, quality=False)
    assert h.n_levels >= 3
    _check(h)
    _check(h, levels=2)


def test_3d_real_shapes_and_modes():
    from hdmesh.io.samples import bumpy_torus_volume
    from hdmesh.tetra3d import mesh3d

    h = mesh3d(bumpy_torus_volume(), levels=4, quality=False)
    for modes in (None, ["kd"], ["morton"], ["children"]):
        _check(h, modes=modes)


def test_3d_grows_to_the_from_scratch_tetrahedralization_on_a_cospherical_grid():
    from hdmesh import delaunay3d
    from hdmesh.kernel.incremental3d import IncrementalDelaunay3D

    rng = np.random.default_rng(0)
    g = 5
    x, y, z = np.meshgrid(*[np.arange(g)] * 3, indexing="ij")
    grid = np.column_stack([x.ravel(), y.ravel(), z.ravel()])   # every unit cube cospherical
    grid = grid[rng.permutation(len(grid))]
    for shift in ((0, 0, 0), (1000, 3, 77)):
        inc = IncrementalDelaunay3D()
        for hi in (10, 30, 31, 80, len(grid)):
            inc.add(grid[inc.n:hi] + np.array(shift))
            assert np.array_equal(inc.full_tetrahedra(), canonical_simplices(delaunay3d(grid[:hi])))


def test_3d_unsupported_inputs_say_so():
    from hdmesh.kernel.incremental3d import IncrementalDelaunay3D

    with pytest.raises(Unsupported, match="coplanar"):
        IncrementalDelaunay3D().add(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]))
    with pytest.raises(Unsupported, match="range"):
        IncrementalDelaunay3D().add(np.array([[0, 0, 0], [1 << 20, 0, 0], [0, 1, 0], [0, 0, 1]]))
    with pytest.raises(Unsupported):
        IncrementalDelaunay3D().full_tetrahedra()
    for k in (1, 2, 3):
        with pytest.raises(Unsupported, match="fewer than 4"):
            IncrementalDelaunay3D().add(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]])[:k])
    inc = IncrementalDelaunay3D()   # a layer without new nodes changes nothing
    inc.add(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]))
    before = inc.full_tetrahedra()
    inc.add(np.zeros((0, 3), np.int64))
    assert np.array_equal(inc.full_tetrahedra(), before)


# ---------------------------------------------------------------- property tests
from hypothesis import given, strategies as st  # noqa: E402


@given(st.integers(0, 2**32 - 1), st.integers(4, 60), st.integers(1, 4), st.sampled_from([3, 8, 40]))
def test_property_2d_prefixes_equal_from_scratch(seed, n, batches, extent):
    from hdmesh.kernel.incremental2d import IncrementalCDT

    rng = np.random.default_rng(seed)
    inner = np.unique(rng.integers(0, extent, size=(n, 2)), axis=0)
    inner = inner[rng.permutation(len(inner))]
    box = np.array([[-1, -1], [extent, -1], [extent, extent], [-1, extent]])
    pts = np.concatenate([box, inner]) + 5
    loops = [np.arange(4)]
    cuts = np.unique(np.concatenate([[4], rng.integers(4, len(pts) + 1, size=batches), [len(pts)]]))
    inc = IncrementalCDT()
    for hi in cuts:
        inc.add(pts[inc.n:hi])
        assert np.array_equal(inc.level(loops), _cdt(pts[:hi], loops))


@given(st.integers(0, 2**32 - 1), st.integers(5, 50), st.integers(1, 4), st.sampled_from([3, 6, 1000]))
def test_property_3d_prefixes_equal_from_scratch(seed, n, batches, extent):
    from hdmesh import delaunay3d
    from hdmesh.kernel.incremental3d import IncrementalDelaunay3D

    rng = np.random.default_rng(seed)
    pts = np.unique(rng.integers(0, extent, size=(n, 3)), axis=0)
    pts = pts[rng.permutation(len(pts))]
    # the base must span 3-D: put a tetrahedron's corners first
    corners = np.array([[0, 0, 0], [extent, 0, 0], [0, extent, 0], [0, 0, extent]])
    pts = np.concatenate([corners, pts[~(pts[:, None, :] == corners[None]).all(axis=2).any(axis=1)]])
    cuts = np.unique(np.concatenate([[4], rng.integers(4, len(pts) + 1, size=batches), [len(pts)]]))
    inc = IncrementalDelaunay3D()
    for hi in cuts:
        inc.add(pts[inc.n:hi])
        assert np.array_equal(inc.full_tetrahedra(), canonical_simplices(delaunay3d(pts[:hi])))


@pytest.mark.parametrize("alpha", [{"mode": "hull"}, {"mode": "fixed", "value": 9.0}, {"mode": "fixed", "value": 5.0}])
def test_incremental_3d_boundary_faces_from_neighbours_equal_the_sorted_ones(alpha):
    """The incremental 3D level seeds boundary_faces from its face neighbours (no sort of 4m faces):
    the same faces, order and fourth corners as the sort of every face gives."""
    from hdmesh.codec.coders.faces import _boundary_faces, boundary_faces
    from hdmesh.codec.levels import _Incremental3DLevels

    rng = np.random.default_rng(7)
    p = np.unique(rng.integers(0, 50, (2000, 3)), axis=0)
    p = p[rng.permutation(len(p))]
    inc = _Incremental3DLevels()
    inc.add(p[:900])
    inc.add(p[900:])
    kept = inc.level(p, (), {"alpha": alpha}, False)
    got, want = boundary_faces(kept), _boundary_faces(np.array(kept))
    assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1]) and len(want[0])
