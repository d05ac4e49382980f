"""The encoder's per-layer coder choice (hdmesh.codec.choice, choice.choose_payload) and its fast helpers.

The estimate path must give the bytes of the exhaustive search (every coder coded, the smallest kept)
wherever the estimates do not rule out the winner; the helpers that replaced slower code (the bucket
grid location, the grid nearest neighbours, the compiled face search and Morton keys, the coder copy)
must give exactly what they replaced.
"""

import numpy as np
import pytest

from hdmesh import delaunay2d
from hdmesh.codec import canonical_hierarchy, choice, decode, encode
from hdmesh.codec.choice import LayerInputs, children_estimate, morton_estimate
from hdmesh.codec.coders.faces import boundary_faces, face_geometry, face_prediction
from hdmesh.codec.coders.faces_search import FACE_CANDIDATES, _faces_assign
from hdmesh.codec.coders.lattice import _rasterize
from hdmesh.codec.coders.points import morton_keys
from hdmesh.codec.coders.tri_locate import locate_in_triangles
from hdmesh.codec.rangecoder import RangeEncoder, UIntModel
from hdmesh.codec.syntax import MODE_CHILDREN, MODE_MORTON

from ._codec_synth import (
    sphere_shell,
    synthetic_2d,
    synthetic_3d,
    synthetic_dense_3d,
    synthetic_grid_2d,
)


def _both(h, **kw):
    """(estimate-path bytes, exhaustive bytes, per-layer traces of each)."""
    kw.setdefault("rebuild", "test-cdt2d" if h.kind == "2d" else "test-alpha3d")
    choice._TRACE = []
    try:
        fast = encode(h, **kw)
        t_fast = choice._TRACE
        choice._TRACE = []
        choice._EXHAUSTIVE.append(True)
        try:
            full = encode(h, **kw)
        finally:
            choice._EXHAUSTIVE.pop()
        t_full = choice._TRACE
    finally:
        choice._TRACE = None
    return fast, full, t_fast, t_full


CASES = [lambda: synthetic_2d(seed=0), lambda: synthetic_2d(seed=3, holes=True), lambda: synthetic_grid_2d(seed=1),
         lambda: synthetic_3d(seed=0), lambda: synthetic_3d(seed=2, stored_flags=True),
         lambda: synthetic_dense_3d(seed=0)]


@pytest.mark.parametrize("make", CASES)
def test_estimates_choose_what_the_exhaustive_search_chooses(make):
    h = make()
    fast, full, t_fast, t_full = _both(h)
    assert fast == full
    if h.kind == "2d":  # the built-in rebuild: the incremental meshes (3D: the builders' case below)
        fast2, full2, _, _ = _both(h, rebuild=None)
        assert fast2 == full2
    g, c = decode(fast), canonical_hierarchy(h)
    for a, b in zip(g.levels, c.levels):
        assert np.array_equal(a.simplices, b.simplices)
    for tf, tx in zip(t_fast, t_full):
        coded = {k: v for k, v in tx.items() if not isinstance(k, tuple) and v is not None}
        win = min(coded.values())
        for mode in (MODE_MORTON, MODE_CHILDREN):  # a skipped coder would not have won
            if ("estimate", mode) in tf and mode not in tf:
                assert coded[mode] > win


@pytest.mark.parametrize("metadata", [False, "lean"])
def test_builder_hierarchies_choose_alike(metadata):
    from hdmesh.io import samples
    from hdmesh.tetra3d import mesh3d

    for h in (mesh3d(sphere_shell(1500, seed=3), levels=4, quality=False),
              mesh3d(samples.bumpy_torus_volume(), quality=False)):
        fast, full, _, _ = _both(h, rebuild=None, metadata=metadata)
        assert fast == full
        g, c = decode(fast), canonical_hierarchy(h)
        for a, b in zip(g.levels, c.levels):
            assert np.array_equal(a.simplices, b.simplices)


