"""Invariant checks of a 2D (constrained) Delaunay triangulation, exact, with Python integers."""

from __future__ import annotations

import math

import numpy as np

from . import _kernel2d_oracle as orc


def lifted_dets(P, tri, d):
    """Exact incircle determinants of triangles ``tri`` (k, 3) against points ``d`` (k,) as Python ints."""
    A = P[tri[:, 0]].astype(object)
    B = P[tri[:, 1]].astype(object)
    C = P[tri[:, 2]].astype(object)
    D = P[d].astype(object)
    ad, bd, cd = A - D, B - D, C - D
    al = ad[:, 0] ** 2 + ad[:, 1] ** 2
    bl = bd[:, 0] ** 2 + bd[:, 1] ** 2
    cl = cd[:, 0] ** 2 + cd[:, 1] ** 2
    return al * (bd[:, 0] * cd[:, 1] - bd[:, 1] * cd[:, 0]) + bl * (cd[:, 0] * ad[:, 1] - cd[:, 1] * ad[:, 0]) + cl * (
        ad[:, 0] * bd[:, 1] - ad[:, 1] * bd[:, 0]
    )


def twice_areas(P, tri):
    a, b, c = P[tri[:, 0]], P[tri[:, 1]], P[tri[:, 2]]
    return (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])


def check_triangulation(points, tri, *, brute=False, constrained_edges=None):
    """Assert the exact invariants of a Delaunay triangulation of ``points``.

    * every triangle CCW and not flat; every point used; ids in range
    * edge-manifold with consistent orientation, Euler characteristic of a disk
    * twice the areas sum to twice the hull area; boundary = hull boundary points
    * locally Delaunay (perturbed) across every interior edge; with
      ``brute=True`` also no point strictly inside any circumcircle and the
      perturbed empty-circle test against every point.
    With ``constrained_edges`` (CDT) the edges in it are exempt from the local test,
    and the hull/usage checks are skipped.
    """
    P = np.asarray(points, dtype=np.int64)
    P = P - P.min(axis=0)  # the invariants are translation invariant; keeps int64 exact
    tri = np.asarray(tri, dtype=np.int64)
    n = len(P)
    assert tri.ndim == 2 and tri.shape[1] == 3 and tri.dtype == np.int64
    assert tri.min() >= 0 and tri.max() < n
    ar = twice_areas(P, tri)
    assert (ar > 0).all(), f"{int((ar <= 0).sum())} triangles are not strictly CCW"
    interior, boundary = orc.edge_structure(tri, n)
    if constrained_edges is None:
        assert len(np.unique(tri)) == n, "not every point is a vertex"
        assert int(ar.sum()) == orc.hull_twice_area(P), "triangles do not cover the convex hull exactly"
        E = len(interior) // 2 + len(boundary)
        assert n - E + len(tri) == 1, "Euler characteristic of a disk violated"
        assert len(tri) == 2 * n - 2 - len(boundary)
        assert set(np.unique(boundary).tolist()) == orc.hull_boundary_points(P), "boundary is not the hull boundary"
    # local Delaunay property on every interior edge (each pair checked from one side)
    if len(interior):
        t, i, t2, i2 = interior.T
        d = tri[t2, i2]
        keep = np.ones(len(t), bool)
        if constrained_edges is not None:
            a = tri[t, (i + 1) % 3]
            b = tri[t, (i + 2) % 3]
            cons = set((min(p, q), max(p, q)) for p, q in np.asarray(constrained_edges).tolist())
            keep = np.array([(min(p, q), max(p, q)) not in cons for p, q in zip(a.tolist(), b.tolist())], bool)
        t, d = t[keep], d[keep]
        dets = lifted_dets(P, tri[t], d)
        assert all(v <= 0 for v in dets), "an interior edge is not locally Delaunay"
        for k in np.flatnonzero(np.array([v == 0 for v in dets], bool)):
            a, b, c = (P[j] for j in tri[t[k]])
            assert orc.sos_incircle(a, b, c, P[d[k]]) < 0, "a cocircular edge violates the tie-break"
    if brute:
        for row in tri.tolist():
            a, b, c = (P[j] for j in row)
            dets = lifted_dets(P, np.tile(np.array(row), (n, 1)), np.arange(n))
            for j in range(n):
                if j in row:
                    continue
                if constrained_edges is None:
                    assert dets[j] <= 0, "a point lies strictly inside a circumcircle"
                    if dets[j] == 0:
                        assert orc.sos_incircle(a, b, c, P[j]) < 0, "perturbed empty-circle violated"


def lattice_circle(R):
    """Every integer point on the circle of radius ``R`` about the origin (all cocircular), (k, 2) int64."""
    out = []
    for x in range(-R, R + 1):
        y2 = R * R - x * x
        y = math.isqrt(y2)
        if y * y == y2:
            out.append((x, y))
            if y:
                out.append((x, -y))
    return np.array(out, dtype=np.int64)
