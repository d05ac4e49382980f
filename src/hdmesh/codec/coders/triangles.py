"""Mode 1, triangles (2D): a finer level's new node lies in a hole of the coarser Delaunay mesh
(paper 2.1: removed nodes are an independent set), away from the coarse nodes.  Per coarse triangle
the number of new nodes inside, then each one's rank among the triangle's admissible lattice points
(:mod:`hdmesh.codec.coders.lattice`).  The decoder uses the coarse level's rebuilt triangles.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hdmesh.codec.coders.lattice import (
    _isqrt,
    _rasterize,  # noqa: F401 (no longer used here: the encoder locates by tri_locate; kept for a clean merge)
    _tri_box,
)
from hdmesh.codec.coders.points import (
    N_CLASSES,
    _bitlen,
    decode_point_set,
    encode_point_set,
)
from hdmesh.codec.coders.ranks import _dec_rank, _enc_uniform, _gap_ctx
from hdmesh.codec.coders.slots import (
    PARALLEL_MIN_ITEMS,
    _half_heights,
    _point_in_tri_tab,
    _rank_in_tri_tab,
    _tri_slots,
    _tri_slots_seq,
)

# ---------------------------------------------------------------- 2D: nodes inside coarse triangles
from hdmesh.codec.rangecoder import (  # noqa: E402
    _DOVER,
    MODEL_WIDTH,
    PROB_INIT,
    UIntModel,
    _dec_uint,
    _enc_uint,
)
from hdmesh.errors import StreamCorruptError


@njit(cache=True)
def _encode_tri_ranks(st, out, P, tri, slots, counts, gap_probs, seq_tri, seq_pt, r2min, start):
    """For each (triangle, point) in order: rank among the triangle's allowed points still
    free after the earlier points of the same triangle (ranks ascending within a triangle).
    Returns the index reached (the output buffer filled up), or -1 - k if point k is not
    an allowed point of its triangle."""
    scratch = np.zeros(1, dtype=np.int32)
    h = _isqrt(r2min - 1) if r2min >= 1 else -1
    hh = _half_heights(r2min, h)
    prev_t = -1
    prev_r = -1
    if start > 0:
        prev_t = seq_tri[start - 1]
        prev_r = _rank_in_tri_tab(P, tri[prev_t, 0], tri[prev_t, 1], tri[prev_t, 2], r2min,
                                  seq_pt[start - 1, 0], seq_pt[start - 1, 1], h, hh)
    for k in range(start, seq_tri.shape[0]):
        t = seq_tri[k]
        r = _rank_in_tri_tab(P, tri[t, 0], tri[t, 1], tri[t, 2], r2min, seq_pt[k, 0], seq_pt[k, 1], h, hh)
        if r < 0:
            return -1 - k
        base = prev_r + 1 if t == prev_t else 0
        if st[4] + st[3] + 256 > out.shape[0]:
            return k
        if counts[t] == 1:
            _enc_uniform(st, out, scratch, r - base, slots[t] - base)
        else:
            _enc_uint(st, out, gap_probs, _gap_ctx(slots[t], counts[t]), r - base)
        prev_t = t
        prev_r = r
    return seq_tri.shape[0]


@njit(cache=True)
def _decode_tri_ranks(st, data, P, tri, slots, counts, gap_probs, seq_tri, out_pts, r2min, limit):
    scratch = np.zeros(1, dtype=np.int32)
    h = _isqrt(r2min - 1) if r2min >= 1 else -1
    hh = _half_heights(r2min, h)
    prev_t = -1
    prev_r = -1
    pt = np.zeros(2, dtype=np.int64)
    for k in range(seq_tri.shape[0]):
        t = seq_tri[k]
        base = prev_r + 1 if t == prev_t else 0
        r = _dec_rank(st, data, scratch, gap_probs, slots[t], counts[t], base, limit)
        if r < 0:
            return False
        if not _point_in_tri_tab(P, tri[t, 0], tri[t, 1], tri[t, 2], r2min, r, pt, h, hh):
            return False
        out_pts[k, 0] = pt[0]
        out_pts[k, 1] = pt[1]
        prev_t = t
        prev_r = r
    return True


#: triangle mode is allowed only while the coarse triangles' bounding boxes hold at most this many
#: lattice points, plus TRI_WORK_PER_NODE per coarse node (the decoder checks it before any work)
TRI_WORK_BASE = 1 << 24


TRI_WORK_PER_NODE = 1024


#: the encoder's owner map (one int32 per lattice point of the coarse box) stays below this
TRI_RASTER_MAX = 1 << 25


@njit(cache=True)
def _tri_work(P, tri):
    w = 0
    for t in range(tri.shape[0]):
        xmin, xmax, ymin, ymax = _tri_box(P, tri[t, 0], tri[t, 1], tri[t, 2])
        w += (xmax - xmin + 1) * (ymax - ymin + 1)
    return w


def _slots_of(P, tri, r2min, out):
    """:func:`hdmesh.codec.coders.slots._tri_slots`: in threads for many triangles (a previous numba
    ``prange`` team measured a loss here under load: the 10^5-node benchmark's decode 0.20-0.22 s with 2
    threads against 0.155 s with one; Python threads over nogil chunks do not spin while they wait)."""
    _tri_slots(P, tri, r2min, out)


def triangle_work(coarse_q, tri) -> int:
    """Lattice points in the triangles' bounding boxes: a bound on the triangle mode's work."""
    if len(tri) == 0:
        return 0
    return int(_tri_work(np.ascontiguousarray(coarse_q, dtype=np.int64), np.ascontiguousarray(tri, dtype=np.int64)))


def triangle_mode_allowed(coarse_q, tri) -> bool:
    return triangle_work(coarse_q, tri) <= TRI_WORK_BASE + TRI_WORK_PER_NODE * len(coarse_q)


def _nearest_d2(coarse_q, new_q):
    from scipy.spatial import cKDTree

    _, j = cKDTree(coarse_q.astype(np.float64)).query(new_q.astype(np.float64), k=1)
    return np.sum((coarse_q[np.asarray(j, dtype=np.int64)] - new_q) ** 2, axis=1)


def encode_in_triangles(enc, coarse_q, tri, new_q, bits, r2min=None, t_of=None) -> np.ndarray:
    """Code ``new_q`` by the coarse triangle holding each (2D); the rest as a Morton set.

    ``r2min``: the least squared distance from a new node to a coarse node, and ``t_of``: each new
    node's :func:`locate_in_triangles`, when the caller has them.
    Returns, for each new node (in ``new_q`` order), its triangle (-1: outside).
    """
    coarse_q = np.ascontiguousarray(coarse_q, dtype=np.int64)
    new_q = np.ascontiguousarray(new_q, dtype=np.int64)
    tri = np.ascontiguousarray(tri, dtype=np.int64)
    if r2min is None:
        r2min = int(_nearest_d2(coarse_q, new_q).min()) if len(new_q) else 1
    enc.encode_uints(UIntModel(1), [0], [r2min])
    slots = np.zeros(len(tri), dtype=np.int64)
    _slots_of(coarse_q, tri, r2min, slots)
    if t_of is None:
        from hdmesh.codec.coders.tri_locate import locate_in_triangles

        t_of = locate_in_triangles(coarse_q, tri, new_q)
    inside = t_of >= 0
    counts = np.bincount(t_of[inside], minlength=len(tri))
    live = slots > 0
    assert not np.any(counts[~live])
    enc.encode_uints(UIntModel(N_CLASSES), np.minimum(_bitlen(slots[live]), N_CLASSES - 1), counts[live])
    idx = np.flatnonzero(inside)
    if (len(tri) < 1 << 21 and 2 * bits <= 42 and len(idx)  # (triangle, x, y) packed in one int64: one sort
            and new_q[idx].min() >= 0 and new_q[idx].max() < 1 << bits):
        idx = idx[np.argsort((t_of[idx] << (2 * bits)) | (new_q[idx, 0] << bits) | new_q[idx, 1])]
    else:
        idx = idx[np.lexsort((new_q[idx, 1], new_q[idx, 0], t_of[idx]))]
    seq_tri = np.ascontiguousarray(t_of[idx])
    seq_pt = np.ascontiguousarray(new_q[idx])
    gap = UIntModel(N_CLASSES)
    k = 0
    while True:
        k = _encode_tri_ranks(enc._st, enc._out, coarse_q, tri, slots, counts, gap.probs, seq_tri, seq_pt, r2min, k)
        if k < 0:
            raise AssertionError("a new node is not an allowed point of its triangle")
        if k == len(seq_tri):
            break
        enc._grow()
    encode_point_set(enc, new_q[~inside], bits)
    return t_of


#: new nodes a thread's chunk of the point search holds (each ~0.1-0.3 us)
POINT_CHUNK_MIN = 1 << 12


def decode_in_triangles(dec, coarse_q, tri, n_new, bits, span):
    """Return ``(new_q, triangle)`` (triangle -1: coded as outside)."""
    coarse_q = np.ascontiguousarray(coarse_q, dtype=np.int64)
    tri = np.ascontiguousarray(tri, dtype=np.int64)
    if not triangle_mode_allowed(coarse_q, tri):
        raise StreamCorruptError("triangle mode used where the coarse mesh is too large for it")
    (r2min,) = dec.decode_uints(UIntModel(1), [0])
    if r2min < 1 or r2min > (1 << 54):
        raise StreamCorruptError(f"exclusion radius {r2min} out of range")
    if len(tri) < PARALLEL_MIN_ITEMS:
        # a small mesh: slots, counts and ranks in one compiled call (no Python between the steps)
        status, pts, seq_tri = _decode_small(dec._st, dec._data, coarse_q, tri, int(r2min), int(n_new),
                                             dec.OVERRUN_LIMIT)
    else:  # the slots and the points in threads, the entropy-coded counts and ranks between them
        from hdmesh.kernel.chunks import map_ranges

        slots = np.zeros(len(tri), dtype=np.int64)
        _slots_of(coarse_q, tri, int(r2min), slots)
        status, seq_tri, ranks = _decode_ranks(dec._st, dec._data, len(tri), slots, int(n_new), dec.OVERRUN_LIMIT)
        pts = np.zeros((len(seq_tri), 2), dtype=np.int64)
        if status == 0 and sum(map_ranges(lambda lo, hi: _points_of_ranks(coarse_q, tri, int(r2min), seq_tri, ranks,
                                                                            pts, lo, hi), len(seq_tri), POINT_CHUNK_MIN)):
            status = 3
    return finish_triangle_layer(dec, status, pts, seq_tri, n_new, bits, span)


def finish_triangle_layer(dec, status, pts, seq_tri, n_new, bits, span):
    """The end of a layer coded in the coarse triangles (modes 1 and 5): the compiled decode's ``status`` as
    one clear error (1 the data ended, 2 the counts exceed the layer, 3 inconsistent ranks), then the nodes
    no triangle holds (a Morton set).  Returns ``(new_q, triangle)`` (triangle -1: coded outside)."""
    if status == 1:
        dec._exhausted()
    if status == 2:
        raise StreamCorruptError("triangle counts exceed the layer's new nodes")
    if status == 3:
        raise StreamCorruptError("node ranks inside triangles are inconsistent")
    out = decode_point_set(dec, n_new - len(seq_tri), 2, bits, span)
    return np.concatenate([pts, out]), np.concatenate([seq_tri, np.full(len(out), -1, dtype=np.int64)])


@njit(cache=True)
def _decode_small(st, data, P, tri, r2min, n_new, limit):
    """The triangle mode's slots (:func:`_tri_slots_seq`), per-triangle counts (class: the slots' bit
    length, the live triangles in order) and ranks (:func:`_decode_tri_ranks`), as the Python path
    above does them step by step.  (status, points, triangle of each point); status 0 decoded, 1 the
    data ended, 2 the counts exceed ``n_new``, 3 the ranks are inconsistent."""
    slots = np.zeros(tri.shape[0], dtype=np.int64)
    _tri_slots_seq(P, tri, r2min, slots)
    return _decode_counts_ranks(st, data, P, tri, slots, r2min, n_new, limit)


@njit(cache=True)
def _decode_counts_ranks(st, data, P, tri, slots, r2min, n_new, limit):
    """:func:`_decode_small` after its slot count (``slots``, given): the per-triangle counts and ranks
    (:func:`_decode_ranks`), then each rank's point (:func:`_points_of_ranks`)."""
    none = np.zeros((0, 2), dtype=np.int64)
    status, seq_tri, ranks = _decode_ranks(st, data, tri.shape[0], slots, n_new, limit)
    if status != 0:
        return status, none, seq_tri
    pts = np.zeros((seq_tri.shape[0], 2), dtype=np.int64)
    if _points_of_ranks(P, tri, r2min, seq_tri, ranks, pts, 0, seq_tri.shape[0]) != 0:
        return 3, none, seq_tri
    return 0, pts, seq_tri


