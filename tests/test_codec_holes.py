"""Layer mode 5 ("holes", format 1.4) and the 1.4 provenance record.

Round trips forced into mode 5 on pathological 2D sets (exact grids, cocircular rings, tiny objects, a
layer that adds no node, holes that hold nodes, triangles that hold several), every level and partial
decode equal to the encoder's; the visiting order against its definition; the version byte; damaged
mode-5 payloads (CRCs recomputed) decode to a clear error or some hierarchy, never a crash; the
provenance record's field rules.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hdmesh.codec import canonical_hierarchy, decode, decode_stream, encode, read_info
from hdmesh.codec.coders.holes import ORDER_BLOCK_SHIFT, live_order
from hdmesh.codec.format import StreamHeader, parse_stream, write_stream
from hdmesh.errors import StreamCorruptError, StreamError
from hdmesh.mesh import Frame, Hierarchy, Level

from ._codec_synth import (
    _edges,
    _independent,
    assert_every_bit_flip_rejected,
    cdt_rebuild,
    synthetic_2d,
    synthetic_3d,
    synthetic_grid_2d,
)
from .test_codec_roundtrip import assert_same_hierarchy


def _modes(data):
    return [p[0] for p in parse_stream(data).layers]


def _roundtrip(h, **kw):
    data = encode(h, modes=["holes"], rebuild="test-cdt2d", **kw)
    c = canonical_hierarchy(h)
    assert_same_hierarchy(decode(data), c)
    for k in range(1, h.n_levels + 1):  # partial decodes: the coarsest k levels exactly
        p = decode(data, levels=k)
        for a, b in zip(p.levels, c.levels[h.n_levels - k:]):
            assert np.array_equal(a.simplices, b.simplices) and np.array_equal(a.is_boundary, b.is_boundary)
    return data


def _hierarchy(pts, loop, n_levels, seed, fraction=0.6):
    """Levels by independent sets of the interior nodes (the builders' removal) inside one loop."""
    rng = np.random.default_rng(seed)
    pts = np.asarray(pts, dtype=np.int64)
    loops, ids, levels = [np.asarray(loop, dtype=np.int64)], np.arange(len(pts)), []
    for k in range(n_levels):
        simp = cdt_rebuild(pts, ids, loops, {})
        levels.append(Level(k, ids, simp, np.isin(ids, loops[0]), tuple(loops), {}))
        cand = ids[~np.isin(ids, loops[0])]
        ids = np.setdiff1d(ids, _independent(rng, cand, _edges(simp), fraction))
    return Hierarchy("2d", pts, levels, Frame.identity(2), {}, {})


def _grid(g, step):
    x, y = np.meshgrid(np.arange(g), np.arange(g), indexing="ij")
    p = np.column_stack([x.ravel(), y.ravel()]) * step
    border = np.flatnonzero((x == 0).ravel() | (y == 0).ravel() | (x == g - 1).ravel() | (y == g - 1).ravel())
    c = p[border] - p[border].mean(axis=0)
    return p, border[np.argsort(np.arctan2(c[:, 1], c[:, 0]))]


def test_exact_grid_is_cocircular_everywhere():
    p, loop = _grid(12, 3)
    data = _roundtrip(_hierarchy(p, loop, 4, seed=1))
    assert set(_modes(data)[1:]) == {5} and read_info(data)["version"] == "1.4"


def test_cocircular_ring_and_centre():
    ang = np.arange(24) * (2 * np.pi / 24)
    ring = np.unique(np.rint(np.column_stack([np.cos(ang), np.sin(ang)]) * 40).astype(np.int64) + 50, axis=0)
    c = ring - 50
    loop = np.argsort(np.arctan2(c[:, 1], c[:, 0]))
    inner = np.array([[50, 50], [44, 52], [57, 45], [50, 62], [38, 47], [61, 58]])
    _roundtrip(_hierarchy(np.concatenate([ring, inner]), loop, 3, seed=2, fraction=1.0))


def test_tiny_objects():
    sq = [[0, 0], [9, 0], [9, 9], [0, 9]]
    _roundtrip(_hierarchy(sq + [[4, 5]], [0, 1, 2, 3], 2, seed=0, fraction=1.0))  # one node in one triangle
    _roundtrip(_hierarchy(sq + [[2, 3], [7, 6]], [0, 1, 2, 3], 2, seed=0, fraction=1.0))


def test_layer_that_adds_no_node():
    h = synthetic_2d(5, size=40, n_interior=50, n_levels=3)
    lv = h.levels
    same = Level(lv[0].level, lv[0].node_ids, lv[0].simplices, lv[0].is_boundary, lv[0].loops, lv[0].info)
    levels = [Level(0, same.node_ids, same.simplices, same.is_boundary, same.loops, same.info)] + \
             [Level(k + 1, x.node_ids, x.simplices, x.is_boundary, x.loops, x.info) for k, x in enumerate(lv)]
    h2 = Hierarchy("2d", h.points, levels, h.frame, h.params, h.meta)
    data = _roundtrip(h2)
    assert read_info(data)["layers"][0]["new_nodes"] == 0  # finest first


def test_loose_and_multi_layers_round_trip():
    """The jittered grid removes random nodes, not independent ones: holes overlap and hold nodes
    ("loose"), and some coarse triangles hold two ("multi")."""
    for seed in (41, 42, 7):
        _roundtrip(synthetic_grid_2d(seed))


def test_stored_flags_contexts():
    h = synthetic_2d(8, size=40, n_interior=60, n_levels=3)
    flip = [Level(lv.level, lv.node_ids, lv.simplices, ~lv.is_boundary, lv.loops, lv.info) for lv in h.levels]
    _roundtrip(Hierarchy("2d", h.points, flip, h.frame, h.params, h.meta))


def test_live_order_is_its_definition():
    rng = np.random.default_rng(0)
    for m, hi in [(0, 5), (7, 3), (5000, 40), (20000, 10**6), (9000, 2**40), (4096 * 3 + 5, 2)]:
        s = rng.integers(0, hi, m).astype(np.int64)
        idx = np.arange(m)
        want = idx[np.lexsort((idx, -s, idx >> ORDER_BLOCK_SHIFT))]
        assert np.array_equal(live_order(s), want[s[want] > 0])


def test_version_byte_and_mode_refusals():
    h = synthetic_2d(3, size=32, n_interior=30, n_levels=2)
    assert read_info(encode(h, rebuild="test-cdt2d", modes=["triangles", "kd"]))["version"] == "1.0"
    d = encode(h, rebuild="test-cdt2d", modes=["holes"])
    ps = parse_stream(d)
    assert _modes(d) == [2, 5] and read_info(d)["version"] == "1.4"
    with pytest.raises(StreamCorruptError, match="unknown coding mode 5"):  # never a base layer
        decode(write_stream(ps.header, [bytes([5]) + ps.layers[0][1:], ps.layers[1]], []))
    with pytest.raises(StreamCorruptError, match="unknown coding mode 7"):
        decode(write_stream(ps.header, [ps.layers[0], bytes([7]) + ps.layers[1][1:]], []))
    d3 = encode(synthetic_3d(4, n=60, size=24, n_levels=2), rebuild="test-alpha3d", modes=["kd"])
    p3 = parse_stream(d3)
    with pytest.raises(StreamCorruptError, match="unknown coding mode 5"):  # never in 3D
        decode(write_stream(p3.header, [p3.layers[0], bytes([5]) + p3.layers[1][1:]], []))


def test_forged_layer_flags_are_damage(monkeypatch):
    """A mode-5 layer whose flags say 4 or more (valid CRCs): refused."""
    import hdmesh.codec.coders.holes as holes

    h = synthetic_grid_2d(43, g=9, n_levels=3)  # its layers are "loose"
    monkeypatch.setattr(holes, "FLAG_LOOSE", 6)  # the encoder writes flags 6 or 7
    data = encode(h, rebuild="test-cdt2d", modes=["holes"])
    monkeypatch.undo()
    with pytest.raises(StreamCorruptError, match="layer flags out of range"):
        decode(data)


_STREAM = encode(synthetic_grid_2d(43, g=9, n_levels=3), rebuild="test-cdt2d", modes=["holes"])
_DECODED = decode(_STREAM)


def test_stream_uses_mode5():
    assert _modes(_STREAM)[1:] == [5, 5]


def test_every_single_bit_flip_is_detected():
    assert_every_bit_flip_rejected(_STREAM, decode)


def test_truncation_at_every_byte():
    for n in range(len(_STREAM)):
        try:
            ds = decode_stream(_STREAM[:n], partial=True)
        except StreamError:
            continue
        assert not ds.complete
        if ds.levels_decoded:
            for a, b in zip(ds.hierarchy.levels, _DECODED.levels[_DECODED.n_levels - ds.levels_decoded:]):
                assert np.array_equal(a.simplices, b.simplices)


@settings(max_examples=150, deadline=None)
@given(st.data())
def test_fuzz_mode5_payloads(data):
    """Random changes inside a mode-5 layer, CRCs recomputed: a clear error or some hierarchy."""
    ps = parse_stream(_STREAM)
    i = data.draw(st.integers(1, len(ps.layers) - 1))
    p = bytearray(ps.layers[i])
    for _ in range(data.draw(st.integers(1, 4))):
        j = data.draw(st.integers(2, max(2, len(p) - 1)))
        if j < len(p):
            p[j] = data.draw(st.integers(0, 255))
    layers = list(ps.layers)
    layers[i] = bytes(p)
    try:
        g = decode(write_stream(ps.header, layers, list(ps.sections.items())))
    except StreamError:
        return
    assert g.n_levels == _DECODED.n_levels


# ---------------------------------------------------------------- the provenance record (format 1.4)
def test_lean_stream_carries_a_short_provenance_record():
    h = synthetic_2d(9, size=32, n_interior=30, n_levels=2)
    lean, none = encode(h, metadata="lean"), encode(h, metadata=False)
    from hdmesh._version import __version__

    text = f"hdmesh {__version__}"
    # the field alone: varint length + the text (and a byte more where the stated length's varint grows)
    assert len(lean) - len(none) in (1 + len(text), 2 + len(text))
    g = decode(lean)
    assert g.meta == {"encoder": text} and g.params == {}
    assert decode(lean, metadata=False).meta == {}
    assert read_info(lean)["version"] == "1.4" and read_info(none)["version"] in ("1.0", "1.3")


def _with_header(data, **kw):
    ps = parse_stream(data)
    return write_stream(StreamHeader(**{**ps.header.__dict__, **kw}), list(ps.layers), list(ps.sections.items()))


def test_provenance_field_rules():
    h = synthetic_2d(9, size=32, n_interior=30, n_levels=2)
    lean = encode(h, metadata="lean")
    with pytest.raises(ValueError, match="printable ASCII"):
        _with_header(lean, provenance="bad\ntext")
    with pytest.raises(StreamCorruptError, match="provenance record and a JSON 'meta'"):
        decode(_with_header(lean, meta={"meta": {"x": 1}}))
    # the flag in a stream that says 1.2 (CRCs valid): refused
    bad = bytearray(lean)
    bad[9] = 2
    import zlib

    hlen = int.from_bytes(bad[10:14], "little")
    bad[14 + hlen:18 + hlen] = (zlib.crc32(bytes(bad[8:14 + hlen])) & 0xFFFFFFFF).to_bytes(4, "little")
    bad[-4:] = (zlib.crc32(bytes(bad[:-4])) & 0xFFFFFFFF).to_bytes(4, "little")
    with pytest.raises(StreamCorruptError, match="provenance flag needs format 1.4"):
        decode(bytes(bad))


def test_holes_beat_triangles_on_independent_sets():
    """What the mode is for: removed nodes of independent sets, whose holes it skips."""
    h = synthetic_2d(11, size=96, n_interior=400, n_levels=4)
    sizes = {m: sum(len(p) for p in parse_stream(encode(h, rebuild="test-cdt2d", modes=[m], metadata=False)).layers[1:])
             for m in ("holes", "triangles")}
    assert sizes["holes"] < 0.95 * sizes["triangles"], sizes


def test_large_mesh_path_equals_the_small_one():
    """From 2^15 coarse triangles the decoder takes the slots from the parallel dispatcher (the encoder does
    not try mode 5 there, a stream may): the same nodes either way."""
    from hdmesh.codec.coders import holes
    from hdmesh.codec.rangecoder import RangeDecoder, RangeEncoder
    from hdmesh.kernel.api import delaunay2d
    from hdmesh.kernel.canonical import canonical_simplices

    rng = np.random.default_rng(5)
    g = np.stack(np.meshgrid(np.arange(130), np.arange(130), indexing="ij"), -1).reshape(-1, 2) * 6
    coarse = g + rng.integers(-1, 2, g.shape)
    tri = canonical_simplices(np.asarray(delaunay2d(coarse), dtype=np.int64))
    assert len(tri) >= holes.PARALLEL_MIN_ITEMS
    t = rng.choice(len(tri), 3000, replace=False)
    new = np.unique((coarse[tri[t, 0]] + coarse[tri[t, 1]] + coarse[tri[t, 2]]) // 3, axis=0)
    new = new[~np.isin(new[:, 0] * 4096 + new[:, 1], coarse[:, 0] * 4096 + coarse[:, 1])]  # not coarse nodes
    enc = RangeEncoder()
    holes.encode_in_holes(enc, coarse, tri, new, 10)
    data = enc.finish()
    got = {}
    for name, lim in (("large", holes.PARALLEL_MIN_ITEMS), ("small", 1 << 62)):
        old = holes.PARALLEL_MIN_ITEMS
        holes.PARALLEL_MIN_ITEMS = lim
        try:
            pts, _ = holes.decode_in_holes(RangeDecoder(data), coarse, tri, len(new), 10, coarse.max(axis=0))
        finally:
            holes.PARALLEL_MIN_ITEMS = old
        got[name] = pts[np.lexsort((pts[:, 1], pts[:, 0]))]
    assert np.array_equal(got["large"], new) and np.array_equal(got["small"], new)


def test_a_parsed_header_with_provenance_packs_to_the_same_bytes():
    """parse -> pack is the identity: the record that unpacking turns into ``meta`` is written back as the
    record, not also as JSON (which a decoder refuses: both at once)."""
    from hdmesh.codec.format import parse_stream

    for h in (synthetic_2d(31, size=40, n_interior=50), synthetic_2d(32, size=40, n_interior=50, holes=True)):
        data = encode(h, metadata="lean")
        ps = parse_stream(data)
        assert ps.header.provenance and ps.header.meta.get("meta", {}).get("encoder") == ps.header.provenance
        assert ps.header.pack() in data


def test_info_counts_the_metadata_as_written():
    """A lean stream holds no JSON metadata (its provenance is the short record); info says so."""
    from hdmesh._version import __version__

    h = synthetic_2d(33, size=40, n_interior=50)
    lean, full = read_info(encode(h, metadata="lean")), read_info(encode(h, metadata="full"))
    assert lean["metadata_bytes"] == 0 and lean["provenance"] == f"hdmesh {__version__}"
    assert full["metadata_bytes"] > 0 and full["provenance"] == ""
