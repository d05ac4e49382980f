"""Constrained Delaunay triangulation by segment insertion, and the even-odd domain.

Private: call :func:`hdmesh.constrained_delaunay2d`, which validates the
segments (indices, zero length, repeats, closed loops).  This module detects
what needs the geometry: segments that cross, and points lying in the interior
of a segment.

Method
------
Start from the Delaunay triangulation of :mod:`hdmesh.kernel.triangulate2d` (ghost
triangles included) and insert each segment ``(u, v)`` in input order:

1. Turn around ``u`` to the triangle whose wedge at ``u`` contains the
   direction of ``v``.  If ``v`` is a neighbour of ``u`` the segment is already
   an edge: mark it constrained.  A neighbour collinear with and in the
   direction of ``v`` lies in the segment's interior: error.
2. Walk from ``u`` to ``v`` across the triangles the segment crosses (exact
   ``orient2d``), collecting the crossed edges.  Crossing a constrained edge
   means two segments cross; meeting a vertex exactly on the segment means a
   point lies in its interior: errors, reported with the ids.
3. Flip the crossed edges away (Sloan 1993): an edge whose quadrilateral is
   strictly convex is flipped, and the new diagonal is queued again if it
   still crosses ``u-v``; this terminates with ``u-v`` an edge.  (The
   pseudo-polygon re-triangulation of Anglada 1997 was tried first: it breaks
   when the walk passes on both sides of a vertex's whole star, which makes a
   chain vertex repeat; flips have no such case.)
4. Restore the constrained Delaunay property by Lawson flips, starting from
   every edge of every changed triangle and propagating to the outer edges of
   each flip; constrained edges are never flipped.  The test is the same
   symbolically perturbed :func:`hdmesh.kernel.predicates2d.incircle`.

A triangulation in which every unconstrained edge is locally Delaunay (in the
perturbed sense) is *the* constrained Delaunay triangulation, which is unique
because the perturbed points are in general position; so the result does not
depend on the input order of points or segments.

Finally every triangle gets a parity: ghost triangles (outside the hull) are
0, and crossing an edge flips the parity exactly when the edge is a
constraint.  Because every segment vertex has degree 2 (closed loops), the
parity does not depend on the path, and the triangles of parity 1 are the
domain by the even-odd rule (holes and several components included).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hdmesh.kernel.canonical import _min_first, bucket_insert
from hdmesh.kernel.predicates2d import incircle, orient2d

OK = 0
ERR_CROSS = 4  # info: (segment index, constrained edge endpoint, other endpoint)
ERR_ON_SEGMENT = 5  # info: (segment index, point id, -1)
ERR_INTERNAL = 3


@njit(cache=True)
def _slot_of(tn, t, target):
    for j in range(3):
        if tn[t, j] == target:
            return j
    return -1


@njit(cache=True)
def _index_of(tv, t, v):
    for j in range(3):
        if tv[t, j] == v:
            return j
    return -1


@njit(cache=True)
def _mark_edge(tv, tn, tc, t, slot):
    tc[t, slot] = 1
    o = tn[t, slot]
    j = _slot_of(tn, o, t)
    tc[o, j] = 1


@njit(cache=True)
def _find_edge(tv, tn, vert_tri, x, y):
    """A triangle holding the edge x-y (either direction) and the index of its opposite vertex, or (-1, -1)."""
    t0 = vert_tri[x]
    t = t0
    guard = 0
    while True:
        ix = _index_of(tv, t, x)
        if tv[t, (ix + 1) % 3] == y:
            return t, (ix + 2) % 3
        if tv[t, (ix + 2) % 3] == y:
            return t, (ix + 1) % 3
        t = tn[t, (ix + 1) % 3]
        guard += 1
        if t == t0 or guard > tv.shape[0]:
            return -1, -1


@njit(cache=True)
def _flip(tv, tn, tc, vert_tri, xs, ys, t1, i1, check_convex):
    """Flip the edge opposite vertex ``i1`` of ``t1``; return (ok, t1, t2).

    With ``t1 = (a, b, c)`` (edge a-b opposite c) and ``t2 = (b, a, d)`` the new
    triangles are ``t1 = (a, d, c)`` and ``t2 = (d, b, c)``.  Refused (ok False)
    when the quadrilateral is not strictly convex.
    """
    c = tv[t1, i1]
    a = tv[t1, (i1 + 1) % 3]
    b = tv[t1, (i1 + 2) % 3]
    t2 = tn[t1, i1]
    i2 = _slot_of(tn, t2, t1)
    d = tv[t2, i2]
    if check_convex:
        if orient2d(xs[a], ys[a], xs[d], ys[d], xs[c], ys[c]) <= 0:
            return False, t1, t2
        if orient2d(xs[d], ys[d], xs[b], ys[b], xs[c], ys[c]) <= 0:
            return False, t1, t2
    # outer neighbours (and their constraint flags) before the flip
    n1a = tn[t1, (i1 + 1) % 3]  # opposite a in t1: edge b-c
    c1a = tc[t1, (i1 + 1) % 3]
    n1b = tn[t1, (i1 + 2) % 3]  # opposite b in t1: edge c-a
    c1b = tc[t1, (i1 + 2) % 3]
    ja = _index_of(tv, t2, a)
    jb = _index_of(tv, t2, b)
    n2a = tn[t2, ja]  # opposite a in t2: edge d-b
    c2a = tc[t2, ja]
    n2b = tn[t2, jb]  # opposite b in t2: edge a-d
    c2b = tc[t2, jb]
    j1b = _slot_of(tn, n2b, t2)
    j1a = _slot_of(tn, n1a, t1)
    tv[t1, 0], tv[t1, 1], tv[t1, 2] = a, d, c
    tn[t1, 0], tn[t1, 1], tn[t1, 2] = t2, n1b, n2b
    tc[t1, 0], tc[t1, 1], tc[t1, 2] = 0, c1b, c2b
    tv[t2, 0], tv[t2, 1], tv[t2, 2] = d, b, c
    tn[t2, 0], tn[t2, 1], tn[t2, 2] = n1a, t1, n2a
    tc[t2, 0], tc[t2, 1], tc[t2, 2] = c1a, 0, c2a
    tn[n2b, j1b] = t1
    tn[n1a, j1a] = t2
    vert_tri[a] = t1
    vert_tri[b] = t2
    vert_tri[c] = t1
    vert_tri[d] = t1
    return True, t1, t2


@njit(cache=True)
def _grow(a, used):
    b = np.empty(2 * a.shape[0] + 16, a.dtype)
    b[:used] = a[:used]
    return b


@njit(cache=True)
def _crosses(xs, ys, u, v, c, d):
    if c == u or c == v or d == u or d == v:
        return False
    oc = orient2d(xs[u], ys[u], xs[v], ys[v], xs[c], ys[c])
    od = orient2d(xs[u], ys[u], xs[v], ys[v], xs[d], ys[d])
    return (oc > 0 and od < 0) or (oc < 0 and od > 0)


@njit(cache=True)
def insert_segments(xs, ys, tv, tn, ntri, segs):
    """Insert ``segs`` into the triangulation in place; return (status, tc, i0, i1, i2).

    ``tc[t, i]`` is 1 when the edge opposite vertex ``i`` of triangle ``t`` is
    a constraint.
    """
    n = xs.shape[0]
    cap = tv.shape[0]
    tc = np.zeros((cap, 3), np.int8)
    vert_tri = np.full(n, -1, np.int32)
    for t in range(ntri):
        for i in range(3):
            if tv[t, i] >= 0:
                vert_tri[tv[t, i]] = t
    qcap = 4 * n + 16
    qa = np.empty(qcap, np.int64)  # circular queue of crossed edges (vertex pairs)
    qb = np.empty(qcap, np.int64)
    sa = np.empty(qcap, np.int64)  # stack of edges to make locally Delaunay
    sb = np.empty(qcap, np.int64)
    touched = np.empty(cap, np.int32)
    stamp = np.full(cap, -1, np.int64)

    for si in range(segs.shape[0]):
        u = segs[si, 0]
        v = segs[si, 1]
        ux, uy, vx, vy = xs[u], ys[u], xs[v], ys[v]
        # 1. the wedge at u containing the direction of v
        t = vert_tri[u]
        iu = _index_of(tv, t, u)
        start = t
        found = False
        done = False
        guard = 0
        while True:
            a = tv[t, (iu + 1) % 3]
            b = tv[t, (iu + 2) % 3]
            if a == v:
                _mark_edge(tv, tn, tc, t, (iu + 2) % 3)
                done = True
                break
            if b == v:
                _mark_edge(tv, tn, tc, t, (iu + 1) % 3)
                done = True
                break
            if a >= 0 and b >= 0:
                oa = orient2d(ux, uy, xs[a], ys[a], vx, vy)
                ob = orient2d(ux, uy, xs[b], ys[b], vx, vy)
                if oa == 0 and (xs[a] - ux) * (vx - ux) + (ys[a] - uy) * (vy - uy) > 0:
                    return ERR_ON_SEGMENT, tc, si, a, -1
                if ob == 0 and (xs[b] - ux) * (vx - ux) + (ys[b] - uy) * (vy - uy) > 0:
                    return ERR_ON_SEGMENT, tc, si, b, -1
                if oa > 0 and ob < 0:
                    found = True
                    break
            # next triangle counter-clockwise around u: across edge (u, b)
            t = tn[t, (iu + 1) % 3]
            iu = _index_of(tv, t, u)
            guard += 1
            if t == start or guard > cap:
                break
        if done:
            continue
        if not found:
            return ERR_INTERNAL, tc, si, -1, -1
        # 2. walk u -> v collecting the crossed edges; t = (u, r, l)
        r = tv[t, (iu + 1) % 3]
        l = tv[t, (iu + 2) % 3]
        qh = 0
        qn = 0
        cur = t
        cslot = iu
        while True:
            if tc[cur, cslot] != 0:
                return ERR_CROSS, tc, si, l, r
            if qn >= qcap:
                return ERR_INTERNAL, tc, si, -2, -1
            qa[qn] = l
            qb[qn] = r
            qn += 1
            nxt = tn[cur, cslot]
            jl = _index_of(tv, nxt, l)
            jr = _index_of(tv, nxt, r)
            w = tv[nxt, 3 - jl - jr]
            if w == v:
                break
            ow = orient2d(ux, uy, vx, vy, xs[w], ys[w])
            if ow == 0:
                return ERR_ON_SEGMENT, tc, si, w, -1
            if ow > 0:
                l = w
                cslot = jl
            else:
                r = w
                cslot = jr
            cur = nxt
        # 3. flip crossed edges away (Sloan 1993): a crossed edge whose
        # quadrilateral is strictly convex is flipped; if the new diagonal
        # still crosses u-v it goes back in the queue.  Terminates (Sloan).
        nt = 0
        size = qn
        qt = qn % qcap
        guard = 0
        while size > 0:
            x = qa[qh]
            y = qb[qh]
            qh = (qh + 1) % qcap
            size -= 1
            t1, i1 = _find_edge(tv, tn, vert_tri, x, y)
            if t1 < 0:
                return ERR_INTERNAL, tc, si, -3, -1
            ok, t1, t2 = _flip(tv, tn, tc, vert_tri, xs, ys, t1, i1, True)
            guard += 1
            if guard > 64 * (qn + 4) * (qn + 4):
                return ERR_INTERNAL, tc, si, -4, -1
            if not ok:
                qa[qt] = x
                qb[qt] = y
                qt = (qt + 1) % qcap
                size += 1
                continue
            for k2 in range(2):
                tt = t1 if k2 == 0 else t2
                if stamp[tt] != si:
                    stamp[tt] = si
                    touched[nt] = tt
                    nt += 1
            # new diagonal: t1 = (a, d, c), edge c-a ... the new edge is d-c (opposite a in t1)
            c = tv[t1, 2]
            d = tv[t1, 1]
            if _crosses(xs, ys, u, v, c, d):
                qa[qt] = c
                qb[qt] = d
                qt = (qt + 1) % qcap
                size += 1
        t1, i1 = _find_edge(tv, tn, vert_tri, u, v)
        if t1 < 0:
            return ERR_INTERNAL, tc, si, -5, -1
        _mark_edge(tv, tn, tc, t1, i1)
        # 4. restore the constrained Delaunay property (Lawson flips) around
        # every triangle that changed; flips propagate to the outer edges
        sp = 0
        for k in range(nt):
            tt = touched[k]
            if sp + 3 >= sa.shape[0]:
                sa = _grow(sa, sp)
                sb = _grow(sb, sp)
            for i in range(3):
                sa[sp] = tv[tt, (i + 1) % 3]
                sb[sp] = tv[tt, (i + 2) % 3]
                sp += 1
        guard = 0
        while sp > 0:
            sp -= 1
            x = sa[sp]
            y = sb[sp]
            if x < 0 or y < 0:
                continue
            t1, i1 = _find_edge(tv, tn, vert_tri, x, y)
            if t1 < 0 or tc[t1, i1] != 0 or tv[t1, 2] < 0:
                continue
            t2 = tn[t1, i1]
            if tv[t2, 2] < 0:
                continue
            i2 = _slot_of(tn, t2, t1)
            a = tv[t1, 0]
            b = tv[t1, 1]
            c = tv[t1, 2]
            d = tv[t2, i2]
            if incircle(xs[a], ys[a], xs[b], ys[b], xs[c], ys[c], xs[d], ys[d]) <= 0:
                continue
            ok, t1, t2 = _flip(tv, tn, tc, vert_tri, xs, ys, t1, i1, True)
            if not ok:
                return ERR_INTERNAL, tc, si, -6, -1
            guard += 1
            if guard > 16 * cap:
                return ERR_INTERNAL, tc, si, -7, -1
            # t1 = (a, d, c), t2 = (d, b, c): the four outer edges
            if sp + 4 >= sa.shape[0]:
                sa = _grow(sa, sp)
                sb = _grow(sb, sp)
            sa[sp], sb[sp] = tv[t1, 0], tv[t1, 1]
            sa[sp + 1], sb[sp + 1] = tv[t1, 2], tv[t1, 0]
            sa[sp + 2], sb[sp + 2] = tv[t2, 0], tv[t2, 1]
            sa[sp + 3], sb[sp + 3] = tv[t2, 1], tv[t2, 2]
            sp += 4
    return OK, tc, -1, -1, -1


@njit(cache=True, inline="always")
def even_odd_parities(tv, tn, tc, ntri):
    """Each triangle's parity (int8): 0 for the infinite ones, flipped across every constrained edge, by
    a breadth-first walk from the outside (the even-odd rule)."""
    par = np.full(ntri, -1, np.int8)
    queue = np.empty(ntri, np.int32)
    qh = 0
    qt = 0
    for t in range(ntri):
        if tv[t, 2] < 0:
            par[t] = 0
            queue[qt] = t
            qt += 1
    while qh < qt:
        t = queue[qh]
        qh += 1
        for i in range(3):
            o = tn[t, i]
            if par[o] < 0:
                par[o] = par[t] ^ tc[t, i]
                queue[qt] = o
                qt += 1
    return par


@njit(cache=True)
def inside_triangles(tv, tn, tc, ntri):
    """Triangles of odd parity (even-odd rule), as an (m, 3) int64 array."""
    par = even_odd_parities(tv, tn, tc, ntri)
    m = 0
    for t in range(ntri):
        if par[t] == 1:
            m += 1
    out = np.empty((m, 3), np.int64)
    k = 0
    for t in range(ntri):
        if par[t] == 1:
            out[k, 0] = tv[t, 0]
            out[k, 1] = tv[t, 1]
            out[k, 2] = tv[t, 2]
            k += 1
    return out


@njit(cache=True)
def inside_counts(tv, tn, tc, ntri, start):
    """The first pass of :func:`inside_canonical`: the parities and the domain triangle count; ``start``
    (n+1,) zeros becomes the bucket starts."""
    par = even_odd_parities(tv, tn, tc, ntri)
    n = start.shape[0] - 1
    m = 0
    for t in range(ntri):
        if par[t] == 1:
            a = min(tv[t, 0], tv[t, 1], tv[t, 2])
            start[a + 1] += 1
            m += 1
    for v in range(n):
        start[v + 1] += start[v]
    return par, m


@njit(cache=True)
def inside_fill(tv, par, ntri, start, fill, out):
    """The second pass of :func:`inside_canonical`: each domain triangle rotated min-first into its bucket
    (``fill``: a copy of ``start[:n]``, the write cursors)."""
    for t in range(ntri):
        if par[t] == 1:
            a, b, c = _min_first(np.int64(tv[t, 0]), np.int64(tv[t, 1]), np.int64(tv[t, 2]))
            bucket_insert(out, start, fill, a, b, c)


def inside_canonical(tv, tn, tc, ntri, n):
    """:func:`inside_triangles` already in :func:`hdmesh.mesh.canonical_simplices` form, in two passes.

    The same rows as ``canonical_simplices(inside_triangles(...))`` (ids in ``[0, n)``): each odd-parity
    triangle rotated to start at its smallest id, bucketed by that id (counting sort) and each bucket
    sorted by its other two ids (insertion, as :func:`hdmesh.kernel.canonical.sorted_triangles_min_first`);
    triangles are distinct, so that is the lexicographic order.  Read straight from the kernel's int32
    table, no intermediate (m, 3) arrays; the result is a numpy-owned array (a frozen ``Level`` holds it
    without a copy).
    """
    start = np.zeros(n + 1, dtype=np.int64)  # numpy's arrays: huge pages (see cdt_removal.remove_from_cdt)
    par, m = inside_counts(tv, tn, tc, ntri, start)
    out = np.empty((m, 3), dtype=np.int64)
    inside_fill(tv, par, ntri, start, start[:n].copy(), out)
    return out


def loops_cdt_canonical(local, segs):
    """Even-odd CDT of trusted, validated input as canonical rows: ``(status, simplices or None)``.

    ``local`` (n, 2) int64 points in the local frame (each coordinate's minimum 0, extent below
    ``2**MAX_EXTENT_BITS``, not all collinear), ``segs`` (k, 2) int64 closed loops as
    :func:`hdmesh.kernel.validate._as_segments` returns them.  The same triangles as
    ``canonical_simplices(constrained_delaunay2d(local, segs))``, without the facade's checks of the
    points; on a non-OK kernel status the caller repeats the call through
    :func:`hdmesh.constrained_delaunay2d`, which raises its usual error.
    """
    from hdmesh.kernel import triangulate2d as k2

    status, tv, tn, ntri, _i0, _i1 = k2.delaunay_local(local)
    if status != k2.OK:
        return status, None
    xs = np.ascontiguousarray(local[:, 0])
    ys = np.ascontiguousarray(local[:, 1])
    status, tc, _si, _a, _b = insert_segments(xs, ys, tv, tn, ntri, segs)
    if status != OK:
        return status, None
    return OK, inside_canonical(tv, tn, tc, ntri, len(local))
