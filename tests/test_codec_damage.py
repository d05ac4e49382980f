"""Damaged streams: truncation at any byte, flipped bits, forged headers, trailing bytes, fuzzing."""

import struct
import zlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hdmesh.codec import decode, decode_stream, encode, read_info
from hdmesh.codec.format import MAGIC, StreamHeader, _varint, parse_stream
from hdmesh.errors import StreamCorruptError, StreamError, StreamTruncatedError

from ._codec_synth import synthetic_2d, synthetic_3d
from ._codec_synth import assert_every_bit_flip_rejected


@pytest.fixture(scope="module")
def stream2d():
    return encode(synthetic_2d(11, size=32, n_interior=30, n_levels=3), rebuild="test-cdt2d",
                  extra_sections=[(b"MOTN", b"motion!")])


@pytest.fixture(scope="module")
def stream3d():
    return encode(synthetic_3d(12, n=60, size=24), rebuild="test-alpha3d")


def _layer_ends(data):
    ps = parse_stream(data)
    ends, pos = [], ps.header_bytes
    for b in ps.layer_bytes:
        pos += b
        ends.append(pos)
    return ps.header_bytes, ends


@pytest.mark.parametrize("which", ["stream2d", "stream3d"])
def test_truncation_at_every_byte(which, request):
    data = request.getfixturevalue(which)
    hb, ends = _layer_ends(data)
    full = decode_stream(data).hierarchy
    for cut in range(len(data)):
        part = data[:cut]
        with pytest.raises(StreamTruncatedError) as ei:
            decode_stream(part)
        expect = sum(1 for e in ends if e <= cut)
        p = ei.value.partial
        if cut < hb:
            assert p is None
            continue
        assert p.levels_decoded == expect and not p.complete
        ds = decode_stream(part, partial=True)
        assert ds.levels_decoded == expect and not ds.complete and ds.problem
        if expect:
            g = ds.hierarchy
            assert g.n_levels == expect
            assert np.array_equal(g.points, full.points[:len(g.points)])
            for a, b in zip(g.levels, full.levels[full.n_levels - expect:]):
                assert np.array_equal(a.node_ids, b.node_ids) and np.array_equal(a.is_boundary, b.is_boundary)
        else:
            assert ds.hierarchy is None


def test_truncated_partial_rebuilds_meshes(stream2d):
    hb, ends = _layer_ends(stream2d)
    ds = decode_stream(stream2d[:ends[1] + 3], partial=True)
    full = decode(stream2d)
    assert ds.levels_decoded == 2
    for a, b in zip(ds.hierarchy.levels, full.levels[-2:]):
        assert np.array_equal(a.simplices, b.simplices)


@pytest.mark.parametrize("which", ["stream2d", "stream3d"])
def test_every_single_bit_flip_is_detected(which, request):
    assert_every_bit_flip_rejected(request.getfixturevalue(which), decode_stream)


def _forge(data, **changes):
    """Rewrite the header with ``changes`` and a correct CRC (a forged, well-formed header)."""
    ps = parse_stream(data)
    h = StreamHeader(**{**ps.header.__dict__, **changes})
    if "stream_length" not in changes:  # keep the stated length true when the header's size changes
        grow = len(h.pack()) - len(ps.header.pack())
        h = StreamHeader(**{**h.__dict__, "stream_length": ps.header.stream_length + grow})
    hp = h.pack()
    pre = struct.pack("<BBI", 1, 0, len(hp))
    out = MAGIC + pre + hp + struct.pack("<I", zlib.crc32(pre + hp)) + data[ps.header_bytes:-4]
    return out + struct.pack("<I", zlib.crc32(out))  # and a correct whole-stream CRC


def test_forged_huge_node_count(stream2d):
    bad = _forge(stream2d, counts=(2**40,) * 3)
    with pytest.raises(StreamError, match="more than"):
        decode(bad)
    ps = parse_stream(stream2d)
    counts = list(ps.header.counts)
    bad = _forge(stream2d, counts=(counts[0], counts[1], counts[1] + 10**9))
    with pytest.raises(StreamError, match="more than a .*-byte stream can hold"):
        decode(bad)


def test_forged_negative_counts(stream2d):
    ps = parse_stream(stream2d)
    c = ps.header.counts
    with pytest.raises(StreamCorruptError, match="counts"):
        decode(_forge(stream2d, counts=(c[1], c[0], c[2])))  # a level with fewer nodes than the coarser one
    with pytest.raises(StreamCorruptError, match="counts"):
        decode(_forge(stream2d, counts=(0, c[1], c[2])))


