"""numba loops of the 3D hierarchy (compiled on first use, cached on disk).

Float loops here never decide topology on their own: :func:`alpha_status`
returns "unsure" where its rigorous error bound does not settle the test,
and the caller decides those exactly with Python integers.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hdmesh.geometry.measures3d import _cross, _sub
from hdmesh.kernel.canonical import sorted3
from hdmesh.kernel.csr import counts_to_offsets

EPS = np.finfo(np.float64).eps


@njit(cache=True)
def alpha_status(pts, tets, alpha):
    """Per tet: 1 if R <= alpha surely, 0 if R > alpha surely, 2 if the float bound cannot tell."""
    m = tets.shape[0]
    out = np.empty(m, np.int8)
    eps = 2.220446049250313e-16
    slack = 1e-12
    for t in range(m):
        b = (float(pts[tets[t, 1], 0] - pts[tets[t, 0], 0]), float(pts[tets[t, 1], 1] - pts[tets[t, 0], 1]),
             float(pts[tets[t, 1], 2] - pts[tets[t, 0], 2]))
        c = (float(pts[tets[t, 2], 0] - pts[tets[t, 0], 0]), float(pts[tets[t, 2], 1] - pts[tets[t, 0], 1]),
             float(pts[tets[t, 2], 2] - pts[tets[t, 0], 2]))
        d = (float(pts[tets[t, 3], 0] - pts[tets[t, 0], 0]), float(pts[tets[t, 3], 1] - pts[tets[t, 0], 1]),
             float(pts[tets[t, 3], 2] - pts[tets[t, 0], 2]))
        cd0 = c[1] * d[2] - c[2] * d[1]
        cd1 = c[2] * d[0] - c[0] * d[2]
        cd2 = c[0] * d[1] - c[1] * d[0]
        db0 = d[1] * b[2] - d[2] * b[1]
        db1 = d[2] * b[0] - d[0] * b[2]
        db2 = d[0] * b[1] - d[1] * b[0]
        bc0 = b[1] * c[2] - b[2] * c[1]
        bc1 = b[2] * c[0] - b[0] * c[2]
        bc2 = b[0] * c[1] - b[1] * c[0]
        pcd0 = abs(c[1] * d[2]) + abs(c[2] * d[1])
        pcd1 = abs(c[2] * d[0]) + abs(c[0] * d[2])
        pcd2 = abs(c[0] * d[1]) + abs(c[1] * d[0])
        pdb0 = abs(d[1] * b[2]) + abs(d[2] * b[1])
        pdb1 = abs(d[2] * b[0]) + abs(d[0] * b[2])
        pdb2 = abs(d[0] * b[1]) + abs(d[1] * b[0])
        pbc0 = abs(b[1] * c[2]) + abs(b[2] * c[1])
        pbc1 = abs(b[2] * c[0]) + abs(b[0] * c[2])
        pbc2 = abs(b[0] * c[1]) + abs(b[1] * c[0])
        det = b[0] * cd0 + b[1] * cd1 + b[2] * cd2
        det_err = 16 * eps * (abs(b[0]) * pcd0 + abs(b[1]) * pcd1 + abs(b[2]) * pcd2)
        bb = b[0] * b[0] + b[1] * b[1] + b[2] * b[2]
        cc = c[0] * c[0] + c[1] * c[1] + c[2] * c[2]
        dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
        n0 = bb * cd0 + cc * db0 + dd * bc0
        n1 = bb * cd1 + cc * db1 + dd * bc1
        n2 = bb * cd2 + cc * db2 + dd * bc2
        e0 = 16 * eps * (bb * pcd0 + cc * pdb0 + dd * pbc0)
        e1 = 16 * eps * (bb * pcd1 + cc * pdb1 + dd * pbc1)
        e2 = 16 * eps * (bb * pcd2 + cc * pdb2 + dd * pbc2)
        l0, l1, l2 = max(abs(n0) - e0, 0.0), max(abs(n1) - e1, 0.0), max(abs(n2) - e2, 0.0)
        h0, h1, h2 = abs(n0) + e0, abs(n1) + e1, abs(n2) + e2
        dl = max(abs(det) - det_err, 0.0)
        dh = abs(det) + det_err
        a2 = alpha[t] * alpha[t]
        lhs_lo = (l0 * l0 + l1 * l1 + l2 * l2) * (1 - slack)
        lhs_hi = (h0 * h0 + h1 * h1 + h2 * h2) * (1 + slack)
        rhs_lo = 4.0 * a2 * dl * dl * (1 - slack)
        rhs_hi = 4.0 * a2 * dh * dh * (1 + slack)
        if lhs_hi < rhs_lo:
            out[t] = 1
        elif lhs_lo > rhs_hi:
            out[t] = 0
        else:
            out[t] = 2
    return out


@njit(cache=True)
def edge_length_sums(pts, edges, weights_region, n_regions):
    """Total edge length (float64) and, per region of each endpoint, the length sums and counts."""
    total = 0.0
    rsum = np.zeros(n_regions)
    rcnt = np.zeros(n_regions, np.int64)
    for e in range(edges.shape[0]):
        a, b = edges[e, 0], edges[e, 1]
        d0, d1, d2 = _sub(pts, a, b)
        ln = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        total += ln
        if n_regions > 0:
            ra, rb = weights_region[a], weights_region[b]
            rsum[ra] += ln
            rcnt[ra] += 1
            rsum[rb] += ln
            rcnt[rb] += 1
    return total, rsum, rcnt


@njit(cache=True)
def boundary_plane_sums(p, f, n):
    """The sums behind :func:`hdmesh.tetra3d.hierarchy.boundary_distances`, in numpy's order.

    ``p`` (n, 3) float64, ``f`` (k, 3) boundary faces.  Returns ``normal`` (n, 3): per vertex the sum
    of the area vectors ``0.5 * (p1 - p0) x (p2 - p0)`` of its faces, accumulated face by face (as
    ``np.bincount(f.ravel(), weights=np.repeat(area, 3))``); ``cnt`` (n,) the number of distinct
    boundary neighbours and ``cen`` (n, 3) the sum of their coordinates in ascending neighbour order
    (as ``np.bincount`` over the ``np.unique``-sorted directed edges).  Same operations, same order:
    bit-identical to the numpy expressions it replaces.
    """
    k = f.shape[0]
    normal = np.zeros((n, 3))
    deg = np.zeros(n + 1, np.int64)
    for t in range(k):
        a, b, c = f[t, 0], f[t, 1], f[t, 2]
        u0, u1, u2 = _sub(p, b, a)
        v0, v1, v2 = _sub(p, c, a)
        x0, x1, x2 = _cross(u0, u1, u2, v0, v1, v2)
        x0, x1, x2 = 0.5 * x0, 0.5 * x1, 0.5 * x2
        for j in range(3):
            v = f[t, j]
            normal[v, 0] += x0
            normal[v, 1] += x1
            normal[v, 2] += x2
            deg[v + 1] += 2
    fill = counts_to_offsets(deg)
    nbr = np.empty(deg[n], np.int64)
    for t in range(k):
        for j in range(3):
            a, b = f[t, j], f[t, (j + 1) % 3]
            nbr[fill[a]] = b
            fill[a] += 1
            nbr[fill[b]] = a
            fill[b] += 1
    cnt = np.zeros(n, np.int64)
    cen = np.zeros((n, 3))
    for v in range(n):
        s, e = deg[v], deg[v + 1]
        for j in range(s + 1, e):
            x = nbr[j]
            q = j
            while q > s and nbr[q - 1] > x:
                nbr[q] = nbr[q - 1]
                q -= 1
            nbr[q] = x
        for j in range(s, e):
            w = nbr[j]
            if j > s and w == nbr[j - 1]:
                continue
            cnt[v] += 1
            cen[v, 0] += p[w, 0]
            cen[v, 1] += p[w, 1]
            cen[v, 2] += p[w, 2]
    return normal, cnt, cen


@njit(cache=True)
def sorted_tets_order(s, n):
    """The order of tetrahedra ``s`` by their sorted vertex ids, for rows in canonical order (sorted, smallest
    id first, so the rows of one smallest id are together): each such run sorted by the key of its other
    three ids, sorted (insertion sort of a vertex's few dozen tetrahedra; ids < 2^21)."""
    m = s.shape[0]
    order = np.arange(m)
    key = np.empty(m, np.int64)
    for t in range(m):
        b, c, d = sorted3(s[t, 1], s[t, 2], s[t, 3])
        key[t] = (b * n + c) * n + d
    lo = 0
    while lo < m:
        hi = lo + 1
        while hi < m and s[hi, 0] == s[lo, 0]:
            hi += 1
        for i in range(lo + 1, hi):
            j = i
            while j > lo and key[order[j - 1]] > key[order[j]]:
                order[j - 1], order[j] = order[j], order[j - 1]
                j -= 1
        lo = hi
    return order


@njit(cache=True)
def six_volumes(p, s):
    """Six times the signed volume of each tetrahedron ``s`` of integer points ``p``, exact in int64
    (coordinate differences below 2**20, the finest quantization: every product below 2**60, every sum
    below 2**63)."""
    m = s.shape[0]
    out = np.empty(m, np.int64)
    for t in range(m):
        a = s[t, 0]
        bx, by, bz = p[s[t, 1], 0] - p[a, 0], p[s[t, 1], 1] - p[a, 1], p[s[t, 1], 2] - p[a, 2]
        cx, cy, cz = p[s[t, 2], 0] - p[a, 0], p[s[t, 2], 1] - p[a, 1], p[s[t, 2], 2] - p[a, 2]
        dx, dy, dz = p[s[t, 3], 0] - p[a, 0], p[s[t, 3], 1] - p[a, 1], p[s[t, 3], 2] - p[a, 2]
        out[t] = bx * (cy * dz - cz * dy) - by * (cx * dz - cz * dx) + bz * (cx * dy - cy * dx)
    return out


@njit(cache=True)
def match_sorted_rows(old, new):
    """For each row of ``new`` (four sorted ids), the row of ``old`` equal to it, or -1.  Both arrays have
    their rows in non-decreasing order of the first id (a level's canonical tetrahedra in global ids):
    a merge on that id, then a scan of the few dozen rows that share it."""
    k, m = old.shape[0], new.shape[0]
    out = np.full(m, -1, np.int64)
    i = 0
    j = 0
    while j < m:
        a = new[j, 0]
        while i < k and old[i, 0] < a:
            i += 1
        e = i
        while e < k and old[e, 0] == a:
            e += 1
        while j < m and new[j, 0] == a:
            for r in range(i, e):
                if old[r, 1] == new[j, 1] and old[r, 2] == new[j, 2] and old[r, 3] == new[j, 3]:
                    out[j] = r
                    break
            j += 1
        i = e
    return out


@njit(cache=True)
def sorted_id_rows(ids, s):
    """``numpy.sort(ids[s], axis=1)`` for tetrahedra ``s``: each row's four global ids ascending (a
    sorting network, no temporaries)."""
    m = s.shape[0]
    out = np.empty((m, 4), np.int64)
    for t in range(m):
        a, b, c, d = ids[s[t, 0]], ids[s[t, 1]], ids[s[t, 2]], ids[s[t, 3]]
        if a > b:
            a, b = b, a
        if c > d:
            c, d = d, c
        if a > c:
            a, c = c, a
        if b > d:
            b, d = d, b
        if b > c:
            b, c = c, b
        out[t, 0], out[t, 1], out[t, 2], out[t, 3] = a, b, c, d
    return out


@njit(cache=True)
def tet_centroids(p, s):
    """The centroids of tetrahedra ``s`` of points ``p`` (float64): the sum of the four corners, then a
    quarter (exact for integer corners below 2**50)."""
    m = s.shape[0]
    out = np.empty((m, 3))
    for t in range(m):
        for d in range(3):
            out[t, d] = 0.25 * (float(p[s[t, 0], d]) + float(p[s[t, 1], d]) + float(p[s[t, 2], d])
                                + float(p[s[t, 3], d]))
    return out
