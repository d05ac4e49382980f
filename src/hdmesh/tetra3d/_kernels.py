"""numba loops of the 3D hierarchy (compiled on first use, cached on disk).

Float loops here never decide topology on their own: :func:`alpha_status`
returns "unsure" where its rigorous error bound does not settle the test,
and the caller decides those exactly with Python integers.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# face i is opposite vertex i, oriented outward for a positively oriented tet
OUTWARD = np.array([[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]], dtype=np.int64)
EPS = np.finfo(np.float64).eps


@njit(cache=True, inline="always")
def _sub(p, i, j):
    return p[i, 0] - p[j, 0], p[i, 1] - p[j, 1], p[i, 2] - p[j, 2]


@njit(cache=True, inline="always")
def _cross(u0, u1, u2, v0, v1, v2):
    return u1 * v2 - u2 * v1, u2 * v0 - u0 * v2, u0 * v1 - u1 * v0


@njit(cache=True)
def greedy_independent(order, indptr, indices, marked):
    """Take each vertex of ``order`` that is not marked; mark it and its neighbours. Returns the taken ones."""
    out = np.empty(len(order), np.int64)
    k = 0
    for v in order:
        if not marked[v]:
            out[k] = v
            k += 1
            marked[v] = True
            for j in range(indptr[v], indptr[v + 1]):
                marked[indices[j]] = True
    return out[:k]


@njit(cache=True)
def unique_edges(tets, n):
    """Distinct edges of tets (rows u < v), in lexicographic order."""
    m = tets.shape[0]
    cnt = np.zeros(n + 1, np.int64)
    for t in range(m):
        for i in range(4):
            for j in range(i + 1, 4):
                a, b = tets[t, i], tets[t, j]
                cnt[min(a, b) + 1] += 1
    for v in range(n):
        cnt[v + 1] += cnt[v]
    fill = cnt[:-1].copy()
    other = np.empty(cnt[n], np.int64)
    for t in range(m):
        for i in range(4):
            for j in range(i + 1, 4):
                a, b = tets[t, i], tets[t, j]
                lo, hi = min(a, b), max(a, b)
                other[fill[lo]] = hi
                fill[lo] += 1
    out = np.empty((cnt[n], 2), np.int64)
    mark = np.full(n, -1, np.int64)
    k = 0
    for v in range(n):
        k0 = k
        for j in range(cnt[v], cnt[v + 1]):
            w = other[j]
            if mark[w] != v:
                mark[w] = v
                # insertion into the sorted run out[k0:k]
                pos = k
                while pos > k0 and out[pos - 1, 1] > w:
                    out[pos, 1] = out[pos - 1, 1]
                    pos -= 1
                out[pos, 1] = w
                out[k, 0] = v
                k += 1
    return out[:k]


@njit(cache=True)
def face_neighbors(tets, n):
    """``nb[t, i]``: the tet sharing face i (opposite vertex i) of tet t, or -1."""
    m = tets.shape[0]
    cnt = np.zeros(n + 1, np.int64)
    for t in range(m):
        for i in range(4):
            lo = n
            for j in range(4):
                if j != i and tets[t, j] < lo:
                    lo = tets[t, j]
            cnt[lo + 1] += 1
    for v in range(n):
        cnt[v + 1] += cnt[v]
    fill = cnt[:-1].copy()
    keys = np.empty(4 * m, np.int64)
    fid = np.empty(4 * m, np.int32)
    for t in range(m):
        for i in range(4):
            a = n
            b = n
            c = n
            for j in range(4):
                if j == i:
                    continue
                x = tets[t, j]
                if x < a:
                    c = b
                    b = a
                    a = x
                elif x < b:
                    c = b
                    b = x
                else:
                    c = x
            pos = fill[a]
            fill[a] += 1
            keys[pos] = b * n + c
            fid[pos] = 4 * t + i
    nb = np.full((m, 4), -1, np.int64)
    for v in range(n):
        s, e = cnt[v], cnt[v + 1]
        # insertion sort of the bucket by key (buckets are small)
        for j in range(s + 1, e):
            kj, fj = keys[j], fid[j]
            q = j
            while q > s and keys[q - 1] > kj:
                keys[q] = keys[q - 1]
                fid[q] = fid[q - 1]
                q -= 1
            keys[q] = kj
            fid[q] = fj
        for j in range(s, e - 1):
            if keys[j] == keys[j + 1]:
                f1, f2 = fid[j], fid[j + 1]
                nb[f1 // 4, f1 % 4] = f2 // 4
                nb[f2 // 4, f2 % 4] = f1 // 4
    return nb


@njit(cache=True)
def components(nb):
    """Face-connected components: labels numbered by first tet (union-find with path halving)."""
    m = nb.shape[0]
    parent = np.arange(m)
    for t in range(m):
        for i in range(4):
            u = nb[t, i]
            if u > t:
                a = t
                while parent[a] != a:
                    parent[a] = parent[parent[a]]
                    a = parent[a]
                b = u
                while parent[b] != b:
                    parent[b] = parent[parent[b]]
                    b = parent[b]
                if a != b:
                    if a < b:
                        parent[b] = a
                    else:
                        parent[a] = b
    label = np.full(m, -1, np.int64)
    count = 0
    for t in range(m):
        a = t
        while parent[a] != a:
            a = parent[a]
        if label[a] < 0:
            label[a] = count
            count += 1
        label[t] = label[a]
    return count, label


@njit(cache=True)
def edges_and_map(tets):
    """Distinct edges of ``tets`` (rows u < v, lexicographic) and ``tet_edge`` (m, 6): the edge id of each
    tet's edges (0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)."""
    m = tets.shape[0]
    n = 0
    for t in range(m):
        for i in range(4):
            if tets[t, i] + 1 > n:
                n = tets[t, i] + 1
    cnt = np.zeros(n + 1, np.int64)
    for t in range(m):
        for i in range(4):
            for j in range(i + 1, 4):
                cnt[min(tets[t, i], tets[t, j]) + 1] += 1
    for v in range(n):
        cnt[v + 1] += cnt[v]
    fill = cnt[:-1].copy()
    other = np.empty(cnt[n], np.int32)
    src = np.empty(cnt[n], np.int32)
    for t in range(m):
        e = 0
        for i in range(4):
            for j in range(i + 1, 4):
                a, b = tets[t, i], tets[t, j]
                lo, hi = min(a, b), max(a, b)
                other[fill[lo]] = hi
                src[fill[lo]] = 6 * t + e  # m < 2**28 tets assumed (int32 buffers)
                fill[lo] += 1
                e += 1
    out = np.empty((cnt[n], 2), np.int64)
    tet_edge = np.empty((m, 6), np.int64)
    mark = np.full(n, -1, np.int64)
    slot = np.empty(n, np.int64)
    k = 0
    for v in range(n):
        k0 = k
        for j in range(cnt[v], cnt[v + 1]):
            w = other[j]
            if mark[w] != v:
                mark[w] = v
                pos = k
                while pos > k0 and out[pos - 1, 1] > w:
                    out[pos, 1] = out[pos - 1, 1]
                    pos -= 1
                out[pos, 1] = w
                out[k, 0] = v
                k += 1
        for a in range(k0, k):
            slot[out[a, 1]] = a
        for j in range(cnt[v], cnt[v + 1]):
            q = src[j]
            tet_edge[q // 6, q % 6] = slot[other[j]]
    return out[:k], tet_edge


@njit(cache=True)
def vertex_volumes(pts, tets, n):
    """Sum of |volume| of the tets at each vertex."""
    out = np.zeros(n)
    for t in range(tets.shape[0]):
        a = tets[t, 0]
        b0, b1, b2 = _sub(pts, tets[t, 1], a)
        c0, c1, c2 = _sub(pts, tets[t, 2], a)
        d0, d1, d2 = _sub(pts, tets[t, 3], a)
        x0, x1, x2 = _cross(c0, c1, c2, d0, d1, d2)
        vol = abs(b0 * x0 + b1 * x1 + b2 * x2) / 6.0
        for i in range(4):
            out[tets[t, i]] += vol
    return out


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
def radius_ratio(pts, tets):
    """3 r / R per tet (float64, 0 for a flat one)."""
    m = tets.shape[0]
    out = np.empty(m)
    for t in range(m):
        a = tets[t, 0]
        b0, b1, b2 = _sub(pts, tets[t, 1], a)
        c0, c1, c2 = _sub(pts, tets[t, 2], a)
        d0, d1, d2 = _sub(pts, tets[t, 3], a)
        x0, x1, x2 = _cross(c0, c1, c2, d0, d1, d2)
        y0, y1, y2 = _cross(d0, d1, d2, b0, b1, b2)
        z0, z1, z2 = _cross(b0, b1, b2, c0, c1, c2)
        det = b0 * x0 + b1 * x1 + b2 * x2
        if det == 0:
            out[t] = 0.0
            continue
        bb = b0 * b0 + b1 * b1 + b2 * b2
        cc = c0 * c0 + c1 * c1 + c2 * c2
        dd = d0 * d0 + d1 * d1 + d2 * d2
        n0 = bb * x0 + cc * y0 + dd * z0
        n1 = bb * x1 + cc * y1 + dd * z1
        n2 = bb * x2 + cc * y2 + dd * z2
        big_r = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2) / (2 * abs(det))
        w0, w1, w2 = _cross(c0 - b0, c1 - b1, c2 - b2, d0 - b0, d1 - b1, d2 - b2)
        area = 0.5 * (math.sqrt(x0 * x0 + x1 * x1 + x2 * x2) + math.sqrt(y0 * y0 + y1 * y1 + y2 * y2)
                      + math.sqrt(z0 * z0 + z1 * z1 + z2 * z2) + math.sqrt(w0 * w0 + w1 * w1 + w2 * w2))
        r = 0.5 * abs(det) / area
        q = 3 * r / big_r
        out[t] = min(max(q, 0.0), 1.0)
    return out


