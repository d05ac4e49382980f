"""Mode 5, holes (2D enhancement layers, format 1.4; docs/stream.md 6.13): the triangle coder
(mode 1, :mod:`hdmesh.codec.coders.triangles`) with the holes of the coarser mesh made explicit.

A removed node ``v`` of an independent set (paper 2.1) leaves a hole: inserting it back into the
coarser Delaunay mesh destroys exactly the coarse triangles whose circumcircle holds it (its
Bowyer-Watson cavity), and those triangles hold no other new node.  Mode 1 codes a count for every
coarse triangle with a slot; here the triangles are visited largest first (a hole's triangles are
the large ones), one occupancy bit each, and a triangle next to a decoded node's triangle (two
corners in common) whose circumcircle holds that node is known to be in its hole: it is skipped.
Each coarse node remembers the last two nodes decoded in a triangle it is a corner of (its
*owners*); that finds the neighbours without a triangle adjacency (building one cost more than the
whole layer's decoding), and the number of owners at a triangle's corners is the bit's context.
The node's rank within its triangle is coded as in mode 1.

Measured (docs/stream.md section 9): the streams of the benchmark's 2D samples 8-10% smaller.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hdmesh.codec.coders.lattice import _isqrt
from hdmesh.codec.coders.points import N_CLASSES, encode_point_set
from hdmesh.codec.coders.ranks import _dec_rank, _enc_uniform, _gap_ctx
from hdmesh.codec.coders.slots import (
    PARALLEL_MIN_ITEMS,
    _half_heights,
    _point_in_tri_tab,
    _rank_in_tri_tab,
    _tri_slots_seq,
)

# decode_in_triangles is re-exported: the decoder takes both triangle-mode decoders from here (one import line
# in decoder.py, which is at its size limit)
from hdmesh.codec.coders.triangles import (
    _nearest_d2,
    _slots_of,
    decode_in_triangles,
    finish_triangle_layer,
    triangle_mode_allowed,
)
from hdmesh.codec.rangecoder import (
    _DOVER,
    MAX_BYTES_PER_VALUE,
    MODEL_WIDTH,
    PROB_INIT,
    BitModel,
    UIntModel,
    _dec_bit,
    _dec_uint,
    _enc_bit,
    _enc_uint,
)
from hdmesh.errors import StreamCorruptError
from hdmesh.kernel.predicates2d import incircle_exact

__all__ = ["encode_in_holes", "decode_in_holes", "decode_in_triangles", "live_order", "N_OCC_CTX",
           "HOLES_MAX_TRIANGLES", "HOLES_MAX_NODES"]

#: occupancy contexts: the owner slots filled at the triangle's three corners (0..6, capped at 4), and
#: :data:`CTX_IN_CAVITY` for a triangle in a known hole (coded only in a "loose" layer)
N_OCC_CTX = 6
CTX_IN_CAVITY = 5
#: the layer's flags (coded after ``r2min``): a triangle may hold more than one node (its count - 1 is
#: coded); a known hole may hold a node (its triangles are coded, not skipped: a hierarchy whose removed
#: nodes are not an independent set, or whose holes overlap)
FLAG_MULTI, FLAG_LOOSE = 1, 2
#: owner slots per coarse node: the last nodes decoded in a triangle with that corner, latest first
N_OWNERS = 2


#: the encoder tries mode 5 only on layers whose coarse level has at most this many triangles: its decoding walks
#: the triangles out of memory order and costs about 2x mode 1's counts and ranks a layer (measured at 10^5 nodes:
#: 16.6 against 8.4 ms for the finest layer's 151k triangles, one thread), which would add about 15% to the
#: 10^5-node decode; the benchmark's 2,000-node objects (at most 3,000 triangles a layer) are far below it
HOLES_MAX_TRIANGLES = 1 << 15
#: owners are int32 indices: a layer of more nodes is not coded in mode 5
HOLES_MAX_NODES = (1 << 31) - 1
#: the visiting order sorts the triangles by slots within blocks of ``2**ORDER_BLOCK_SHIFT`` consecutive indices
#: (the canonical order sweeps the domain by the triangles' smallest node id): a block's triangles and nodes
#: stay in cache.  One sort over the whole layer measured 3.5x slower to decode at 10^5 nodes (28 of 36 ms a
#: layer went to cache misses) for 0.5% smaller occupancy bits; the benchmark's 2,000-node objects are one block.
ORDER_BLOCK_SHIFT = 12
#: a block whose largest slot count is at most this is counting-sorted; a larger one merge-sorted
_COUNT_SORT_MAX = 1 << 13


@njit(cache=True)
def live_order(slots):
    """The triangles with a slot, block by block (index ``>> ORDER_BLOCK_SHIFT`` ascending), within a
    block by slots descending, ties by index ascending."""
    m = slots.shape[0]
    n_live = 0
    for t in range(m):
        if slots[t] > 0:
            n_live += 1
    out = np.empty(n_live, dtype=np.int64)
    above = np.zeros(_COUNT_SORT_MAX + 2, dtype=np.int64)
    pos = 0
    size = 1 << ORDER_BLOCK_SHIFT
    for b0 in range(0, m, size):
        b1 = min(m, b0 + size)
        mx = 0
        k = 0
        for t in range(b0, b1):
            if slots[t] > 0:
                mx = max(mx, slots[t])
                k += 1
        if k == 0:
            continue
        if mx <= _COUNT_SORT_MAX:
            above[:mx + 1] = 0  # above[s - 1] ends as pos + the block's live triangles with more than s - 1 slots
            for t in range(b0, b1):
                if slots[t] > 0:
                    above[slots[t] - 1] += 1
            above[mx] = pos
            for s in range(mx - 1, -1, -1):
                above[s] += above[s + 1]
            for t in range(b0, b1):
                s = slots[t]
                if s > 0:
                    out[above[s]] = t
                    above[s] += 1
        else:
            live = np.empty(k, dtype=np.int64)
            key = np.empty(k, dtype=np.int64)
            i = 0
            for t in range(b0, b1):
                if slots[t] > 0:
                    live[i] = t
                    key[i] = -slots[t]
                    i += 1
            out[pos:pos + k] = live[np.argsort(key, kind="mergesort")]
        pos += k
    return out


@njit(cache=True, inline="always")
def _shares(i, o0, o1):
    return i >= 0 and (o0 == i or o1 == i)


@njit(cache=True, inline="always")
def _in_circle(P, a, b, c, pts, i):
    return incircle_exact(P[a, 0], P[a, 1], P[b, 0], P[b, 1], P[c, 0], P[c, 1], pts[i, 0], pts[i, 1]) > 0


@njit(cache=True, inline="always")
def _hole_ctx(P, tri, t, owner, pts):
    """Triangle ``t``'s occupancy context, or -1 where it is in a known hole: two of its corners share an
    owner ``i`` (``t`` is the neighbour of node ``i``'s triangle across that edge) and node ``i`` lies
    strictly inside ``t``'s circumcircle (exact).  Each corner's owners read once (the loop's memory
    traffic is most of its cost)."""
    a = tri[t, 0]
    b = tri[t, 1]
    c = tri[t, 2]
    a0 = owner[a, 0]
    a1 = owner[a, 1]
    b0 = owner[b, 0]
    b1 = owner[b, 1]
    c0 = owner[c, 0]
    c1 = owner[c, 1]
    n = (a0 >= 0) + (a1 >= 0) + (b0 >= 0) + (b1 >= 0) + (c0 >= 0) + (c1 >= 0)
    if n >= 2:
        # the edges (a, b), (b, c), (c, a), each corner's owners latest first
        for e in range(6):
            i = a0 if e == 0 else (a1 if e == 1 else (b0 if e == 2 else (b1 if e == 3 else (c0 if e == 4 else c1))))
            if e < 2:
                hit = _shares(i, b0, b1)
            elif e < 4:
                hit = _shares(i, c0, c1)
            else:
                hit = _shares(i, a0, a1)
            if hit and _in_circle(P, a, b, c, pts, i):
                return -1
    return min(n, 4)


@njit(cache=True, inline="always")
def _own(tri, t, owner, i):
    """Node ``i`` was decoded in triangle ``t``: it becomes the latest owner of the three corners."""
    for k in range(3):
        v = tri[t, k]
        for s in range(N_OWNERS - 1, 0, -1):
            owner[v, s] = owner[v, s - 1]
        owner[v, 0] = i


@njit(cache=True)
def _encode_holes(st, out, P, tri, slots, order, first, count, pts, occ, extra, gap, r2min, multi, loose, owner,
                  start):
    """Code the occupancy bits, counts and ranks in ``order`` from ``order[start]`` on
    (``pts[first[t]:first[t] + count[t]]``: triangle t's nodes, ascending in the enumeration order;
    ``owner``: the corners' owners, indices into ``pts``, kept between calls).  Returns the index
    reached (the output buffer is full: grow it and call again), or -1 where an occupied triangle lies
    in a known hole and the layer is not ``loose`` (code it loose), or -2 where a node is not an allowed
    point of its triangle."""
    scratch = np.zeros(1, dtype=np.int32)
    h = _isqrt(r2min - 1)
    hh = _half_heights(r2min, h)
    for j in range(start, order.shape[0]):
        t = order[j]
        c = count[t]
        if st[4] + st[3] + MAX_BYTES_PER_VALUE * (c + 2) > out.shape[0]:
            return j
        ctx = _hole_ctx(P, tri, t, owner, pts)
        if ctx < 0 and not loose:
            if c > 0:
                return -1
            continue
        _enc_bit(st, out, occ, CTX_IN_CAVITY if ctx < 0 else ctx, 1 if c > 0 else 0)
        if c == 0:
            continue
        if multi:
            _enc_uint(st, out, extra, 0, c - 1)
        prev = -1
        for i in range(first[t], first[t] + c):
            r = _rank_in_tri_tab(P, tri[t, 0], tri[t, 1], tri[t, 2], r2min, pts[i, 0], pts[i, 1], h, hh)
            if r < 0:
                return -2
            if c == 1:
                _enc_uniform(st, out, scratch, r, slots[t])
            else:
                _enc_uint(st, out, gap, _gap_ctx(slots[t], c), r - (prev + 1))
            prev = r
        for i in range(first[t], first[t] + c):
            _own(tri, t, owner, i)
    return order.shape[0]


@njit(cache=True)
def _decode_holes(st, data, P, tri, slots, r2min, multi, loose, n_new, limit):
    """(status, points, triangle of each point) in decoding order; status 0 decoded, 1 the data ended,
    2 the counts exceed ``n_new``, 3 a rank is inconsistent."""
    order = live_order(slots)
    owner = np.full((P.shape[0], N_OWNERS), -1, dtype=np.int32)  # indices into pts
    occ = np.full(N_OCC_CTX, PROB_INIT, dtype=np.int32)
    extra = np.full((1, MODEL_WIDTH), PROB_INIT, dtype=np.int32)
    gap = np.empty((N_CLASSES, MODEL_WIDTH), dtype=np.int32)
    fresh = np.ones(N_CLASSES, dtype=np.bool_)  # a gap row is set when first used (a fresh model)
    scratch = np.zeros(1, dtype=np.int32)
    h = _isqrt(r2min - 1)
    hh = _half_heights(r2min, h)
    pts = np.zeros((n_new, 2), dtype=np.int64)
    seq = np.zeros(n_new, dtype=np.int64)
    pt = np.zeros(2, dtype=np.int64)
    total = 0
    for j in range(order.shape[0]):
        t = order[j]
        ctx = _hole_ctx(P, tri, t, owner, pts)
        if ctx < 0 and not loose:
            continue
        bit = _dec_bit(st, data, occ, CTX_IN_CAVITY if ctx < 0 else ctx)
        if st[_DOVER] > limit:
            return 1, pts[:0], seq[:0]
        if bit == 0:
            continue
        more = 0
        if multi:
            more = _dec_uint(st, data, extra, 0)
            if st[_DOVER] > limit:
                return 1, pts[:0], seq[:0]
        if more >= n_new - total:  # (compared before adding: more may be near 2**63)
            return 2, pts[:0], seq[:0]
        c = 1 + more
        if c > 1:
            g = _gap_ctx(slots[t], c)
            if fresh[g]:
                gap[g, :] = PROB_INIT
                fresh[g] = False
        prev = -1
        for i in range(total, total + c):
            r = _dec_rank(st, data, scratch, gap, slots[t], c, prev + 1, limit)
            if r < 0 or not _point_in_tri_tab(P, tri[t, 0], tri[t, 1], tri[t, 2], r2min, r, pt, h, hh):
                return 3, pts[:0], seq[:0]
            pts[i, 0] = pt[0]
            pts[i, 1] = pt[1]
            seq[i] = t
            prev = r
        for i in range(total, total + c):
            _own(tri, t, owner, i)
        total += c
    return 0, pts[:total], seq[:total]


@njit(cache=True)
def _decode_small(st, data, P, tri, n_new, limit):
    """A small mesh's layer in one compiled call (no Python between the steps, as mode 1's
    ``triangles._decode_small``): ``r2min`` and the flags, the slots, then :func:`_decode_holes`.
    Statuses as there, and 4: ``r2min`` out of range, 5: the flags out of range."""
    head = np.full((2, MODEL_WIDTH), PROB_INIT, dtype=np.int32)
    r2min = _dec_uint(st, data, head, 0)
    flags = _dec_uint(st, data, head, 1)
    none = np.zeros((0, 2), dtype=np.int64)
    if st[_DOVER] > limit:
        return 1, none, np.zeros(0, dtype=np.int64)
    if r2min < 1 or r2min > (1 << 54):
        return 4, none, np.zeros(0, dtype=np.int64)
    if flags > (FLAG_MULTI | FLAG_LOOSE):
        return 5, none, np.zeros(0, dtype=np.int64)
    slots = np.zeros(tri.shape[0], dtype=np.int64)
    _tri_slots_seq(P, tri, r2min, slots)
    return _decode_holes(st, data, P, tri, slots, r2min, (flags & FLAG_MULTI) != 0, (flags & FLAG_LOOSE) != 0,
                         n_new, limit)


def encode_in_holes(enc, coarse_q, tri, new_q, bits, r2min=None, t_of=None) -> np.ndarray:
    """Code ``new_q`` (2D) in the coarse triangles ``tri`` (canonical, counter-clockwise) by mode 5;
    the nodes outside every triangle as a Morton set.  ``r2min`` and ``t_of`` as
    :func:`~hdmesh.codec.coders.triangles.encode_in_triangles` takes them.  Returns each new node's
    triangle (-1: outside).  The layer is coded "loose" (:data:`FLAG_LOOSE`) only where a node lies in
    a triangle that an earlier node's cavity covers."""
    coarse_q = np.ascontiguousarray(coarse_q, dtype=np.int64)
    new_q = np.ascontiguousarray(new_q, dtype=np.int64)
    tri = np.ascontiguousarray(tri, dtype=np.int64)
    if r2min is None:
        r2min = int(_nearest_d2(coarse_q, new_q).min()) if len(new_q) else 1
    if t_of is None:
        from hdmesh.codec.coders.tri_locate import locate_in_triangles

        t_of = locate_in_triangles(coarse_q, tri, new_q)
    inside = t_of >= 0
    count = np.bincount(t_of[inside], minlength=len(tri)).astype(np.int64)
    multi = bool(len(count) > 0 and count.max() > 1)
    slots = np.zeros(len(tri), dtype=np.int64)
    _slots_of(coarse_q, tri, r2min, slots)
    idx = np.flatnonzero(inside)
    idx = idx[np.lexsort((new_q[idx, 1], new_q[idx, 0], t_of[idx]))]  # by triangle, then enumeration order
    first = np.zeros(len(tri), dtype=np.int64)
    first[1:] = np.cumsum(count)[:-1]
    order = live_order(slots)
    pts = np.ascontiguousarray(new_q[idx])
    start = enc._st.copy()  # the bytes before the state's position are final: restoring the state restarts
    for loose in (False, True):
        enc._st[:] = start
        enc.encode_uints(UIntModel(2), [0, 1], [r2min, FLAG_MULTI * multi + FLAG_LOOSE * loose])
        models = BitModel(N_OCC_CTX).probs, UIntModel(1).probs, UIntModel(N_CLASSES).probs
        owner = np.full((len(coarse_q), N_OWNERS), -1, dtype=np.int32)
        j = 0
        while 0 <= j < len(order):
            k = _encode_holes(enc._st, enc._out, coarse_q, tri, slots, order, first, count, pts, *models,
                              int(r2min), multi, loose, owner, j)
            if k == j:
                enc._grow()
            j = k
        if j != -1:
            break
    if j == -2:
        raise AssertionError("a new node is not an allowed point of its triangle")
    encode_point_set(enc, new_q[~inside], bits)
    return t_of


def decode_in_holes(dec, coarse_q, tri, n_new, bits, span):
    """Return ``(new_q, triangle)`` of a mode-5 layer's interior nodes (triangle -1: coded outside)."""
    coarse_q = np.ascontiguousarray(coarse_q, dtype=np.int64)
    tri = np.ascontiguousarray(tri, dtype=np.int64)
    if not triangle_mode_allowed(coarse_q, tri):
        raise StreamCorruptError("holes mode used where the coarse mesh is too large for it")
    if n_new > HOLES_MAX_NODES:
        raise StreamCorruptError(f"holes mode with {n_new} nodes in a layer (at most {HOLES_MAX_NODES})")
    if len(tri) < PARALLEL_MIN_ITEMS:  # r2min, flags, slots and the rest in one compiled call
        status, pts, seq_tri = _decode_small(dec._st, dec._data, coarse_q, tri, int(n_new), dec.OVERRUN_LIMIT)
    else:  # the slots by the parallel dispatcher between the header values and the rest
        r2min, flags = (int(v) for v in dec.decode_uints(UIntModel(2), [0, 1]))
        status = 4 if r2min < 1 or r2min > (1 << 54) else 5 if flags > FLAG_MULTI | FLAG_LOOSE else 0
        if not status:
            slots = np.zeros(len(tri), dtype=np.int64)
            _slots_of(coarse_q, tri, r2min, slots)
            status, pts, seq_tri = _decode_holes(dec._st, dec._data, coarse_q, tri, slots, r2min,
                                                 bool(flags & FLAG_MULTI), bool(flags & FLAG_LOOSE), int(n_new),
                                                 dec.OVERRUN_LIMIT)
    if status == 4:
        raise StreamCorruptError("exclusion radius out of range")
    if status == 5:
        raise StreamCorruptError("holes mode: layer flags out of range (above 3)")
    return finish_triangle_layer(dec, status, pts, seq_tri, n_new, bits, span)
