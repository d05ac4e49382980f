"""The decoder's per-layer bookkeeping: a layer's new nodes merged into the id order, its refined loops.

A decoded layer's nodes get the ids following the coarser level's, in lexicographic order of position
(docs/stream.md); :func:`merge_new_nodes` does the whole merge in one compiled call (the packed
lexicographic keys fit: a header bounds ``d * bits`` by 62), the numpy version is its tested reference.  :func:`refined_loops` rebuilds
a 2D level's loops vectorised over the loops.  Both were per-layer Python work that a small object
(a 2,000-node plane with dozens of loops, six layers) paid more for than for its triangulations.
"""

from __future__ import annotations

from itertools import pairwise

import numpy as np
from numba import njit

from hdmesh.errors import StreamCorruptError
from hdmesh.kernel.canonical import lexicographic_order
from hdmesh.kernel.sorting import radix_order


def lexorder(q, bits=None):
    """Lexicographic order of the rows of ``q`` (non-negative offsets below ``2**bits``): one packed
    int64 key and one sort where the key fits (rows are distinct, so it is the lexsort's order)."""
    d = q.shape[1]
    if bits is not None and d * bits <= 62 and len(q):
        key = q[:, 0].copy()
        for a in range(1, d):
            key = (key << bits) | q[:, a]
        return np.argsort(key, kind="stable")
    return lexicographic_order(q)


def lex_keys(q, bits):
    """The packed lexicographic key of each row of ``q`` (non-negative offsets below ``2**bits``, ``d * bits``
    at most 62, as every stream's header guarantees): distinct positions have distinct keys, ordered as the
    rows' lexicographic order (what :func:`lexorder` sorts)."""
    q = np.asarray(q, dtype=np.int64)
    key = q[:, 0].copy() if q.ndim == 2 and q.shape[1] else np.zeros(len(q), dtype=np.int64)
    for a in range(1, q.shape[1] if q.ndim == 2 else 0):
        key = (key << bits) | q[:, a]
    return key


def merge_new_nodes(q, keys, new_q, n_new, bits):
    """A layer's new positions ``new_q`` (rows may repeat: a loop node and an interior one) merged into
    the nodes ``q`` so far (``keys``: their sorted :func:`lex_keys`).  Returns ``(ids, q, keys)``: the id
    of every row of ``new_q`` (the distinct positions numbered after ``len(q)`` in lexicographic order),
    the positions and sorted keys with them appended.  Raises StreamCorruptError where the distinct
    positions are not ``n_new`` or one is a coarser level's node (checked in that order)."""
    new_q = np.ascontiguousarray(new_q, dtype=np.int64)
    if new_q.ndim == 2 and new_q.shape[1] * bits <= 62:
        status, nu, ids, uq, merged = _merge_kernel(new_q, bits, np.ascontiguousarray(keys, dtype=np.int64),
                                                    len(q))
        if nu != n_new:
            raise StreamCorruptError(f"layer decodes {nu} distinct new nodes, the header says {n_new}")
        if status == 2:
            raise StreamCorruptError("layer decodes a node that a coarser level already has")
        return ids, np.concatenate([q, uq]), merged
    return _merge_numpy(q, keys, new_q, n_new, bits)


def _merge_numpy(q, keys, new_q, n_new, bits):
    """:func:`merge_new_nodes` by numpy: the reference the kernel is tested against."""
    new_keys = lex_keys(new_q, bits)
    ukeys, first, inv = np.unique(new_keys, return_index=True, return_inverse=True)
    if len(ukeys) != n_new:
        raise StreamCorruptError(f"layer decodes {len(ukeys)} distinct new nodes, the header says {n_new}")
    if len(keys):
        at = np.minimum(np.searchsorted(keys, ukeys), len(keys) - 1)
        if np.any(keys[at] == ukeys):
            raise StreamCorruptError("layer decodes a node that a coarser level already has")
    base = len(q)
    q = np.concatenate([q, new_q[first]])  # the distinct keys ascending: the positions in lexicographic order
    keys = np.sort(np.concatenate([keys, ukeys]), kind="stable")  # two sorted runs: a merge
    return base + inv.reshape(-1), q, keys


