"""Format 1.2: the "alpha3d" alpha descriptions travel in the layers, field by field, and no mesh needs
the JSON metadata (docs/stream.md sections 3, 5, 6.11)."""

import struct
import zlib

import numpy as np
import pytest

from hdmesh.codec import decode, decode_stream, encode, read_info
from hdmesh.codec.format import StreamHeader, parse_stream, write_stream
from hdmesh.errors import InputError, StreamCorruptError, StreamError
from hdmesh.io.outputs import same_json
from hdmesh.mesh import canonical_simplices

from ._mask_synth import alpha_modes_hierarchy, ball_mask_hierarchy


def _meshes(h):
    return [canonical_simplices(lv.simplices).tolist() for lv in h.levels]


def _rewrite(data, *, layer=None, block=None, meta=None):
    """The stream with layer ``layer``'s params block replaced by ``block`` and/or the header's
    metadata replaced by ``meta``, every CRC recomputed (so only the parser can object)."""
    ps = parse_stream(data)
    layers = list(ps.layers)
    if layer is not None:
        p = layers[layer]
        pos = 1
        while p[pos] & 0x80:
            pos += 1
        pos += 1  # past n_new
        ln, shift, q = 0, 0, pos
        while True:
            b = p[q]
            ln |= (b & 0x7F) << shift
            q += 1
            if not b & 0x80:
                break
            shift += 7
        from hdmesh.codec.format import _varint

        layers[layer] = p[:pos] + _varint(len(block)) + block + p[q + ln:]
    header = ps.header if meta is None else StreamHeader(**{**ps.header.__dict__, "meta": meta})
    return write_stream(header, layers, list(ps.sections.items()))


@pytest.mark.parametrize("metadata", ["full", "lean", "none"])
def test_every_alpha_kind_round_trips_in_binary(metadata):
    h = alpha_modes_hierarchy(3)
    data = encode(h, metadata=metadata)
    info = read_info(data)
    uses_6 = 6 in {p[0] for p in parse_stream(data).layers}  # mode 6 (kd box) makes it 1.3
    # 1.4: the lean provenance record
    assert info["version"] == ("1.4" if metadata == "lean" else "1.3" if uses_6 else "1.2")
    g = decode(data)
    assert _meshes(g) == _meshes(decode(encode(h, metadata="full")))
    for lv, want in zip(g.levels, ["local", "fixed", "global", "hull"]):
        assert lv.info["alpha"]["mode"] == want
    if metadata == "full":
        assert g == h  # informative keys (the local counts) come back from the metadata
    else:
        assert "counts" not in g.levels[0].info["alpha"]


def test_meshes_never_need_the_metadata(monkeypatch):
    h = alpha_modes_hierarchy(4)
    data = encode(h, metadata="full")
    g = decode(data, metadata=False)
    assert g.params == {} and g.meta == {} and _meshes(g) == _meshes(decode(data))
    # metadata a decoder must refuse (nested deeper than its bound) is never read with metadata=False
    import hdmesh.codec.format as fmt

    monkeypatch.setattr(fmt, "pack_metadata", lambda meta: zlib.compress(b"[" * 200 + b"]" * 200))
    bad = _rewrite(data, meta={"x": 1})
    monkeypatch.undo()
    with pytest.raises(StreamCorruptError, match="nested deeper"):
        decode(bad)
    assert _meshes(decode(bad, metadata=False)) == _meshes(g)


def test_mask_levels_round_trip_exactly():
    h = ball_mask_hierarchy(5, n=600, size=40)
    for metadata in ("full", "none"):
        data = encode(h, metadata=metadata)
        g = decode(data, metadata=False)
        hc = decode(encode(h, metadata="full"))
        assert _meshes(g) == _meshes(hc)
        for lv, src in zip(g.levels, hc.levels):
            assert lv.info["alpha"]["mode"] == "mask"
            assert np.array_equal(lv.info["alpha"]["keep"], src.info["alpha"]["keep"])
    assert decode(encode(h)) == h