def test_estimate_path_skips_coders():
    """On a larger layer the estimates rule coders out (the point of them) and the bytes stay."""
    h = synthetic_2d(seed=1, size=200, n_interior=3000)
    fast, full, t_fast, t_full = _both(h)
    assert fast == full
    n_fast = sum(len([k for k in t if not isinstance(k, tuple)]) for t in t_fast)
    n_full = sum(len([k for k in t if not isinstance(k, tuple)]) for t in t_full)
    assert n_fast < n_full


def test_morton_estimate_stays_below_the_coded_size():
    for h in (synthetic_2d(seed=2, size=200, n_interior=2000), synthetic_3d(seed=1, n=600, size=60)):
        _, _, _, t_full = _both(h)
        _, _, t_fast, _ = _both(h)
        for tf, tx in zip(t_fast, t_full):
            if ("estimate", MODE_MORTON) in tf:
                assert tf[("estimate", MODE_MORTON)] < tx[MODE_MORTON]


def test_layer_inputs_match_the_coders_own():
    from hdmesh.codec.coders.children import assign_parents
    from hdmesh.codec.coders.points import spacing_classes

    rng = np.random.default_rng(0)
    for d in (2, 3):
        q = np.unique(rng.integers(0, 300, size=(400, d)), axis=0)
        new = rng.integers(-20, 320, size=(150, d))
        li = LayerInputs(q, new, 9)
        assert np.array_equal(li.parent(), assign_parents(q, new))
        assert np.array_equal(li.spacing(), spacing_classes(q))
        kq, kn, order = li.keys()
        assert np.array_equal(kq, np.sort(morton_keys(q, 9)))
        assert np.array_equal(kn, morton_keys(new, 9)[order]) and np.all(np.diff(kn) >= 0)
        assert children_estimate(li) > 0 and morton_estimate(li) > 0
    from hdmesh import delaunay3d

    for seed in range(3):  # 3D: the spacing classes from the full Delaunay's edges
        q = np.unique(np.random.default_rng(seed).integers(0, 50 * (seed + 1), size=(300, 3)), axis=0)
        full = np.asarray(delaunay3d(q), dtype=np.int64)
        assert np.array_equal(LayerInputs(q, q[:5], 9, full).spacing(), spacing_classes(q))


@pytest.mark.parametrize("seed", range(6))
def test_grid_nearest_distances_equal_the_tree(seed):
    rng = np.random.default_rng(seed)
    span = int(rng.integers(2, 3000))
    q = np.unique(rng.integers(0, span, size=(int(rng.integers(1, 500)), 2)), axis=0)
    new = rng.integers(-60, span + 60, size=(300, 2)) + 100  # some outside the coarse box
    a, b = LayerInputs(q, new, 13), LayerInputs(q, new, 13)
    j, d2 = a.nearest_any()
    assert np.array_equal(d2, b.nearest()[1])
    assert np.array_equal(np.sum((q[j] - new) ** 2, axis=1), d2)
    assert a.r2min() == int(b.nearest()[1].min())


@pytest.mark.parametrize("seed", range(8))
def test_bucket_location_equals_the_raster(seed):
    rng = np.random.default_rng(seed)
    span = int(rng.integers(3, 80))
    p = np.unique(rng.integers(0, span, size=(int(rng.integers(3, 200)), 2)), axis=0).astype(np.int64)
    if len(p) < 3 or np.linalg.matrix_rank(p[1:] - p[0]) < 2:
        pytest.skip("collinear sample")
    tri = np.asarray(delaunay2d(p), dtype=np.int64)
    lo, ext = p.min(axis=0), p.max(axis=0) - p.min(axis=0) + 1
    owner = np.full((int(ext[0]), int(ext[1])), -1, dtype=np.int32)
    _rasterize(p, tri, int(lo[0]), int(lo[1]), owner)
    # every lattice point of the box and around it: corners, edges (two triangles), outside
    xs, ys = np.meshgrid(np.arange(lo[0] - 2, lo[0] + ext[0] + 2), np.arange(lo[1] - 2, lo[1] + ext[1] + 2))
    pts = np.column_stack([xs.ravel(), ys.ravel()]).astype(np.int64)
    rel = pts - lo
    inbox = np.all((rel >= 0) & (rel < ext), axis=1)
    want = np.full(len(pts), -1)
    want[inbox] = owner[rel[inbox, 0], rel[inbox, 1]]
    assert np.array_equal(locate_in_triangles(p, tri, pts), want)