@njit(cache=True)
def _merge_kernel(new_q, bits, keys, base):
    """(status, distinct count, ids, distinct positions in lexicographic order, merged sorted keys);
    status 0 merged, 2 a position is a coarser node's (the caller checks the count first).  One sort: the
    rows by their packed lexicographic key, whose distinct values ascending are the new ids' order."""
    n, d = new_q.shape
    nk = np.empty(n, dtype=np.int64)
    for i in range(n):
        k = new_q[i, 0]
        for a in range(1, d):
            k = (k << bits) | new_q[i, a]
        nk[i] = k
    order = radix_order(nk)  # rows of one position are interchangeable: any sort (a radix one: few passes)
    ukeys = np.empty(n, dtype=np.int64)
    ids = np.empty(n, dtype=np.int64)
    uq = np.empty((n, d), dtype=np.int64)
    nu = 0
    for j in range(n):
        i = order[j]
        if nu == 0 or nk[i] != ukeys[nu - 1]:
            ukeys[nu] = nk[i]
            for a in range(d):
                uq[nu, a] = new_q[i, a]
            nu += 1
        ids[i] = base + nu - 1
    ukeys = ukeys[:nu]
    empty = np.zeros((0, d), dtype=np.int64)
    # a distinct key already among the coarser nodes' (both sorted: one merge pass)
    p = 0
    for u in range(nu):
        while p < keys.shape[0] and keys[p] < ukeys[u]:
            p += 1
        if p < keys.shape[0] and keys[p] == ukeys[u]:
            return 2, nu, np.zeros(0, dtype=np.int64), empty, keys
    merged = np.empty(keys.shape[0] + nu, dtype=np.int64)
    p = 0
    u = 0
    for r in range(merged.shape[0]):
        if u >= nu or (p < keys.shape[0] and keys[p] <= ukeys[u]):
            merged[r] = keys[p]
            p += 1
        else:
            merged[r] = ukeys[u]
            u += 1
    return 0, nu, ids, uq[:nu], merged


def refine_loops(loops, cat, lens, counts, loop_ids, nl_lens):
    """:func:`refined_loops` in one compiled call where no node is on two loops (``cat``, ``lens``: the
    coarser loops' concatenation and lengths, or None); returns ``(loops, cat, lens, checked)``,
    ``checked`` True where every id of the new loops is distinct (what ``IncrementalCDT.level`` would
    check again).  A repeated node takes the numpy path, which tells a loop that repeats a node (an
    error) from two loops that share one."""
    if cat is None:
        cat = np.concatenate(loops) if loops else np.zeros(0, dtype=np.int64)
        lens = np.fromiter((len(lp) for lp in loops), np.int64, len(loops))
    status, new_cat, new_lens = _refine_kernel(np.ascontiguousarray(cat, dtype=np.int64), lens,
                                               np.ascontiguousarray(counts, dtype=np.int64), loop_ids,
                                               np.asarray(nl_lens, dtype=np.int64))
    if status:
        return (*refined_loops(loops, counts, loop_ids, nl_lens), False)
    bounds = np.concatenate([[0], np.cumsum(new_lens)]).tolist()
    return [frozen(new_cat[s:e]) for s, e in pairwise(bounds)], new_cat, new_lens, True


