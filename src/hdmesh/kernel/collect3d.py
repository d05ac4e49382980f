"""The canonical collection of a tetrahedralization (:func:`hdmesh.kernel.tetrahedralize._collect_canonical_inf`)
in threads, for the stream decoder's incremental levels (:mod:`hdmesh.kernel.incremental3d`), which collect
every level's full tetrahedra: at 10^5 nodes four collections were a third of a decode.

The same passes as the serial collection, each over chunks (:mod:`hdmesh.kernel.chunks`): the live finite
tetrahedra numbered (a count a chunk, then each chunk's rows from its offset), each row sorted in place
(:func:`~hdmesh.kernel.tetrahedralize.canonical_row`) and counted by its smallest id (a count array a chunk),
the rows placed in their buckets (each chunk from its own offsets within every bucket), each bucket sorted by
the other three ids (ranges of smallest ids), then the output gathered (ranges of rows).  A bucket's sorted
content does not depend on the order its rows arrived in (the rows are distinct), so the arrays are the
serial collection's exactly, for any number of threads; the builders keep the serial one, so that a "one
build" baseline is not changed by this.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hdmesh.kernel.tetrahedralize import _row_less, canonical_row


@njit(cache=True, nogil=True)
def _live_count(tv, inf, lo, hi):
    m = 0
    for t in range(lo, hi):
        if tv[t, 0] >= 0 and tv[t, 0] != inf and tv[t, 1] != inf and tv[t, 2] != inf and tv[t, 3] != inf:
            m += 1
    return m


@njit(cache=True, nogil=True)
def _number(tv, inf, ids, first, lo, hi):
    m = first
    for t in range(lo, hi):
        ids[t] = -1
        if tv[t, 0] >= 0 and tv[t, 0] != inf and tv[t, 1] != inf and tv[t, 2] != inf and tv[t, 3] != inf:
            ids[t] = m
            m += 1


@njit(cache=True, nogil=True)
def _rows(tv, tn, ids, s, nb, count, want_neighbors, lo, hi):
    """Rows of the tetrahedra ``lo .. hi - 1`` in canonical form (neighbours following), ``count[v + 1]``
    incremented for each row's smallest id ``v``."""
    for t in range(lo, hi):
        r = ids[t]
        if r < 0:
            continue
        for k in range(4):
            s[r, k] = tv[t, k]
        if want_neighbors:
            for k in range(4):
                nb[r, k] = ids[tn[t, k] >> 2]
        canonical_row(s, nb, r, want_neighbors)
        count[s[r, 0] + 1] += 1


@njit(cache=True, nogil=True)
def _place(s, fill, rows, lo, hi):
    for r in range(lo, hi):
        v = s[r, 0]
        rows[fill[v]] = r
        fill[v] += 1


@njit(cache=True, nogil=True)
def _sort_buckets(s, start, rows, v_lo, v_hi):
    for v in range(v_lo, v_hi):
        lo = start[v]
        hi = start[v + 1]
        for i in range(lo + 1, hi):
            x = rows[i]
            j = i
            while j > lo and _row_less(s, rows[j - 1], x):
                rows[j] = rows[j - 1]
                j -= 1
            rows[j] = x


@njit(cache=True, nogil=True)
def _gather(s, nb, rows, rank, out_s, want_neighbors, lo, hi):
    for i in range(lo, hi):
        r = rows[i]
        for k in range(4):
            out_s[i, k] = s[r, k]
        if want_neighbors:
            rank[r] = i


@njit(cache=True, nogil=True)
def _gather_neighbors(nb, rows, rank, out_n, lo, hi):
    for i in range(lo, hi):
        r = rows[i]
        for k in range(4):
            q = nb[r, k]
            out_n[i, k] = rank[q] if q >= 0 else -1


def collect_canonical_threads(tv, tn, n, inf, want_neighbors, parts):
    """``_collect_canonical_inf(tv, tn, n, inf, want_neighbors)`` in ``parts`` threads: the same
    ``(simplices, neighbors)``."""
    from hdmesh.kernel.chunks import chunk_bounds, run_all

    ntet = tv.shape[0]
    tb = chunk_bounds(ntet, parts)
    spans = [(int(tb[k]), int(tb[k + 1])) for k in range(parts)]
    live = run_all([(_live_count, tv, inf, lo, hi) for lo, hi in spans])
    firsts = np.concatenate([[0], np.cumsum(live)]).astype(np.int64)
    m = int(firsts[-1])
    ids = np.empty(ntet, np.int64)
    run_all([(_number, tv, inf, ids, int(firsts[k]), lo, hi) for k, (lo, hi) in enumerate(spans)])
    s = np.empty((m, 4), np.int64)
    nb = np.empty((m if want_neighbors else 0, 4), np.int64)
    counts = [np.zeros(n + 1, np.int64) for _ in range(parts)]
    run_all([(_rows, tv, tn, ids, s, nb, counts[k], want_neighbors, lo, hi) for k, (lo, hi) in enumerate(spans)])
    del ids
    # a chunk of rows (the tetrahedra's chunks give rows firsts[k] .. firsts[k + 1]) starts, in each bucket,
    # after the earlier chunks' rows of that bucket
    per = np.stack([c[1:] for c in counts])  # (parts, n): rows of each chunk in each bucket
    start = np.concatenate([[0], np.cumsum(per.sum(axis=0))]).astype(np.int64)
    fills = start[:-1] + np.concatenate([np.zeros((1, n), np.int64), np.cumsum(per, axis=0)[:-1]])
    del per, counts
    rows = np.empty(m, np.int64)
    run_all([(_place, s, np.ascontiguousarray(fills[k]), rows, int(firsts[k]), int(firsts[k + 1]))
             for k in range(parts)])
    del fills
    cuts = np.searchsorted(start[:n], np.arange(1, parts) * (m / parts)).tolist()
    vb = [0] + cuts + [n]
    run_all([(_sort_buckets, s, start, rows, vb[k], vb[k + 1]) for k in range(parts)])
    rb = chunk_bounds(m, parts)
    rspans = [(int(rb[k]), int(rb[k + 1])) for k in range(parts)]
    out_s = np.empty((m, 4), np.int64)
    rank = np.empty(m if want_neighbors else 0, np.int64)
    run_all([(_gather, s, nb, rows, rank, out_s, want_neighbors, lo, hi) for lo, hi in rspans])
    out_n = np.empty((m if want_neighbors else 0, 4), np.int64)
    if want_neighbors:
        run_all([(_gather_neighbors, nb, rows, rank, out_n, lo, hi) for lo, hi in rspans])
    return out_s, out_n
