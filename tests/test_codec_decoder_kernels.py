"""The decoder's compiled per-layer paths (docs/stream.md, "Decoding small objects") against the numpy /
column-scan references they replace: the same values on random and degenerate inputs, the same errors in
the same order, and whole hierarchies with dozens of loops, holes and grid (cocircular) nodes decoding to
the encoder's meshes and to the from-scratch rebuild."""

import numpy as np
import pytest
from scipy import ndimage

from hdmesh.codec import canonical_hierarchy, decode_stream, encode
from hdmesh.codec.coders import chains
from hdmesh.codec.coders import lattice as L
from hdmesh.codec.coders import slots as S
from hdmesh.codec.coders.points import morton_keys, morton_points
from hdmesh.codec.layer_nodes import (
    _merge_numpy,
    lex_keys,
    merge_new_nodes,
    refine_loops,
    refined_loops,
)
from hdmesh.codec.levels import rebuild_only
from hdmesh.codec.rangecoder import RangeDecoder, RangeEncoder
from hdmesh.errors import StreamCorruptError
from hdmesh.kernel.incremental2d import IncrementalCDT, loop_segments
from hdmesh.mesh import canonical_simplices


def _triangles(rng, n, spread):
    """Random CCW, CW and degenerate (collinear) triangles over a few shared corners."""
    P = rng.integers(-spread, spread + 1, size=(3 * n, 2)).astype(np.int64)
    P[3 * (n // 4):3 * (n // 4) + 3] = [[0, 0], [2, 2], [5, 5]]  # collinear
    tri = np.arange(3 * n, dtype=np.int64).reshape(n, 3)
    return P, tri


def _orient(P, tri):
    a, b, c = P[tri[:, 0]], P[tri[:, 1]], P[tri[:, 2]]
    return (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])


@pytest.mark.parametrize("r2", [1, 2, 5, 13, 50, 400, (1 << 24) + 5])
def test_slot_loops_equal_the_column_scan(r2):
    """Serial and parallel loops agree everywhere (CW and degenerate triangles too); on CCW triangles
    both equal the column scan; above the half-height table's size (r2 > 4096^2) the square-root path."""
    rng = np.random.default_rng(r2)
    P, tri = _triangles(rng, 300, 40 if r2 < 1 << 20 else 9000)
    cw = _orient(P, tri) < 0
    tri[cw] = tri[cw][:, [0, 2, 1]]   # most CCW ...
    tri[:20] = tri[:20][:, [0, 2, 1]]  # ... some CW on purpose
    seq, par = np.zeros(len(tri), np.int64), np.zeros(len(tri), np.int64)
    S._tri_slots_seq(P, tri, r2, seq)
    S._tri_slots_par(P, tri, r2, par, min_chunk=7)  # several chunks: threads
    assert np.array_equal(seq, par)
    o = _orient(P, tri)
    assert np.all(seq[o == 0] == 0)
    if r2 < 1 << 20:  # the scan is O(area): small triangles only
        ref = np.zeros(len(tri), np.int64)
        L._tri_counts(P, tri, r2, ref)
        assert np.array_equal(seq[o > 0], ref[o > 0])


def test_half_heights_are_the_square_roots():
    for r2 in (1, 2, 3, 13, 101, 4097 ** 2):
        h = L._isqrt(r2 - 1)
        hh = S._half_heights(r2, h)
        if h > S._HH_MAX:
            assert len(hh) == 0
            continue
        assert [int(v) for v in hh] == [int(np.floor(np.sqrt(r2 - 1 - k * k) + 1e-9)) for k in range(h + 1)]


@pytest.mark.parametrize("r2", [1, 4, 13, 40])
def test_table_point_search_equals_the_scan(r2):
    rng = np.random.default_rng(7 + r2)
    for k in range(40):
        P = rng.integers(0, 30 if k % 4 else 110, size=(3, 2)).astype(np.int64)  # some wider than the scan's 64
        if (P[1, 0] - P[0, 0]) * (P[2, 1] - P[0, 1]) - (P[1, 1] - P[0, 1]) * (P[2, 0] - P[0, 0]) <= 0:
            P[[1, 2]] = P[[2, 1]]
        n = np.zeros(1, np.int64)
        L._tri_counts(P, np.array([[0, 1, 2]]), r2, n)
        h = L._isqrt(r2 - 1)
        hh = S._half_heights(r2, h)
        for rank in range(int(n[0]) + 2):  # past the last rank: both say there is none
            a, b = np.zeros(2, np.int64), np.zeros(2, np.int64)
            assert L._point_in_tri(P, 0, 1, 2, r2, rank, a) == S._point_in_tri_tab(P, 0, 1, 2, r2, rank, b, h, hh)
            assert np.array_equal(a, b)


def test_morton_kernels_equal_the_bit_loops():
    rng = np.random.default_rng(0)
    for d, bits in ((2, 1), (2, 13), (2, 31), (3, 21), (3, 11)):
        q = rng.integers(0, 1 << bits, size=(500, d))
        ref = np.zeros(len(q), np.int64)
        for b in range(bits):
            for a in range(d):
                ref |= ((q[:, a] >> b) & 1) << (b * d + a)
        assert np.array_equal(morton_keys(q, bits), ref)
        assert np.array_equal(morton_points(ref, d, bits), q)


def test_node_merge_equals_numpy():
    rng = np.random.default_rng(3)
    bits = 9
    for trial in range(30):
        old = np.unique(rng.integers(0, 1 << bits, size=(rng.integers(0, 200), 2)), axis=0)
        rng.shuffle(old)
        new = rng.integers(0, 1 << bits, size=(rng.integers(1, 120), 2))
        new = np.concatenate([new, new[: rng.integers(0, 10)]])  # repeated rows (loop + interior)
        keys = np.sort(lex_keys(old, bits))
        n_new = len(np.unique(new, axis=0))
        clash = len(old) and (np.unique(np.concatenate([old, np.unique(new, axis=0)]), axis=0).shape[0]
                              < len(old) + n_new)
        for n_claim in (n_new, n_new + 1):
            outs = []
            for fn in (merge_new_nodes, _merge_numpy):
                try:
                    outs.append(fn(old, keys, new, n_claim, bits))
                except StreamCorruptError as exc:
                    outs.append(str(exc))
            if isinstance(outs[0], str) or isinstance(outs[1], str):
                assert outs[0] == outs[1]
                assert n_claim != n_new or clash
            else:
                for a, b in zip(outs[0], outs[1]):
                    assert np.array_equal(a, b)
                # the contract itself: new ids after the old ones, in lexicographic order of position
                ids, q, _ = outs[0]
                uniq, inv = np.unique(new, axis=0, return_inverse=True)
                assert np.array_equal(q[len(old):], uniq)
                assert np.array_equal(ids, len(old) + inv.reshape(-1))


def test_node_merge_3d_and_wide_keys():
    """Three axes and 31 bits an axis (62-bit keys): the same ids and order as a lexsort."""
    rng = np.random.default_rng(11)
    for d, bits in ((3, 20), (2, 31), (3, 5)):
        old = np.unique(rng.integers(0, 1 << bits, size=(50, d)), axis=0)
        new = np.concatenate([rng.integers(0, 1 << bits, size=(80, d)), old[:0]])
        new = np.concatenate([new, new[:7]])
        keys = np.sort(lex_keys(old, bits))
        uniq, inv = np.unique(new, axis=0, return_inverse=True)
        ids, q, merged = merge_new_nodes(old, keys, new, len(uniq), bits)
        assert np.array_equal(q[len(old):], uniq) and np.array_equal(ids, len(old) + inv.reshape(-1))
        assert np.array_equal(merged, np.sort(lex_keys(np.concatenate([old, uniq]), bits)))
        with pytest.raises(StreamCorruptError, match="coarser level"):
            merge_new_nodes(old, keys, np.concatenate([new, old[:1]]), len(uniq) + 1, bits)


def _loops(rng, n_loops, first_id=0):
    ids = rng.permutation(np.arange(first_id, first_id + 40 * n_loops))
    lens = rng.integers(3, 12, size=n_loops)
    out, s = [], 0
    for ln in lens:
        out.append(ids[s:s + ln])
        s += ln
    return out


def test_refined_loops_equal_numpy_and_errors_alike():
    rng = np.random.default_rng(5)
    for trial in range(40):
        loops = _loops(rng, int(rng.integers(1, 30)))
        m = sum(len(lp) for lp in loops)
        counts = rng.integers(0, 3, size=m) * (rng.random(m) < 0.4)
        nl = [int(x) for x in rng.integers(3, 7, size=rng.integers(0, 3))]
        loop_ids = np.arange(10_000, 10_000 + int(counts.sum()) + sum(nl))
        if trial % 5 == 4 and len(loop_ids) > 1:
            loop_ids[-1] = loop_ids[0]  # a repeated node: within one loop or across two
        try:
            ref = refined_loops(loops, counts, loop_ids, nl)
        except StreamCorruptError as exc:
            with pytest.raises(StreamCorruptError, match=str(exc)):
                refine_loops(loops, None, None, counts, loop_ids, nl)
            continue
        got = refine_loops(loops, None, None, counts, loop_ids, nl)
        assert len(got[0]) == len(ref[0])
        for a, b in zip(got[0], ref[0]):
            assert np.array_equal(a, b) and not a.flags.writeable
        assert np.array_equal(got[1], ref[1]) and np.array_equal(got[2], ref[2])
        assert got[3] == (len(np.unique(got[1])) == len(got[1]))


def test_checked_segments_equal_the_validated_ones():
    rng = np.random.default_rng(1)
    loops = _loops(rng, 9)
    n = 40 * 9
    cat = np.concatenate(loops)
    lens = np.array([len(lp) for lp in loops])
    ref = np.concatenate([np.column_stack([lp, np.roll(lp, -1)]) for lp in loops])
    assert np.array_equal(loop_segments(loops, n), ref)
    assert np.array_equal(chains._next_in_loop(lens), np.concatenate(
        [np.roll(np.arange(s, s + ln), -1) for s, ln in zip(np.cumsum(lens) - lens, lens)]))
    assert loop_segments([loops[0], loops[0][:2]], n) is None        # a loop of 2
    assert loop_segments([loops[0], loops[0][:3]], n) is None        # a node on two loops
    assert loop_segments([cat[:5] + n], n) is None                   # an id out of range


def _chains_stream(rng, lens, span):
    enc = RangeEncoder()
    out = []
    for ln in lens:
        q = np.cumsum(rng.integers(-3, 4, size=(ln, 2)), axis=0) + span // 2
        chains.encode_chain(enc, q)
        out.append(q)
    return enc.finish(), out


def test_batched_chains_equal_one_by_one():
    rng = np.random.default_rng(2)
    span = np.array([200, 150])
    lens = [int(x) for x in rng.integers(3, 40, size=25)]
    data, qs = _chains_stream(rng, lens, span)
    got = chains.decode_chains(RangeDecoder(data), lens, 2, span)
    one = [chains.decode_chain(d, ln, 2, span) for d in [RangeDecoder(data)] for ln in lens]
    for a, b, c in zip(got, one, qs):
        assert np.array_equal(a, b) and np.array_equal(a, c)
    # errors in the same order: a chain leaving the box, then the end of the data
    for bad_span, cut in ((np.array([10, 10]), len(data)), (span, 3)):
        msgs = []
        for fn in (lambda d, sp=bad_span: chains.decode_chains(d, lens, 2, sp),
                   lambda d, sp=bad_span: [chains.decode_chain(d, ln, 2, sp) for ln in lens]):
            with pytest.raises(StreamCorruptError) as exc:
                fn(RangeDecoder(data[:cut]))
            msgs.append(str(exc.value))
        assert msgs[0] == msgs[1]


def test_refinement_kernel_decodes_what_the_encoder_coded():
    rng = np.random.default_rng(9)
    span = np.array([500, 400])
    for trial in range(20):
        loops_q = [np.cumsum(rng.integers(-20, 21, size=(int(rng.integers(3, 15)), 2)), axis=0) + 200
                   for _ in range(int(rng.integers(1, 8)))]
        a, b, _ = chains.loop_segments(loops_q)
        counts = rng.integers(0, 4, size=len(a)) * (rng.random(len(a)) < 0.5)
        _, pred = chains._interpolate(a, b, counts)
        ins = pred + rng.integers(-5, 6, size=pred.shape)
        enc = RangeEncoder()
        chains.encode_loop_refinement(enc, loops_q, counts, ins)
        data = enc.finish()
        c2, q2 = chains.decode_loop_refinement(RangeDecoder(data), loops_q, int(counts.sum()), span)
        assert np.array_equal(c2, counts) and np.array_equal(q2, ins)
        if counts.sum():
            with pytest.raises(StreamCorruptError, match="more boundary nodes"):
                chains.decode_loop_refinement(RangeDecoder(data), loops_q, int(counts.sum()) - 1, span)


def test_checked_level_cut_equals_the_checked_one_on_a_grid():
    g = 12
    x, y = np.meshgrid(np.arange(g), np.arange(g), indexing="ij")
    q = np.column_stack([x.ravel() * 3, y.ravel() * 3])  # cocircular everywhere
    outer = [i * g for i in range(g)] + [(g - 1) * g + j for j in range(1, g)] + \
        [i * g + g - 1 for i in range(g - 2, -1, -1)] + [j for j in range(g - 2, 0, -1)]
    hole = [i * g + 4 for i in range(4, 8)] + [7 * g + j for j in range(5, 8)] + \
        [i * g + 7 for i in range(6, 3, -1)] + [4 * g + j for j in range(6, 4, -1)]  # every node on it
    loops = [np.array(outer), np.array(hole)]
    ref = IncrementalCDT()
    ref.add(q)
    a = ref.level(loops)
    cat = np.concatenate(loops)
    b = ref.level(loops, checked=(cat, np.array([len(lp) for lp in loops])))
    seg = np.concatenate([np.column_stack([lp, np.roll(lp, -1)]) for lp in loops])
    from hdmesh import constrained_delaunay2d

    c = canonical_simplices(np.asarray(constrained_delaunay2d(q, seg)))
    assert np.array_equal(a, b) and np.array_equal(a, c)


@pytest.mark.parametrize("modes", [None, ["triangles"]])
def test_dozens_of_loops_decode_to_the_encoders_meshes(modes):
    """A coins-like plane (many components, one with a hole) on the built-in cdt2d: every level equals the
    encoder's mesh and the rebuild-every-level reference."""
    from hdmesh.image2d.hierarchy import mesh2d

    yy, xx = np.mgrid[:90, :120]
    m = np.zeros((90, 120), bool)
    for k, (cy, cx) in enumerate([(12 + 22 * i, 14 + 23 * j) for i in range(4) for j in range(5)]):
        m |= (yy - cy) ** 2 + (xx - cx) ** 2 < (7 + k % 3) ** 2
    m[8:17, 10:19] &= ~((yy[8:17, 10:19] - 12) ** 2 + (xx[8:17, 10:19] - 14) ** 2 < 9)  # a ring
    rng = np.random.default_rng(4)
    img = ndimage.gaussian_filter(rng.random(m.shape), 2)
    img = ((img - img.min()) / np.ptp(img) * 255).astype(np.uint8)
    h = mesh2d(img, mask=m, nodes=600)
    data = encode(h, metadata="lean", modes=modes)
    ds = decode_stream(data)
    assert set(ds.level_sources) == {"incremental"}
    with rebuild_only():
        old = decode_stream(data)
    c = canonical_hierarchy(h)
    assert decode_stream(encode(h, metadata=True, modes=modes)).hierarchy == c  # levels' info included
    for a, b, r in zip(ds.hierarchy.levels, c.levels, old.hierarchy.levels):
        assert np.array_equal(a.simplices, canonical_simplices(b.simplices))
        assert np.array_equal(a.is_boundary, b.is_boundary)
        assert np.array_equal(a.simplices, r.simplices)
        assert len(a.loops) == len(b.loops) and all(np.array_equal(x, y) for x, y in zip(a.loops, r.loops))


@pytest.mark.parametrize("grid", [False, True])
def test_renumbered_continuation_equals_a_build_from_scratch(grid):
    """The base level continued from a subset's triangulation (renumbered) is the from-scratch one."""
    rng = np.random.default_rng(11)
    if grid:
        x, y = np.meshgrid(np.arange(15), np.arange(15), indexing="ij")
        q = np.column_stack([x.ravel() * 2, y.ravel() * 2])  # cocircular everywhere
    else:
        q = np.unique(rng.integers(0, 300, size=(400, 2)), axis=0)
    q = q[rng.permutation(len(q))]
    sub = rng.choice(len(q), size=len(q) // 3, replace=False)
    part = IncrementalCDT()
    part.add(q[sub])
    part.extend_renumbered(sub, q)
    full = IncrementalCDT()
    full.add(q)
    border = np.flatnonzero((q[:, 0] == q[:, 0].min()) | (q[:, 0] == q[:, 0].max())
                            | (q[:, 1] == q[:, 1].min()) | (q[:, 1] == q[:, 1].max()))
    if grid:  # the square's border, in order, as the loop
        c = q[border] - q[border].mean(axis=0)
        loop = border[np.argsort(np.arctan2(c[:, 1], c[:, 0]))]
        assert np.array_equal(part.level([loop]), full.level([loop]))
    n = len(q)
    assert part.n == full.n == n
    # the Delaunay triangulations themselves (ghosts dropped), as global triangles
    def triangles(inc):
        t = inc.tv[:inc.ntri]
        t = t[(t >= 0).all(axis=1)]
        return canonical_simplices(inc.to_global[t])

    assert np.array_equal(triangles(part), triangles(full))
    bad = IncrementalCDT()
    bad.add(q[sub])
    with pytest.raises(Exception, match="not those rows"):
        bad.extend_renumbered(np.roll(sub, 1), q)
