"""The optimal single alpha: CGAL's ``Alpha_shape_3::find_optimal_alpha(1)`` in hdmesh's terms.

:func:`optimal_alpha` is the smallest alpha (a circumradius bound, as everywhere in hdmesh) at which
the kept Delaunay tetrahedra form **one solid component** (face-connected) and **every point is a
vertex of a kept tetrahedron**.  As in CGAL, the answer is the first alpha, in increasing order, at
which both hold; the property is not monotone (a larger alpha can add a tetrahedron whose neighbours
are all still dropped, a second component for a while), so it is found by walking the tetrahedra in
increasing circumradius with a union-find over their shared faces, not by bisection.

Exactness: the walk orders the tetrahedra by float circumradius, but the answer is then checked with
the exact test :func:`hdmesh.tetra3d.alpha.circumradius_within` (the kept set at the returned float
alpha is exactly the set the test keeps, and it is verified to be one component covering every
point); where float rounding misordered two nearly equal radii and the check fails, the walk goes on
to the next candidate.  The returned value is the smallest float ``a`` with ``R <= a`` for the
critical tetrahedron (so it is exactly representable, and the exact test keeps that tetrahedron).

Local alpha (:mod:`hdmesh.tetra3d.density`) is bounded above by this value per region, so it never
keeps more volume than the best single alpha, and it is raised towards it where a region needs more
to stay in one piece.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["optimal_alpha", "solid_check", "circumradii"]


@njit(cache=True)
def _find(parent, a):
    while parent[a] != a:
        parent[a] = parent[parent[a]]
        a = parent[a]
    return a


@njit(cache=True)
def _first_solid(order, tets, nb, n_points, start):
    """Index ``i >= start`` into ``order`` after whose tetrahedron the added set (``order[:i + 1]``) is
    one face-connected component covering all ``n_points``; -1 if none (never for a full Delaunay)."""
    m = order.shape[0]
    parent = np.arange(tets.shape[0])
    added = np.zeros(tets.shape[0], np.bool_)
    uses = np.zeros(n_points, np.int64)
    covered = 0
    comps = 0
    for i in range(m):
        t = order[i]
        added[t] = True
        comps += 1
        for j in range(4):
            v = tets[t, j]
            if uses[v] == 0:
                covered += 1
            uses[v] += 1
            u = nb[t, j]
            if u >= 0 and added[u]:
                a = _find(parent, t)
                b = _find(parent, u)
                if a != b:
                    parent[max(a, b)] = min(a, b)
                    comps -= 1
        if i >= start and comps == 1 and covered == n_points:
            return i
    return -1


@njit(cache=True)
def _solid(tets, nb, keep, n_points):
    """(components of the kept tetrahedra, points in no kept tetrahedron)."""
    m = tets.shape[0]
    parent = np.arange(m)
    used = np.zeros(n_points, np.bool_)
    comps = 0
    for t in range(m):
        if not keep[t]:
            continue
        comps += 1
        for j in range(4):
            used[tets[t, j]] = True
            u = nb[t, j]
            if 0 <= u < t and keep[u]:
                a = _find(parent, t)
                b = _find(parent, u)
                if a != b:
                    parent[max(a, b)] = min(a, b)
                    comps -= 1
    isolated = 0
    for v in range(n_points):
        if not used[v]:
            isolated += 1
    return comps, isolated


def solid_check(tets, neighbors, keep, n_points: int) -> tuple[int, int]:
    """``(components, isolated)`` of the kept tetrahedra ``tets[keep]``: face-connected components
    (through ``neighbors`` of the full set) and the number of the ``n_points`` in no kept one."""
    return _solid(np.ascontiguousarray(tets, dtype=np.int64), np.ascontiguousarray(neighbors, dtype=np.int64),
                  np.ascontiguousarray(keep, dtype=np.bool_), int(n_points))


def circumradii(points, simplices) -> np.ndarray:
    """Float circumradius of each tetrahedron (the walk's order only; decisions use the exact test)."""
    from hdmesh.quality import circumradius

    return circumradius(np.asarray(points, dtype=np.float64), simplices)


def _smallest_float_within(points, tet, r: float) -> float:
    """The smallest float ``a`` with ``R(tet) <= a`` exactly, searched from the float radius ``r``.

    On the bit patterns of positive floats (ordered like the values): a doubling search from ``r``
    brackets the answer, a bisection closes it, so a float radius off by many ulps (a sliver's
    cancellation) costs a few dozen exact tests, not one per ulp."""
    from hdmesh.tetra3d.alpha import circumradius_within

    one = np.asarray(tet, dtype=np.int64).reshape(1, 4)

    def ok(bits):
        return bool(circumradius_within(points, one, float(np.int64(bits).view(np.float64)))[0])

    top = int(np.float64(np.finfo(np.float64).max).view(np.int64))
    b = int(np.float64(max(float(r), 0.0)).view(np.int64))
    d = 1
    if ok(b):
        while b - d > 0 and ok(b - d):
            d *= 2
        lo, hi = max(b - d, 0), b - d // 2
    else:
        while b + d < top and not ok(b + d):
            d *= 2
        lo, hi = b + d // 2, min(b + d, top)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (lo, mid) if ok(mid) else (mid, hi)
    return float(np.int64(hi).view(np.float64))


def optimal_alpha(points, simplices, *, neighbors=None) -> float:
    """The smallest single alpha keeping one solid component that uses every point.

    Parameters
    ----------
    points : ndarray of shape (n, 3), int
        Integer coordinates (the frame of :func:`hdmesh.quantize`).
    simplices : ndarray of shape (m, 4), int
        Their full Delaunay tetrahedralization (the convex hull's).
    neighbors : ndarray of shape (m, 4), int, optional
        Face neighbours (scipy's convention); computed when absent.

    Returns
    -------
    float
        Alpha in the units of ``points``: the kept set ``circumradius_within(points, simplices, a)`` is
        one face-connected component and every point is in it.

    >>> import numpy as np
    >>> from hdmesh.kernel.api import delaunay3d
    >>> g = np.array([[x, y, z] for x in range(3) for y in range(3) for z in range(3)]) * 2
    >>> t = np.asarray(delaunay3d(g))
    >>> round(optimal_alpha(g, t), 6)   # the cubes' circumradius: sqrt(3)
    1.732051
    """
    from hdmesh.geometry.topology3d import face_neighbors
    from hdmesh.kernel.canonical import lexicographic_order
    from hdmesh.tetra3d.alpha import circumradius_within

    pts = np.ascontiguousarray(points, dtype=np.int64)
    s = np.ascontiguousarray(np.asarray(simplices, dtype=np.int64).reshape(-1, 4))
    nb = face_neighbors(s) if neighbors is None else np.ascontiguousarray(neighbors, dtype=np.int64)
    n = len(pts)
    r = circumradii(pts, s)
    # ties in radius by the tetrahedra's vertex positions (ranks in the points' lexicographic order)
    rank = np.empty(n, np.int64)
    rank[lexicographic_order(pts)] = np.arange(n)
    key = np.sort(rank[s], axis=1)
    order = np.lexsort((key[:, 3], key[:, 2], key[:, 1], key[:, 0], r)).astype(np.int64)
    start = 0
    while True:
        i = int(_first_solid(order, s, nb, n, start))
        if i < 0:
            return float(np.inf)
        a = _smallest_float_within(pts, s[order[i]], float(r[order[i]]))
        comps, isolated = solid_check(s, nb, circumradius_within(pts, s, a), n)
        if comps == 1 and isolated == 0:
            return a
        start = i + 1  # float order misplaced a nearly equal radius: the next candidate