@njit(cache=True)
def angle_deviation(pts, tris):
    """|angle - 60| (degrees) at each corner of each triangle, (t, 3); angle j at vertex j.

    Law of cosines on the squared side lengths (clamped), one acos per corner.
    """
    k = tris.shape[0]
    out = np.empty((k, 3))
    for t in range(k):
        p0, p1, p2 = tris[t, 0], tris[t, 1], tris[t, 2]
        u0, u1, u2 = _sub(pts, p1, p2)
        v0, v1, v2 = _sub(pts, p2, p0)
        w0, w1, w2 = _sub(pts, p0, p1)
        a2 = u0 * u0 + u1 * u1 + u2 * u2   # opposite vertex 0
        b2 = v0 * v0 + v1 * v1 + v2 * v2   # opposite vertex 1
        c2 = w0 * w0 + w1 * w1 + w2 * w2   # opposite vertex 2
        a, b, c = math.sqrt(a2), math.sqrt(b2), math.sqrt(c2)
        for j in range(3):
            if j == 0:
                num, den = b2 + c2 - a2, 2 * b * c
            elif j == 1:
                num, den = a2 + c2 - b2, 2 * a * c
            else:
                num, den = a2 + b2 - c2, 2 * a * b
            cs = num / den if den > 0 else 1.0
            cs = min(1.0, max(-1.0, cs))
            out[t, j] = abs(math.degrees(math.acos(cs)) - 60.0)
    return out


