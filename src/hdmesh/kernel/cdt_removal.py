"""Local removal of an independent set of nodes from a constrained Delaunay triangulation (numba).

Paper section 2.1: each removed node leaves a hole, re-triangulated by the Delaunay criterion.  The
hole of a node is filled with constrained-Delaunay ears (:func:`remove_from_cdt`); where a removed
reflex boundary node lets nodes see each other across its new chord, Lawson flips
(:func:`lawson_flip`) restore the constrained Delaunay property, and :func:`assemble_level` puts the
level's rows in canonical order.  The result equals a rebuild by
:func:`hdmesh.kernel.constrained_delaunay2d` (tested on every level); decisions use the kernel's exact
predicates.  The unconstrained counterpart is :mod:`hdmesh.kernel.removal2d`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hdmesh.kernel.canonical import _min_first, bucket_insert, rotate_min_first
from hdmesh.kernel.csr import counts_to_offsets
from hdmesh.kernel.predicates2d import incircle, orient2d


@njit(cache=True)
def _ear_clip(poly, k, xs, ys, out, no):
    """Constrained-Delaunay ears of the CCW polygon ``poly[:k]`` into ``out`` from row ``no``.

    An ear ``(a, b, c)`` goes when it is strictly convex and no other polygon
    vertex is inside its circle (the kernel's perturbed incircle).  Such a
    triangle is constrained Delaunay for the polygon, so it belongs to the
    unique CDT whatever the order.  ``poly`` is overwritten.  Returns the new
    row count, or -1 when no ear qualifies (the caller then uses the kernel on
    this hole).
    """
    p = poly  # overwritten: the caller refills it for every hole (no allocation per hole)
    while k > 3:
        found = False
        for i in range(k):
            a = p[(i - 1) % k]; b = p[i]; c = p[(i + 1) % k]
            if orient2d(xs[a], ys[a], xs[b], ys[b], xs[c], ys[c]) <= 0:
                continue
            ok = True
            for j in range(k):
                x = p[j]
                if x == a or x == b or x == c:
                    continue
                if incircle(xs[a], ys[a], xs[b], ys[b], xs[c], ys[c], xs[x], ys[x]) >= 0:
                    ok = False
                    break
            if ok:
                out[no, 0] = a; out[no, 1] = b; out[no, 2] = c
                no += 1
                for j in range(i, k - 1):
                    p[j] = p[j + 1]
                k -= 1
                found = True
                break
        if not found:
            return -1
    if k == 3:
        if orient2d(xs[p[0]], ys[p[0]], xs[p[1]], ys[p[1]], xs[p[2]], ys[p[2]]) <= 0:
            return -1
        out[no, 0] = p[0]; out[no, 1] = p[1]; out[no, 2] = p[2]
        no += 1
    return no


def remove_from_cdt(simplices, removed, xs, ys):
    """Delete an independent set of nodes from a CDT and re-triangulate each hole locally.

    ``removed`` (n,) bool marks the nodes (no two share an edge, so each
    triangle has at most one of them).  The hole of a node is bounded by its
    link, closed (interior node) or open from its next to its previous loop
    neighbour and closed by the new chord (boundary node).  Returns
    ``(keep (m,) bool, new (q, 3) triangles, src (q,) removed node of each new
    triangle, failed node ids)``; the holes of ``failed`` nodes (no qualifying
    ear) are not filled here.

    The large arrays are numpy's (allocated here, filled by the compiled passes
    :func:`_owners` and :func:`_fill_holes`): numpy asks the kernel for huge
    pages on big blocks, numba's allocator does not, and at 10^6 nodes the
    first-touch page faults of ~100 MB per level cost as much as the passes.
    """
    m = simplices.shape[0]
    n = removed.shape[0]
    owner = np.empty(m, dtype=np.int8)  # the removed corner of each triangle (a byte: less traffic)
    cnt = np.zeros(n + 1, dtype=np.int64)
    keep = np.empty(m, dtype=np.bool_)
    _owners(simplices, removed, owner, cnt, keep)
    total = int(cnt[n])  # prefix sums: cnt[v]..cnt[v+1] are v's triangles
    tri_of = np.empty(total, dtype=np.int64)
    out = np.empty((total, 3), dtype=np.int64)  # a hole of d triangles gets at most d - 1 new ones
    src = np.empty(total, dtype=np.int64)
    failed = np.empty(n, dtype=np.int64)
    no, nf = _fill_holes(simplices, owner, cnt, cnt[:n].copy(), xs, ys, tri_of, out, src, failed)
    return keep, out[:no], src[:no], failed[:nf].copy()  # views: no copy of the new rows


@njit(cache=True)
def _owners(simplices, removed, owner, cnt, keep):
    """:func:`remove_from_cdt`'s first pass: each triangle's removed corner (or -1), whether it stays,
    and ``cnt`` turned into the offsets of each removed node's triangles."""
    m = simplices.shape[0]
    n = removed.shape[0]
    for t in range(m):
        owner[t] = -1
        keep[t] = True
        for i in range(3):
            v = simplices[t, i]
            if removed[v]:
                owner[t] = i
                cnt[v + 1] += 1
                keep[t] = False
    for v in range(n):
        cnt[v + 1] += cnt[v]


