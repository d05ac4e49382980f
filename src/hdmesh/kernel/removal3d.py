"""Local removal of an independent set of vertices from a 3D Delaunay tetrahedralization.

Each removed vertex leaves a hole (its star), refilled from the Delaunay tetrahedralization of its
link vertices computed by the same kernel with the same perturbation, so the result equals a rebuild
of the remaining points (tested); about 3x faster (docs/kernel3d.md).  The public, validating entry
point is :func:`hdmesh.kernel.remove_vertices3d`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hdmesh.kernel.canonical import is_canonical_array, sorted3
from hdmesh.kernel.csr import counts_to_offsets
from hdmesh.kernel.predicates3d import (
    collinear,
    orient3d,
)
from hdmesh.kernel.tetrahedralize import (
    _build,
    _check_input,
    _collect_canonical,
    _grow1,
    _grow2,
    canonical_row,
)


@njit(cache=True)
def _stars(T, rem, n):
    """``(pos, start, inc, n_kept, status)``: each vertex's rank in ``rem`` (-1 if kept), each removed
    vertex's star (the tetrahedra ``inc[start[r]:start[r + 1]]`` of ``rem[r]``) and the count of
    tetrahedra with no removed vertex; status 1 where two removed vertices share a tetrahedron (not
    independent)."""
    m = T.shape[0]
    pos = np.full(n, -1, np.int64)
    for i in range(rem.shape[0]):
        pos[rem[i]] = i
    cnt = np.zeros(rem.shape[0] + 1, np.int64)
    nkept = 0
    for t in range(m):
        c = 0
        w = -1
        for k in range(4):
            r = pos[T[t, k]]
            if r >= 0:
                c += 1
                w = r
        if c > 1:
            return pos, cnt, cnt[:0].copy(), 0, 1
        if c == 1:
            cnt[w + 1] += 1
        else:
            nkept += 1
    fill = counts_to_offsets(cnt)
    inc = np.empty(cnt[rem.shape[0]], np.int64)
    for t in range(m):
        for k in range(4):
            r = pos[T[t, k]]
            if r >= 0:
                inc[fill[r]] = t
                fill[r] += 1
                break
    return pos, cnt, inc, nkept, 0


@njit(cache=True)
def _copy_kept(T, pos, out):
    """The tetrahedra with no removed vertex, in their order, into the first rows of ``out``."""
    k = 0
    for t in range(T.shape[0]):
        if pos[T[t, 0]] < 0 and pos[T[t, 1]] < 0 and pos[T[t, 2]] < 0 and pos[T[t, 3]] < 0:
            out[k] = T[t]
            k += 1


@njit(cache=True, nogil=True)
def _refill(P, T, rem, cnt, inc, first, last):
    """The tetrahedra refilling the holes of ``rem[first:last]``, each from the Delaunay
    tetrahedralization of its link (see :func:`remove_vertices`): ``(tets, onb, star_t, star_f,
    status)`` (status 0 ok, 2 internal).  Their face neighbours ``onb``: a row of ``tets`` (inside the
    hole), ``-1`` (a new hull face) or ``-(t + 2)`` (the link face of the star tetrahedron ``t``: the
    neighbour is what lies beyond that face); and each star tetrahedron ``star_t[i]`` whose link face is
    face ``star_f[i] & 3`` of row ``star_f[i] >> 2``.  Its own scratch, so chunks of ``rem`` run in
    threads (``nogil``; the holes are disjoint)."""
    n = P.shape[0]
    out = np.empty((16 + 8 * (last - first), 4), np.int64)
    onb = np.empty((16 + 8 * (last - first), 4), np.int64)
    star_t = np.empty(16 + 24 * (last - first), np.int64)
    star_f = np.empty(16 + 24 * (last - first), np.int64)
    nstar = 0
    nout = 0
    loc = np.full(n, -1, np.int64)
    buf = np.empty(64, np.int64)
    hsize = 512
    hkey = np.full(hsize, -1, np.int64)
    hv1 = np.empty(hsize, np.int64)
    hv2 = np.empty(hsize, np.int64)
    hgen = np.zeros(hsize, np.int64)
    gen = 0
    for r in range(first, last):
        v = rem[r]
        # the star of v: inc[cnt[r]:cnt[r + 1]]
        nl = 0
        for i in range(cnt[r], cnt[r + 1]):
            t = inc[i]
            for k in range(4):
                u = T[t, k]
                if u != v and loc[u] < 0:
                    if nl >= buf.shape[0]:
                        buf = _grow1(buf, 2 * buf.shape[0])
                    loc[u] = nl
                    buf[nl] = u
                    nl += 1
        L = np.empty((nl, 3), np.int64)
        for i in range(nl):
            for k in range(3):
                L[i, k] = P[buf[i], k]
        for k in range(3):
            lo = L[0, k]
            for i in range(nl):
                lo = min(lo, L[i, k])
            for i in range(nl):
                L[i, k] -= lo
        tv, tn = _build(L, np.arange(nl))
        linf = nl
        nt = tv.shape[0]
        inside = np.zeros(nt, np.bool_)
        via = np.full((nt, 4), -1, np.int64)  # the star tetrahedron whose link face this face is
        stack = np.empty(nt, np.int64)
        ns = 0
        ok = True
        if nt > 0:
            # every face of the link's tetrahedralization, by its sorted vertex triple, -> the (at most
            # two) tetrahedra holding it as 4 * x + w (w = the slot off the face); open addressing
            while hsize < 8 * nt:
                hsize *= 2
                hkey = np.full(hsize, -1, np.int64)
                hv1 = np.empty(hsize, np.int64)
                hv2 = np.empty(hsize, np.int64)
                hgen = np.zeros(hsize, np.int64)
            gen += 1
            hmask = hsize - 1
            base = nl + 1
            for x in range(nt):
                if tv[x, 0] < 0:
                    continue
                for w in range(4):
                    a, b, c = sorted3(tv[x, (w + 1) & 3], tv[x, (w + 2) & 3], tv[x, (w + 3) & 3])
                    key = (a * base + b) * base + c
                    h = (key * 2654435761) & hmask
                    while hgen[h] == gen and hkey[h] != key:
                        h = (h + 1) & hmask
                    if hgen[h] != gen:
                        hgen[h] = gen
                        hkey[h] = key
                        hv1[h] = 4 * x + w
                        hv2[h] = -1
                    else:
                        hv2[h] = 4 * x + w
            for i in range(cnt[r], cnt[r + 1]):
                t = inc[i]
                # the link face of t (opposite v), in local ids, and v's side of it
                la = -1
                lb = -1
                lc = -1
                for k in range(4):
                    u = T[t, k]
                    if u == v:
                        continue
                    if la < 0:
                        la = loc[u]
                    elif lb < 0:
                        lb = loc[u]
                    else:
                        lc = loc[u]
                sv = orient3d(P, buf[la], buf[lb], buf[lc], v)
                a, b, c = sorted3(la, lb, lc)
                key = (a * base + b) * base + c
                h = (key * 2654435761) & hmask
                while hgen[h] == gen and hkey[h] != key:
                    h = (h + 1) & hmask
                if hgen[h] != gen:
                    ok = False  # the face is not in the link's tetrahedralization
                    continue
                # of the two tetrahedra on the face at most one lies on v's side; an infinite one on
                # v's side means the face becomes a hull face (v was a hull vertex)
                for e in (hv1[h], hv2[h]):
                    if e < 0:
                        continue
                    x = e >> 2
                    w = e & 3
                    if tv[x, w] == linf:
                        continue
                    sw = orient3d(L, la, lb, lc, tv[x, w])
                    if (sw > 0) == (sv > 0):
                        via[x, w] = t
                        if not inside[x]:
                            inside[x] = True
                            stack[ns] = x
                            ns += 1
                        break
        if not ok:
            return out[:0], onb[:0], star_t[:0], star_f[:0], 2
        while ns > 0:
            ns -= 1
            x = stack[ns]
            for k in range(4):
                if via[x, k] >= 0:
                    continue
                u = tn[x, k] >> 2
                if tv[u, 0] == linf or tv[u, 1] == linf or tv[u, 2] == linf or tv[u, 3] == linf:
                    continue  # a hull face of the link's tetrahedralization: new hull
                if not inside[u]:
                    inside[u] = True
                    stack[ns] = u
                    ns += 1
        row = np.full(nt, -1, np.int64)
        nin = 0
        for x in range(nt):
            if inside[x]:
                row[x] = nout + nin
                nin += 1
        while nout + nin > out.shape[0]:
            out = _grow2(out, 2 * out.shape[0])
            onb = _grow2(onb, 2 * onb.shape[0])
        while nstar + cnt[r + 1] - cnt[r] > star_t.shape[0]:
            star_t = _grow1(star_t, 2 * star_t.shape[0])
            star_f = _grow1(star_f, 2 * star_f.shape[0])
        for x in range(nt):
            if inside[x]:
                for k in range(4):
                    out[nout, k] = buf[tv[x, k]]
                    if via[x, k] >= 0:
                        onb[nout, k] = -(via[x, k] + 2)
                        star_t[nstar] = via[x, k]
                        star_f[nstar] = 4 * nout + k
                        nstar += 1
                    else:
                        # not a link face: a tetrahedron of the hole, or an infinite one (new hull)
                        u = tn[x, k] >> 2
                        onb[nout, k] = row[u] if inside[u] else -1
                nout += 1
        for i in range(nl):
            loc[buf[i]] = -1
    return out[:nout], onb[:nout], star_t[:nstar], star_f[:nstar], 0


#: below this many removed vertices the refills run in the calling thread (a pool's start-up is not worth it)
THREAD_MIN = 2048


def _remove(P, T, rem, NB=None):
    """Local removal of an independent set: each hole refilled from the Delaunay tetrahedralization of
    its link (see :func:`remove_vertices`).  Returns ``(tets, tn, status)``: status 0 ok, 1 not
    independent, 2 internal; ``tets`` ends with one row of the infinite vertex ``n`` (the hull's side,
    skipped by the canonical collection), and with ``NB`` (the face neighbours of ``T``) ``tn`` holds the
    neighbours as ``4 * row`` (that last row across a hull face), else ``tn`` is None.  The refills run in
    chunks, in threads when there are many (the same set of tetrahedra whatever the chunks; the caller
    sorts it canonically)."""
    n = P.shape[0]
    pos, cnt, inc, nkept, status = _stars(T, rem, n)
    if status != 0:
        return T[:0].copy(), None, 0, status
    from hdmesh.kernel.chunks import map_ranges

    parts = map_ranges(lambda lo, hi: _refill(P, T, rem, cnt, inc, lo, hi), rem.shape[0], THREAD_MIN)
    if any(part[-1] != 0 for part in parts):
        return T[:0].copy(), None, 0, 2
    # one output array (no concatenated copy: the peak stays one array of the result's size)
    total = nkept + sum(len(part[0]) for part in parts)
    out = np.empty((total + 1, 4), np.int64)
    out[total] = n
    _copy_kept(T, pos, out)
    tn = None if NB is None else np.empty((total + 1, 4), np.int64)
    at = nkept
    for tets, onb, star_t, star_f, _ in parts:
        out[at:at + len(tets)] = tets
        if tn is not None:
            # rows of the chunk -> rows of out; the star references stay as they are
            tn[at:at + len(tets)] = np.where(onb >= 0, onb + at, onb)
            star_f += 4 * at
        at += len(tets)
    if tn is not None:
        tn[total] = 4 * total
        star_t = np.concatenate([part[2] for part in parts])
        star_f = np.concatenate([part[3] for part in parts])
        _link_neighbors(T, NB, pos, star_t, star_f, nkept, tn)
    return out, tn, nkept, 0


@njit(cache=True)
def _link_neighbors(T, NB, pos, star_t, star_f, nkept, tn):
    """Fill ``tn`` (see :func:`_remove`): a kept tetrahedron keeps its neighbours, renumbered, except
    across a link face, where the refill's tetrahedron on that face is the neighbour (none: the face is
    a new hull face); a refill's face on the link face of a star tetrahedron ``t`` meets what lay beyond
    that face (kept, another hole's refill, or the hull)."""
    m = T.shape[0]
    hull = 4 * (tn.shape[0] - 1)
    newrow = np.full(m, -1, np.int64)
    k = 0
    for t in range(m):
        if pos[T[t, 0]] < 0 and pos[T[t, 1]] < 0 and pos[T[t, 2]] < 0 and pos[T[t, 3]] < 0:
            newrow[t] = k
            k += 1
    beyond = np.full(m, -1, np.int64)  # star tetrahedron -> 4 * row + face of the refill on its link face
    for i in range(star_t.shape[0]):
        beyond[star_t[i]] = star_f[i]
    for t in range(m):
        r = newrow[t]
        if r < 0:
            continue
        for j in range(4):
            tn[r, j] = _across(NB[t, j], newrow, beyond, hull)
    for r in range(nkept, tn.shape[0] - 1):
        for j in range(4):
            e = tn[r, j]
            if e >= 0:
                tn[r, j] = 4 * e
            elif e == -1:
                tn[r, j] = hull
            else:
                t = -(e + 2)
                kv = 0
                while pos[T[t, kv]] < 0:
                    kv += 1
                tn[r, j] = _across(NB[t, kv], newrow, beyond, hull)


@njit(cache=True, inline="always")
def _across(s, newrow, beyond, hull):
    """The new neighbour (``4 * row``) where the old one was ``s``: itself if kept, else the refill on
    its link face, else the hull."""
    if s < 0:
        return hull
    if newrow[s] >= 0:
        return 4 * newrow[s]
    f = beyond[s]
    return hull if f < 0 else 4 * (f >> 2)


@njit(cache=True)
def _merge_canonical(out, tn, nkept, want_neighbors):
    """The canonical form and order of :func:`_remove`'s rows (its last row, the infinite one, dropped),
    with their neighbours from ``tn`` when ``want_neighbors``: ``(simplices, neighbors)``.

    The kept rows ``out[:nkept]`` come from a canonical input, so they are canonical and in order already;
    only the refills are made canonical (each row sorted, an odd sort undone by swapping the last two, the
    neighbours' columns following) and sorted, then merged into the kept rows: a pass in order instead of
    a counting sort of every row."""
    total = out.shape[0] - 1
    nref = total - nkept
    for r in range(nkept, total):
        canonical_row(out, tn, r, want_neighbors)
    # the refills in lexicographic order (few: a sort of their keys; rows are distinct)
    order = np.empty(nref, np.int64)
    for i in range(nref):
        order[i] = nkept + i
    _sort_rows(out, order)
    # merge: position of every row in the result
    newpos = np.empty(total + 1, np.int64)
    newpos[total] = -1  # the infinite row: a hull face
    i = 0
    j = 0
    k = 0
    while i < nkept or j < nref:
        if j >= nref or (i < nkept and _row_before(out, i, order[j])):
            newpos[i] = k
            i += 1
        else:
            newpos[order[j]] = k
            j += 1
        k += 1
    simplices = np.empty((total, 4), np.int64)
    for r in range(total):
        for c in range(4):
            simplices[newpos[r], c] = out[r, c]
    neighbors = np.empty((total if want_neighbors else 0, 4), np.int64)
    if want_neighbors:
        for r in range(total):
            q = newpos[r]
            for c in range(4):
                neighbors[q, c] = newpos[tn[r, c] >> 2]
    return simplices, neighbors


@njit(cache=True, inline="always")
def _row_before(s, x, y):
    """Row ``x`` of ``s`` before row ``y``, lexicographically."""
    for c in range(4):
        if s[x, c] != s[y, c]:
            return s[x, c] < s[y, c]
    return False


@njit(cache=True)
def _sort_rows(s, idx):
    """``idx`` (row ids of ``s``) sorted by their rows, lexicographically: by the first column with numpy's
    stable sort, then an insertion sort of each run of equal first ids (a few rows each)."""
    first = np.empty(idx.shape[0], np.int64)
    for i in range(idx.shape[0]):
        first[i] = s[idx[i], 0]
    by = np.argsort(first, kind="mergesort")
    tmp = idx[by]
    for i in range(idx.shape[0]):
        idx[i] = tmp[i]
    lo = 0
    while lo < idx.shape[0]:
        hi = lo + 1
        while hi < idx.shape[0] and s[idx[hi], 0] == s[idx[lo], 0]:
            hi += 1
        for a in range(lo + 1, hi):
            x = idx[a]
            b = a
            while b > lo and _row_before(s, x, idx[b - 1]):
                idx[b] = idx[b - 1]
                b -= 1
            idx[b] = x
        lo = hi


@njit(cache=True)
def _spans_3d(P, keep):
    # True when the kept points are not all coplanar (exact)
    a = -1
    b = -1
    c = -1
    for i in range(P.shape[0]):
        if not keep[i]:
            continue
        if a < 0:
            a = i
        elif b < 0:
            b = i
        elif c < 0:
            if not collinear(P, a, b, i):
                c = i
        elif orient3d(P, a, b, c, i) != 0:
            return True
    return False


def remove_vertices(points: np.ndarray, simplices: np.ndarray, removed, neighbors=None):
    """Delaunay tetrahedra after removing an independent set of vertices, locally.

    ``points`` : (n, 3) integer coordinates with extents below
    ``2**MAX_EXTENT_BITS`` (translated here so each axis minimum is 0);
    ``simplices`` : (m, 4) the Delaunay tetrahedra of ``points`` (every point
    a vertex), e.g. :func:`tetrahedralize` or a previous result of this
    function; ``removed`` : row ids, or a bool mask of shape (n,), no two of
    which share a tetrahedron.  Returns the canonical tetrahedra of the remaining
    points as ids into ``points`` (no removed id appears), equal to
    ``keep[tetrahedralize(points[keep])]`` (tested), where ``keep`` is the
    complement of ``removed``.  The remaining points must not be coplanar.
    Each hole is refilled with the tetrahedra of the (perturbed) Delaunay
    tetrahedralization of its link that lie inside it: with the canonical
    perturbation those are exactly the global ones.  With ``neighbors`` (the
    face neighbours of ``simplices``, scipy's convention, -1 on the hull)
    returns ``(simplices, neighbors)`` of the result: the kept tetrahedra's
    carried over, the refills' from their link tetrahedralizations, joined
    across the link faces (equal to a fresh face matching; tested).

    >>> import numpy as np
    >>> cube = np.array([[x, y, z] for x in (0, 2) for y in (0, 2) for z in (0, 2)] + [[1, 1, 1]])
    >>> from hdmesh.kernel.tetrahedralize import tetrahedralize
    >>> tets = tetrahedralize(cube)
    >>> len(tets), len(remove_vertices(cube, tets, [8]))
    (12, 6)
    """
    P = np.asarray(points, dtype=np.int64)
    P = _check_input(P - P.min(axis=0) if P.ndim == 2 and len(P) else P)
    T = np.ascontiguousarray(simplices, dtype=np.int64)
    if T.ndim != 2 or T.shape[1] != 4 or (len(T) and (T.min() < 0 or T.max() >= len(P))):
        raise ValueError("remove_vertices: simplices must be (m, 4) ids into points")
    r = np.asarray(removed)
    if r.dtype == bool:
        if r.shape != (len(P),):
            raise ValueError(f"remove_vertices: a removed mask must have shape ({len(P)},)")
        r = np.flatnonzero(r)
    rem = np.unique(r.astype(np.int64))
    if rem.size and (rem[0] < 0 or rem[-1] >= len(P)):
        raise ValueError("remove_vertices: removed ids out of range")
    keep = np.ones(len(P), np.bool_)
    keep[rem] = False
    if not _spans_3d(P, keep):
        raise ValueError("remove_vertices: the remaining points are coplanar (or fewer than 4)")
    NB = None
    if neighbors is not None:
        NB = np.ascontiguousarray(neighbors, dtype=np.int64)
        if NB.shape != T.shape or (len(NB) and (NB.min() < -1 or NB.max() >= len(T))):
            raise ValueError("remove_vertices: neighbors must be (m, 4) rows of simplices or -1")
    out, tn, nkept, status = _remove(P, T, rem, NB)
    if status == 1:
        raise ValueError("remove_vertices: removed vertices must be independent (no two in one tetrahedron)")
    if status != 0:
        raise RuntimeError("internal error in the 3D vertex removal (a link face was not found); please report it")
    if is_canonical_array(T):
        # the kept rows are in order already: only the refills are sorted, then merged
        res = _merge_canonical(out, out if tn is None else tn, nkept, tn is not None)
    else:
        res = _collect_canonical(out, out if tn is None else tn, P.shape[0], tn is not None)
    return res[0] if tn is None else res