@njit(cache=True)
def solid_angles(pts, tets):
    """Van Oosterom-Strackee solid angle of each tet at each vertex, (m, 4)."""
    m = tets.shape[0]
    out = np.empty((m, 4))
    for t in range(m):
        for i in range(4):
            o = tets[t, i]
            j0 = tets[t, (i + 1) % 4]
            j1 = tets[t, (i + 2) % 4]
            j2 = tets[t, (i + 3) % 4]
            a0, a1, a2 = _sub(pts, j0, o)
            b0, b1, b2 = _sub(pts, j1, o)
            c0, c1, c2 = _sub(pts, j2, o)
            la = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
            lb = math.sqrt(b0 * b0 + b1 * b1 + b2 * b2)
            lc = math.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
            x0, x1, x2 = _cross(b0, b1, b2, c0, c1, c2)
            num = abs(a0 * x0 + a1 * x1 + a2 * x2)
            ab = a0 * b0 + a1 * b1 + a2 * b2
            ac = a0 * c0 + a1 * c1 + a2 * c2
            bc = b0 * c0 + b1 * c1 + b2 * c2
            den = la * lb * lc + ab * lc + ac * lb + bc * la
            out[t, i] = 2.0 * math.atan2(num, den)
    return out


@njit(cache=True)
def faces_where(tets, nb, mode):
    """Outward faces of ``tets`` with ``nb < 0`` (mode 0: boundary) or ``nb < t`` (mode 1: each face once)."""
    m = tets.shape[0]
    k = 0
    for t in range(m):
        for i in range(4):
            if (nb[t, i] < 0) if mode == 0 else (nb[t, i] < t):
                k += 1
    out = np.empty((k, 3), np.int64)
    k = 0
    for t in range(m):
        for i in range(4):
            if (nb[t, i] < 0) if mode == 0 else (nb[t, i] < t):
                for j in range(3):
                    out[k, j] = tets[t, OUTWARD[i, j]]
                k += 1
    return out


