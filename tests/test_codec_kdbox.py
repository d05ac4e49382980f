"""Mode 6 (kd box, docs/stream.md 6.12): value tables + the kd box tree, exact round trips on awkward
sets, damaged payloads refused, and whole streams that use it."""

import itertools

import numpy as np
import pytest

from hdmesh.codec import canonical_hierarchy, decode, encode
from hdmesh.codec.coders.kdbox import decode_kdbox, encode_kdbox, table_flags
from hdmesh.codec.format import parse_stream
from hdmesh.codec.rangecoder import BitModel, RangeDecoder, RangeEncoder, UIntModel
from hdmesh.errors import StreamCorruptError

from ._codec_synth import synthetic_3d
from .test_codec_roundtrip import assert_same_hierarchy


def _roundtrip(q, ref, span, flags=None):
    q = np.asarray(q, dtype=np.int64).reshape(-1, len(span))
    ref = np.asarray(ref, dtype=np.int64).reshape(-1, len(span))
    enc = RangeEncoder()
    encode_kdbox(enc, q, ref, span, flags)
    data = enc.finish()
    got = decode_kdbox(RangeDecoder(data), len(q), ref, len(span), np.asarray(span))
    assert got.shape == q.shape
    assert sorted(map(tuple, got.tolist())) == sorted(map(tuple, q.tolist()))
    return data


def _sets():
    rng = np.random.default_rng(5)
    g = np.stack(np.meshgrid(*[np.arange(0, 40, 4)] * 3, indexing="ij"), -1).reshape(-1, 3)
    cluster = np.unique(np.concatenate([rng.integers(0, 3, (30, 3)) + c for c in ([0, 0, 0], [500, 9, 70])]), axis=0)
    plane = np.unique(np.column_stack([rng.integers(0, 300, (200, 2)), np.full(200, 17)]), axis=0)
    return {
        "grid": (g, (39, 39, 39)),
        "lattice clusters": (cluster, (502, 11, 72)),
        "one point": (np.array([[3, 0, 7]]), (9, 0, 7)),
        "plane": (plane, (299, 299, 40)),
        "random": (np.unique(rng.integers(0, 2**20, (500, 3)), axis=0), (2**20 - 1,) * 3),
        "empty": (np.zeros((0, 3), dtype=np.int64), (5, 5, 5)),
        "flat box": (np.unique(rng.integers(0, 50, (80, 3)) * [1, 0, 1], axis=0), (49, 0, 49)),
    }


@pytest.mark.parametrize("name", sorted(_sets()))
def test_kdbox_roundtrip_every_table_choice(name):
    q, span = _sets()[name]
    for flags in itertools.product([False, True], repeat=3):
        _roundtrip(q, np.zeros((0, 3)), span, list(flags))
        # with a reference: half of the set (the other half coded), and points the set does not hold
        if len(q) > 1:
            _roundtrip(q[::2], q[1::2], span, list(flags))
    _roundtrip(q, np.zeros((0, 3)), span)


def test_kdbox_2d_and_reference_values_shared():
    rng = np.random.default_rng(6)
    q = np.unique(rng.integers(0, 30, (120, 2)) * [7, 3], axis=0)
    _roundtrip(q[::3], np.delete(q, np.s_[::3], axis=0), (203, 87))
    _roundtrip(q, np.zeros((0, 2)), (203, 87), [True, True])


def test_tables_pay_on_a_sub_lattice_only():
    rng = np.random.default_rng(7)
    sub = np.unique(rng.integers(0, 64, (400, 3)) * [37, 1, 101], axis=0)
    assert table_flags(sub, np.zeros((0, 3), dtype=np.int64), sub.max(axis=0)) == [True, False, True]
    on = len(_roundtrip(sub, np.zeros((0, 3)), sub.max(axis=0), [True, False, True]))
    off = len(_roundtrip(sub, np.zeros((0, 3)), sub.max(axis=0), [False, False, False]))
    assert on < 0.8 * off


def _decode_raw(data, n, ref, span):
    return decode_kdbox(RangeDecoder(data), n, np.asarray(ref, dtype=np.int64).reshape(-1, len(span)), len(span),
                        np.asarray(span))


def test_damaged_tables_are_refused():
    # a table of more new values than nodes, and a value beyond the span
    for count, gaps in ((9, [0] * 9), (1, [40])):
        enc = RangeEncoder()
        enc.encode_bits(BitModel(3), [0, 1, 2], [1, 0, 0])
        m = UIntModel(4)
        enc.encode_uints(m, [0], [count])
        enc.encode_uints(m, [1] * len(gaps), gaps)
        with pytest.raises(StreamCorruptError):
            _decode_raw(enc.finish() + bytes(8), 3, np.zeros((0, 3)), (30, 30, 30))


def test_garbage_is_refused_or_a_valid_set():
    rng = np.random.default_rng(8)
    q, span = _sets()["lattice clusters"]
    good = _roundtrip(q, np.zeros((0, 3)), span)
    refused = 0
    for trial in range(200):
        data = bytearray(good)
        if trial % 2:
            data = data[: rng.integers(1, len(data))]  # truncated
        else:
            for _ in range(3):
                data[rng.integers(0, len(data))] ^= 1 << int(rng.integers(0, 8))
        try:
            got = _decode_raw(bytes(data), len(q), np.zeros((0, 3)), span)
        except StreamCorruptError:
            refused += 1
            continue
        # what decodes is a set of distinct points in the box
        assert len(np.unique(got, axis=0)) == len(q) and got.min() >= 0 and np.all(got <= np.asarray(span))
    assert refused > 100


def test_claimed_count_beyond_the_box_is_refused():
    enc = RangeEncoder()
    encode_kdbox(enc, np.array([[0, 0, 0], [1, 1, 1]]), np.zeros((0, 3), dtype=np.int64), (1, 1, 1))
    with pytest.raises(StreamCorruptError):
        _decode_raw(enc.finish(), 9, np.zeros((0, 3)), (1, 1, 1))  # 9 points in a box of 8


@pytest.mark.parametrize("step", [1, (3, 1, 5)])
def test_streams_in_mode_6(step):
    h = synthetic_3d(51, n=120, size=12, n_levels=3, step=step)
    data = encode(h, rebuild="test-alpha3d", modes=["kdbox"])
    assert {p[0] for p in parse_stream(data).layers} == {6} and data[9] == 3  # format 1.3
    assert_same_hierarchy(decode(data), canonical_hierarchy(h))
    auto = encode(h, rebuild="test-alpha3d")
    assert_same_hierarchy(decode(auto), canonical_hierarchy(h))
    assert len(auto) <= len(data)
    if step != 1:  # the sub-lattice: mode 6 wins its layers, a 1.3 stream
        assert 6 in {p[0] for p in parse_stream(auto).layers}


def test_streams_without_mode_6_keep_their_minor():
    h = synthetic_3d(52, n=80, size=24, n_levels=2)
    data = encode(h, rebuild="test-alpha3d", modes=["kd", "morton", "children"])
    assert data[9] == 0