def test_forged_header_fields(stream2d):
    with pytest.raises(StreamError, match="flag"):
        decode(_forge(stream2d, flags=0x80))
    with pytest.raises(StreamCorruptError, match="coordinate box"):
        decode(_forge(stream2d, bbox_max=(2**26, 0)))
    with pytest.raises(StreamCorruptError, match="scale"):
        decode(_forge(stream2d, scale=float("nan")))
    with pytest.raises(StreamError, match="rebuild method"):
        decode(_forge(stream2d, rebuild="no-such-method"))
    with pytest.raises(StreamCorruptError, match="stream length"):
        decode(_forge(stream2d, stream_length=10))


def test_wrong_counts_with_valid_crcs_are_caught(stream2d):
    ps = parse_stream(stream2d)
    c = ps.header.counts
    with pytest.raises(StreamCorruptError):
        decode(_forge(stream2d, counts=(c[0] + 1, c[1] + 1, c[2] + 1)))


def test_bad_magic_version_and_trailing_garbage(stream2d):
    with pytest.raises(StreamError, match="bad magic"):
        decode(b"PK\x03\x04" + stream2d[4:])
    with pytest.raises(StreamError, match="bad magic"):
        decode(b"hello")
    with pytest.raises(StreamTruncatedError):
        decode(b"")
    bad = bytearray(stream2d)
    bad[8] = 2  # major version 2
    with pytest.raises(StreamError, match="version 2.0"):
        decode(bytes(bad))
    with pytest.raises(StreamError, match="trailing garbage: 3 bytes"):
        decode(stream2d + b"abc")
    with pytest.raises(StreamError, match="must be bytes"):
        decode("a string")


def test_minor_version_is_accepted(stream2d):
    bad = bytearray(stream2d)
    bad[9] = 7  # minor version 7: readable, but the header CRC covers it
    with pytest.raises(StreamCorruptError, match="header CRC"):
        decode(bytes(bad))


def test_info_on_truncated_stream(stream2d):
    info = read_info(stream2d[:-20])
    assert not info["complete"] and info["layers"][-1]["complete"]


@settings(max_examples=150)
@given(st.binary(max_size=300))
def test_fuzz_random_bytes(data):
    try:
        decode_stream(data, partial=True)
    except StreamError:
        pass


@settings(max_examples=150)
@given(st.data())
def test_fuzz_mutated_streams(data):
    base = data.draw(st.sampled_from(["2d", "3d"]))
    s = bytearray(_STREAMS[base])
    for _ in range(data.draw(st.integers(1, 4))):
        op = data.draw(st.sampled_from(["flip", "set", "cut", "insert"]))
        i = data.draw(st.integers(0, max(0, len(s) - 1)))
        if op == "flip" and s:
            s[i] ^= 1 << data.draw(st.integers(0, 7))
        elif op == "set" and s:
            s[i] = data.draw(st.integers(0, 255))
        elif op == "cut":
            del s[i:]
        else:
            s[i:i] = data.draw(st.binary(min_size=1, max_size=8))
    try:
        ds = decode_stream(bytes(s), partial=True)
    except StreamError:
        return
    # anything that decodes without error is the original, or a cut one whose complete layers are
    # the original's (damage inside the cut-off, incomplete layer is harmless and cannot be seen)
    orig = _STREAMS[base]
    if ds.complete:
        assert bytes(s) == orig
        return
    assert len(s) < len(orig)
    if ds.levels_decoded:
        full = _DECODED[base]
        k = ds.levels_decoded
        assert np.array_equal(ds.hierarchy.points, full.points[:len(ds.hierarchy.points)])
        for a, b in zip(ds.hierarchy.levels, full.levels[full.n_levels - k:]):
            assert np.array_equal(a.simplices, b.simplices) and np.array_equal(a.is_boundary, b.is_boundary)


_STREAMS = {
    "2d": encode(synthetic_2d(13, size=32, n_interior=25, n_levels=3), rebuild="test-cdt2d"),
    "3d": encode(synthetic_3d(14, n=50, size=20), rebuild="test-alpha3d"),
}
_DECODED = {k: decode(v) for k, v in _STREAMS.items()}


def test_metadata_zip_bomb_is_refused(stream2d):
    bomb = zlib.compress(b'{"a":"' + b"x" * (40 * 2**20) + b'"}', 9)  # 40 MiB from about 40 KiB
    ps = parse_stream(stream2d)
    hp = StreamHeader(**{**ps.header.__dict__, "meta": {}}).pack()
    assert hp.endswith(b"\x00")  # empty metadata: a zero length at the end
    with pytest.raises(StreamCorruptError, match="inflates beyond"):
        StreamHeader.unpack(hp[:-1] + _varint(len(bomb)) + bomb)