@njit(cache=True)
def _fill_holes(simplices, owner, cnt, fill, xs, ys, tri_of, out, src, failed):
    """:func:`remove_from_cdt`'s hole filling into the caller's arrays (``fill``: a copy of the starts
    ``cnt[:n]``, the write cursors); returns (new rows, failed nodes)."""
    m = simplices.shape[0]
    n = cnt.shape[0] - 1
    for t in range(m):
        if owner[t] >= 0:
            v = simplices[t, owner[t]]
            tri_of[fill[v]] = t
            fill[v] += 1
    no = 0
    nf = 0
    maxd = 0
    for v in range(n):
        maxd = max(maxd, cnt[v + 1] - cnt[v])
    heads = np.empty(maxd, dtype=np.int64)
    tails = np.empty(maxd, dtype=np.int64)
    poly = np.empty(maxd + 1, dtype=np.int64)
    for v in range(n):
        d = cnt[v + 1] - cnt[v]
        if d == 0:
            continue
        for q in range(d):
            t = tri_of[cnt[v] + q]
            i = owner[t]
            heads[q] = simplices[t, (i + 1) % 3]
            tails[q] = simplices[t, (i + 2) % 3]
        # start: a head that is nobody's tail (open chain), else the first edge (closed link)
        s = 0
        for q in range(d):
            isTail = False
            for r in range(d):
                if tails[r] == heads[q]:
                    isTail = True
                    break
            if not isTail:
                s = q
                break
        k = 0
        poly[k] = heads[s]; k += 1
        cur = tails[s]
        steps = 0
        while cur != poly[0] and steps <= d:
            poly[k] = cur; k += 1
            nxt = -1
            for r in range(d):
                if heads[r] == cur:
                    nxt = tails[r]
                    break
            if nxt < 0:
                break
            cur = nxt
            steps += 1
        if k < 3:
            continue  # a boundary node with one triangle: its ear is simply cut off
        r = _ear_clip(poly, k, xs, ys, out, no)
        if r < 0:
            failed[nf] = v
            nf += 1
        else:
            for q in range(no, r):
                src[q] = v
            no = r
    return no, nf


@njit(cache=True)
def _materialize(t, tri, nbr, cnt, vt):
    """Fill the unknown (-2) neighbours of triangle ``t`` from the vertex -> triangle lists.

    The lists are those of the triangulation before any flip.  Every triangle
    changed by a flip, and every neighbour of one, is materialized before the
    flip and kept exact by it, so an unknown entry only ever has unchanged
    neighbours, which the old lists still hold.
    """
    for i in range(3):
        if nbr[t, i] != -2:
            continue
        a = tri[t, (i + 1) % 3]
        b = tri[t, (i + 2) % 3]
        found = -1
        for q in range(cnt[b], cnt[b + 1]):
            s = vt[q]
            if s == t:
                continue
            for j in range(3):
                if tri[s, j] == b and tri[s, (j + 1) % 3] == a:
                    found = s
                    break
            if found >= 0:
                break
        nbr[t, i] = found


