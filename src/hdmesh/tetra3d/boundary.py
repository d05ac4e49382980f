"""Boundary vertices by the solid-angle sum (paper section 3.1), decided exactly.

The paper calls a vertex a boundary vertex when the sum of the solid angles
of its tetrahedra at it is below ``4 pi``, and interior when it equals
``4 pi``.  We compute the solid angles with the formula of Van Oosterom and
Strackee (1983), ``tan(Omega / 2) = |a . (b x c)| / (abc + (a.b) c + (a.c) b
+ (b.c) a)`` with ``a, b, c`` the edge vectors from the vertex, evaluated with
``atan2`` so obtuse angles (Omega > pi) come out right: this is stabler than
the paper's dihedral-angle form (eq. 2-3), which cancels badly at slivers.

"Equals 4 pi" is **not** decided by a float tolerance: a vertex is interior
exactly when it belongs to at least one kept tetrahedron and every face of the
kept tetrahedra around it is held by two of them (its link is a closed
surface).  For an embedded tetrahedralization that is the same statement (a
closed link covers the whole unit sphere, an open one does not), and
``tests/test_tetra3d_boundary.py`` checks that the float sums agree with it.
A vertex in no kept tetrahedron (its solid-angle sum is 0) is a boundary
vertex too; :func:`boundary_vertices` reports them as ``isolated``.
"""

from __future__ import annotations

import numpy as np

from hdmesh.geometry.topology3d import boundary_faces

__all__ = ["solid_angles", "solid_angle_sums", "boundary_vertices", "FOUR_PI"]

FOUR_PI = 4.0 * np.pi


def solid_angles(points, simplices) -> np.ndarray:
    """Solid angle (steradians) of each tetrahedron at each of its vertices, (m, 4) float64.

    >>> import numpy as np
    >>> corner = solid_angles([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], [[0, 1, 2, 3]])[0, 0]
    >>> bool(np.isclose(corner, np.pi / 2))
    True
    """
    from hdmesh.geometry.measures3d import solid_angles as kernel

    p = np.ascontiguousarray(points, dtype=np.float64)
    s = np.ascontiguousarray(np.asarray(simplices, dtype=np.int64).reshape(-1, 4))
    return kernel(p, s)


def solid_angle_sums(points, simplices, n: int) -> np.ndarray:
    """Sum over the tets of each vertex ``0..n-1`` of its solid angle there, (n,) float64."""
    s = np.asarray(simplices, dtype=np.int64).reshape(-1, 4)
    ang = solid_angles(points, s)
    return np.bincount(s.ravel(), weights=ang.ravel(), minlength=n)[:n]


def boundary_vertices(points, simplices, n: int | None = None, *, with_sums: bool = False, neighbors=None):
    """Classify vertices ``0..n-1`` of a tetrahedral mesh as boundary or interior.

    Parameters
    ----------
    points : ndarray of shape (n, 3)
    simplices : ndarray of shape (m, 4), int
        Kept tetrahedra, ids into ``points``.
    n : int, optional
        Number of vertices (default ``len(points)``).
    with_sums : bool
        Also return the float solid-angle sums.
    neighbors : ndarray of shape (m, 4), optional
        :func:`hdmesh.geometry.topology3d.face_neighbors` of ``simplices``, when known.

    Returns
    -------
    is_boundary : ndarray of shape (n,), bool
        True where the solid-angle sum is below 4 pi, decided exactly: the
        vertex lies on a face held by one kept tetrahedron, or on none.
    isolated : ndarray of shape (n,), bool
        Vertices in no kept tetrahedron (a subset of ``is_boundary``).
    sums : ndarray of shape (n,), float64 (only with ``with_sums``)

    >>> import numpy as np
    >>> pts = np.array([[0, 0, 0], [9, 0, 0], [0, 9, 0], [0, 0, 9], [2, 2, 2]])
    >>> from hdmesh.geometry.topology3d import tet_faces
    >>> tets = np.array([[4, 1, 2, 3], [0, 4, 2, 3], [0, 1, 4, 3], [0, 1, 2, 4]])
    >>> boundary_vertices(pts, tets)[0].tolist()
    [True, True, True, True, False]
    """
    s = np.asarray(simplices, dtype=np.int64).reshape(-1, 4)
    n = len(points) if n is None else int(n)
    used = np.zeros(n, bool)
    used[s.ravel()] = True
    on_face = np.zeros(n, bool)
    on_face[boundary_faces(s, neighbors=neighbors).ravel()] = True
    isolated = ~used
    is_boundary = on_face | isolated
    if with_sums:
        return is_boundary, isolated, solid_angle_sums(points, s, n)
    return is_boundary, isolated