def test_mask_flags_cost_little():
    h = ball_mask_hierarchy(6, n=1500, size=50, n_levels=2)
    from hdmesh.codec.coders.alpha_params import pack_alpha
    from hdmesh.kernel import delaunay3d

    lv = h.levels[0]
    pts = h.points[lv.node_ids]
    full = delaunay3d(pts)
    block = pack_alpha(lv.info["alpha"], pts, full, 10.0)
    assert 8 * len(block) < 0.4 * len(full)  # well under a bit a tetrahedron (raw: one)


def test_mask_with_the_wrong_count_is_refused_by_the_encoder():
    h = ball_mask_hierarchy(7, n=200, size=30, n_levels=2)
    lv = h.levels[1]
    lv.info["alpha"]["keep"] = lv.info["alpha"]["keep"][:-1]
    with pytest.raises(InputError, match="flags for"):
        encode(h)


_F = struct.Struct("<d")


@pytest.mark.parametrize("block, why", [
    (b"\x01" + _F.pack(float("nan")), "finite"),
    (b"\x02" + _F.pack(-1.0), "finite and >= 0"),
    (b"\x01" + _F.pack(float("inf")), "finite"),
    (b"\x01\x00\x00", "end early"),
    (b"\x01" + _F.pack(2.0) + b"\x00", "unexplained bytes"),
    (b"\x07", "unknown alpha kind 7"),
    (b"", "end early"),
    (b"\x03\x00\x00\x00\x00\x01\x01\x01", "grid = 0"),
    (b"\x03\x81\x02", "grid = 257"),
    (b"\x03\x01\x00\x00\x00\x00\x01\x01", "extent = 0"),
    (b"\x03\x7f\x00\x00\x00\x01\x01\x01" + _F.pack(1.0), "end early"),  # 127^3 values claimed, 1 there
    (b"\x03\x01\x00\x00\x00\x01\x01\x01" + _F.pack(float("nan")), "finite"),
    (b"\x04" + _F.pack(0.0), "reference radius must be finite and > 0"),
])
def test_forged_alpha_fields_are_one_clear_error(block, why):
    data = encode(alpha_modes_hierarchy(8), metadata="none")
    bad = _rewrite(data, layer=1, block=block)
    with pytest.raises(StreamCorruptError, match=why):
        decode(bad)


def test_a_mask_cut_short_is_damage_not_a_hang():
    h = ball_mask_hierarchy(9, n=400, size=30, n_levels=2)
    data = encode(h, metadata="none")
    bad = _rewrite(data, layer=0, block=b"\x04" + _F.pack(5.0) + b"\x55")
    with pytest.raises(StreamError):
        decode(bad)


def test_the_flag_is_refused_outside_alpha3d_and_below_1_2():
    data = encode(alpha_modes_hierarchy(10), metadata="none", modes=["children", "morton", "kd", "faces"])
    assert data[9] == 2
    old = bytearray(data)
    old[9] = 1  # say 1.1: the header CRC covers the minor, so recompute it
    hl = struct.unpack_from("<I", old, 10)[0]
    struct.pack_into("<I", old, 14 + hl, zlib.crc32(bytes(old[8:14 + hl])) & 0xFFFFFFFF)
    body = bytes(old[:-4])
    old = body + struct.pack("<I", zlib.crc32(body) & 0xFFFFFFFF)
    with pytest.raises(StreamCorruptError, match="needs format 1.2"):
        decode_stream(old)


def test_informative_keys_join_the_binary_fields():
    h = alpha_modes_hierarchy(11)
    g = decode(encode(h, metadata="full"))
    want = h.levels[0].info["alpha"]
    assert same_json(g.levels[0].info["alpha"], want)