def _faces_assign_reference(Q, faces, N, ax, keep, P2, tri2, new_q):
    """The numpy search the compiled one replaced (best face and offset only)."""
    from scipy.spatial import cKDTree

    nf, m = len(faces), len(new_q)
    best = np.full(m, -1, dtype=np.int64)
    boff = np.full(m, np.iinfo(np.int64).max, dtype=np.int64)
    cen = (Q[faces[:, 0]] + Q[faces[:, 1]] + Q[faces[:, 2]]).astype(np.float64) / 3.0
    k = min(FACE_CANDIDATES, nf)
    _, cand = cKDTree(cen).query(new_q.astype(np.float64), k=k)
    cand = np.asarray(cand, dtype=np.int64).reshape(m, k)
    for j in range(k):
        f = cand[:, j]
        uv = np.take_along_axis(new_q, keep[f], axis=1)
        t = tri2[f]
        ins = N[f, ax[f]] != 0
        for e0, e1 in ((0, 1), (1, 2), (2, 0)):
            U, V = P2[t[:, e0]], P2[t[:, e1]]
            ins &= (V[:, 0] - U[:, 0]) * (uv[:, 1] - U[:, 1]) - (V[:, 1] - U[:, 1]) * (uv[:, 0] - U[:, 0]) >= 0
        off = np.abs(new_q[np.arange(m), ax[f]] - face_prediction(Q, faces, N, ax, keep, f, uv))
        better = ins & ((off < boff) | ((off == boff) & (f < best)))
        best[better] = f[better]
        boff[better] = off[better]
    return best, boff


def test_compiled_face_search_equals_the_numpy_one():
    from scipy.spatial import Delaunay

    rng = np.random.default_rng(4)
    q = sphere_shell(400, seed=3, r=300) + 400
    tets = np.asarray(Delaunay(q.astype(float)).simplices, dtype=np.int64)
    faces, opp = boundary_faces(tets)
    geo = face_geometry(q, faces, opp)
    new = q[rng.integers(0, len(q), 300)] + rng.integers(-4, 5, size=(300, 3))
    best, boff, _, _ = _faces_assign(q, faces, *geo, new)
    rb, ro = _faces_assign_reference(q, faces, *geo, new)
    dup = (best < 0) & (rb >= 0)  # the compiled path also drops a face's repeated projections
    assert np.array_equal(best[~dup], rb[~dup]) and np.array_equal(boff, ro)


def test_range_encoder_copy_continues_alike():
    rng = np.random.default_rng(6)
    head, tail = rng.integers(0, 5000, 3000), rng.integers(0, 90, 2000)
    pre = RangeEncoder()
    pre.encode_uints(UIntModel(1), np.zeros(len(head), dtype=np.int64), head)
    a = pre.copy()
    a.encode_uints(UIntModel(1), np.zeros(len(tail), dtype=np.int64), tail)
    ref = RangeEncoder()
    ref.encode_uints(UIntModel(1), np.zeros(len(head), dtype=np.int64), head)
    ref.encode_uints(UIntModel(1), np.zeros(len(tail), dtype=np.int64), tail)
    b = pre.copy()  # the original is untouched by the first copy's coding
    b.encode_uints(UIntModel(1), np.zeros(len(tail), dtype=np.int64), tail)
    assert a.finish() == ref.finish() == b.finish()