@njit(cache=True)
def lawson_flip(tri, seed, nxt_loop, xs, ys, n, dirty):
    """Make a triangulation constrained Delaunay by Lawson flips, in place; returns the flip count.

    ``tri`` (m, 3) CCW triangles; the edges of the triangles flagged in
    ``seed`` (m,) bool are the only ones that may not be locally Delaunay
    (an edge between two untouched triangles keeps its status: the test
    looks at those two triangles only), so they seed the flip stack.  An
    edge ``a-b`` with ``nxt_loop[a] == b`` or ``nxt_loop[b] == a`` is a
    constraint and is never flipped.  A triangulation whose unconstrained
    edges are all locally Delaunay is the constrained Delaunay
    triangulation, unique under the kernel's perturbed ``incircle``.
    Neighbours are found lazily, so the cost is the vertex -> triangle lists
    (one counting pass) plus the work near the seeds.  Flipped triangles are
    flagged in ``dirty`` (m,) bool.
    """
    return _lawson(tri, seed, nxt_loop, xs, ys, n, dirty, np.zeros(1, dtype=np.bool_), False,
                   np.zeros(n + 1, dtype=np.int64))


@njit(cache=True)
def _lawson(tri, seed, nxt_loop, xs, ys, n, dirty, allowed, bounded, cnt):
    """:func:`lawson_flip`; ``bounded``: ``tri`` is only the part of a mesh around the seeds, and a
    flip whose four corners are not all ``allowed`` returns -2 at once (see :func:`assemble_near_seeds`).
    ``cnt`` (n+1,) zeros: the caller's (numpy's, huge pages), the vertex -> triangle offsets."""
    m = tri.shape[0]
    for t in range(m):
        for i in range(3):
            cnt[tri[t, i] + 1] += 1
    fill = counts_to_offsets(cnt)
    vt = np.empty(cnt[n], dtype=np.int64)
    for t in range(m):
        for i in range(3):
            v = tri[t, i]
            vt[fill[v]] = t
            fill[v] += 1
    nbr = np.full((m, 3), -2, dtype=np.int64)
    ns = 0
    for t in range(m):
        if seed[t]:
            ns += 1
    cap = 3 * ns + 16
    stack_t = np.empty(cap, dtype=np.int64)
    stack_i = np.empty(cap, dtype=np.int64)
    sp = 0
    for t in range(m):
        if seed[t]:
            for i in range(3):
                stack_t[sp] = t; stack_i[sp] = i; sp += 1
    flips = 0
    while sp > 0:
        sp -= 1
        t = stack_t[sp]; i = stack_i[sp]
        _materialize(t, tri, nbr, cnt, vt)
        t2 = nbr[t, i]
        if t2 < 0:
            continue
        c = tri[t, i]; u = tri[t, (i + 1) % 3]; w = tri[t, (i + 2) % 3]
        if nxt_loop[u] == w or nxt_loop[w] == u:
            continue
        j = 0
        for jj in range(3):
            if tri[t2, jj] != u and tri[t2, jj] != w:
                j = jj
        d = tri[t2, j]
        if incircle(xs[c], ys[c], xs[u], ys[u], xs[w], ys[w], xs[d], ys[d]) <= 0:
            continue
        if bounded and not (allowed[c] and allowed[u] and allowed[w] and allowed[d]):
            return -2
        _materialize(t2, tri, nbr, cnt, vt)
        A = nbr[t, (i + 2) % 3]; B = nbr[t, (i + 1) % 3]
        C = nbr[t2, (j + 2) % 3]; D = nbr[t2, (j + 1) % 3]
        for x in (A, B, C, D):
            if x >= 0:
                _materialize(x, tri, nbr, cnt, vt)
        if tri[t2, (j + 1) % 3] != w:  # pragma: no cover - orientation guard
            return -1
        tri[t, 0] = c; tri[t, 1] = u; tri[t, 2] = d
        nbr[t, 0] = D; nbr[t, 1] = t2; nbr[t, 2] = A
        tri[t2, 0] = d; tri[t2, 1] = w; tri[t2, 2] = c
        nbr[t2, 0] = B; nbr[t2, 1] = t; nbr[t2, 2] = C
        dirty[t] = True
        dirty[t2] = True
        if D >= 0:
            for k in range(3):
                if nbr[D, k] == t2:
                    nbr[D, k] = t
        if B >= 0:
            for k in range(3):
                if nbr[B, k] == t:
                    nbr[B, k] = t2
        flips += 1
        if sp + 4 > stack_t.shape[0]:
            grow_t = np.empty(2 * stack_t.shape[0], dtype=np.int64)
            grow_i = np.empty(2 * stack_t.shape[0], dtype=np.int64)
            grow_t[:sp] = stack_t[:sp]; grow_i[:sp] = stack_i[:sp]
            stack_t = grow_t; stack_i = grow_i
        stack_t[sp] = t; stack_i[sp] = 0; sp += 1
        stack_t[sp] = t; stack_i[sp] = 2; sp += 1
        stack_t[sp] = t2; stack_i[sp] = 0; sp += 1
        stack_t[sp] = t2; stack_i[sp] = 2; sp += 1
    return flips