@njit(cache=True)
def _decode_ranks(st, data, nt, slots, n_new, limit):
    """The entropy-coded part of a triangle layer: each live triangle's count (class: the slots' bit length,
    triangles in order), then each new node's rank among its triangle's allowed points.  ``(status,
    triangle of each node, rank of each node)``; status 0 decoded, 1 the data ended, 2 the counts exceed
    ``n_new``, 3 a rank is inconsistent."""
    # the models' rows are set to PROB_INIT when first used, not all 33 x 4096 up front (a fresh model
    # is that value everywhere; a row nothing reads may hold anything)
    probs = np.empty((N_CLASSES, MODEL_WIDTH), dtype=np.int32)
    fresh = np.ones(N_CLASSES, dtype=np.bool_)
    full = np.zeros(nt, dtype=np.int64)
    total = 0
    big = False
    for t in range(nt):
        if slots[t] > 0:
            v = slots[t]
            nb = 0
            while v > 0:
                v >>= 1
                nb += 1
            c = min(nb, N_CLASSES - 1)
            if fresh[c]:
                probs[c, :] = PROB_INIT
                fresh[c] = False
            full[t] = _dec_uint(st, data, probs, c)
            if st[_DOVER] > limit:
                return 1, np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
            big = big or full[t] > n_new
            total += full[t]
    if big or total > n_new:
        return 2, np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    seq_tri = np.empty(total, dtype=np.int64)
    k = 0
    for t in range(nt):
        for _ in range(full[t]):
            seq_tri[k] = t
            k += 1
    gap = np.empty((N_CLASSES, MODEL_WIDTH), dtype=np.int32)
    fresh[:] = True
    for t in range(nt):  # the rows _dec_rank reads: a triangle of 2 or more nodes, its gap class
        if full[t] >= 2:
            c = _gap_ctx(slots[t], full[t])
            if fresh[c]:
                gap[c, :] = PROB_INIT
                fresh[c] = False
    # _decode_tri_ranks' ranks; the points are found apart (:func:`_points_of_ranks`, in threads when many)
    scratch = np.zeros(1, dtype=np.int32)
    ranks = np.empty(total, dtype=np.int64)
    prev_t = -1
    prev_r = -1
    for k in range(total):
        t = seq_tri[k]
        base = prev_r + 1 if t == prev_t else 0
        r = _dec_rank(st, data, scratch, gap, slots[t], full[t], base, limit)
        if r < 0:
            return 3, seq_tri, ranks
        ranks[k] = r
        prev_t = t
        prev_r = r
    return 0, seq_tri, ranks


@njit(cache=True, nogil=True)
def _points_of_ranks(P, tri, r2min, seq_tri, ranks, pts, lo, hi):
    """``pts[lo:hi]``: the allowed point of each rank in its triangle (:func:`_point_in_tri_tab`, the same
    point as :func:`_point_in_tri_fast`); returns how many ranks have none (0 on consistent data)."""
    h = _isqrt(r2min - 1)
    hh = _half_heights(r2min, h)
    pt = np.zeros(2, dtype=np.int64)
    bad = 0
    for k in range(lo, hi):
        t = seq_tri[k]
        if _point_in_tri_tab(P, tri[t, 0], tri[t, 1], tri[t, 2], r2min, ranks[k], pt, h, hh):
            pts[k, 0] = pt[0]
            pts[k, 1] = pt[1]
        else:
            bad += 1
    return bad
