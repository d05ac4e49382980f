"""The hand-written range coder and the position coders: round trips, limits, near-entropy sizes."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hdmesh.codec.coders.children import decode_children, encode_children
from hdmesh.codec.coders.kdtrie import decode_kd_set, encode_kd_set
from hdmesh.codec.coders.lattice import _point_in_tri, _rank_in_tri, _tri_counts
from hdmesh.codec.coders.points import box_bits, decode_point_set, encode_point_set, morton_keys
from hdmesh.codec.rangecoder import BitModel, RangeDecoder, RangeEncoder, UIntModel, unzigzag, zigzag
from hdmesh.errors import StreamCorruptError


@settings(max_examples=80)
@given(st.lists(st.tuples(st.integers(0, 3), st.integers(0, 2**63 - 1) | st.integers(0, 40)), max_size=60),
       st.lists(st.integers(0, 1), max_size=60))
def test_round_trip_any_values(pairs, bits):
    ctx = np.array([c for c, _ in pairs], dtype=np.int64)
    vals = np.array([v for _, v in pairs], dtype=np.int64)
    enc = RangeEncoder()
    enc.encode_uints(UIntModel(4), ctx, vals)
    enc.encode_bits(BitModel(1), np.zeros(len(bits), dtype=np.int64), bits)
    enc.encode_sints(UIntModel(4), ctx, -vals // 3)
    data = enc.finish()
    dec = RangeDecoder(data)
    assert dec.decode_uints(UIntModel(4), ctx).tolist() == vals.tolist()
    assert dec.decode_bits(BitModel(1), np.zeros(len(bits), dtype=np.int64)).tolist() == list(bits)
    assert dec.decode_sints(UIntModel(4), ctx).tolist() == (-vals // 3).tolist()
    assert dec.overrun <= 4


def test_long_runs_and_carries():
    """Highly skewed bits drive long 0xFF runs and carries through them."""
    rng = np.random.default_rng(5)
    for p in (0.001, 0.5, 0.999):
        bits = (rng.random(200_000) < p).astype(np.int64)
        enc = RangeEncoder()
        enc.encode_bits(BitModel(1), np.zeros(len(bits), dtype=np.int64), bits)
        data = enc.finish()
        dec = RangeDecoder(data)
        assert np.array_equal(dec.decode_bits(BitModel(1), np.zeros(len(bits), dtype=np.int64)), bits)
        # 1 bit a bit when balanced; skewed bits cost little (the 11-bit probabilities with
        # adaptation shift 4 floor the cost at about 0.01 bit)
        assert len(data) * 8 <= len(bits) * (1.03 if p == 0.5 else 0.04)


def test_close_to_entropy_for_geometric_values():
    rng = np.random.default_rng(6)
    vals = rng.geometric(0.05, 100_000) - 1
    enc = RangeEncoder()
    enc.encode_uints(UIntModel(1), np.zeros(len(vals), dtype=np.int64), vals)
    bits = 8 * len(enc.finish()) / len(vals)
    p = 0.05
    entropy = (-(1 - p) * np.log2(1 - p) - p * np.log2(p)) / p
    assert entropy < bits < entropy * 1.05


def test_exhausted_data_is_an_error_not_a_hang():
    enc = RangeEncoder()
    enc.encode_uints(UIntModel(1), np.zeros(1000, dtype=np.int64), np.arange(1000) * 977)
    data = enc.finish()
    with pytest.raises(StreamCorruptError, match="ended"):
        RangeDecoder(data[:20]).decode_uints(UIntModel(1), np.zeros(1000, dtype=np.int64))


def test_bad_arguments():
    enc = RangeEncoder()
    with pytest.raises(ValueError):
        enc.encode_uints(UIntModel(1), [0], [-1])
    with pytest.raises(ValueError):
        enc.encode_uints(UIntModel(1), [1], [0])
    with pytest.raises(ValueError):
        enc.encode_bits(BitModel(1), [0], [2])
    enc.finish()
    with pytest.raises(RuntimeError):
        enc.finish()


def test_zigzag():
    v = np.array([0, -1, 1, -2, 2, -(2**40), 2**40])
    assert zigzag(v).tolist()[:5] == [0, 1, 2, 3, 4]
    assert unzigzag(zigzag(v)).tolist() == v.tolist()


@pytest.mark.parametrize("d", [2, 3])
def test_point_set_coders_round_trip(d):
    rng = np.random.default_rng(7 + d)
    span = np.array([300, 200, 100][:d])
    q = np.unique(rng.integers(0, span + 1, size=(500, d)), axis=0)
    ref = np.unique(rng.integers(0, span + 1, size=(200, d)), axis=0)
    bits = box_bits(span)
    for name in ("morton", "kd", "children"):
        enc = RangeEncoder()
        if name == "morton":
            encode_point_set(enc, q, bits)
        elif name == "kd":
            encode_kd_set(enc, q, ref, bits)
        else:
            new = q[~np.isin(morton_keys(q, bits), morton_keys(ref, bits))]
            encode_children(enc, ref, new)
        dec = RangeDecoder(enc.finish())
        if name == "morton":
            back = decode_point_set(dec, len(q), d, bits, span)
            want = q
        elif name == "kd":
            back = decode_kd_set(dec, len(q), ref, d, bits, span)
            want = q
        else:
            back, _ = decode_children(dec, ref, len(new), span)
            want = new
        assert sorted(map(tuple, back.tolist())) == sorted(map(tuple, want.tolist())), name


def test_triangle_lattice_counts_against_brute_force():
    from hdmesh import delaunay2d

    rng = np.random.default_rng(8)
    q = np.unique(rng.integers(0, 40, size=(30, 2)), axis=0)
    tri = np.asarray(delaunay2d(q))
    for r2 in (1, 4, 13):
        slots = np.zeros(len(tri), dtype=np.int64)
        _tri_counts(q, tri, r2, slots)
        X, Y = np.meshgrid(np.arange(41), np.arange(41), indexing="ij")
        X, Y = X.ravel(), Y.ravel()
        for t, (a, b, c) in enumerate(q[tri]):
            o = lambda u, v: (v[0] - u[0]) * (Y - u[1]) - (v[1] - u[1]) * (X - u[0])  # noqa: E731
            inside = (o(a, b) >= 0) & (o(b, c) >= 0) & (o(c, a) >= 0)
            far = np.ones_like(inside)
            for v in (a, b, c):
                far &= (X - v[0]) ** 2 + (Y - v[1]) ** 2 >= r2
            assert slots[t] == int(np.count_nonzero(inside & far))
            out = np.zeros(2, dtype=np.int64)
            for k in range(slots[t]):
                assert _point_in_tri(q, *tri[t], r2, k, out)
                assert _rank_in_tri(q, *tri[t], r2, out[0], out[1]) == k
