"""The 2D codec's fast paths at 10^5 nodes (docs/stream.md, "The 2D codec at 10^5 nodes") against the paths
they stand in for: the slot count's block (r2min <= 4) and disc (r2min <= 64) paths against the column path
on random, thin, close-cornered, clockwise, degenerate and wide triangles; the level cut's hull shortcut
against the parity walk and a from-scratch build; the range coder's local-state run against the per-bit
coder; capacity reservations against growth."""

import numpy as np
import pytest
from numba import njit

from hdmesh import constrained_delaunay2d
from hdmesh.codec.coders import slots as S
from hdmesh.codec.rangecoder import RangeEncoder, UIntModel, _enc_uint
from hdmesh.kernel import cdt as C
from hdmesh.kernel import incremental2d as I
from hdmesh.mesh import canonical_simplices


@njit(cache=True)
def _column_slots(P, tri, r2min, out):
    """The column path alone (what the fast paths must reproduce)."""
    h = S._isqrt(r2min - 1) if r2min >= 1 else -1
    hh = S._half_heights(r2min, h)
    for t in range(tri.shape[0]):
        out[t] = S._tri_slot(P, tri[t, 0], tri[t, 1], tri[t, 2], r2min, h, hh)


@pytest.mark.parametrize("spread", [4, 7, 12, 40, 300, 8190, 8200, 30000])
def test_slot_fast_paths_equal_the_column_path(spread):
    rng = np.random.default_rng(spread)
    for trial in range(6):
        P = rng.integers(0, spread, size=(80, 2)).astype(np.int64)
        if trial % 3 == 0:
            P[:40] = P[:40] // 2 * 2  # collinear rows, close corners, thin triangles
        tri = rng.integers(0, 80, size=(500, 3)).astype(np.int64)  # either orientation, some degenerate
        for r2 in list(range(0, 19)) + [24, 25, 26, 49, 63, 64, 65, 100, 1000]:
            ref, seq, par = (np.zeros(len(tri), np.int64) for _ in range(3))
            _column_slots(P, tri, r2, ref)
            S._tri_slots_seq(P, tri, r2, seq)
            S._tri_slots_par(P, tri, r2, par, min_chunk=7)  # several chunks: threads
            assert np.array_equal(seq, ref), (spread, r2)
            assert np.array_equal(par, ref), (spread, r2)


def test_block_tables_are_the_disc():
    for r2 in (1, 2, 3, 4):
        disc, dup, pc = S._block_tables(r2)
        dx, dy = S._disc_offsets(r2)
        assert bin(disc).count("1") == len(dx)
        assert all(pc[v] == bin(v).count("1") for v in range(512))


def _grid_with_frame(g, jitter, seed):
    rng = np.random.default_rng(seed)
    x, y = np.meshgrid(np.arange(g), np.arange(g), indexing="ij")
    border = ((x == 0) | (y == 0) | (x == g - 1) | (y == g - 1)).ravel()
    p = np.column_stack([x.ravel() * 4, y.ravel() * 4]).astype(np.int64)
    p[~border] += rng.integers(-jitter, jitter + 1, size=(int((~border).sum()), 2))
    b = np.flatnonzero(border)
    loop = b[np.argsort(np.arctan2(p[b, 1] - p[b, 1].mean(), p[b, 0] - p[b, 0].mean()))]
    return p, loop


@pytest.mark.parametrize("hull", [True, False])
def test_level_cut_with_and_without_the_hull_shortcut(hull):
    """A frame loop (the hull: the shortcut) and a loop inside it (the walk); both equal a from-scratch CDT,
    and the shortcut's parities equal the walk's."""
    p, loop = _grid_with_frame(18, 1, 3)
    if not hull:  # drop one frame corner: the loop is then not every hull edge
        loop = loop[loop != np.flatnonzero((p[:, 0] == 0) & (p[:, 1] == 0))[0]]
    order = np.random.default_rng(0).permutation(len(p))
    inc = I.IncrementalCDT(capacity=len(p))
    inc.add(p[order[:100]])
    inc.add(p[order[100:]])
    ids = np.empty(len(p), np.int64)
    ids[order] = np.arange(len(p))
    got = inc.level([ids[loop]])
    ref = canonical_simplices(np.asarray(constrained_delaunay2d(p[order], np.column_stack([ids[loop], np.roll(ids[loop], -1)]))))
    assert np.array_equal(got, ref)
    seg = inc.to_internal[np.column_stack([ids[loop], np.roll(ids[loop], -1)])]
    status, tc, *_ = C.insert_segments(inc.xs, inc.ys, inc.tv[:inc.ntri].copy(), inc.tn[:inc.ntri].copy(), inc.ntri, seg)
    assert status == C.OK
    walk = I._parities(inc.tv, inc.tn, tc, inc.ntri, len(seg) + 1)  # a count no hull has: the walk
    assert np.array_equal(I._parities(inc.tv, inc.tn, tc, inc.ntri, len(seg)), walk)


def test_reserve_and_growth_give_the_same_triangulation():
    p, loop = _grid_with_frame(12, 1, 5)
    a, b = I.IncrementalCDT(), I.IncrementalCDT(capacity=10 * len(p))
    for inc in (a, b):
        for part in np.array_split(np.arange(len(p)), 4):
            inc.add(p[part])
    assert np.array_equal(a.level([loop]), b.level([loop]))
    assert np.array_equal(a.level([loop], keep=False), b.level([loop], keep=False))


def test_range_coder_run_equals_the_per_value_coder():
    rng = np.random.default_rng(2)
    vals = np.concatenate([rng.integers(0, 3, 5000), rng.integers(0, 1 << 40, 300), [0, 1, (1 << 62) + 7]])
    ctx = rng.integers(0, 5, len(vals))
    enc = RangeEncoder()
    enc.encode_uints(UIntModel(5), ctx, vals)
    ref = RangeEncoder()
    probs = UIntModel(5).probs
    for c, v in zip(ctx, vals):
        if ref._st[4] + 300 > len(ref._out):
            ref._grow()
        _enc_uint(ref._st, ref._out, probs, int(c), int(v))
    assert enc.finish() == ref.finish()


@pytest.mark.parametrize("r2", [0, 1, 2, 4, 5, 9, 13, 40])
def test_tabled_and_enumerated_rank_search_equal_the_scan(r2):
    """_rank_in_tri_tab / _point_in_tri_tab (the enumeration below 200 box points, the tabled scan, the
    binary search) against the column scans, every lattice point of each box and one past it."""
    from hdmesh.codec.coders import lattice as L

    rng = np.random.default_rng(40 + r2)
    h = L._isqrt(r2 - 1) if r2 >= 1 else -1
    hh = S._half_heights(r2, h)
    for k in range(60):
        P = rng.integers(0, [6, 12, 20, 40, 120][k % 5], size=(3, 2)).astype(np.int64)
        n = 0
        for x in range(P[:, 0].min() - 1, P[:, 0].max() + 2):
            for y in range(P[:, 1].min() - 1, P[:, 1].max() + 2):
                ref = L._rank_in_tri(P, 0, 1, 2, r2, x, y)
                assert S._rank_in_tri_tab(P, 0, 1, 2, r2, x, y, h, hh) == ref
                n += ref >= 0
        for rank in range(n + 2):
            a, b = np.zeros(2, np.int64), np.zeros(2, np.int64)
            assert L._point_in_tri(P, 0, 1, 2, r2, rank, a) == S._point_in_tri_tab(P, 0, 1, 2, r2, rank, b, h, hh)
            assert np.array_equal(a, b)
