"""Local removal of an independent set of vertices from a 2D Delaunay triangulation.

Private: call :func:`hdmesh.kernel.api.remove_vertices`.

For each removed vertex ``v`` (no two removed vertices share an edge, so the
holes are disjoint), the star of ``v`` is deleted and its hole is filled with
the triangles of the Delaunay triangulation of the link vertices of ``v``
that lie inside the star: for an interior vertex by Delaunay ears of the
star-shaped link polygon (no allocation), for a hull vertex by the kernel's
triangulation of the link vertices filtered by an exact centroid test.  That is exact for the symbolically perturbed
points: the link edges are Delaunay edges of the remaining points, hence of
the link vertices, so no such triangle straddles the star's boundary, and a
triangle with an empty (perturbed) circle among all remaining points is one
among the link vertices and vice versa inside the hole.  The small
triangulations are computed by the same kernel
(:func:`hdmesh.kernel.triangulate2d.triangulate`) with the same lexicographic
tie-break, so the result equals a from-scratch :func:`hdmesh.delaunay2d` of the
remaining points (tested).  Hull vertices work the same way: their link is an
open chain, and the star polygon is ``v`` followed by the chain.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hdmesh.kernel.triangulate2d import triangulate
from hdmesh.kernel.predicates2d import incircle, orient2d

OK = 0
ERR_ADJACENT = 6  # info: two removed vertices that share an edge
ERR_NOT_MANIFOLD = 7  # info: a vertex whose star is not a fan
ERR_NOT_CCW = 8  # info: the row of a triangle that is not counter-clockwise


@njit(cache=True, inline="always")
def _push(out, no, a, b, c):
    """Append triangle (a, b, c) as row ``no`` of ``out``, doubling ``out`` when full."""
    if no >= out.shape[0]:
        grown = np.empty((2 * out.shape[0] + 8, 3), np.int64)
        grown[:no] = out[:no]
        out = grown
    out[no, 0] = a
    out[no, 1] = b
    out[no, 2] = c
    return out, no + 1


@njit(cache=True)
def _inside_polygon3(qx, qy, px, py, k):
    """Even-odd test of (qx, qy) against the closed polygon (px[:k], py[:k]); all coordinates pre-scaled."""
    cnt = 0
    for i in range(k):
        j = i + 1 if i + 1 < k else 0
        ax, ay, bx, by = px[i], py[i], px[j], py[j]
        if (ay > qy) != (by > qy):
            o = orient2d(ax, ay, bx, by, qx, qy)
            if (o > 0) == (by > ay):
                cnt += 1
    return cnt % 2 == 1


@njit(cache=True)
def remove_from_delaunay(xs, ys, simp, removed):
    """Return (status, simplices, info0, info1): the triangulation without the ``removed`` vertices."""
    n = xs.shape[0]
    m = simp.shape[0]
    # the stars of the removed vertices only (CSR over removed ids) and the
    # kept triangles; only the stars' orientations are checked (the kept
    # triangles are passed through: checking them costs a cache miss each)
    rid = np.full(n, -1, np.int64)
    nr = 0
    for v in range(n):
        if removed[v]:
            rid[v] = nr
            nr += 1
    rverts = np.empty(nr, np.int64)
    for v in range(n):
        if removed[v]:
            rverts[rid[v]] = v
    ptr = np.zeros(nr + 1, np.int64)
    out = np.empty((m, 3), np.int64)
    no = 0
    for t in range(m):
        a = simp[t, 0]
        b = simp[t, 1]
        c = simp[t, 2]
        if removed[a] or removed[b] or removed[c]:
            if orient2d(xs[a], ys[a], xs[b], ys[b], xs[c], ys[c]) <= 0:
                return ERR_NOT_CCW, out[:0], t, -1
            for i in range(3):
                r = rid[simp[t, i]]
                if r >= 0:
                    ptr[r + 1] += 1
        else:
            out[no, 0] = a
            out[no, 1] = b
            out[no, 2] = c
            no += 1
    for r in range(nr):
        ptr[r + 1] += ptr[r]
    inc = np.empty(ptr[nr], np.int64)
    fill = ptr[:-1].copy()
    for t in range(m):
        if removed[simp[t, 0]] or removed[simp[t, 1]] or removed[simp[t, 2]]:
            for i in range(3):
                r = rid[simp[t, i]]
                if r >= 0:
                    inc[fill[r]] = t
                    fill[r] += 1
    maxdeg = 0
    for r in range(nr):
        maxdeg = max(maxdeg, ptr[r + 1] - ptr[r])
    la = np.empty(maxdeg, np.int64)
    lb = np.empty(maxdeg, np.int64)
    used = np.zeros(maxdeg, np.bool_)
    chain = np.empty(maxdeg + 2, np.int64)
    st_ia = np.empty(maxdeg + 2, np.int64)
    st_ib = np.empty(maxdeg + 2, np.int64)
    lx = np.empty(maxdeg + 2, np.int64)
    ly = np.empty(maxdeg + 2, np.int64)
    px = np.empty(maxdeg + 2, np.int64)
    py = np.empty(maxdeg + 2, np.int64)
    for r in range(nr):
        v = rverts[r]
        k = ptr[r + 1] - ptr[r]
        if k == 0:
            continue
        for j in range(k):
            t = inc[ptr[r] + j]
            i = 0
            while simp[t, i] != v:
                i += 1
            a = simp[t, (i + 1) % 3]
            b = simp[t, (i + 2) % 3]
            if removed[a]:
                return ERR_ADJACENT, out[:0], v, a
            if removed[b]:
                return ERR_ADJACENT, out[:0], v, b
            la[j] = a
            lb[j] = b
            used[j] = False
        # the link in CCW order; on the hull it starts where no triangle ends
        start = la[0]
        hull = False
        for j in range(k):
            isend = False
            for j2 in range(k):
                if lb[j2] == la[j]:
                    isend = True
                    break
            if not isend:
                start = la[j]
                hull = True
                break
        nc = 0
        chain[nc] = start
        nc += 1
        cur = start
        for _ in range(k):
            nxt = -1
            for j in range(k):
                if not used[j] and la[j] == cur:
                    used[j] = True
                    nxt = lb[j]
                    break
            if nxt < 0:
                return ERR_NOT_MANIFOLD, out[:0], v, cur
            if nxt == start and not hull:
                break
            chain[nc] = nxt
            nc += 1
            cur = nxt
        if not hull:
            # interior vertex: Delaunay ears of the star-shaped link polygon.
            # Sub-problem (ia, ib): base edge P[ia] -> P[ib] with the chain
            # P[ib+1 .. ia-1] on its left (P[nc] = P[0]); the apex is the chain
            # vertex strictly left of the base whose perturbed circle holds no
            # other such vertex (the pencil of circles through the base orders
            # them).  Every edge met is a Delaunay edge of the link vertices,
            # so the ear triangle is the Delaunay one and lies in the hole.
            chain[nc] = chain[0]
            sp = 0
            st_ia[0] = nc
            st_ib[0] = 1
            sp = 1
            while sp > 0:
                sp -= 1
                ia = st_ia[sp]
                ib = st_ib[sp]
                a = chain[ia]
                b = chain[ib]
                c = -1
                for x in range(ib + 1, ia):
                    px_ = chain[x]
                    if orient2d(xs[a], ys[a], xs[b], ys[b], xs[px_], ys[px_]) <= 0:
                        continue
                    if c < 0:
                        c = x
                    else:
                        pc = chain[c]
                        if incircle(xs[a], ys[a], xs[b], ys[b], xs[pc], ys[pc], xs[px_], ys[px_]) > 0:
                            c = x
                if c < 0:
                    return ERR_NOT_MANIFOLD, out[:0], v, a
                out, no = _push(out, no, a, b, chain[c])
                if c - ib >= 2:
                    st_ia[sp] = c
                    st_ib[sp] = ib
                    sp += 1
                if ia - c >= 2:
                    st_ia[sp] = ia
                    st_ib[sp] = c
                    sp += 1
            continue
        # hull vertex: Delaunay triangulation of the link vertices, keeping the
        # triangles inside the star polygon (scaled by 3 for an exact centroid test)
        npoly = 0
        if hull:
            px[npoly] = 3 * xs[v]
            py[npoly] = 3 * ys[v]
            npoly += 1
        for j in range(nc):
            px[npoly] = 3 * xs[chain[j]]
            py[npoly] = 3 * ys[chain[j]]
            npoly += 1
        mx = xs[chain[0]]
        my = ys[chain[0]]
        for j in range(nc):
            mx = min(mx, xs[chain[j]])
            my = min(my, ys[chain[j]])
        for j in range(nc):
            lx[j] = xs[chain[j]] - mx
            ly[j] = ys[chain[j]] - my
        if nc < 3:
            continue
        status, tv, tn, ntri, _, _ = triangulate(lx[:nc].copy(), ly[:nc].copy(), np.arange(nc))
        if status != 0:
            continue  # collinear link: the hole has no area (hull vertex on a flat side)
        for t in range(ntri):
            if tv[t, 2] < 0:
                continue
            a = chain[tv[t, 0]]
            b = chain[tv[t, 1]]
            c = chain[tv[t, 2]]
            qx = xs[a] + xs[b] + xs[c]
            qy = ys[a] + ys[b] + ys[c]
            if _inside_polygon3(qx, qy, px, py, npoly):
                out, no = _push(out, no, a, b, c)
    return OK, out[:no].copy(), -1, -1