@njit(cache=True)
def _refine_kernel(cat, lens, counts, loop_ids, nl_lens):
    """(status, concatenation, lengths) of the refined loops sorted by first id; status 1 (nothing
    sorted) where an id occurs twice."""
    nl = lens.shape[0]
    nn = nl_lens.shape[0]
    n_ins = 0
    for s in range(counts.shape[0]):
        n_ins += counts[s]
    total = cat.shape[0] + n_ins
    for m in range(nn):
        total += nl_lens[m]
    allids = np.empty(total, dtype=np.int64)
    all_lens = np.empty(nl + nn, dtype=np.int64)
    pos = 0
    s = 0
    t = 0
    for lp in range(nl):
        start = pos
        for _ in range(lens[lp]):
            allids[pos] = cat[s]
            pos += 1
            for _ in range(counts[s]):
                allids[pos] = loop_ids[t]
                t += 1
                pos += 1
            s += 1
        all_lens[lp] = pos - start
    for m in range(nn):
        for _ in range(nl_lens[m]):
            allids[pos] = loop_ids[t]
            t += 1
            pos += 1
        all_lens[nl + m] = nl_lens[m]
    top = 0
    for i in range(total):
        top = max(top, allids[i])
    seen = np.zeros(top + 1, dtype=np.bool_)
    for i in range(total):
        if seen[allids[i]]:
            return 1, allids, all_lens
        seen[allids[i]] = True
    starts = np.empty(nl + nn, dtype=np.int64)
    firsts = np.empty(nl + nn, dtype=np.int64)
    acc = 0
    for k in range(nl + nn):
        starts[k] = acc
        firsts[k] = allids[acc] if all_lens[k] else -1
        acc += all_lens[k]
    order = np.argsort(firsts, kind="mergesort")  # stable, as list.sort by the first id
    out = np.empty(total, dtype=np.int64)
    out_lens = np.empty(nl + nn, dtype=np.int64)
    pos = 0
    for r in range(nl + nn):
        k = order[r]
        out_lens[r] = all_lens[k]
        for j in range(all_lens[k]):
            out[pos] = allids[starts[k] + j]
            pos += 1
    return 0, out, out_lens


def refined_loops(loops, counts, loop_ids, nl_lens):
    """The finer level's loops: ``counts[s]`` of the layer's loop nodes ``loop_ids`` (in order) inserted
    after coarse loop node ``s`` (loops concatenated), then the new loops of ``nl_lens`` from the rest;
    each loop a read-only array of its own (a Level then shares it, not copies it).  Vectorised over the
    loops (a 2,000-node object has dozens); a loop that repeats a node is an error.  The loops come back
    sorted by their first id, with their concatenation and lengths: ``(loops, cat, lens)``."""
    cat = np.concatenate(loops) if loops else np.zeros(0, dtype=np.int64)
    n_ins = int(counts.sum())
    csum = np.cumsum(counts)
    at = np.arange(len(cat)) + csum - counts  # coarse node s keeps its order, after the nodes inserted before it
    out = np.empty(len(cat) + n_ins, dtype=np.int64)
    mask = np.ones(len(out), dtype=bool)
    mask[at] = False
    out[at] = cat
    out[mask] = loop_ids[:n_ins]
    lens = np.fromiter((len(lp) for lp in loops), np.int64, len(loops))
    ends = np.cumsum(lens)
    csum0 = np.concatenate([[0], csum])
    new_lens = lens + csum0[ends] - csum0[ends - lens]
    allids = np.concatenate([out, loop_ids[n_ins:n_ins + int(sum(nl_lens))]])
    all_lens = np.concatenate([new_lens, np.asarray(nl_lens, dtype=np.int64)])
    bounds = np.concatenate([[0], np.cumsum(all_lens)]).tolist()
    if len(allids) and np.bincount(allids).max() > 1:  # some node twice: within one loop is an error
        for s, e in pairwise(bounds):
            if len(np.unique(allids[s:e])) != e - s:
                raise StreamCorruptError("a decoded loop repeats a node")
    # sorted by first id (a stable sort, as list.sort by int(lp[0]))
    order = np.argsort(allids[bounds[:-1]], kind="stable").tolist() if len(all_lens) else []
    out_loops = [frozen(allids[bounds[k]:bounds[k + 1]]) for k in order]
    cat = np.concatenate(out_loops) if out_loops else np.zeros(0, dtype=np.int64)
    return out_loops, cat, all_lens[order]


def frozen(a):
    """A read-only copy that owns its data: what Level keeps as it is (hdmesh._arrays.readonly)."""
    a = np.array(a, dtype=np.int64)
    a.setflags(write=False)
    return a
