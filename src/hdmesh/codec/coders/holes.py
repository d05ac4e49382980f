"""Mode 6, holes (2D enhancement layers, format 1.3; docs/stream.md 6.12): the triangle coder
(mode 1, :mod:`hdmesh.codec.coders.triangles`) with the holes of the coarser mesh made explicit.

A removed node ``v`` of an independent set (paper 2.1) leaves a hole: inserting it back into the
coarser Delaunay mesh destroys exactly the coarse triangles whose circumcircle holds it (its
Bowyer-Watson cavity), and those triangles hold no other new node.  Mode 1 codes a count for every
coarse triangle with a slot; here the triangles are visited largest first (the holes' triangles
are the large ones), one occupancy bit each, and once a triangle's node is decoded its cavity is
grown and every triangle of it is known to be empty: it codes nothing.  The bits that are left take
their context from how many of the triangle's neighbours lie in a known cavity and whether it
touches the domain's border.  The node's rank within its triangle is coded as in mode 1.

Measured (docs/stream.md section 9): the occupancy costs 1.1-1.7 bits a new node on the finest
layers of the benchmark's 2D samples instead of 2.1-2.6 for mode 1's counts.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hdmesh.codec.coders.faces import NotApplicable
from hdmesh.codec.coders.lattice import _isqrt
from hdmesh.codec.coders.points import N_CLASSES, decode_point_set, encode_point_set
from hdmesh.codec.coders.ranks import _dec_rank, _enc_uniform, _gap_ctx
from hdmesh.codec.coders.slots import _half_heights, _point_in_tri_tab, _rank_in_tri_tab
# decode_in_triangles is re-exported: the decoder takes both triangle-mode decoders from here (one import line
# in decoder.py, which is at its size limit)
from hdmesh.codec.coders.triangles import _nearest_d2, _slots_of, decode_in_triangles, triangle_mode_allowed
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

__all__ = ["encode_in_holes", "decode_in_holes", "decode_in_triangles", "tri_neighbors", "live_order", "N_OCC_CTX"]

#: occupancy contexts: ``2 * min(neighbours in a known cavity, 2) + (an edge on the domain's border)``
N_OCC_CTX = 6


@njit(cache=True)
def tri_neighbors(tri, n_pts):
    """``nb[t, k]``: the triangle across the edge of ``t`` opposite its corner ``k`` (the one holding
    the reversed edge), -1 where none (the domain's border: a loop segment or the hull).  Linear: the
    directed edges bucketed by their first node, each twin found in its node's few edges."""
    m = tri.shape[0]
    start = np.zeros(n_pts + 1, dtype=np.int64)
    for t in range(m):
        for k in range(3):
            start[tri[t, (k + 1) % 3] + 1] += 1
    for v in range(n_pts):
        start[v + 1] += start[v]
    fill = start[:-1].copy()
    dest = np.empty(3 * m, dtype=np.int64)
    half = np.empty(3 * m, dtype=np.int64)
    for t in range(m):
        for k in range(3):
            u = tri[t, (k + 1) % 3]
            dest[fill[u]] = tri[t, (k + 2) % 3]
            half[fill[u]] = t
            fill[u] += 1
    nb = np.full((m, 3), -1, dtype=np.int64)
    for t in range(m):
        for k in range(3):
            u = tri[t, (k + 1) % 3]
            v = tri[t, (k + 2) % 3]
            for j in range(start[v], start[v + 1]):
                if dest[j] == u:
                    nb[t, k] = half[j]
                    break
    return nb


@njit(cache=True)
def live_order(slots):
    """The triangles with a slot, by slots descending, ties by index ascending (a counting sort where
    the slot counts are small, as on every fine level; a stable sort otherwise)."""
    m = slots.shape[0]
    n_live = 0
    mx = 0
    for t in range(m):
        if slots[t] > 0:
            n_live += 1
            mx = max(mx, slots[t])
    out = np.empty(n_live, dtype=np.int64)
    if mx <= 4 * m + 1024:
        above = np.zeros(mx + 2, dtype=np.int64)  # above[s]: live triangles with more than s slots
        for t in range(m):
            if slots[t] > 0:
                above[slots[t] - 1] += 1
        for s in range(mx - 1, -1, -1):
            above[s] += above[s + 1]
        for t in range(m):
            s = slots[t]
            if s > 0:
                out[above[s]] = t
                above[s] += 1
        return out
    live = np.empty(n_live, dtype=np.int64)
    k = 0
    for t in range(m):
        if slots[t] > 0:
            live[k] = t
            k += 1
    key = np.empty(n_live, dtype=np.int64)
    for i in range(n_live):
        key[i] = -slots[live[i]]
    return live[np.argsort(key, kind="mergesort")]


@njit(cache=True, inline="always")
def _occ_ctx(nb, cav, t):
    inside = 0
    border = 0
    for k in range(3):
        w = nb[t, k]
        if w < 0:
            border = 1
        elif cav[w] == 1:
            inside += 1
    return 2 * min(inside, 2) + border


@njit(cache=True)
def _grow_cavity(P, tri, nb, cav, stack, t, x, y):
    """Mark ``t`` and every triangle reached from it through unmarked triangles whose circumcircle
    strictly holds ``(x, y)`` (exact).  Each triangle is marked once a layer, so a layer's cavities
    cost O(triangles) together whatever the stream says."""
    cav[t] = 1
    stack[0] = t
    top = 1
    while top > 0:
        top -= 1
        u = stack[top]
        for k in range(3):
            w = nb[u, k]
            if w >= 0 and cav[w] == 0:
                a = tri[w, 0]
                b = tri[w, 1]
                c = tri[w, 2]
                if incircle_exact(P[a, 0], P[a, 1], P[b, 0], P[b, 1], P[c, 0], P[c, 1], x, y) > 0:
                    cav[w] = 1
                    stack[top] = w
                    top += 1


@njit(cache=True)
def _encode_holes(st, out, P, tri, nb, slots, order, first, count, pts, occ, extra, gap, r2min, multi):
    """Code the occupancy bits, counts and ranks in ``order`` (``pts[first[t]:first[t] + count[t]]``:
    triangle t's nodes, ascending in the enumeration order).  Returns 0, or 1 where an occupied
    triangle lies in an earlier node's cavity (the mode cannot take the layer), or 2 where a node is
    not an allowed point of its triangle."""
    m = tri.shape[0]
    cav = np.zeros(m, dtype=np.int8)
    stack = np.empty(m + 1, dtype=np.int64)
    scratch = np.zeros(1, dtype=np.int32)
    h = _isqrt(r2min - 1)
    hh = _half_heights(r2min, h)
    for j in range(order.shape[0]):
        t = order[j]
        c = count[t]
        if cav[t] == 1:
            if c > 0:
                return 1
            continue
        _enc_bit(st, out, occ, _occ_ctx(nb, cav, t), 1 if c > 0 else 0)
        if c == 0:
            continue
        if multi:
            _enc_uint(st, out, extra, 0, c - 1)
        prev = -1
        for i in range(first[t], first[t] + c):
            r = _rank_in_tri_tab(P, tri[t, 0], tri[t, 1], tri[t, 2], r2min, pts[i, 0], pts[i, 1], h, hh)
            if r < 0:
                return 2
            if c == 1:
                _enc_uniform(st, out, scratch, r, slots[t])
            else:
                _enc_uint(st, out, gap, _gap_ctx(slots[t], c), r - (prev + 1))
            prev = r
        for i in range(first[t], first[t] + c):
            _grow_cavity(P, tri, nb, cav, stack, t, pts[i, 0], pts[i, 1])
    return 0


@njit(cache=True)
def _decode_holes(st, data, P, tri, slots, r2min, multi, n_new, limit):
    """(status, points, triangle of each point) in decoding order; status 0 decoded, 1 the data ended,
    2 the counts exceed ``n_new``, 3 a rank is inconsistent."""
    m = tri.shape[0]
    nb = tri_neighbors(tri, P.shape[0])
    order = live_order(slots)
    cav = np.zeros(m, dtype=np.int8)
    stack = np.empty(m + 1, dtype=np.int64)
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
        if cav[t] == 1:
            continue
        bit = _dec_bit(st, data, occ, _occ_ctx(nb, cav, t))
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
            _grow_cavity(P, tri, nb, cav, stack, t, pts[i, 0], pts[i, 1])
        total += c
    return 0, pts[:total], seq[:total]


def encode_in_holes(enc, coarse_q, tri, new_q, bits, r2min=None, t_of=None) -> np.ndarray:
    """Code ``new_q`` (2D) in the coarse triangles ``tri`` (canonical, counter-clockwise) by mode 6;
    the nodes outside every triangle as a Morton set.  ``r2min`` and ``t_of`` as
    :func:`~hdmesh.codec.coders.triangles.encode_in_triangles` takes them.  Returns each new node's
    triangle (-1: outside); raises :class:`~hdmesh.codec.coders.faces.NotApplicable` where a node lies
    in a triangle that an earlier node's cavity covers (mode 1 then takes the layer)."""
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
    multi = int(len(count) > 0 and count.max() > 1)
    enc.encode_uints(UIntModel(2), [0, 1], [r2min, multi])
    slots = np.zeros(len(tri), dtype=np.int64)
    _slots_of(coarse_q, tri, r2min, slots)
    idx = np.flatnonzero(inside)
    idx = idx[np.lexsort((new_q[idx, 1], new_q[idx, 0], t_of[idx]))]  # by triangle, then enumeration order
    first = np.zeros(len(tri), dtype=np.int64)
    first[1:] = np.cumsum(count)[:-1]
    nb = tri_neighbors(tri, len(coarse_q))
    order = live_order(slots)
    # every decision costs < 12 bits: room for all of them, so the compiled loop never stops to grow
    need = int(enc._st[4] + enc._st[3]) + len(order) * 2 + len(idx) * 2 * MAX_BYTES_PER_VALUE + 64
    while len(enc._out) < need:
        enc._grow()
    status = _encode_holes(enc._st, enc._out, coarse_q, tri, nb, slots, order, first, count,
                           np.ascontiguousarray(new_q[idx]), BitModel(N_OCC_CTX).probs, UIntModel(1).probs,
                           UIntModel(N_CLASSES).probs, int(r2min), multi)
    if status == 1:
        raise NotApplicable("a new node lies in an earlier node's cavity")
    if status == 2:
        raise AssertionError("a new node is not an allowed point of its triangle")
    encode_point_set(enc, new_q[~inside], bits)
    return t_of


def decode_in_holes(dec, coarse_q, tri, n_new, bits, span):
    """Return ``(new_q, triangle)`` of a mode-6 layer's interior nodes (triangle -1: coded outside)."""
    coarse_q = np.ascontiguousarray(coarse_q, dtype=np.int64)
    tri = np.ascontiguousarray(tri, dtype=np.int64)
    if not triangle_mode_allowed(coarse_q, tri):
        raise StreamCorruptError("holes mode used where the coarse mesh is too large for it")
    r2min, multi = (int(v) for v in dec.decode_uints(UIntModel(2), [0, 1]))
    if r2min < 1 or r2min > (1 << 54):
        raise StreamCorruptError(f"exclusion radius {r2min} out of range")
    if multi > 1:
        raise StreamCorruptError(f"holes mode: flag {multi} is not 0 or 1")
    slots = np.zeros(len(tri), dtype=np.int64)
    _slots_of(coarse_q, tri, r2min, slots)
    status, pts, seq_tri = _decode_holes(dec._st, dec._data, coarse_q, tri, slots, r2min, bool(multi),
                                         int(n_new), dec.OVERRUN_LIMIT)
    if status == 1:
        dec._exhausted()
    if status == 2:
        raise StreamCorruptError("triangle counts exceed the layer's new nodes")
    if status == 3:
        raise StreamCorruptError("node ranks inside triangles are inconsistent")
    out = decode_point_set(dec, n_new - len(seq_tri), 2, bits, span)
    return np.concatenate([pts, out]), np.concatenate([seq_tri, np.full(len(out), -1, dtype=np.int64)])
