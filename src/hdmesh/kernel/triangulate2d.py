"""Incremental 2D Delaunay triangulation (Bowyer-Watson) on validated int64 points.

Private: call :func:`hdmesh.delaunay2d`, which validates and translates the
input.  This module assumes ``(n, 2)`` int64 points with each coordinate in
``[0, 2**MAX_EXTENT_BITS)``, no duplicates and not all collinear (it still
reports those cases with a status code instead of misbehaving).

Data structure
--------------
Triangles live in two ``int32`` arrays of shape ``(cap, 3)``: ``tv[t, i]`` the
vertex ids (rows of ``points``, CCW) and ``tn[t, i]`` the triangle across the
edge *opposite* vertex ``i`` (scipy's ``neighbors`` convention).  The
triangulation is closed into a sphere by one *infinite vertex* ``INF = -1``:
each hull edge ``(u, v)`` (with the outside to the left of ``u -> v``) carries
a ghost triangle ``(u, v, INF)``, always with ``INF`` at position 2.  Every
triangle therefore has three neighbours and no ``-1`` neighbour exists.  With
``n`` points there are exactly ``2 n - 2`` triangles, ghosts included, at all
times after the first three points, so slots are reused and never leak.

Algorithm
---------
Points are inserted in a biased randomized insertion order (BRIO, Amenta,
Choi and Rote 2003): geometric rounds drawn with a fixed seed, each round
sorted along a Hilbert curve, so that consecutive points are close and the
visibility walk from the last created triangle is short.  For each point:

1. *Locate* by a visibility walk (cross any edge that has the point strictly
   on its other side, starting the edge scan at a rotating offset).  It stops
   in a real triangle containing the point (closed) or in a ghost triangle
   whose hull edge sees the point strictly.  Either is in conflict.
2. *Cavity*: depth-first search over neighbours in conflict.  A real triangle
   conflicts when :func:`hdmesh.kernel.predicates2d.incircle` (exact, symbolically
   perturbed) is positive; a ghost ``(u, v, INF)`` when ``orient2d(u, v, p) > 0``
   or ``p`` is collinear with and strictly inside the segment ``uv``
   (the limit of the lifted picture; no perturbation is needed there).
3. *Re-triangulate*: every cavity boundary edge ``(u, v)`` makes the new
   triangle ``(u, v, p)``; neighbours among new triangles are linked through a
   per-vertex table.

The insertion order only affects speed: the result is the unique Delaunay
triangulation of the perturbed point set.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hdmesh.kernel.predicates2d import incircle, orient2d

INF = -1

OK = 0
ERR_DUPLICATE = 1
ERR_COLLINEAR = 2
ERR_INTERNAL = 3


@njit(cache=True)
def _hilbert_keys(xs, ys, nbits):
    """Hilbert curve index of each point on a ``2**nbits`` grid (one scale for both axes)."""
    n = xs.shape[0]
    ext = np.int64(1)
    for i in range(n):
        ext = max(ext, xs[i], ys[i])
    shift = 0
    while (ext >> shift) >= (np.int64(1) << nbits):
        shift += 1
    side = np.int64(1) << nbits
    keys = np.empty(n, np.int64)
    for i in range(n):
        x = xs[i] >> shift
        y = ys[i] >> shift
        d = np.int64(0)
        s = side >> 1
        while s > 0:
            rx = (x & s) > 0
            ry = (y & s) > 0
            d += s * s * ((3 * rx) ^ ry)
            if not ry:
                if rx:
                    x = side - 1 - x
                    y = side - 1 - y
                x, y = y, x
            s >>= 1
        keys[i] = d
    return keys


def insertion_order(xs, ys, *, seed=0):
    """BRIO order: random geometric rounds (fixed seed), Hilbert-sorted within each."""
    n = xs.shape[0]
    keys = _hilbert_keys(xs, ys, 12)
    rng = np.random.default_rng(seed)
    u = rng.random(n)
    # round r holds the points with 2**-(r+1) <= u < 2**-r: the last round
    # (r = 0) is half of the points, the one before a quarter, ...
    level = np.minimum(np.floor(-np.log2(np.maximum(u, 1e-300))), 30).astype(np.int64)
    keys = ((30 - level) << 33) | keys
    return np.argsort(keys)


@njit(cache=True)
def _in_conflict(tv, t, xs, ys, p):
    px = xs[p]
    py = ys[p]
    a = tv[t, 0]
    b = tv[t, 1]
    c = tv[t, 2]
    if c < 0:
        o = orient2d(xs[a], ys[a], xs[b], ys[b], px, py)
        if o > 0:
            return True
        if o < 0:
            return False
        # collinear with the hull edge: in conflict iff strictly inside it
        dot1 = (px - xs[a]) * (xs[b] - xs[a]) + (py - ys[a]) * (ys[b] - ys[a])
        dot2 = (px - xs[b]) * (xs[a] - xs[b]) + (py - ys[b]) * (ys[a] - ys[b])
        return dot1 > 0 and dot2 > 0
    return incircle(xs[a], ys[a], xs[b], ys[b], xs[c], ys[c], px, py) > 0


@njit(cache=True)
def start_triangulation(xs, ys, order, n, cap):
    """The first triangle of ``order[:n]`` and its three ghosts, in arrays of ``cap`` slots.

    Swaps the first point not collinear with ``order[0]``, ``order[1]`` into ``order[2]`` (in
    place).  Returns ``(status, tv, tn, ntri, info0, info1)``; insert ``order[3:n]`` next with
    :func:`insert_points`.
    """
    tv = np.full((cap, 3), -2, np.int32)
    tn = np.full((cap, 3), -2, np.int32)
    if n < 3:
        return ERR_COLLINEAR, tv, tn, 0, -1, -1
    p0 = order[0]
    p1 = order[1]
    if xs[p0] == xs[p1] and ys[p0] == ys[p1]:
        return ERR_DUPLICATE, tv, tn, 0, p0, p1
    k = -1
    for j in range(2, n):
        q = order[j]
        if orient2d(xs[p0], ys[p0], xs[p1], ys[p1], xs[q], ys[q]) != 0:
            k = j
            break
    if k < 0:
        return ERR_COLLINEAR, tv, tn, 0, -1, -1
    order[2], order[k] = order[k], order[2]
    a = p0
    b = p1
    c = order[2]
    if orient2d(xs[a], ys[a], xs[b], ys[b], xs[c], ys[c]) < 0:
        a, b = b, a
    # triangle 0 = (a, b, c); ghosts 1 = (c, b, INF), 2 = (a, c, INF), 3 = (b, a, INF)
    tv[0, 0], tv[0, 1], tv[0, 2] = a, b, c
    tn[0, 0], tn[0, 1], tn[0, 2] = 1, 2, 3
    tv[1, 0], tv[1, 1], tv[1, 2] = c, b, INF
    tn[1, 0], tn[1, 1], tn[1, 2] = 3, 2, 0
    tv[2, 0], tv[2, 1], tv[2, 2] = a, c, INF
    tn[2, 0], tn[2, 1], tn[2, 2] = 1, 3, 0
    tv[3, 0], tv[3, 1], tv[3, 2] = b, a, INF
    tn[3, 0], tn[3, 1], tn[3, 2] = 2, 1, 0
    return OK, tv, tn, 4, -1, -1


@njit(cache=True)
def triangulate(xs, ys, order):
    """Delaunay triangulation with ghost triangles.

    Returns ``(status, tv, tn, ntri, info0, info1)``; ``status`` is ``OK`` or an
    ``ERR_*`` code (``ERR_DUPLICATE``: rows ``info0`` and ``info1`` coincide).
    """
    n = xs.shape[0]
    order = order.copy()
    status, tv, tn, ntri, i0, i1 = start_triangulation(xs, ys, order, n, 2 * n + 4)
    if status != OK:
        return status, tv, tn, ntri, i0, i1
    status, ntri, _, i0, i1 = insert_points(xs, ys, order, 3, n, tv, tn, ntri, 0)
    return status, tv, tn, ntri, i0, i1


@njit(cache=True)
def insert_points(xs, ys, order, lo, hi, tv, tn, ntri, last):
    """Insert the points ``order[lo:hi]`` into the triangulation ``tv, tn`` (``ntri`` slots used).

    The arrays must have room for ``2 * (points present after) + 4`` triangles; ``last`` is a
    triangle to start the first walk from.  Returns ``(status, ntri, last, info0, info1)``.  The
    triangulation before the call may come from any insertion order (it is the unique Delaunay
    triangulation of its points), so this also continues a finished one with more points.
    """
    cap = tv.shape[0]
    n = xs.shape[0]
    mark = np.full(cap, -1, np.int64)  # 2*stamp: in the cavity, 2*stamp+1: tested, not
    stack = np.empty(cap, np.int32)
    cavity = np.empty(cap, np.int32)
    bu = np.empty(cap, np.int32)
    bv = np.empty(cap, np.int32)
    bo = np.empty(cap, np.int32)
    bj = np.empty(cap, np.int32)
    newt = np.empty(cap, np.int32)
    start_of = np.full(n + 1, -1, np.int32)  # vertex (INF -> n) -> new triangle
    rot = 0
    for it in range(lo, hi):
        p = order[it]
        px = xs[p]
        py = ys[p]
        # 1. locate
        t = last
        steps = 0
        while True:
            if tv[t, 2] < 0:
                break
            moved = False
            for kk in range(3):
                i = (kk + rot) % 3
                e0 = tv[t, (i + 1) % 3]
                e1 = tv[t, (i + 2) % 3]
                if orient2d(xs[e0], ys[e0], xs[e1], ys[e1], px, py) < 0:
                    t = tn[t, i]
                    moved = True
                    break
            rot = (rot + 1) % 3
            if not moved:
                break
            steps += 1
            if steps > 4 * cap:
                return ERR_INTERNAL, ntri, last, p, -1
        if tv[t, 2] >= 0:
            for i in range(3):
                q = tv[t, i]
                if xs[q] == px and ys[q] == py:
                    return ERR_DUPLICATE, ntri, last, q, p
        # 2. cavity
        ins = 2 * it
        outs = 2 * it + 1
        mark[t] = ins
        ncav = 0
        nb = 0
        sp = 0
        stack[sp] = t
        sp += 1
        while sp > 0:
            sp -= 1
            c0 = stack[sp]
            cavity[ncav] = c0
            ncav += 1
            for i in range(3):
                o = tn[c0, i]
                mo = mark[o]
                if mo == ins:
                    continue
                if mo != outs:
                    if _in_conflict(tv, o, xs, ys, p):
                        mark[o] = ins
                        stack[sp] = o
                        sp += 1
                        continue
                    mark[o] = outs
                # boundary edge of the cavity
                bu[nb] = tv[c0, (i + 1) % 3]
                bv[nb] = tv[c0, (i + 2) % 3]
                bo[nb] = o
                for j in range(3):
                    if tn[o, j] == c0:
                        bj[nb] = j
                        break
                nb += 1
        if nb != ncav + 2:
            return ERR_INTERNAL, ntri, last, p, -1
        # 3. new triangles (u, v, p), reusing the cavity's slots
        for k2 in range(nb):
            if k2 < ncav:
                s = cavity[k2]
            else:
                s = ntri
                ntri += 1
            newt[k2] = s
            u = bu[k2]
            tv[s, 0] = u
            tv[s, 1] = bv[k2]
            tv[s, 2] = p
            tn[s, 2] = bo[k2]
            tn[bo[k2], bj[k2]] = s
            start_of[u if u >= 0 else n] = s
        for k2 in range(nb):
            s = newt[k2]
            v = bv[k2]
            s2 = start_of[v if v >= 0 else n]
            tn[s, 0] = s2
            tn[s2, 1] = s
        for k2 in range(nb):
            s = newt[k2]
            if bu[k2] < 0:
                # (INF, v, p) -> (v, p, INF)
                v0, v1, v2 = tv[s, 0], tv[s, 1], tv[s, 2]
                n0, n1, n2 = tn[s, 0], tn[s, 1], tn[s, 2]
                tv[s, 0], tv[s, 1], tv[s, 2] = v1, v2, v0
                tn[s, 0], tn[s, 1], tn[s, 2] = n1, n2, n0
            elif bv[k2] < 0:
                # (u, INF, p) -> (p, u, INF)
                v0, v1, v2 = tv[s, 0], tv[s, 1], tv[s, 2]
                n0, n1, n2 = tn[s, 0], tn[s, 1], tn[s, 2]
                tv[s, 0], tv[s, 1], tv[s, 2] = v2, v0, v1
                tn[s, 0], tn[s, 1], tn[s, 2] = n2, n0, n1
            else:
                last = s
    return OK, ntri, last, -1, -1




@njit(cache=True)
def real_triangles(tv, ntri):
    """The finite triangles (rows of ``tv`` without ``INF``) as an (m, 3) int64 array."""
    m = 0
    for t in range(ntri):
        if tv[t, 2] >= 0:
            m += 1
    out = np.empty((m, 3), np.int64)
    k = 0
    for t in range(ntri):
        if tv[t, 2] >= 0:
            out[k, 0] = tv[t, 0]
            out[k, 1] = tv[t, 1]
            out[k, 2] = tv[t, 2]
            k += 1
    return out


@njit(cache=True)
def _renumber(tv, ntri, order):
    for t in range(ntri):
        for i in range(3):
            v = tv[t, i]
            if v >= 0:
                tv[t, i] = order[v]


def delaunay_local(local):
    """Triangulate validated local points; returns (status, tv, tn, ntri, info0, info1).

    The kernel runs on the points renumbered in insertion order (consecutive
    insertions then touch neighbouring memory); vertex ids and the ``info``
    ids are mapped back to rows of ``local`` before returning.
    """
    xs = np.ascontiguousarray(local[:, 0], dtype=np.int64)
    ys = np.ascontiguousarray(local[:, 1], dtype=np.int64)
    order = insertion_order(xs, ys).astype(np.int64)
    status, tv, tn, ntri, i0, i1 = triangulate(xs[order], ys[order], np.arange(len(order), dtype=np.int64))
    _renumber(tv, ntri, order)
    if i0 >= 0:
        i0 = int(order[i0])
    if i1 >= 0:
        i1 = int(order[i1])
    if status == ERR_DUPLICATE and i0 > i1:
        i0, i1 = i1, i0
    return status, tv, tn, ntri, i0, i1