@njit(cache=True)
def csr_from_edges(edges, n):
    """Symmetric adjacency (indptr, indices) of an edge list; each row's neighbours in ascending order."""
    cnt = np.zeros(n + 1, np.int64)
    for e in range(edges.shape[0]):
        cnt[edges[e, 0] + 1] += 1
        cnt[edges[e, 1] + 1] += 1
    for v in range(n):
        cnt[v + 1] += cnt[v]
    fill = cnt[:-1].copy()
    idx = np.empty(cnt[n], np.int64)
    for e in range(edges.shape[0]):
        a, b = edges[e, 0], edges[e, 1]
        idx[fill[a]] = b
        fill[a] += 1
        idx[fill[b]] = a
        fill[b] += 1
    for v in range(n):
        idx[cnt[v]:cnt[v + 1]] = np.sort(idx[cnt[v]:cnt[v + 1]])
    return cnt, idx


@njit(cache=True)
def is_canonical(s):
    """True when rows of positively oriented tets are in hdmesh.mesh.canonical_simplices form already.

    For a positively oriented tet exactly one of (a, b, c, d) and (a, b, d, c) with a < b < c, d is
    positive, so the row shape and the row order settle it.
    """
    m = s.shape[0]
    for t in range(m):
        if not (s[t, 0] < s[t, 1] and s[t, 1] < s[t, 2] and s[t, 1] < s[t, 3] and s[t, 2] != s[t, 3]):
            return False
        if t > 0:
            less = False
            for j in range(4):
                if s[t - 1, j] != s[t, j]:
                    less = s[t - 1, j] < s[t, j]
                    break
            if not less:
                return False
    return True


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
def used_edges(tet_edge, keep, n_edges):
    """Mask of the edges that belong to at least one kept tet."""
    used = np.zeros(n_edges, np.bool_)
    for t in range(tet_edge.shape[0]):
        if keep[t]:
            for j in range(6):
                used[tet_edge[t, j]] = True
    return used


@njit(cache=True)
def csr_from_sorted_edges(edges, n):
    """:func:`csr_from_edges` for edges already in lexicographic order (rows u < v, as
    :func:`edges_and_map` gives them): each row comes out ascending without a sort (its neighbours
    below it are appended first, in ascending order, then those above it, in ascending order)."""
    cnt = np.zeros(n + 1, np.int64)
    for e in range(edges.shape[0]):
        cnt[edges[e, 0] + 1] += 1
        cnt[edges[e, 1] + 1] += 1
    for v in range(n):
        cnt[v + 1] += cnt[v]
    fill = cnt[:-1].copy()
    idx = np.empty(cnt[n], np.int64)
    for e in range(edges.shape[0]):
        a, b = edges[e, 0], edges[e, 1]
        idx[fill[a]] = b
        fill[a] += 1
        idx[fill[b]] = a
        fill[b] += 1
    return cnt, idx


