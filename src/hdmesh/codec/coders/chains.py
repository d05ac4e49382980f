"""Closed 2D loops: a chain (first point, then steps) and the refinement of a coarser loop.

The refinement codes, per coarse segment, how many boundary nodes a finer level inserts, then each
one's offset from the chord (paper 2.2: removed boundary nodes lie within Dmax of it).
Specified in docs/stream.md section 6.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hdmesh.codec.coders.points import N_CLASSES, _bitlen, _check_box

# ---------------------------------------------------------------- 2D: nodes inside coarse triangles
from hdmesh.codec.rangecoder import _DOVER, MODEL_WIDTH, PROB_INIT, UIntModel, _dec_uint  # noqa: E402
from hdmesh.errors import StreamCorruptError


# ---------------------------------------------------------------- chains (closed loops)
def encode_chain(enc, q: np.ndarray) -> None:
    """Code one loop whose length the decoder already knows."""
    q = np.asarray(q, dtype=np.int64)
    d = q.shape[1]
    m = UIntModel(2 * d)
    enc.encode_uints(m, np.arange(d), q[0])
    steps = np.diff(q, axis=0)
    enc.encode_sints(m, np.tile(np.arange(d, 2 * d), len(steps)), steps.reshape(-1))


def decode_chain(dec, length: int, d: int, span) -> np.ndarray:
    m = UIntModel(2 * d)
    first = dec.decode_uints(m, np.arange(d))
    steps = dec.decode_sints(m, np.tile(np.arange(d, 2 * d), length - 1)).reshape(length - 1, d)
    q = np.concatenate([first[None, :], first[None, :] + np.cumsum(steps, axis=0)])
    _check_box(q, span)
    return q


def decode_chains(dec, lengths, d: int, span) -> list:
    """``[decode_chain(dec, n, d, span) for n in lengths]`` in one compiled call: each chain with its
    own fresh model, values and checks in the same order, so the same positions and the same errors
    (the data's end first, then a node outside the box, chain by chain)."""
    lengths = np.ascontiguousarray(lengths, dtype=np.int64)
    if len(lengths) == 0:
        return []
    if lengths.min() < 1:
        return [decode_chain(dec, int(n), d, span) for n in lengths]  # the single path's own error
    out = np.empty((int(lengths.sum()), d), dtype=np.int64)
    status = _decode_chains(dec._st, dec._data, lengths, np.ascontiguousarray(span, dtype=np.int64), out,
                            dec.OVERRUN_LIMIT)
    if status == 1:
        dec._exhausted()
    if status == 2:
        raise StreamCorruptError("decoded node outside the coordinate box")
    return np.split(out, np.cumsum(lengths)[:-1])


@njit(cache=True)
def _decode_chains(st, data, lengths, span, out, limit):
    """0: decoded; 1: the data ended (more than ``limit`` zero bytes read past it); 2: a chain leaves
    the box [0, span]."""
    d = out.shape[1]
    probs = np.empty((2 * d, MODEL_WIDTH), dtype=np.int32)
    row = 0
    for c in range(lengths.shape[0]):
        probs[:] = PROB_INIT  # each chain's model starts fresh (decode_chain's UIntModel(2 d))
        start = row
        for a in range(d):
            out[row, a] = _dec_uint(st, data, probs, a)
            if st[_DOVER] > limit:
                return 1
        row += 1
        for k in range(1, lengths[c]):
            for a in range(d):
                u = _dec_uint(st, data, probs, d + a)
                if st[_DOVER] > limit:
                    return 1
                v = -(u >> 1) - 1 if u & 1 else u >> 1  # unzigzag
                out[row, a] = out[row - 1, a] + v
            row += 1
        for r in range(start, row):
            for a in range(d):
                if out[r, a] < 0 or out[r, a] > span[a]:
                    return 2
    return 0


# ---------------------------------------------------------------- 2D loop refinement
def _segment_classes(coarse_loops_q):
    """Per coarse segment: (a, b, class); class from the segment's Chebyshev length."""
    if not coarse_loops_q:
        z = np.zeros((0, 2), dtype=np.int64)
        return z, z, np.zeros(0, dtype=np.int64)
    a = np.concatenate([lp for lp in coarse_loops_q])
    b = a[_next_in_loop(np.fromiter((len(lp) for lp in coarse_loops_q), np.int64, len(coarse_loops_q)))]
    cls = np.minimum(_bitlen(np.max(np.abs(b - a), axis=1)), N_CLASSES - 1)
    return a, b, cls


def _next_in_loop(lens):
    """For loops of ``lens`` concatenated: the index of each entry's successor in its loop (the last
    entry's is its loop's first): one index array instead of a ``np.roll`` a loop."""
    lens = np.asarray(lens, dtype=np.int64)
    ends = np.cumsum(lens)
    nxt = np.arange(1, int(lens.sum()) + 1)
    full = lens > 0
    nxt[ends[full] - 1] = (ends - lens)[full]
    return nxt


def _interpolate(a, b, counts):
    """Predicted positions of the inserted nodes: node j of c on segment a->b is
    ``floor((a * (c + 1 - j) + b * j + (c + 1) // 2) / (c + 1))``, j = 1..c."""
    seg = np.repeat(np.arange(len(counts)), counts)
    c = counts[seg]
    start = np.cumsum(counts) - counts
    j = np.arange(len(seg)) - start[seg] + 1
    num = a[seg] * (c + 1 - j)[:, None] + b[seg] * j[:, None] + ((c + 1) // 2)[:, None]
    return seg, np.floor_divide(num, (c + 1)[:, None])


def _residual_ctx(a, b, cls, seg, d):
    # per (class, axis-is-the-segment's-major-axis): a chord's along-axis offsets are wide,
    # its across-axis offsets narrow
    major = np.argmax(np.abs(b - a), axis=1)[seg]
    axis = np.tile(np.arange(d), len(seg)).reshape(len(seg), d)
    return (2 * cls[seg][:, None] + (axis == major[:, None])).reshape(-1)


def encode_loop_refinement(enc, coarse_loops_q, counts, inserted_q) -> None:
    """``counts[s]`` nodes inserted after segment ``s``'s start (segments in loop order,
    loops in order); ``inserted_q`` their positions in the same order."""
    a, b, cls = _segment_classes(coarse_loops_q)
    counts = np.asarray(counts, dtype=np.int64)
    enc.encode_uints(UIntModel(N_CLASSES), cls, counts)
    if counts.sum():
        seg, pred = _interpolate(a, b, counts)
        res = np.asarray(inserted_q, dtype=np.int64) - pred
        enc.encode_sints(UIntModel(2 * N_CLASSES), _residual_ctx(a, b, cls, seg, 2), res.reshape(-1))


def loop_segments(coarse_loops_q):
    """``(a, b, class)`` of every coarse loop segment, for :func:`decode_loop_refinement` (a decoder
    keeps them while the loops do not change: a layer that adds no node costs O(1) Python, not a
    pass over the loops)."""
    return _segment_classes(coarse_loops_q)


def loop_segments_of(q, loops, cat=None, lens=None):
    """:func:`loop_segments` of the loops ``loops`` (id arrays) over the positions ``q``: the same
    arrays, gathered in one indexing instead of one a loop (``cat``, ``lens``: the loops' concatenation
    and lengths, where the caller has them)."""
    if not loops:
        return _segment_classes([])
    ids = np.concatenate(loops) if cat is None else cat
    if lens is None:
        lens = np.fromiter((len(lp) for lp in loops), np.int64, len(loops))
    return _segments_kernel(np.ascontiguousarray(q, dtype=np.int64), np.ascontiguousarray(ids, dtype=np.int64),
                            np.ascontiguousarray(lens, dtype=np.int64))


@njit(cache=True)
def _segments_kernel(q, ids, lens):
    """:func:`_segment_classes` of the loops ``ids`` (lengths ``lens``, concatenated) over ``q``."""
    m = ids.shape[0]
    d = q.shape[1]
    a = np.empty((m, d), dtype=np.int64)
    b = np.empty((m, d), dtype=np.int64)
    cls = np.empty(m, dtype=np.int64)
    s = 0
    for lp in range(lens.shape[0]):
        for j in range(lens[lp]):
            k = s + j
            nxt = s + j + 1 if j + 1 < lens[lp] else s
            big = 0
            for ax in range(d):
                a[k, ax] = q[ids[k], ax]
                b[k, ax] = q[ids[nxt], ax]
                big = max(big, abs(b[k, ax] - a[k, ax]))
            nb = 0
            while big > 0:
                big >>= 1
                nb += 1
            cls[k] = min(nb, N_CLASSES - 1)
        s += lens[lp]
    return a, b, cls


def decode_loop_refinement(dec, coarse_loops_q, max_new: int, span, segments=None):
    """Return ``(counts, inserted_q)`` (``segments``: :func:`loop_segments` of ``coarse_loops_q``).

    One compiled call: the counts, :func:`_interpolate`'s predictions, :func:`_residual_ctx`'s contexts
    and the residuals in the order and with the models :func:`encode_loop_refinement` codes them, the
    checks in the same order (the data's end, too many nodes, a node outside the box)."""
    a, b, cls = _segment_classes(coarse_loops_q) if segments is None else segments
    status, counts, q = _decode_refinement(dec._st, dec._data, np.ascontiguousarray(a, dtype=np.int64),
                                           np.ascontiguousarray(b, dtype=np.int64),
                                           np.ascontiguousarray(cls, dtype=np.int64), int(max_new),
                                           np.ascontiguousarray(span, dtype=np.int64), dec.OVERRUN_LIMIT)
    if status == 1:
        dec._exhausted()
    if status == 3:
        raise StreamCorruptError("layer inserts more boundary nodes than it has new nodes")
    if status == 2:
        raise StreamCorruptError("decoded node outside the coordinate box")
    return counts, q


@njit(cache=True)
def _decode_refinement(st, data, a, b, cls, max_new, span, limit):
    """(status, counts, inserted positions); status 0 decoded, 1 the data ended, 2 a node outside
    [0, span], 3 more nodes than ``max_new``."""
    ns = cls.shape[0]
    counts = np.empty(ns, dtype=np.int64)
    none = np.zeros((0, 2), dtype=np.int64)
    # each model row set to PROB_INIT when first used (a fresh model is that value everywhere)
    probs = np.empty((N_CLASSES, MODEL_WIDTH), dtype=np.int32)
    fresh = np.ones(2 * N_CLASSES, dtype=np.bool_)
    total = 0
    big = False
    for s in range(ns):
        if fresh[cls[s]]:
            probs[cls[s], :] = PROB_INIT
            fresh[cls[s]] = False
        counts[s] = _dec_uint(st, data, probs, cls[s])
        if st[_DOVER] > limit:
            return 1, counts, none
        big = big or counts[s] > max_new
        total += counts[s]
    if big or total > max_new:
        return 3, counts, none
    if total == 0:
        return 0, counts, none
    probs2 = np.empty((2 * N_CLASSES, MODEL_WIDTH), dtype=np.int32)
    fresh[:] = True
    q = np.empty((total, 2), dtype=np.int64)
    k = 0
    for s in range(ns):
        c = counts[s]
        if c == 0:
            continue
        major = 1 if abs(b[s, 1] - a[s, 1]) > abs(b[s, 0] - a[s, 0]) else 0  # np.argmax: the first on a tie
        for j in range(1, c + 1):
            for ax in range(2):
                c2 = 2 * cls[s] + (1 if ax == major else 0)
                if fresh[c2]:
                    probs2[c2, :] = PROB_INIT
                    fresh[c2] = False
                u = _dec_uint(st, data, probs2, c2)
                if st[_DOVER] > limit:
                    return 1, counts, none
                res = -(u >> 1) - 1 if u & 1 else u >> 1  # unzigzag
                q[k, ax] = (a[s, ax] * (c + 1 - j) + b[s, ax] * j + (c + 1) // 2) // (c + 1) + res
            k += 1
    for r in range(total):
        for ax in range(2):
            if q[r, ax] < 0 or q[r, ax] > span[ax]:
                return 2, counts, q
    return 0, counts, q