@njit(cache=True)
def merge_rows(a_rows, a_keys, b_rows, b_keys):
    """Merge two row sets sorted by their (distinct) keys into one sorted (m, 3) array."""
    na = a_keys.shape[0]
    nb = b_keys.shape[0]
    out = np.empty((na + nb, 3), dtype=np.int64)
    i = 0
    j = 0
    for k in range(na + nb):
        if j >= nb or (i < na and a_keys[i] < b_keys[j]):
            out[k, 0] = a_rows[i, 0]; out[k, 1] = a_rows[i, 1]; out[k, 2] = a_rows[i, 2]
            i += 1
        else:
            out[k, 0] = b_rows[j, 0]; out[k, 1] = b_rows[j, 1]; out[k, 2] = b_rows[j, 2]
            j += 1
    return out


@njit(cache=True)
def assemble_level(simplices, keep, extra, extra_seed, nxt_loop, xs, ys, n):
    """Kept triangles + re-filled holes -> the next level's canonical triangle array.

    ``simplices`` is the previous level in canonical form, ``keep`` its
    surviving rows, ``extra`` the new hole triangles with ``extra_seed``
    flagging those that seed the Lawson flips.  The untouched kept rows stay
    canonical and in order; new and flipped rows are rotated.  Returns
    ``(clean rows, their keys, changed rows, their keys, flips)``, flips < 0 on
    an internal error; the caller sorts the changed rows (numpy's sort is
    faster than numba's) and merges (:func:`merge_rows`).  Ids must be < 2^21.
    """
    m0 = simplices.shape[0]
    nk = 0
    for t in range(m0):
        if keep[t]:
            nk += 1
    m = nk + extra.shape[0]
    tri = np.empty((m, 3), dtype=np.int64)
    seed = np.zeros(m, dtype=np.bool_)
    k = 0
    for t in range(m0):
        if keep[t]:
            tri[k, 0] = simplices[t, 0]; tri[k, 1] = simplices[t, 1]; tri[k, 2] = simplices[t, 2]
            k += 1
    for q in range(extra.shape[0]):
        tri[k, 0] = extra[q, 0]; tri[k, 1] = extra[q, 1]; tri[k, 2] = extra[q, 2]
        seed[k] = extra_seed[q]
        k += 1
    dirty = np.zeros(m, dtype=np.bool_)
    for t in range(nk, m):
        dirty[t] = True
    flips = lawson_flip(tri, seed, nxt_loop, xs, ys, n, dirty)
    if flips < 0:
        return tri, np.zeros(0, dtype=np.int64), tri, np.zeros(0, dtype=np.int64), flips
    nd = 0
    for t in range(m):
        if dirty[t]:
            nd += 1
    clean = np.empty((m - nd, 3), dtype=np.int64)
    ckeys = np.empty(m - nd, dtype=np.int64)
    drows0 = np.empty((nd, 3), dtype=np.int64)
    a = 0
    b = 0
    for t in range(m):
        if dirty[t]:
            drows0[b, 0] = tri[t, 0]; drows0[b, 1] = tri[t, 1]; drows0[b, 2] = tri[t, 2]
            b += 1
        else:
            clean[a, 0] = tri[t, 0]; clean[a, 1] = tri[t, 1]; clean[a, 2] = tri[t, 2]
            ckeys[a] = (tri[t, 0] * n + tri[t, 1]) * n + tri[t, 2]
            a += 1
    drows, dkeys = rotate_min_first(drows0, n)
    return clean, ckeys, drows, dkeys, flips


