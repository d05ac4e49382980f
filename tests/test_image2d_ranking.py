"""The compiled node-selection and level passes against the plain forms they replace (issue 16).

Each fast pass must give exactly what the slower, obvious form gives: the SUSAN sums bit for bit, the
corner peaks, the candidate orders (lexsort), the spaced selection (bucket grid), the interior
independent set (the cost-order greedy walk) and the local Lawson assembly (the whole-level one).
"""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from hdmesh.geometry.independent import greedy_independent, greedy_independent_by_rank
from hdmesh.geometry.pointgrid import select_spaced, select_spaced_pixels, spacing_offsets
from hdmesh.geometry.tables2d import triangle_adjacency
from hdmesh.image2d.ranking import (ascending_order, corner_peaks, descending_order, edge_candidates, radix_order,
                                   raster_order)
from hdmesh.image2d.saliency import SUSAN_OFFSETS, susan_corners, susan_usan


@njit
def _usan_lut_per_pixel(pad, lut, span, offsets):
    """The per-pixel loop the row loops replaced (the same numba arithmetic, offsets in order)."""
    h = pad.shape[0] - 6
    w = pad.shape[1] - 6
    out = np.zeros((h, w), dtype=np.float64)
    for y in range(h):
        for x in range(w):
            c0 = pad[y + 3, x + 3]
            acc = 0.0
            for k in range(offsets.shape[0]):
                acc += lut[pad[y + 3 + offsets[k, 0], x + 3 + offsets[k, 1]] - c0 + span]
            out[y, x] = acc
    return out


@njit
def _usan_float_per_pixel(pad, t, offsets):
    h = pad.shape[0] - 6
    w = pad.shape[1] - 6
    out = np.zeros((h, w), dtype=np.float64)
    for y in range(h):
        for x in range(w):
            c0 = pad[y + 3, x + 3]
            acc = 0.0
            for k in range(offsets.shape[0]):
                d = (pad[y + 3 + offsets[k, 0], x + 3 + offsets[k, 1]] - c0) / t
                acc += np.exp(-(d ** 6))
            out[y, x] = acc
    return out


def _usan_per_pixel(a, t):
    pad = np.pad(a, 3, mode="edge")
    if np.all(a == np.round(a)):
        span = int(a.max() - a.min())
        lut = np.exp(-((np.arange(-span, span + 1, dtype=np.float64) / t) ** 6))
        return _usan_lut_per_pixel(pad.astype(np.int64), lut, span, SUSAN_OFFSETS)
    return _usan_float_per_pixel(pad, float(t), SUSAN_OFFSETS)


