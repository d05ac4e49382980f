"""Per-cell shape measures written into every level file: radius ratio and the smallest angle.

* triangles: ``2 r / R`` (1 equilateral, 0 flat) and the smallest interior angle (degrees);
* tetrahedra: ``3 r / R`` (:func:`hdmesh.geometry.measures3d.radius_ratio`, the Volume Test's
  measure) and the smallest dihedral angle (degrees; 70.53 for a regular tetrahedron, 0 for a
  sliver or a flat one).

Float64 on world points; they never decide topology.  The 2D measures are plain numpy (no numba
compile on the 2D path, which must stay instant), the 3D ones numba loops (cached on disk like the
other kernels; ``hdmesh warmup`` compiles them, as it runs ``mesh3d``).  :mod:`hdmesh.quality`
exports them as public functions; the data model's level files (:meth:`hdmesh.Hierarchy.to_meshio`)
use them from here because the layout keeps :mod:`hdmesh.quality` above the data model.

>>> import numpy as np
>>> tri = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 3 ** 0.5 / 2]])
>>> round(float(triangle_radius_ratio(tri, [[0, 1, 2]])[0]), 12)
1.0
>>> round(float(triangle_min_angle(tri, [[0, 1, 2]])[0]), 9)
60.0
>>> tet = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]])
>>> round(float(tetra_min_dihedral(tet, [[0, 1, 2, 3]])[0]), 4)
70.5288
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hdmesh.errors import InvalidShapeError

__all__ = ["triangle_radius_ratio", "triangle_min_angle", "tetra_radius_ratio", "tetra_min_dihedral",
           "cell_quality"]


def _corners(points, simplices, k: int):
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] not in (2, 3):
        raise InvalidShapeError(f"points must have shape (n, 2) or (n, 3), got {p.shape}")
    if p.shape[1] == 2:  # cross products below need three components
        p = np.column_stack([p, np.zeros(len(p))])
    s = np.asarray(simplices, dtype=np.int64).reshape(-1, k)
    return [p[s[:, j]] for j in range(k)]


def _angle(u, v) -> np.ndarray:
    """Angle between rows of ``u`` and ``v`` in degrees: atan2 stays accurate near 0 and 180."""
    return np.degrees(np.arctan2(np.linalg.norm(np.cross(u, v), axis=1), (u * v).sum(1)))


def triangle_radius_ratio(points, triangles) -> np.ndarray:
    """``2 r / R`` per triangle, (t,) float64 in [0, 1]: ``16 A^2 / (P a b c)`` (0 for a flat one)."""
    a, b, c = _corners(points, triangles, 3)
    la, lb, lc = (np.linalg.norm(v, axis=1) for v in (c - b, a - c, b - a))
    four_area = 2.0 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    den = (la + lb + lc) * la * lb * lc
    with np.errstate(divide="ignore", invalid="ignore"):
        q = np.where(den > 0, four_area * four_area / den, 0.0)
    return np.clip(q, 0.0, 1.0)


def triangle_min_angle(points, triangles) -> np.ndarray:
    """The smallest interior angle of each triangle in degrees, (t,) float64."""
    a, b, c = _corners(points, triangles, 3)
    return np.minimum(np.minimum(_angle(b - a, c - a), _angle(c - b, a - b)), _angle(a - c, b - c))


def tetra_radius_ratio(points, tetrahedra) -> np.ndarray:
    """``3 r / R`` per tetrahedron, (m,) float64 in [0, 1] (the numba kernel of the Volume Test)."""
    from hdmesh.geometry.measures3d import radius_ratio

    p = np.ascontiguousarray(points, dtype=np.float64)
    s = np.ascontiguousarray(np.asarray(tetrahedra, dtype=np.int64).reshape(-1, 4))
    return radius_ratio(p, s) if len(s) else np.zeros(0)


@njit(cache=True)
def _min_dihedral(pts, tets):
    """Numba loop of :func:`tetra_min_dihedral` (numpy's row-wise cross products cost ~20x more)."""
    m = tets.shape[0]
    out = np.empty(m)
    nrm = np.empty((4, 3))
    for t in range(m):
        for i in range(4):
            a, b, c = tets[t, (i + 1) % 4], tets[t, (i + 2) % 4], tets[t, (i + 3) % 4]
            u0, u1, u2 = pts[b, 0] - pts[a, 0], pts[b, 1] - pts[a, 1], pts[b, 2] - pts[a, 2]
            v0, v1, v2 = pts[c, 0] - pts[a, 0], pts[c, 1] - pts[a, 1], pts[c, 2] - pts[a, 2]
            n0, n1, n2 = u1 * v2 - u2 * v1, u2 * v0 - u0 * v2, u0 * v1 - u1 * v0
            o = tets[t, i]
            side = n0 * (pts[o, 0] - pts[a, 0]) + n1 * (pts[o, 1] - pts[a, 1]) + n2 * (pts[o, 2] - pts[a, 2])
            length = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
            f = 0.0 if length == 0 else (-1.0 if side > 0 else 1.0) / length  # outward unit normal
            nrm[i, 0], nrm[i, 1], nrm[i, 2] = n0 * f, n1 * f, n2 * f
        best = 180.0
        for i in range(4):
            for j in range(i + 1, 4):
                d0, d1, d2 = nrm[i, 0] - nrm[j, 0], nrm[i, 1] - nrm[j, 1], nrm[i, 2] - nrm[j, 2]
                s0, s1, s2 = nrm[i, 0] + nrm[j, 0], nrm[i, 1] + nrm[j, 1], nrm[i, 2] + nrm[j, 2]
                # angle between unit normals: 2 atan2(|u - v|, |u + v|), accurate near 0 and 180
                between = 2.0 * math.atan2(math.sqrt(d0 * d0 + d1 * d1 + d2 * d2),
                                           math.sqrt(s0 * s0 + s1 * s1 + s2 * s2))
                best = min(best, 180.0 - math.degrees(between))
        out[t] = best
    return out


def tetra_min_dihedral(points, tetrahedra) -> np.ndarray:
    """The smallest of the six dihedral angles of each tetrahedron in degrees, (m,) float64.

    The dihedral angle at the edge shared by the faces opposite corners ``i`` and ``j`` is 180
    degrees minus the angle between their outward unit normals (0 for a flat tetrahedron).
    """
    p = np.ascontiguousarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise InvalidShapeError(f"points must have shape (n, 3), got {p.shape}")
    s = np.ascontiguousarray(np.asarray(tetrahedra, dtype=np.int64).reshape(-1, 4))
    return _min_dihedral(p, s) if len(s) else np.zeros(0)


def cell_quality(points, simplices) -> dict:
    """The per-cell arrays of a level file: name -> (m,) float64.

    Triangles (3 ids a row): ``radius_ratio`` (2r/R) and ``min_angle``; tetrahedra (4 ids):
    ``radius_ratio`` (3r/R) and ``min_dihedral_angle`` (degrees).
    """
    s = np.asarray(simplices, dtype=np.int64)
    if s.ndim != 2 or s.shape[1] not in (3, 4):
        raise InvalidShapeError(f"simplices must have shape (m, 3) or (m, 4), got {s.shape}")
    if s.shape[1] == 3:
        return {"radius_ratio": triangle_radius_ratio(points, s), "min_angle": triangle_min_angle(points, s)}
    return {"radius_ratio": tetra_radius_ratio(points, s), "min_dihedral_angle": tetra_min_dihedral(points, s)}
