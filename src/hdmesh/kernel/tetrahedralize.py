"""The 3D Delaunay kernel: incremental Bowyer-Watson on exact predicates.

Internal module; the public, validating entry point is
:func:`hdmesh.kernel.api.delaunay3d`.

Contract of :func:`tetrahedralize`
----------------------------------
``points : ndarray of shape (n, 3), int64``, translated so that each axis
minimum is 0, every coordinate ``< 2**MAX_EXTENT_BITS``
(:data:`hdmesh.kernel.predicates3d.MAX_EXTENT_BITS`), no duplicate rows, not all
coplanar (so n >= 4).  Returns ``simplices : ndarray of shape (m, 4),
int64``: indices into ``points``, every row positively oriented
(``det[b - a, c - a, d - a] > 0``), covering the convex hull, every point a
vertex, no flat tetrahedron.  The tetrahedra are the Delaunay tetrahedra of
the points with the lifts perturbed canonically (see
:mod:`hdmesh.kernel.predicates3d`): the same set of point quadruples whatever the
input order and after any integer translation.  Rows come in canonical
order (:func:`hdmesh.mesh.canonical_simplices`).

Method
------
* Insertion order: a biased randomized insertion order (BRIO, Amenta, Choi
  and Rote) whose rounds are each sorted along a 3D Hilbert curve, from a
  fixed seed; the order changes only the running time, never the result.
* Data structure: flat int32 arrays, ``tv[t, k]`` the vertices of tetrahedron
  ``t`` and ``tn[t, k] = 4 * u + j`` its neighbour across the face opposite
  vertex ``k`` (``u``'s face ``j``).  One infinite vertex (id ``n``) closes
  the hull: an infinite tetrahedron is a hull facet plus it, stored so that
  substituting a point for the infinite vertex gives a positive orientation
  exactly when that point lies beyond the facet.  Dead tetrahedra go to a
  free list.
* Point location: visibility walk from the last created tetrahedron, faces
  tried in a pseudo-random order.
* Insertion: the conflict region (tetrahedra whose perturbed circumsphere
  contains the point; an infinite tetrahedron is in conflict when the point
  is beyond its facet, or in its plane and inside its circumcircle with the
  same perturbation) is grown by a search over neighbours, then its boundary
  is starred from the new point; the new faces are glued through a small
  hash table keyed by edge.
* Removal (:func:`remove_vertices`): an independent set, each hole refilled
  from the tetrahedralization of its link; equal to a rebuild, about 3x
  faster (docs/kernel3d.md).

Limits: at most 2**26 points and 2**29 tetrahedra (int32 ids in the kernel);
10**6 uniform points need under 1 GB.  numba's on-disk cache of this module
does not notice edits of :mod:`hdmesh.kernel.predicates3d` (compiled into it): touch
this file after editing that one.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hdmesh.kernel.predicates3d import (
    collinear,
    MAX_EXTENT_BITS,
    incircle_coplanar_sos,
    insphere_sos,
    orient3d,
)
from hdmesh.kernel.spacecurve import insertion_order


# ---------------------------------------------------------------- kernel
@njit(cache=True)
def _orient_sub(P, tv, t, k, p):
    # orient3d of tetrahedron t with its vertex in slot k replaced by p
    v0 = tv[t, 0]
    v1 = tv[t, 1]
    v2 = tv[t, 2]
    v3 = tv[t, 3]
    if k == 0:
        v0 = p
    elif k == 1:
        v1 = p
    elif k == 2:
        v2 = p
    else:
        v3 = p
    return orient3d(P, v0, v1, v2, v3)


@njit(cache=True)
def _conflict(P, tv, t, p, inf):
    k = -1
    for s in range(4):
        if tv[t, s] == inf:
            k = s
    if k < 0:
        return insphere_sos(P, tv[t, 0], tv[t, 1], tv[t, 2], tv[t, 3], p) > 0
    o = _orient_sub(P, tv, t, k, p)
    if o > 0:
        return True
    if o < 0:
        return False
    a = tv[t, (k + 1) & 3]
    b = tv[t, (k + 2) & 3]
    c = tv[t, (k + 3) & 3]
    return incircle_coplanar_sos(P, a, b, c, p) > 0


@njit(cache=True)
def _grow2(a, newcap):
    b = np.empty((newcap, a.shape[1]), a.dtype)
    b[: a.shape[0]] = a
    return b


@njit(cache=True)
def _grow1(a, newcap):
    b = np.empty(newcap, a.dtype)
    b[: a.shape[0]] = a
    return b


@njit(cache=True)
def _build(P, order):
    n = P.shape[0]
    ok, tv, tn, mark, a, b, c, d = _start(P, order, n, n, 7 * n + 64)
    if not ok:
        return tv[:0], tn[:0]
    tv, tn, mark, ntet, free, nfree, last = _insert_range(P, order, 0, n, n, tv, tn, mark, 5,
                                                          np.empty(256, np.int32), 0, 0, a, b, c, d)
    return tv[:ntet], tn[:ntet]


@njit(cache=True)
def _start(P, order, n, inf, cap):
    """The first tetrahedron of ``order[:n]`` and its 4 infinite ones (vertex ``inf``), in arrays of
    ``cap`` slots.  Returns ``(ok, tv, tn, mark, a, b, c, d)``; ``ok`` is False where the points are
    collinear or coplanar."""
    tv = np.empty((cap, 4), np.int32)
    tn = np.empty((cap, 4), np.int32)
    mark = np.zeros(cap, np.int64)

    # ---- initial tetrahedron from the first points of the order
    a = order[0]
    b = order[1]
    ci = -1
    for i in range(2, n):
        c = order[i]
        if not collinear(P, a, b, c):
            ci = i
            break
    if ci < 0:
        return False, tv, tn, mark, -1, -1, -1, -1  # all collinear (callers exclude it)
    c = order[ci]
    di = -1
    for i in range(ci + 1, n):
        if orient3d(P, a, b, c, order[i]) != 0:
            di = i
            break
    if di < 0:
        return False, tv, tn, mark, -1, -1, -1, -1  # all coplanar
    d = order[di]
    if orient3d(P, a, b, c, d) < 0:
        a, b = b, a
    tv[0, 0] = a
    tv[0, 1] = b
    tv[0, 2] = c
    tv[0, 3] = d
    for k in range(4):
        t = k + 1
        for s in range(4):
            tv[t, s] = tv[0, s]
        tv[t, k] = inf
        # flip the orientation: inf substitutes "beyond the facet"
        s1 = (k + 1) & 3
        s2 = (k + 2) & 3
        tmp = tv[t, s1]
        tv[t, s1] = tv[t, s2]
        tv[t, s2] = tmp
    # glue the five by brute force: faces with equal vertex sets
    for t in range(5):
        for k in range(4):
            tn[t, k] = -1
    for t in range(5):
        for k in range(4):
            if tn[t, k] >= 0:
                continue
            for u in range(t + 1, 5):
                for j in range(4):
                    # face k of t == face j of u ?
                    cnt = 0
                    for s in range(4):
                        if s == k:
                            continue
                        x = tv[t, s]
                        for r in range(4):
                            if r != j and tv[u, r] == x:
                                cnt += 1
                    if cnt == 3:
                        tn[t, k] = 4 * u + j
                        tn[u, j] = 4 * t + k
    return True, tv, tn, mark, a, b, c, d


@njit(cache=True)
def _insert_range(P, order, lo, hi, inf, tv, tn, mark, ntet, free, nfree, last, a, b, c, d):
    """Insert ``order[lo:hi]`` (skipping ``a, b, c, d``, the first tetrahedron's corners) into the
    tetrahedralization ``tv, tn`` (``ntet`` slots used, free list ``free[:nfree]``), walking first
    from ``last``; any Delaunay tetrahedralization of the points present will do, so this also
    continues a finished one.  Returns ``(tv, tn, mark, ntet, free, nfree, last)`` (arrays may have
    grown)."""
    n = inf  # edge keys below use x * (n + 1) + y with ids <= inf
    cap = tv.shape[0]
    mark[:] = 0  # stamps restart below: no mark of an earlier call may match one

    # ---- work arrays
    cav = np.empty(64, np.int32)
    bnd_t = np.empty(64, np.int32)
    bnd_k = np.empty(64, np.int32)
    hsize = 256
    hkey = np.full(hsize, -1, np.int64)
    hval = np.empty(hsize, np.int32)
    hgen = np.zeros(hsize, np.int64)
    newt = np.empty(64, np.int32)
    seed = np.int64(12345)
    stamp = np.int64(0)

    for it in range(lo, hi):
        p = order[it]
        if p == a or p == b or p == c or p == d:
            continue
        # ---- locate: visibility walk
        t = last
        prev = -1
        steps = 0
        while True:
            if tv[t, 0] == inf or tv[t, 1] == inf or tv[t, 2] == inf or tv[t, 3] == inf:
                break
            steps += 1
            if steps > ntet + 16:
                # a visibility walk in a Delaunay (regular) triangulation is
                # acyclic, so this never happens; if it did, scan for a conflict
                for x in range(ntet):
                    if tv[x, 0] >= 0 and _conflict(P, tv, x, p, inf):
                        t = x
                        break
                break
            seed = (seed * 1103515245 + 12345) & 0x7FFFFFFF
            r = (seed >> 16) & 3
            moved = False
            for i in range(4):
                k = (r + i) & 3
                u = tn[t, k] >> 2
                if u == prev:
                    continue
                if _orient_sub(P, tv, t, k, p) < 0:
                    prev = t
                    t = u
                    moved = True
                    break
            if not moved:
                # (the face towards prev needs no test: p is strictly on this side of it)
                break
        # ---- conflict region (t is in conflict: p inside t, or beyond its hull facet)
        stamp += 2
        cin = stamp
        cout = stamp + 1
        nbnd = 0
        cav[0] = t
        ncav = 1
        mark[t] = cin
        i = 0
        while i < ncav:
            t = cav[i]
            i += 1
            for k in range(4):
                nb = tn[t, k]
                u = nb >> 2
                if mark[u] == cin:
                    continue
                inconf = False
                if mark[u] != cout:
                    if _conflict(P, tv, u, p, inf):
                        inconf = True
                    else:
                        mark[u] = cout
                if inconf:
                    mark[u] = cin
                    if ncav >= cav.shape[0]:
                        cav = _grow1(cav, 2 * cav.shape[0])
                    cav[ncav] = u
                    ncav += 1
                else:
                    if nbnd >= bnd_t.shape[0]:
                        bnd_t = _grow1(bnd_t, 2 * bnd_t.shape[0])
                        bnd_k = _grow1(bnd_k, 2 * bnd_k.shape[0])
                    bnd_t[nbnd] = t
                    bnd_k[nbnd] = k
                    nbnd += 1
        # ---- star the boundary from p
        need = ntet + nbnd - nfree
        if need > cap:
            newcap = max(2 * cap, need + 64)
            if newcap >= 2**29:
                newcap = need + 64
                if newcap >= 2**29:
                    raise MemoryError("tetrahedralize: more than 2**29 tetrahedra (int32 ids)")
            tv = _grow2(tv, newcap)
            tn = _grow2(tn, newcap)
            mark = _grow1(mark, newcap)
            mark[cap:] = 0
            cap = newcap
        while 4 * 3 * nbnd > hsize:
            hsize *= 2
            hkey = np.full(hsize, -1, np.int64)
            hval = np.empty(hsize, np.int32)
            hgen = np.zeros(hsize, np.int64)
        hmask = hsize - 1
        if nbnd > newt.shape[0]:
            newt = _grow1(newt, 2 * nbnd)
        for f in range(nbnd):
            if nfree > 0:
                nfree -= 1
                w = free[nfree]
            else:
                w = ntet
                ntet += 1
            newt[f] = w
        for f in range(nbnd):
            t = bnd_t[f]
            k = bnd_k[f]
            w = newt[f]
            for s in range(4):
                tv[w, s] = tv[t, s]
            tv[w, k] = p
            nb = tn[t, k]
            tn[w, k] = nb
            tn[nb >> 2, nb & 3] = 4 * w + k
        for f in range(nbnd):
            w = newt[f]
            k = bnd_k[f]
            for m in range(4):
                if m == k:
                    continue
                # face m of w: p and the edge of the two other slots
                x = -1
                y = -1
                for s in range(4):
                    if s != k and s != m:
                        if x < 0:
                            x = tv[w, s]
                        else:
                            y = tv[w, s]
                if x > y:
                    x, y = y, x
                key = np.int64(x) * (n + 1) + y
                h = ((np.int64(x) * 73856093) ^ (np.int64(y) * 19349663)) & hmask
                while True:
                    if hgen[h] != stamp:
                        hgen[h] = stamp
                        hkey[h] = key
                        hval[h] = 4 * w + m
                        break
                    if hkey[h] == key:
                        o = hval[h]
                        tn[w, m] = o
                        tn[o >> 2, o & 3] = 4 * w + m
                        hkey[h] = -2  # done; the slot stays occupied so probe chains hold
                        break
                    h = (h + 1) & hmask
        # ---- free the cavity
        if nfree + ncav > free.shape[0]:
            free = _grow1(free, 2 * (nfree + ncav))
        for i in range(ncav):
            t = cav[i]
            tv[t, 0] = -1
            free[nfree] = t
            nfree += 1
        last = -1
        for f in range(nbnd):
            w = newt[f]
            if tv[w, 0] != inf and tv[w, 1] != inf and tv[w, 2] != inf and tv[w, 3] != inf:
                last = w
                break
        if last < 0:
            # every new tet is infinite: step inside through the first one's facet
            w = newt[0]
            for s in range(4):
                if tv[w, s] == inf:
                    last = tn[w, s] >> 2
    return tv, tn, mark, ntet, free, nfree, last


@njit(cache=True)
def _row_less(s, y, x):
    # (s[y, 1], s[y, 2], s[y, 3]) > (s[x, 1], s[x, 2], s[x, 3]) lexicographically
    if s[y, 1] != s[x, 1]:
        return s[y, 1] > s[x, 1]
    if s[y, 2] != s[x, 2]:
        return s[y, 2] > s[x, 2]
    return s[y, 3] > s[x, 3]


@njit(cache=True, inline="always")
def canonical_row(s, nb, r, want_neighbors):
    """Row ``r`` of ``s`` in canonical form, in place: sorted ascending, and where that sort was odd the last
    two swapped back (the orientation kept); with ``want_neighbors`` the columns of ``nb`` follow."""
    odd = False
    for i in range(1, 4):
        j = i
        while j > 0 and s[r, j - 1] > s[r, j]:
            s[r, j - 1], s[r, j] = s[r, j], s[r, j - 1]
            if want_neighbors:
                nb[r, j - 1], nb[r, j] = nb[r, j], nb[r, j - 1]
            odd = not odd
            j -= 1
    if odd:
        s[r, 2], s[r, 3] = s[r, 3], s[r, 2]
        if want_neighbors:
            nb[r, 2], nb[r, 3] = nb[r, 3], nb[r, 2]


@njit(cache=True)
def _collect_canonical(tv, tn, n, want_neighbors):
    """Finite live tetrahedra in canonical form and order, with their neighbours.

    Rows sorted ascending with the orientation restored (the last two swapped
    after an odd permutation), rows in lexicographic order (counting sort on
    the first id, insertion sort within each group); neighbours follow.
    """
    return _collect_canonical_inf(tv, tn, n, n, want_neighbors)


@njit(cache=True, nogil=True)
def _collect_canonical_inf(tv, tn, n, inf, want_neighbors):
    """:func:`_collect_canonical` of vertex ids below ``n`` with the infinite vertex ``inf``."""
    ntet = tv.shape[0]
    ids = np.full(ntet, -1, np.int64)
    m = 0
    for t in range(ntet):
        if tv[t, 0] < 0:
            continue
        if tv[t, 0] == inf or tv[t, 1] == inf or tv[t, 2] == inf or tv[t, 3] == inf:
            continue
        ids[t] = m
        m += 1
    s = np.empty((m, 4), np.int64)
    nb = np.empty((m if want_neighbors else 0, 4), np.int64)
    start = np.zeros(n + 1, np.int64)
    for t in range(ntet):
        r = ids[t]
        if r < 0:
            continue
        for k in range(4):
            s[r, k] = tv[t, k]
        if want_neighbors:
            for k in range(4):
                nb[r, k] = ids[tn[t, k] >> 2]
        canonical_row(s, nb, r, want_neighbors)
        start[s[r, 0] + 1] += 1
    for v in range(n):
        start[v + 1] += start[v]
    fill = start[:-1].copy()
    rows = np.empty(m, np.int64)
    for r in range(m):
        v = s[r, 0]
        rows[fill[v]] = r
        fill[v] += 1
    for v in range(n):
        lo = start[v]
        hi = start[v + 1]
        for i in range(lo + 1, hi):
            x = rows[i]
            j = i
            while j > lo and _row_less(s, rows[j - 1], x):
                rows[j] = rows[j - 1]
                j -= 1
            rows[j] = x
    out_s = np.empty((m, 4), np.int64)
    for i in range(m):
        r = rows[i]
        for k in range(4):
            out_s[i, k] = s[r, k]
    out_n = np.empty((m if want_neighbors else 0, 4), np.int64)
    if want_neighbors:
        rank = np.empty(m, np.int64)
        for i in range(m):
            rank[rows[i]] = i
        for i in range(m):
            r = rows[i]
            for k in range(4):
                q = nb[r, k]
                out_n[i, k] = rank[q] if q >= 0 else -1
    return out_s, out_n


def _check_input(points):
    P = np.ascontiguousarray(points, dtype=np.int64)
    if P.ndim != 2 or P.shape[1] != 3 or P.shape[0] < 4:
        raise ValueError("tetrahedralize: points must have shape (n >= 4, 3)")
    if P.shape[0] > 2**26:
        # int32 tetrahedron ids (4 * id + face) in the kernel: about 7 n tetrahedra
        raise ValueError("tetrahedralize: at most 2**26 points")
    if P.min() < 0 or P.max() >= (1 << MAX_EXTENT_BITS):
        raise ValueError(f"tetrahedralize: coordinates must lie in [0, 2**{MAX_EXTENT_BITS})")
    return P


def tetrahedralize_with_neighbors(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Canonical Delaunay tetrahedra and their neighbours (see the module contract).

    Returns ``(simplices, neighbors)``, both ``ndarray of shape (m, 4), int64``;
    ``neighbors[i, k]`` is the tetrahedron across the face opposite
    ``simplices[i, k]``, -1 on the hull (scipy's convention).
    """
    P = _check_input(points)
    tv, tn = _build(P, insertion_order(P))
    return _collect_canonical(tv, tn, P.shape[0], True)


def tetrahedralize(points: np.ndarray) -> np.ndarray:
    """Canonical Delaunay tetrahedra of integer points (see the module contract).

    >>> import numpy as np
    >>> cube = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)])
    >>> tets = tetrahedralize(cube)
    >>> len(tets)
    6
    """
    P = _check_input(points)
    tv, tn = _build(P, insertion_order(P))
    return _collect_canonical(tv, tn, P.shape[0], False)[0]