@pytest.mark.parametrize("integral", [True, False])
def test_usan_rows_equal_per_pixel_sums_bit_for_bit(integral):
    rng = np.random.default_rng(3)
    a = rng.integers(0, 256, (13, 17)).astype(np.float64)
    if not integral:
        a = a + rng.random(a.shape)
    assert np.array_equal(susan_usan(a, t=20.0), _usan_per_pixel(a, 20.0))


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("d", [0, 1, 2, 3])
def test_corner_peaks_equal_susan_corners_inside(seed, d):
    rng = np.random.default_rng(seed)
    h, w = 23, 31
    r = rng.integers(0, 4, (h, w)).astype(np.float64)  # few values: plateaus everywhere
    r[rng.random((h, w)) < 0.3] = 0.0
    inside = rng.random((h, w)) < 0.8
    ref = susan_corners(np.where(inside, r, 0.0), min_distance=d)
    got = corner_peaks(r, inside, d)
    got = got[np.lexsort((got, -r.ravel()[got]))]
    assert np.array_equal(np.column_stack([got % w, got // w]), ref.reshape(-1, 2))


@pytest.mark.parametrize("n,distinct", [(10, 3), (70_000, 5), (70_000, 60_000), (200_000, 200_000)])
def test_orders_equal_lexsort(n, distinct):
    rng = np.random.default_rng(n + distinct)
    vals = rng.integers(0, distinct, n) / 7.0
    vals[::13] = -0.0
    assert np.array_equal(descending_order(vals), np.lexsort((np.arange(n), -vals)))
    signed = vals - vals.mean()
    assert np.array_equal(ascending_order(signed), np.lexsort((np.arange(n), signed)))
    xy = rng.integers(-5, 300, (n, 2))
    assert np.array_equal(raster_order(xy), np.lexsort((xy[:, 0], xy[:, 1])))
    keys = rng.integers(0, 2**62, n)
    assert np.array_equal(radix_order(keys.view(np.uint64)), np.argsort(keys, kind="stable"))


@pytest.mark.parametrize("seed", range(3))
def test_edge_candidates_equal_the_lexsort_of_non_corners(seed):
    rng = np.random.default_rng(seed)
    h, w = 300, 280  # > 2^16 pixels: the distinct-key path
    inside = rng.random((h, w)) < 0.7
    energy = rng.integers(0, 50, (h, w)) / 3.0
    energy[rng.random((h, w)) < 0.05] = -0.0
    corners = np.sort(rng.choice(np.flatnonzero(inside), 40, replace=False))
    flat = np.flatnonzero(inside)
    rest = flat[~np.isin(flat, corners)]
    ref = rest[np.lexsort((rest, -energy.ravel()[rest]))]
    assert np.array_equal(edge_candidates(inside, corners, energy), ref)
    energy[0, 0] = -1.0
    inside[0, 0] = True
    with pytest.raises(ValueError):
        edge_candidates(inside, corners, energy)


def test_ascending_order_with_nan_is_lexsorts():
    v = np.array([1.0, np.nan, -1.0, 1.0, np.nan, 0.0])
    assert np.array_equal(ascending_order(v), np.lexsort((np.arange(6), v)))


@pytest.mark.parametrize("spacing", [1.0, 1.3, 2.0, 2.5, 3.7])
def test_spaced_pixels_equal_bucket_grid(spacing):
    rng = np.random.default_rng(int(spacing * 10))
    w, h = 60, 45
    ranked = rng.permutation(w * h)[:2000]
    cand = np.column_stack([ranked % w, ranked // w]).astype(np.int64)
    fixed = np.column_stack([rng.integers(0, w, 40), rng.integers(0, h, 40)]).astype(np.int64)
    fixed[0] = [0, 0]
    fixed[1] = [w - 1, h - 1]
    off = spacing_offsets(spacing)
    for count in (10**6, 50):
        ref = select_spaced(cand, fixed, spacing, count, w, h)
        got = select_spaced_pixels(ranked.astype(np.int64), fixed, off, count, w, h)
        assert np.array_equal(got, ref)


@pytest.mark.parametrize("seed", range(5))
def test_greedy_by_rank_equals_cost_order_walk(seed):
    from hdmesh.kernel import delaunay2d

    rng = np.random.default_rng(seed)
    pts = np.unique(rng.integers(0, 60, (400, 2)), axis=0)
    tri = delaunay2d(pts)
    n = len(pts)
    indptr, indices = triangle_adjacency(tri, n, np.zeros(0, np.int64), np.zeros(0, np.int64))
    # a Delaunay triangulation's hull edges appear once: symmetrize as the levels' loops do
    pairs = {(a, b) for a in range(n) for b in indices[indptr[a]:indptr[a + 1]]}
    pairs |= {(b, a) for a, b in pairs}
    rows = sorted(pairs)
    indptr = np.searchsorted([a for a, _ in rows], np.arange(n + 1)).astype(np.int64)
    indices = np.array([b for _, b in rows], dtype=np.int64)
    cost = rng.integers(0, 20, n).astype(np.float64)  # ties by id
    order = np.lexsort((np.arange(n), cost)).astype(np.int64)
    rank = np.empty(n, dtype=np.int64)
    rank[order] = np.arange(n)
    eligible = rng.random(n) < 0.8
    marked = rng.random(n) < 0.1
    ref = np.sort(greedy_independent(order, eligible, indptr, indices, marked.copy(), -1))
    got = greedy_independent_by_rank(rank, np.flatnonzero(eligible & ~marked), indptr, indices)
    assert np.array_equal(got, ref)


def test_local_lawson_assembly_equals_whole_level():
    """assemble_near_seeds (+ merge_kept_rows) gives assemble_level's rows on a level spoiled by flips."""
    from hdmesh.kernel import delaunay2d
    from hdmesh.kernel.canonical import canonical_simplices
    from hdmesh.kernel.cdt_removal import assemble_level, assemble_near_seeds, merge_kept_rows, merge_rows

    rng = np.random.default_rng(7)
    pts = np.unique(rng.integers(0, 200, (3000, 2)), axis=0)
    n = len(pts)
    xs, ys = np.ascontiguousarray(pts[:, 0]), np.ascontiguousarray(pts[:, 1])
    good = canonical_simplices(delaunay2d(pts))
    # spoil the Delaunay property near a few triangles: flip some interior edges, then ask for repair
    t = good.copy()
    flipped = 0
    for a in rng.permutation(len(t))[:40]:
        for b in range(len(t)):
            if b == a:
                continue
            common = set(t[a].tolist()) & set(t[b].tolist())
            if len(common) == 2:
                u, w = [x for x in t[a] if x in common]
                c = [x for x in t[a] if x not in common][0]
                d = [x for x in t[b] if x not in common][0]
                i = t[a].tolist().index(c)
                u, w = t[a][(i + 1) % 3], t[a][(i + 2) % 3]
                ox = lambda p, q, r: (xs[q] - xs[p]) * (ys[r] - ys[p]) - (ys[q] - ys[p]) * (xs[r] - xs[p])
                if ox(c, u, d) > 0 and ox(d, w, c) > 0:
                    t[a] = [c, u, d]
                    t[b] = [d, w, c]
                    flipped += 1
                break
    assert flipped > 5
    spoiled = canonical_simplices(t)
    changed = ~(spoiled[:, None, :] == good[None, :, :]).all(axis=2).any(axis=1)
    keep = ~changed
    extra = np.ascontiguousarray(spoiled[changed])
    seed = np.ones(len(extra), dtype=np.bool_)
    nxt = -np.ones(n, dtype=np.int64)
    clean, ckeys, drows, dkeys, flips = assemble_level(spoiled, keep, extra, seed, nxt, xs, ys, n)
    o = np.argsort(dkeys)
    ref = merge_rows(clean, ckeys, drows[o], dkeys[o])
    assert flips > 0 and np.array_equal(ref, good)
    keep2, drows, dkeys, flips2 = assemble_near_seeds(spoiled, keep, extra, seed, nxt, xs, ys, n)
    assert flips2 > 0  # (-2 would mean: a flip left the rows near the seeds, the caller falls back)
    o = np.argsort(dkeys)
    out = np.empty((np.count_nonzero(keep2) + len(dkeys), 3), dtype=np.int64)
    assert merge_kept_rows(spoiled, keep2, n, drows[o], dkeys[o], out) == len(out)
    assert np.array_equal(out, good)


def test_susan_where_computes_the_same_values_in_the_row_spans():
    from hdmesh.image2d.saliency import susan_response

    rng = np.random.default_rng(11)
    a = rng.integers(0, 256, (40, 50)).astype(np.float64)
    where = np.zeros(a.shape, dtype=bool)
    where[5:30, 10:20] = True
    where[12, 35] = True
    full = susan_response(a)
    part = susan_response(a, where=where)
    assert np.array_equal(part[5:30, 10:20], full[5:30, 10:20])
    assert np.array_equal(part[12, 10:36], full[12, 10:36])  # the row span runs to its last True column
    assert not part[:5].any() and not part[30:].any() and not part[20, 20:].any()


@pytest.mark.parametrize("n,cell", [(0, 4), (7, 100), (3000, 3), (50000, 4)])
def test_point_grid_buckets_equal_stable_argsort(n, cell):
    from hdmesh.geometry.pointgrid import PointGrid

    pts = np.random.default_rng(n).integers(-50, 400, (n, 2))
    g = PointGrid(pts, cell)
    cid = ((pts[:, 1] - g.y0) // g.cell) * g.nx + (pts[:, 0] - g.x0) // g.cell
    order = np.argsort(cid, kind="stable")
    assert np.array_equal(g.order, order)
    assert np.array_equal(g.start, np.searchsorted(cid[order], np.arange(g.nx * g.ny + 1)))
