"""Local removal of an independent set of vertices from a 3D Delaunay tetrahedralization.

Each removed vertex leaves a hole (its star), refilled from the Delaunay tetrahedralization of its
link vertices computed by the same kernel with the same perturbation, so the result equals a rebuild
of the remaining points (tested); about 3x faster (docs/kernel3d.md).  The public, validating entry
point is :func:`hdmesh.kernel.remove_vertices3d`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hdmesh.kernel.canonical import sorted3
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
    tetrahedralization of its link (see :func:`remove_vertices`), and a status (0 ok, 2 internal).
    Its own scratch, so chunks of ``rem`` run in threads (``nogil``; the holes are disjoint)."""
    n = P.shape[0]
    out = np.empty((16 + 8 * (last - first), 4), np.int64)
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
        blocked = np.zeros((nt, 4), np.bool_)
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
                        blocked[x, w] = True
                        if not inside[x]:
                            inside[x] = True
                            stack[ns] = x
                            ns += 1
                        break
        if not ok:
            return out[:0], 2
        while ns > 0:
            ns -= 1
            x = stack[ns]
            for k in range(4):
                if blocked[x, k]:
                    continue
                u = tn[x, k] >> 2
                if tv[u, 0] == linf or tv[u, 1] == linf or tv[u, 2] == linf or tv[u, 3] == linf:
                    continue  # a hull face of the link's tetrahedralization: new hull
                if not inside[u]:
                    inside[u] = True
                    stack[ns] = u
                    ns += 1
        for x in range(nt):
            if inside[x]:
                if nout >= out.shape[0]:
                    out = _grow2(out, 2 * out.shape[0])
                for k in range(4):
                    out[nout, k] = buf[tv[x, k]]
                nout += 1
        for i in range(nl):
            loc[buf[i]] = -1
    return out[:nout], 0



#: below this many removed vertices the refills run in the calling thread (a pool's start-up is not worth it)
THREAD_MIN = 2048


def _remove(P, T, rem):
    """Local removal of an independent set: each hole refilled from the Delaunay tetrahedralization of
    its link (see :func:`remove_vertices`).  Returns (tets, status): status 0 ok, 1 not independent,
    2 internal.  The refills run in chunks, in threads when there are many (the result is the same set
    of tetrahedra whatever the chunks; the caller sorts it canonically)."""
    pos, cnt, inc, nkept, status = _stars(T, rem, P.shape[0])
    if status != 0:
        return T[:0].copy(), status
    import numba

    workers = min(numba.get_num_threads(), max(1, rem.shape[0] // THREAD_MIN))
    bounds = np.linspace(0, rem.shape[0], workers + 1).astype(np.int64)
    if workers == 1:
        parts = [_refill(P, T, rem, cnt, inc, 0, rem.shape[0])]
    else:
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(workers) as pool:
            parts = list(pool.map(lambda k: _refill(P, T, rem, cnt, inc, bounds[k], bounds[k + 1]), range(workers)))
    for _, st in parts:
        if st != 0:
            return T[:0].copy(), st
    # one output array (no concatenated copy: the peak stays one array of the result's size)
    out = np.empty((nkept + sum(len(tets) for tets, _ in parts), 4), np.int64)
    _copy_kept(T, pos, out)
    at = nkept
    for tets, _ in parts:
        out[at:at + len(tets)] = tets
        at += len(tets)
    return out, 0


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


def remove_vertices(points: np.ndarray, simplices: np.ndarray, removed) -> np.ndarray:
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
    perturbation those are exactly the global ones.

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
    out, status = _remove(P, T, rem)
    if status == 1:
        raise ValueError("remove_vertices: removed vertices must be independent (no two in one tetrahedron)")
    if status != 0:
        raise RuntimeError("internal error in the 3D vertex removal (a link face was not found); please report it")
    return _collect_canonical(out, out, P.shape[0], False)[0]
