"""Independent exact checks of a 3D triangulation (used by tests/test_kernel3d_*).

Everything here is exact: int64 where the bounds allow (orientations of points
below 2**20), Python integers (object arrays) for in-sphere determinants.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull

from hdmesh.kernel.predicates3d import insphere_sos


def orient(P, T):
    """Exact det[b - a, c - a, d - a] per row of T (int64; |coords| < 2**20)."""
    P = np.asarray(P, dtype=np.int64)
    a, b, c, d = (P[T[:, k]] for k in range(4))
    u, v, w = b - a, c - a, d - a
    return (
        u[:, 0] * (v[:, 1] * w[:, 2] - v[:, 2] * w[:, 1])
        - u[:, 1] * (v[:, 0] * w[:, 2] - v[:, 2] * w[:, 0])
        + u[:, 2] * (v[:, 0] * w[:, 1] - v[:, 1] * w[:, 0])
    )


def insphere_exact(P, T, q):
    """Exact unperturbed in-sphere sign of points q (one per row of T); +1 inside.

    Python integers, so no range limit.
    """
    Po = np.asarray(P, dtype=np.int64).astype(object)
    rows = [Po[T[:, k]] - Po[q] for k in range(4)]
    m = [np.column_stack([r, (r * r).sum(axis=1)]) for r in rows]
    # 4x4 determinant by cofactor expansion over the lift column
    def det3(x, y, z):
        return (
            x[:, 0] * (y[:, 1] * z[:, 2] - y[:, 2] * z[:, 1])
            - x[:, 1] * (y[:, 0] * z[:, 2] - y[:, 2] * z[:, 0])
            + x[:, 2] * (y[:, 0] * z[:, 1] - y[:, 1] * z[:, 0])
        )

    a, b, c, d = m
    det = (
        -a[:, 3] * det3(b, c, d)
        + b[:, 3] * det3(a, c, d)
        - c[:, 3] * det3(a, b, d)
        + d[:, 3] * det3(a, b, c)
    )
    # det of rows (p - q, |p - q|^2): negative inside for positive tetrahedra
    pos = np.array([x > 0 for x in det], dtype=bool)
    neg = np.array([x < 0 for x in det], dtype=bool)
    return np.where(pos, -1, np.where(neg, 1, 0)).astype(np.int64)


def hull_volume6(P):
    """6 x volume of the convex hull, exact, from qhull's facets (an independent hull)."""
    P = np.asarray(P, dtype=np.int64)
    hull = ConvexHull(P.astype(np.float64))
    v = int(hull.vertices[0])
    F = hull.simplices
    T = np.column_stack([np.full(len(F), v), F])
    return int(np.abs(orient(P, T)).sum())


def interior_facets(N):
    """(i, k, j) for each tet i, face k with neighbour j >= 0."""
    i, k = np.nonzero(N >= 0)
    return i, k, N[i, k]


def check_triangulation(P, T, N=None, *, delaunay=True):
    """Assert every structural and Delaunay invariant of (P, T[, N]); returns T's size."""
    P = np.asarray(P, dtype=np.int64)
    n = len(P)
    T = np.asarray(T)
    assert T.ndim == 2 and T.shape[1] == 4 and T.dtype == np.int64
    assert T.min() >= 0 and T.max() < n
    # no repeated vertex, positive orientation (so no flat tet)
    assert (np.sort(T, axis=1)[:, 1:] != np.sort(T, axis=1)[:, :-1]).all()
    vol = orient(P, T)
    assert (vol > 0).all(), "flat or negatively oriented tetrahedron"
    # every point used
    assert np.array_equal(np.unique(T), np.arange(n)), "a point is not a vertex"
    # hull coverage: volumes sum exactly to the hull's
    assert int(vol.sum()) == hull_volume6(P)
    # faces: each interior face in exactly two tets, hull faces once
    faces = np.sort(np.concatenate([np.delete(T, k, axis=1) for k in range(4)]), axis=1)
    uf, cnt = np.unique(faces, axis=0, return_counts=True)
    assert cnt.max() <= 2
    edges = np.unique(
        np.sort(np.concatenate([T[:, [i, j]] for i in range(4) for j in range(i + 1, 4)]), axis=1), axis=0
    )
    # Euler characteristic of a ball
    assert n - len(edges) + len(uf) - len(T) == 1
    if N is not None:
        N = np.asarray(N)
        assert N.shape == T.shape
        i, k, j = interior_facets(N)
        assert len(i) == 2 * int((cnt == 2).sum())
        assert (N == -1).sum() == int((cnt == 1).sum())
        back = N[j] == i[:, None]
        assert (back.sum(axis=1) == 1).all(), "neighbour relation not symmetric"
        kb = back.argmax(axis=1)
        cols = np.arange(4)
        fa = np.sort(np.where(cols[None, :] == k[:, None], -1, T[i]), axis=1)
        fb = np.sort(np.where(cols[None, :] == kb[:, None], -1, T[j]), axis=1)
        assert np.array_equal(fa, fb), "neighbours do not share the face"
    if delaunay:
        check_local_delaunay(P, T, N)
    return len(T)


def _faces_and_opposite(T):
    # (tet, opposite vertex of the other tet) for every interior face
    faces = np.sort(np.concatenate([np.delete(T, k, axis=1) for k in range(4)]), axis=1)
    tet = np.tile(np.arange(len(T)), 4)
    opp = np.concatenate([T[:, k] for k in range(4)])
    order = np.lexsort(faces.T[::-1])
    faces, tet, opp = faces[order], tet[order], opp[order]
    same = (faces[1:] == faces[:-1]).all(axis=1)
    i = np.nonzero(same)[0]
    return tet[i], opp[i + 1], tet[i + 1], opp[i]


def check_local_delaunay(P, T, N=None):
    """Local Delaunay test on every interior facet, exact and with the SoS predicate.

    Unperturbed: the opposite vertex is never strictly inside.  Perturbed
    (:func:`hdmesh.kernel.predicates3d.insphere_sos`): it is always outside, which
    with hull coverage makes T the unique perturbed Delaunay triangulation.
    """
    P = np.ascontiguousarray(P, dtype=np.int64)
    t1, q1, t2, q2 = _faces_and_opposite(T)
    tt = np.concatenate([t1, t2])
    qq = np.concatenate([q1, q2])
    s = insphere_exact(P, T[tt], qq)
    assert (s <= 0).all(), "a neighbour's vertex is strictly inside a circumsphere"
    for t, q in zip(tt[s == 0], qq[s == 0]):
        a, b, c, d = (int(x) for x in T[t])
        assert insphere_sos(P, a, b, c, d, int(q)) == -1, "perturbed local Delaunay fails"


def check_empty_sphere_bruteforce(P, T):
    """Brute force: no point strictly inside any circumsphere (exact), and every
    non-vertex outside every circumsphere under the perturbation."""
    P = np.ascontiguousarray(P, dtype=np.int64)
    n = len(P)
    tt = np.repeat(np.arange(len(T)), n)
    qq = np.tile(np.arange(n), len(T))
    keep = ~(T[tt] == qq[:, None]).any(axis=1)
    tt, qq = tt[keep], qq[keep]
    s = insphere_exact(P, T[tt], qq)
    assert (s <= 0).all(), "a point is strictly inside a circumsphere"
    for t, q in zip(tt[s == 0], qq[s == 0]):
        a, b, c, d = (int(x) for x in T[t])
        assert insphere_sos(P, a, b, c, d, int(q)) == -1


def canonical_sets(T):
    return sorted(tuple(sorted(int(x) for x in row)) for row in T)
