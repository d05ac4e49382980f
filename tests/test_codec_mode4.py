"""Layer mode 4 ("faces", format 1.1): 3D new nodes coded by the coarse boundary face they lie near.

Round trips forced into the mode on synthetic and builder hierarchies (every level, partial decodes,
every decoder path), the exact slot count against the column-by-column one, the version byte (1.0
unless a layer uses mode 4), refusals of mode 4 where it cannot be, and damaged mode-4 streams.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hdmesh.codec import canonical_hierarchy, decode, decode_stream, encode, read_info
from hdmesh.codec.coders.faces import boundary_faces, face_geometry, face_prediction
from hdmesh.codec.coders.slots import _tri_slots
from hdmesh.codec.coders.lattice import _tri_counts
from hdmesh.codec.format import parse_stream, write_stream
from hdmesh.codec.levels import level_paths, rebuild_only
from hdmesh.errors import StreamCorruptError, StreamError

from ._codec_synth import sphere_shell, synthetic_2d, synthetic_3d, synthetic_dense_3d
from .test_codec_roundtrip import assert_same_hierarchy
from ._codec_synth import assert_every_bit_flip_rejected


def _modes(data):
    return [p[0] for p in parse_stream(data).layers]


def _roundtrip(h, rebuild=None, **kw):
    data = encode(h, modes=["faces"], rebuild=rebuild, **kw)
    c = canonical_hierarchy(h)
    g = decode(data)
    if kw.get("metadata") is False:
        assert np.array_equal(g.points, c.points)
        for a, b in zip(g.levels, c.levels):
            assert np.array_equal(a.node_ids, b.node_ids)
            assert np.array_equal(a.simplices, b.simplices)
            assert np.array_equal(a.is_boundary, b.is_boundary)
    else:
        assert_same_hierarchy(g, c)
    for k in range(1, h.n_levels + 1):  # partial decodes: the coarsest k levels exactly
        p = decode(data, levels=k)
        assert p.n_levels == k
        assert np.array_equal(p.points, c.points[:len(p.points)])
        for a, b in zip(p.levels, c.levels[h.n_levels - k:]):
            assert np.array_equal(a.simplices, b.simplices) and np.array_equal(a.is_boundary, b.is_boundary)
    return data


@pytest.fixture(scope="module")
def sphere_h():
    from hdmesh.tetra3d import mesh3d

    return mesh3d(sphere_shell(1500, seed=3), levels=4, quality=False)


@pytest.fixture(scope="module")
def torus_h():
    from hdmesh.io import samples
    from hdmesh.tetra3d import mesh3d

    return mesh3d(samples.bumpy_torus_volume(), quality=False)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_synthetic_forced(seed):
    h = synthetic_3d(seed, n=120, size=30, n_levels=3)
    data = _roundtrip(h, rebuild="test-alpha3d")
    assert set(_modes(data)[1:]) <= {0, 4} and 4 in _modes(data)
    assert read_info(data)["version"] == "1.1"


def test_synthetic_stored_flags_and_dense():
    data = _roundtrip(synthetic_3d(5, n=80, size=24, n_levels=3, stored_flags=True), rebuild="test-alpha3d")
    assert 4 in _modes(data)
    _roundtrip(synthetic_dense_3d(6, g=6, n_levels=3), rebuild="test-alpha3d")


def test_builder_sphere_every_path(sphere_h):
    data = _roundtrip(sphere_h, metadata=False)
    assert _modes(data)[1:] == [4] * (sphere_h.n_levels - 1)
    ds = decode_stream(data)
    assert ds.level_sources == ("incremental",) * sphere_h.n_levels
    ref = ds.hierarchy
    with level_paths(incremental3d=False):  # the coarse levels mode 4 needs are built, not derived
        ds2 = decode_stream(data)
    assert ds2.level_sources[-1] == "built" and "derived" not in ds2.level_sources[:-1]
    with rebuild_only():
        ds3 = decode_stream(data)
    for other in (ds2.hierarchy, ds3.hierarchy):
        for a, b in zip(ref.levels, other.levels):
            assert np.array_equal(a.simplices, b.simplices) and np.array_equal(a.is_boundary, b.is_boundary)
    # the encoder picks mode 4 on this surface-like set and is smaller than the 1.0 modes (mode 6, format
    # 1.3, left out: this guards mode 4 against the 1.0 modes)
    best = encode(sphere_h, metadata=False, modes=["children", "morton", "kd", "faces"])
    old = encode(sphere_h, metadata=False, modes=["children", "morton", "kd"])
    assert 4 in _modes(best) and len(best) < len(old)
    # a builder's 3D stream ("alpha3d") carries its alpha descriptions in the layers: format 1.2 whatever
    # the modes (the 1.0 / 1.1 minor by mode still holds for other rebuild methods: the golden files)
    assert read_info(old)["version"] == read_info(best)["version"] == "1.2" and old[9] == best[9] == 2
    assert encode(decode(best), metadata=False, modes=["children", "morton", "kd", "faces"]) == best


def test_builder_torus(torus_h):
    data = _roundtrip(torus_h, metadata=False)
    assert 4 in _modes(data)


def test_face_slots_equal_column_counts():
    rng = np.random.default_rng(7)
    for trial in range(200):
        sc = int(rng.choice([3, 10, 60, 3000]))
        pts = rng.integers(0, sc, (30, 2)).astype(np.int64)
        tri = rng.integers(0, 30, (40, 3)).astype(np.int64)
        o = ((pts[tri[:, 1], 0] - pts[tri[:, 0], 0]) * (pts[tri[:, 2], 1] - pts[tri[:, 0], 1])
             - (pts[tri[:, 1], 1] - pts[tri[:, 0], 1]) * (pts[tri[:, 2], 0] - pts[tri[:, 0], 0]))
        tri, o = tri[o != 0], o[o != 0]
        tri[o < 0] = tri[o < 0][:, [0, 2, 1]]
        for r2 in (1, 2, 5, 50, int(rng.integers(1, sc * sc + 2))):
            a = np.zeros(len(tri), np.int64)
            b = np.zeros(len(tri), np.int64)
            _tri_counts(pts, tri, r2, a)
            _tri_slots(pts, tri, r2, b)
            assert np.array_equal(a, b)


def test_face_geometry_is_exact():
    """Projected triangles counter-clockwise, normals outward, prediction on the plane for the corners."""
    h = canonical_hierarchy(synthetic_3d(8, n=100, size=30, n_levels=2))
    q = h.points - h.points.min(axis=0)
    coarse = h.levels[1]
    Q = q[:coarse.n_nodes]
    faces, opp = boundary_faces(coarse.simplices)
    N, ax, keep, P2, tri2 = face_geometry(Q, faces, opp)
    assert len(faces) and np.all(np.sum(N * (Q[opp] - Q[faces[:, 0]]), axis=1) < 0)
    a, b, c = P2[tri2[:, 0]], P2[tri2[:, 1]], P2[tri2[:, 2]]
    assert np.all((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]) > 0)
    f = np.arange(len(faces))
    for j in range(3):
        corner = Q[faces[:, j]]
        uv = np.take_along_axis(corner, keep, axis=1)
        assert np.array_equal(face_prediction(Q, faces, N, ax, keep, f, uv), corner[f, ax])


def _rewrite(data, layer, payload):
    ps = parse_stream(data)
    layers = list(ps.layers)
    layers[layer] = payload
    return write_stream(ps.header, layers, list(ps.sections.items()))


def test_mode4_refused_where_it_cannot_be():
    d2 = encode(synthetic_2d(3, size=32, n_interior=30, n_levels=2), rebuild="test-cdt2d")
    p = parse_stream(d2).layers[1]
    with pytest.raises(StreamCorruptError, match="unknown coding mode 4"):
        decode(_rewrite(d2, 1, bytes([4]) + p[1:]))
    d3 = encode(synthetic_3d(4, n=60, size=24, n_levels=2), rebuild="test-alpha3d", modes=["faces"])
    p0 = parse_stream(d3).layers[0]
    with pytest.raises(StreamCorruptError, match="unknown coding mode 4"):
        decode(_rewrite(d3, 0, bytes([4]) + p0[1:]))
    # a 1.0-mode layer relabelled as mode 4 (valid CRCs): refused or decoded to something else, never a crash
    d3b = encode(synthetic_3d(4, n=60, size=24, n_levels=2), rebuild="test-alpha3d", modes=["kd"])
    p1 = parse_stream(d3b).layers[1]
    try:
        g = decode(_rewrite(d3b, 1, bytes([4]) + p1[1:]))
    except StreamError:
        return
    assert g.n_levels == 2


def test_mode_name_and_info(sphere_h):
    data = encode(sphere_h, metadata=False, modes=["faces"])
    info = read_info(data)
    assert [r["coder"] for r in info["layers"][:-1]] == ["faces"] * (sphere_h.n_levels - 1)
    with pytest.raises(Exception, match="modes must be a subset"):
        encode(sphere_h, modes=["facets"])


_STREAM = encode(synthetic_3d(14, n=50, size=20), rebuild="test-alpha3d", modes=["faces"])
_DECODED = decode(_STREAM)


def test_small_stream_uses_mode4():
    assert 4 in _modes(_STREAM)


def test_truncation_at_every_byte():
    ps = parse_stream(_STREAM)
    for n in range(len(_STREAM)):
        try:
            ds = decode_stream(_STREAM[:n], partial=True)
        except StreamError:
            continue
        assert not ds.complete
        k = ds.levels_decoded
        if k == 0:
            assert ds.hierarchy is None
            continue
        for a, b in zip(ds.hierarchy.levels, _DECODED.levels[_DECODED.n_levels - k:]):
            assert np.array_equal(a.simplices, b.simplices)
    assert len(ps.layers) == _DECODED.n_levels


def test_every_single_bit_flip_is_detected():
    assert_every_bit_flip_rejected(_STREAM, decode)


@settings(max_examples=150, deadline=None)
@given(st.data())
def test_fuzz_mode4_payloads(data):
    """Random changes inside a mode-4 layer, CRCs recomputed: a clear error or some hierarchy."""
    ps = parse_stream(_STREAM)
    i = data.draw(st.integers(1, len(ps.layers) - 1))
    p = bytearray(ps.layers[i])
    for _ in range(data.draw(st.integers(1, 4))):
        j = data.draw(st.integers(2, max(2, len(p) - 1)))
        if j < len(p):
            p[j] = data.draw(st.integers(0, 255))
    try:
        g = decode(_rewrite(_STREAM, i, bytes(p)))
    except StreamError:
        return
    assert g.n_levels == _DECODED.n_levels


def test_rank_and_point_without_the_column_scan_equal_the_scan():
    """Mode 4's faces are thousands of columns wide: rank <-> point by floor sums and a binary search
    (predict._point_in_tri_fast / _rank_in_tri_fast) must give exactly the scan's answers."""
    from hdmesh.codec.coders.lattice import _point_in_tri, _point_in_tri_fast, _rank_in_tri, _rank_in_tri_fast, _tri_counts

    rng = np.random.default_rng(11)
    checked = 0
    for _ in range(150):
        sc = int(rng.choice([5, 40, 300, 5000, 200000]))
        pts = rng.integers(0, sc, size=(3, 2)).astype(np.int64)
        o = (pts[1, 0] - pts[0, 0]) * (pts[2, 1] - pts[0, 1]) - (pts[1, 1] - pts[0, 1]) * (pts[2, 0] - pts[0, 0])
        if o == 0:
            continue
        if o < 0:
            pts = pts[[0, 2, 1]]
        tri = np.array([[0, 1, 2]], np.int64)
        for r2 in (1, 2, 5, 50, 400):
            slots = np.zeros(1, np.int64)
            _tri_counts(pts, tri, r2, slots)
            n = int(slots[0])
            ranks = rng.integers(0, n, size=6) if n else np.zeros(0, np.int64)
            for r in np.concatenate([ranks, [0, max(n - 1, 0), n]]):
                a, b = np.zeros(2, np.int64), np.zeros(2, np.int64)
                assert _point_in_tri(pts, 0, 1, 2, r2, int(r), a) == _point_in_tri_fast(pts, 0, 1, 2, r2, int(r), b)
                assert np.array_equal(a, b)
                checked += 1
            lo, hi = pts.min(axis=0) - 2, pts.max(axis=0) + 2
            for x, y in zip(rng.integers(lo[0], hi[0] + 1, 8), rng.integers(lo[1], hi[1] + 1, 8)):
                assert _rank_in_tri(pts, 0, 1, 2, r2, int(x), int(y)) == _rank_in_tri_fast(pts, 0, 1, 2, r2,
                                                                                               int(x), int(y))
    assert checked > 1000
