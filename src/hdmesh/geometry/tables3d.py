"""Combinatorial tables of a tetrahedral mesh (numba loops): edges, face neighbours, components, CSR adjacency.

Integer work only; shared by the 3D hierarchy, the Volume/Angle tests, the codec and the pictures.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hdmesh.kernel.csr import counts_to_offsets

# face i is opposite vertex i, oriented outward for a positively oriented tet
OUTWARD = np.array([[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]], dtype=np.int64)


@njit(cache=True)
def unique_edges(tets, n):
    """Distinct edges of tets (rows u < v), in lexicographic order."""
    return edge_table(tets, n)[0]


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
    fill = counts_to_offsets(cnt)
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
    cnt, idx = csr_from_sorted_edges(edges, n)
    for v in range(n):
        idx[cnt[v]:cnt[v + 1]] = np.sort(idx[cnt[v]:cnt[v + 1]])
    return cnt, idx


@njit(cache=True, nogil=True)
def csr_from_sorted_edges(edges, n):
    """:func:`csr_from_edges` for edges already in lexicographic order (rows u < v, as
    :func:`edge_table` gives them): each row comes out ascending without a sort (its neighbours
    below it are appended first, in ascending order, then those above it, in ascending order)."""
    cnt = np.zeros(n + 1, np.int64)
    for e in range(edges.shape[0]):
        cnt[edges[e, 0] + 1] += 1
        cnt[edges[e, 1] + 1] += 1
    fill = counts_to_offsets(cnt)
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


@njit(cache=True, nogil=True)
def edge_table(tets, n):
    """Distinct edges of ``tets`` (rows u < v, lexicographic: the same array as :func:`unique_edges`)
    with, for the later :func:`kept_edge_mask`, the tet ``src[j]`` and edge id ``eid[j]`` of each of the
    6m edge occurrences (grouped by lower vertex, so ``eid`` ascends: cache-friendly, unlike a (m, 6) map)."""
    m = tets.shape[0]
    cnt = np.zeros(n + 1, np.int64)
    for t in range(m):
        for i in range(4):
            for j in range(i + 1, 4):
                cnt[min(tets[t, i], tets[t, j]) + 1] += 1
    fill = counts_to_offsets(cnt)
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


def edge_tables(tets, n, with_csr=True):
    """``(edges, src, eid, (indptr, indices))``: :func:`edge_table` and its CSR adjacency
    (:func:`csr_from_sorted_edges`; ``(None, None)`` without ``with_csr``).  Both loops release the GIL,
    so a caller may build these in a thread beside other work."""
    tets = np.ascontiguousarray(tets, dtype=np.int64)
    edges, src, eid = edge_table(tets, n)
    return edges, src, eid, (csr_from_sorted_edges(edges, n) if with_csr else (None, None))


@njit(cache=True)
def kept_edge_mask(src, eid, keep, n_edges):
    """Mask of the edges of :func:`edge_table` that belong to at least one tet with ``keep`` set."""
    used = np.zeros(n_edges, np.bool_)
    for j in range(src.shape[0]):
        if keep[src[j]]:
            used[eid[j]] = True
    return used