def test_mask_flags_with_the_callers_neighbours_equal_the_matched_ones():
    """The decoder hands CodedMask.flags the face neighbours its tetrahedralization carries; renumbered into
    mask order they must give the flags that matching the faces again gives (every tetrahedron's set of
    neighbours, the hull's -1)."""
    from hdmesh.codec.coders.alpha_params import CodedMask, pack_alpha, unpack_alpha
    from hdmesh.kernel.tetrahedralize import tetrahedralize_with_neighbors

    h = ball_mask_hierarchy(7, n=500, size=36, n_levels=2)
    for lv in h.levels:
        pts = np.ascontiguousarray(h.points[lv.node_ids] - h.points.min(axis=0))
        full, nb = tetrahedralize_with_neighbors(pts)
        block = pack_alpha(lv.info["alpha"], pts, full, 6.0)
        desc = unpack_alpha(block, "test")
        coded = desc["keep"]
        assert isinstance(coded, CodedMask)
        a = coded.flags(pts, full)
        b = coded.flags(pts, full, neighbors=nb)
        assert np.array_equal(a, b) and a.any() and not a.all()


def _with_minor(data, minor):
    """``data`` with its minor version byte replaced, the header and trailer CRCs recomputed."""
    old = bytearray(data)
    old[9] = minor
    hl = struct.unpack_from("<I", old, 10)[0]
    struct.pack_into("<I", old, 14 + hl, zlib.crc32(bytes(old[8:14 + hl])) & 0xFFFFFFFF)
    body = bytes(old[:-4])
    return body + struct.pack("<I", zlib.crc32(body) & 0xFFFFFFFF)


def test_linked_masks_round_trip_on_every_level_path(monkeypatch):
    """Format 1.4 (FLAG_MASK_PARENT): each finer mask is coded with the coarser mask's flags; the incremental
    path, the from-scratch builds and the finest-first local derivation (which must decode the coarser masks
    first) all give the encoder's meshes, and partial decodes too."""
    from hdmesh.codec.levels import level_paths, rebuild_only
    from hdmesh.codec.syntax import FLAG_MASK_PARENT

    h = ball_mask_hierarchy(12, n=500, size=36)
    chosen = encode(h, metadata="none")
    monkeypatch.setattr("hdmesh.codec.encoder.LINK_MASKS", "always")
    data = encode(h, metadata="none")
    assert parse_stream(data).header.flags & FLAG_MASK_PARENT and read_info(data)["version"] == "1.4"
    want = _meshes(decode(encode(h, metadata="full")))
    assert _meshes(decode(data)) == want
    with rebuild_only():
        assert _meshes(decode(data)) == want
    with level_paths(incremental3d=False):
        assert _meshes(decode(data)) == want
    for k in range(1, h.n_levels):
        assert _meshes(decode_stream(data, levels=k).hierarchy) == want[h.n_levels - k:]
    monkeypatch.setattr("hdmesh.codec.encoder.LINK_MASKS", False)
    unlinked = encode(h, metadata="none")
    assert not parse_stream(unlinked).header.flags & FLAG_MASK_PARENT and unlinked[9] < 4
    assert _meshes(decode(unlinked)) == want
    # the encoder's choice: the smaller (a small mask's 144 contexts can learn too slowly to pay)
    assert chosen == (data if len(data) < len(unlinked) else unlinked)


def test_linked_masks_below_1_4_are_damage(monkeypatch):
    monkeypatch.setattr("hdmesh.codec.encoder.LINK_MASKS", "always")
    data = encode(ball_mask_hierarchy(13, n=300, size=30), metadata="none")
    assert data[9] == 4
    with pytest.raises(StreamCorruptError, match="linked-masks flag needs format 1.4"):
        decode_stream(_with_minor(data, 3))


def test_linked_masks_without_layer_params_are_damage():
    from hdmesh.codec.syntax import FLAG_MASK_PARENT

    from ._codec_synth import synthetic_2d

    ps = parse_stream(encode(synthetic_2d(14, size=32, n_interior=30, n_levels=2), metadata="none"))
    forged = write_stream(StreamHeader(**{**ps.header.__dict__, "flags": ps.header.flags | FLAG_MASK_PARENT}),
                          list(ps.layers), list(ps.sections.items()))
    assert forged[9] == 4  # the writer gives the flag its minor: only the missing layer parameters are wrong
    with pytest.raises(StreamCorruptError, match="layer-parameters flag"):
        decode_stream(forged)