def assemble_near_seeds(simplices, keep, extra, extra_seed, nxt_loop, xs, ys, n):
    """:func:`assemble_level` when few rows seed the flips: the flips run on the rows near the seeds only.

    ``F`` is the corners of the seed rows and of every row touching one; the flips see only the rows
    with a corner in ``F`` (two read passes over the level instead of vertex -> triangle lists and a
    neighbour table for all of it).  Every edge with an end in ``F`` has its true neighbour among
    those rows; a flip whose four corners are all in ``F`` only examines such edges, so while every
    flip stays inside ``F`` the flips are those of :func:`lawson_flip` on the whole level (the
    result, the unique CDT, is the same).  A flip reaching outside ``F`` returns ``flips = -2``
    (nothing changed: the caller uses :func:`assemble_level`).  Returns ``(keep2, changed rows,
    their keys, flips)``: ``keep2`` marks the rows of ``simplices`` still unchanged (canonical and
    in order), the changed rows (new and flipped, rotated min-first) are unsorted; ids < 2^21.

    The large arrays are numpy's (huge pages: see :func:`remove_from_cdt`); the flips and the row
    assembly are the compiled passes :func:`_near_seeds_flip` and :func:`_near_seeds_rows`.
    """
    m0 = simplices.shape[0]
    q = extra.shape[0]
    lsrc = np.empty(m0 + q, dtype=np.int64)  # rows near the seeds: row of simplices, or m0 + row of extra
    tri, src, dirty, flips, nd = _near_seeds_flip(simplices, keep, extra, extra_seed, nxt_loop, xs, ys, n, lsrc,
                                                  np.zeros(n + 1, dtype=np.int64))
    keep2 = keep.copy()
    if flips < 0:
        return keep2, extra[:0].copy(), np.zeros(0, dtype=np.int64), flips
    drows = np.empty((q + nd, 3), dtype=np.int64)
    dkeys = np.empty(q + nd, dtype=np.int64)
    _near_seeds_rows(extra, tri, src, dirty, m0, n, keep2, drows, dkeys)
    return keep2, drows, dkeys, flips


@njit(cache=True)
def _near_seeds_flip(simplices, keep, extra, extra_seed, nxt_loop, xs, ys, n, lsrc, cnt):
    """:func:`assemble_near_seeds`' rows near the seeds and their flips: ``(rows, their sources,
    flipped flags, flips, changed old rows)``."""
    m0 = simplices.shape[0]
    q = extra.shape[0]
    f0 = np.zeros(n, dtype=np.bool_)
    for j in range(q):
        if extra_seed[j]:
            f0[extra[j, 0]] = True; f0[extra[j, 1]] = True; f0[extra[j, 2]] = True
    f = f0.copy()
    for t in range(m0):
        if keep[t]:
            a = simplices[t, 0]; b = simplices[t, 1]; c = simplices[t, 2]
            if f0[a] or f0[b] or f0[c]:
                f[a] = True; f[b] = True; f[c] = True
    for j in range(q):
        a = extra[j, 0]; b = extra[j, 1]; c = extra[j, 2]
        if f0[a] or f0[b] or f0[c]:
            f[a] = True; f[b] = True; f[c] = True
    nl = 0
    for t in range(m0):
        if keep[t] and (f[simplices[t, 0]] or f[simplices[t, 1]] or f[simplices[t, 2]]):
            lsrc[nl] = t
            nl += 1
    for j in range(q):
        if f[extra[j, 0]] or f[extra[j, 1]] or f[extra[j, 2]]:
            lsrc[nl] = m0 + j
            nl += 1
    tri = np.empty((nl, 3), dtype=np.int64)
    src = lsrc[:nl].copy()
    seed = np.zeros(nl, dtype=np.bool_)
    for k in range(nl):
        r = src[k]
        if r < m0:
            tri[k, 0] = simplices[r, 0]; tri[k, 1] = simplices[r, 1]; tri[k, 2] = simplices[r, 2]
        else:
            tri[k, 0] = extra[r - m0, 0]; tri[k, 1] = extra[r - m0, 1]; tri[k, 2] = extra[r - m0, 2]
            seed[k] = extra_seed[r - m0]
    dirty = np.zeros(nl, dtype=np.bool_)
    flips = _lawson(tri, seed, nxt_loop, xs, ys, n, dirty, f, True, cnt)
    nd = 0
    if flips >= 0:
        for k in range(nl):
            if src[k] < m0 and dirty[k]:
                nd += 1
    return tri, src, dirty, flips, nd


