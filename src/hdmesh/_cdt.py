"""Constrained Delaunay triangulation by segment insertion, and the even-odd domain.

Private: call :func:`hdmesh.constrained_delaunay2d`, which validates the
segments (indices, zero length, repeats, closed loops).  This module detects
what needs the geometry: segments that cross, and points lying in the interior
of a segment.

Method
------
Start from the Delaunay triangulation of :mod:`hdmesh._delaunay2d` (ghost
triangles included) and insert each segment ``(u, v)`` in input order:

1. Turn around ``u`` to the triangle whose wedge at ``u`` contains the
   direction of ``v``.  If ``v`` is a neighbour of ``u`` the segment is already
   an edge: mark it constrained.  A neighbour collinear with and in the
   direction of ``v`` lies in the segment's interior: error.
2. Walk from ``u`` to ``v`` across the triangles the segment crosses (exact
   ``orient2d``), collecting the vertices left and right of it.  Crossing a
   constrained edge means two segments cross; meeting a vertex exactly on the
   segment means a point lies in its interior: errors, reported with the ids.
3. Delete the crossed triangles and re-triangulate the two pseudo-polygons on
   either side by the recursive constrained Delaunay algorithm (Anglada 1997):
   for the base edge ``(a, b)`` pick the chain vertex ``c`` whose circle
   ``(a, b, c)`` contains no other chain vertex, using the same symbolically
   perturbed :func:`hdmesh.predicates.incircle`, and recurse on ``(c, b)`` and
   ``(a, c)``.  The slots of the deleted triangles are reused (there are
   exactly as many new triangles).

With the perturbation the points are in general position, so the constrained
Delaunay triangulation of (point set, segment set) is unique and the result
does not depend on the input order of points or segments.

Finally every triangle gets a parity: ghost triangles (outside the hull) are
0, and crossing an edge flips the parity exactly when the edge is a
constraint.  Because every segment vertex has degree 2 (closed loops), the
parity does not depend on the path, and the triangles of parity 1 are the
domain by the even-odd rule (holes and several components included).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hdmesh.predicates import incircle, orient2d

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
        if tv[t, 2] >= 0:
            for i in range(3):
                vert_tri[tv[t, i]] = t
    crossed = np.empty(cap, np.int32)
    lch = np.empty(n + 2, np.int64)  # left chain: u, L1 .. Lp, v
    rch = np.empty(n + 2, np.int64)
    lext_t = np.empty(n + 2, np.int32)  # external triangle of the chain edge i -> i+1
    lext_j = np.empty(n + 2, np.int32)
    rext_t = np.empty(n + 2, np.int32)
    rext_j = np.empty(n + 2, np.int32)
    poly = np.empty(n + 3, np.int64)
    pext_t = np.empty(n + 3, np.int32)
    pext_j = np.empty(n + 3, np.int32)
    st_ia = np.empty(n + 3, np.int64)
    st_ib = np.empty(n + 3, np.int64)
    st_par = np.empty(n + 3, np.int32)
    st_slot = np.empty(n + 3, np.int32)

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
        # 2. walk u -> v; t = (u, r, l) with r = a (right of u->v), l = b (left)
        r = tv[t, (iu + 1) % 3]
        l = tv[t, (iu + 2) % 3]
        ncr = 0
        crossed[ncr] = t
        ncr += 1
        lch[0] = u
        rch[0] = u
        np_ = 1
        nq = 1
        lch[np_] = l
        rch[nq] = r
        # chain edges (u, l) and (u, r) of the first triangle
        o = tn[t, (iu + 1) % 3]  # opposite r: edge (l, u)
        lext_t[0] = o
        lext_j[0] = _slot_of(tn, o, t)
        o = tn[t, (iu + 2) % 3]  # opposite l: edge (u, r)
        rext_t[0] = o
        rext_j[0] = _slot_of(tn, o, t)
        np_ += 1
        nq += 1
        # crossed edge (l, r) is opposite u in t
        cur = t
        cslot = iu
        while True:
            if tc[cur, cslot] != 0:
                return ERR_CROSS, tc, si, l, r
            nxt = tn[cur, cslot]
            jl = _index_of(tv, nxt, l)
            jr = _index_of(tv, nxt, r)
            jw = 3 - jl - jr
            w = tv[nxt, jw]
            crossed[ncr] = nxt
            ncr += 1
            if w == v:
                # last triangle (l, r, v): chain edges (l, v) and (r, v)
                o = tn[nxt, jr]
                lext_t[np_ - 1] = o
                lext_j[np_ - 1] = _slot_of(tn, o, nxt)
                lch[np_] = v
                np_ += 1
                o = tn[nxt, jl]
                rext_t[nq - 1] = o
                rext_j[nq - 1] = _slot_of(tn, o, nxt)
                rch[nq] = v
                nq += 1
                break
            ow = orient2d(ux, uy, vx, vy, xs[w], ys[w])
            if ow == 0:
                return ERR_ON_SEGMENT, tc, si, w, -1
            if ow > 0:
                # w left: chain edge (l, w) is opposite r; next crossed edge (w, r)
                o = tn[nxt, jr]
                lext_t[np_ - 1] = o
                lext_j[np_ - 1] = _slot_of(tn, o, nxt)
                lch[np_] = w
                np_ += 1
                l = w
                cslot = jl
            else:
                o = tn[nxt, jl]
                rext_t[nq - 1] = o
                rext_j[nq - 1] = _slot_of(tn, o, nxt)
                rch[nq] = w
                nq += 1
                r = w
                cslot = jr
            cur = nxt
        # 3. re-triangulate both sides, reusing the crossed slots
        used = 0
        top_left = -1
        for side in range(2):
            # polygon P[0..m-1] CCW with base edge P[0] -> P[1]; edge j is P[j] -> P[j+1]
            if side == 0:
                m = np_  # u, v, L_p .. L_1
                poly[0] = u
                poly[1] = v
                for j in range(2, m):
                    poly[j] = lch[m - j]
                for j in range(1, m):
                    # edge between L_{p+1-j} and L_{p+2-j}, p = m - 2
                    pext_t[j] = lext_t[m - 1 - j]
                    pext_j[j] = lext_j[m - 1 - j]
            else:
                m = nq  # v, u, R_1 .. R_q
                poly[0] = v
                poly[1] = u
                for j in range(2, m):
                    poly[j] = rch[j - 1]
                for j in range(1, m):
                    pext_t[j] = rext_t[j - 1]
                    pext_j[j] = rext_j[j - 1]
            poly[m] = poly[0]
            sp = 0
            st_ia[sp] = m
            st_ib[sp] = 1
            st_par[sp] = top_left if side == 1 else -1
            st_slot[sp] = 2
            sp += 1
            while sp > 0:
                sp -= 1
                ia = st_ia[sp]
                ib = st_ib[sp]
                par = st_par[sp]
                pslot = st_slot[sp]
                if ia == ib + 1:
                    # polygon edge ib: link the parent with the outside
                    et = pext_t[ib]
                    ej = pext_j[ib]
                    tn[par, pslot] = et
                    tn[et, ej] = par
                    tc[par, pslot] = tc[et, ej]
                    continue
                pa = poly[ia]
                pb = poly[ib]
                c = ib + 1
                for x in range(ib + 2, ia):
                    pc = poly[c]
                    px_ = poly[x]
                    if incircle(xs[pa], ys[pa], xs[pb], ys[pb], xs[pc], ys[pc], xs[px_], ys[px_]) > 0:
                        c = x
                s = crossed[used]
                used += 1
                pc = poly[c]
                tv[s, 0] = pa
                tv[s, 1] = pb
                tv[s, 2] = pc
                vert_tri[pa] = s
                vert_tri[pb] = s
                vert_tri[pc] = s
                tn[s, 2] = par
                if par >= 0:
                    tn[par, pslot] = s
                    tc[s, 2] = tc[par, pslot]
                else:
                    tc[s, 2] = 1  # the segment itself
                    top_left = s
                tc[s, 0] = 0
                tc[s, 1] = 0
                # opposite pa: edge pb -> pc, sub-polygon (c, ib); opposite pb: (ia, c)
                st_ia[sp] = c
                st_ib[sp] = ib
                st_par[sp] = s
                st_slot[sp] = 0
                sp += 1
                st_ia[sp] = ia
                st_ib[sp] = c
                st_par[sp] = s
                st_slot[sp] = 1
                sp += 1
        if used != ncr:
            return ERR_INTERNAL, tc, si, used, ncr
    return OK, tc, -1, -1, -1


@njit(cache=True)
def inside_triangles(tv, tn, tc, ntri):
    """Triangles of odd parity (even-odd rule), as an (m, 3) int64 array."""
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