@njit(cache=True)
def kept_neighbors(nb_full, keep):
    """Face neighbours of the kept tets ``tets[keep]`` from those of all ``tets`` (-1 across a dropped one)."""
    m = nb_full.shape[0]
    rank = np.full(m, -1, np.int64)
    k = 0
    for t in range(m):
        if keep[t]:
            rank[t] = k
            k += 1
    out = np.empty((k, 4), np.int64)
    k = 0
    for t in range(m):
        if keep[t]:
            for i in range(4):
                u = nb_full[t, i]
                out[k, i] = rank[u] if u >= 0 else -1
            k += 1
    return out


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
        u0 = p[b, 0] - p[a, 0]
        u1 = p[b, 1] - p[a, 1]
        u2 = p[b, 2] - p[a, 2]
        v0 = p[c, 0] - p[a, 0]
        v1 = p[c, 1] - p[a, 1]
        v2 = p[c, 2] - p[a, 2]
        x0 = 0.5 * (u1 * v2 - u2 * v1)
        x1 = 0.5 * (u2 * v0 - u0 * v2)
        x2 = 0.5 * (u0 * v1 - u1 * v0)
        for j in range(3):
            v = f[t, j]
            normal[v, 0] += x0
            normal[v, 1] += x1
            normal[v, 2] += x2
            deg[v + 1] += 2
    for v in range(n):
        deg[v + 1] += deg[v]
    fill = deg[:-1].copy()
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
def edge_table(tets, n):
    """Distinct edges of ``tets`` (rows u < v, lexicographic: the same array as :func:`edges_and_map`)
    with, for the later :func:`kept_edge_mask`, the tet ``src[j]`` and edge id ``eid[j]`` of each of the
    6m edge occurrences (grouped by lower vertex, so ``eid`` ascends: cache-friendly, unlike a (m, 6) map)."""
    m = tets.shape[0]
    cnt = np.zeros(n + 1, np.int64)
    for t in range(m):
        for i in range(4):
            for j in range(i + 1, 4):
                cnt[min(tets[t, i], tets[t, j]) + 1] += 1
    for v in range(n):
        cnt[v + 1] += cnt[v]
    fill = cnt[:-1].copy()
    other = np.empty(cnt[n], np.int32)
    src = np.empty(cnt[n], np.int32)  # m < 2**31 tets, n < 2**31 points
    for t in range(m):
        for i in range(4):
            for j in range(i + 1, 4):
                a, b = tets[t, i], tets[t, j]
                lo = min(a, b)
                other[fill[lo]] = max(a, b)
                src[fill[lo]] = t
                fill[lo] += 1
    out = np.empty((cnt[n], 2), np.int64)
    eid = np.empty(cnt[n], np.int32)
    mark = np.full(n, -1, np.int64)
    slot = np.empty(n, np.int64)
    k = 0
    for v in range(n):
        k0 = k
        for j in range(cnt[v], cnt[v + 1]):
            w = other[j]
            if mark[w] != v:
                mark[w] = v
                pos = k
                while pos > k0 and out[pos - 1, 1] > w:
                    out[pos, 1] = out[pos - 1, 1]
                    pos -= 1
                out[pos, 1] = w
                out[k, 0] = v
                k += 1
        for a in range(k0, k):
            slot[out[a, 1]] = a
        for j in range(cnt[v], cnt[v + 1]):
            eid[j] = slot[other[j]]
    return out[:k], src, eid


@njit(cache=True)
def kept_edge_mask(src, eid, keep, n_edges):
    """Mask of the edges of :func:`edge_table` that belong to at least one tet with ``keep`` set."""
    used = np.zeros(n_edges, np.bool_)
    for j in range(src.shape[0]):
        if keep[src[j]]:
            used[eid[j]] = True
    return used