@njit(cache=True)
def _near_seeds_rows(extra, tri, src, dirty, m0, n, keep2, drows, dkeys):
    """:func:`assemble_near_seeds`' changed rows, rotated min-first, with their keys; the old rows
    that changed are cleared in ``keep2``."""
    q = extra.shape[0]
    nl = tri.shape[0]
    for j in range(q):
        a, b, c = _min_first(extra[j, 0], extra[j, 1], extra[j, 2])
        drows[j, 0] = a; drows[j, 1] = b; drows[j, 2] = c
        dkeys[j] = (a * n + b) * n + c
    nr = q
    for k in range(nl):
        r = src[k]
        if r < m0 and not dirty[k]:
            continue
        a, b, c = _min_first(tri[k, 0], tri[k, 1], tri[k, 2])
        if r >= m0:
            i = r - m0  # a new row, perhaps flipped
        else:
            keep2[r] = False
            i = nr
            nr += 1
        drows[i, 0] = a; drows[i, 1] = b; drows[i, 2] = c
        dkeys[i] = (a * n + b) * n + c


@njit(cache=True)
def merge_kept_rows(simplices, keep, n, b_rows, b_keys, out):
    """:func:`merge_rows` of the kept rows of canonical ``simplices`` (keys made on the fly, no copy)
    with rows ``b_rows`` sorted by their keys ``b_keys`` (all keys distinct, ids < 2^21), into
    ``out`` (kept count + len(b_keys), 3)."""
    m0 = simplices.shape[0]
    nb = b_keys.shape[0]
    j = 0
    k = 0
    for t in range(m0):
        if not keep[t]:
            continue
        key = (simplices[t, 0] * n + simplices[t, 1]) * n + simplices[t, 2]
        while j < nb and b_keys[j] < key:
            out[k, 0] = b_rows[j, 0]; out[k, 1] = b_rows[j, 1]; out[k, 2] = b_rows[j, 2]
            j += 1
            k += 1
        out[k, 0] = simplices[t, 0]; out[k, 1] = simplices[t, 1]; out[k, 2] = simplices[t, 2]
        k += 1
    while j < nb:
        out[k, 0] = b_rows[j, 0]; out[k, 1] = b_rows[j, 1]; out[k, 2] = b_rows[j, 2]
        j += 1
        k += 1
    return k


def merge_kept_unsorted(simplices, keep, n, rows, out):
    """:func:`merge_kept_rows` with ``rows`` unsorted (each rotated min-first, all distinct, ids < 2^21).

    ``rows`` are first put in canonical order by a counting sort on their smallest id, each bucket
    (a vertex's few rows) sorted by the other two ids by insertion (as
    :func:`hdmesh.kernel.canonical.sorted_triangles_min_first`): the order ``np.argsort`` of their keys
    gives, in O(q + n) instead of O(q log q), and without the two gathers.  Returns the row count.
    The scratch arrays are numpy's (huge pages: see :func:`remove_from_cdt`).
    """
    q = rows.shape[0]
    start = np.zeros(n + 1, dtype=np.int64)
    fill = np.empty(n, dtype=np.int64)
    srt = np.empty((q, 3), dtype=np.int64)
    keys = np.empty(q, dtype=np.int64)
    _bucket_rows(rows, n, start, fill, srt, keys)
    return merge_kept_rows(simplices, keep, n, srt, keys, out)


@njit(cache=True)
def _bucket_rows(rows, n, start, fill, srt, keys):
    """The counting sort of :func:`merge_kept_unsorted` into ``srt`` and their keys into ``keys``."""
    q = rows.shape[0]
    for j in range(q):
        start[rows[j, 0] + 1] += 1
    for v in range(n):
        start[v + 1] += start[v]
    for v in range(n):
        fill[v] = start[v]
    for j in range(q):
        bucket_insert(srt, start, fill, rows[j, 0], rows[j, 1], rows[j, 2])
    for j in range(q):
        keys[j] = (srt[j, 0] * n + srt[j, 1]) * n + srt[j, 2]
