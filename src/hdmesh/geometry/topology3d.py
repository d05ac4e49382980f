"""Combinatorics of tetrahedral meshes: face neighbours, faces, edges, boundary faces, components.

Arrays follow :mod:`hdmesh.mesh`: ``simplices`` is an (m, 4) int array of
vertex ids, each row positively oriented (``det[b - a, c - a, d - a] > 0``).
Nothing here looks at coordinates.  ``neighbors[t, i]`` (scipy's convention)
is the tetrahedron across face ``i`` of tetrahedron ``t`` (the face opposite
vertex ``i``), or -1 on the boundary of the mesh.

The outward faces of a positively oriented tetrahedron ``(a, b, c, d)`` are
``(b, c, d)``, ``(a, d, c)``, ``(a, b, d)`` and ``(a, c, b)`` (face ``i`` is
opposite vertex ``i``; its right-hand normal points away from that vertex).
The loops are numba kernels (:mod:`hdmesh.geometry.tables3d`).
"""

from __future__ import annotations

import numpy as np

from hdmesh.geometry import tables3d as _tables

__all__ = ["tet_faces", "face_neighbors", "unique_faces", "unique_edges", "boundary_faces", "face_components"]

_OUTWARD = _tables.OUTWARD


def _as_tets(simplices) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(simplices, dtype=np.int64).reshape(-1, 4))


def _n(s: np.ndarray) -> int:
    return int(s.max()) + 1 if s.size else 0


def tet_faces(simplices) -> np.ndarray:
    """All 4m outward-oriented faces, (4m, 3) int64; row ``4 * t + i`` is face ``i`` of tet ``t``.

    >>> tet_faces([[0, 1, 2, 3]])
    array([[1, 2, 3],
           [0, 3, 2],
           [0, 1, 3],
           [0, 2, 1]])
    """
    s = _as_tets(simplices)
    return s[:, _OUTWARD].reshape(-1, 3)


def face_neighbors(simplices) -> np.ndarray:
    """``neighbors`` (m, 4) int64: the tet across face ``i`` of tet ``t``, -1 where none.

    >>> face_neighbors([[0, 1, 2, 3], [1, 2, 3, 4]]).tolist()
    [[1, -1, -1, -1], [-1, -1, -1, 0]]
    """
    s = _as_tets(simplices)
    if len(s) == 0:
        return np.zeros((0, 4), np.int64)
    return _tables.face_neighbors(s, _n(s))


def unique_faces(simplices, *, neighbors=None):
    """Each face of the mesh once: ``(faces, counts)``.

    ``faces`` (f, 3) int64 is outward oriented for the tet that reports it
    (the one with the larger index where two share it); ``counts`` (f,) is 1
    on the boundary, 2 inside.
    """
    s = _as_tets(simplices)
    nb = face_neighbors(s) if neighbors is None else np.ascontiguousarray(neighbors, dtype=np.int64)
    if len(s) == 0:
        return np.zeros((0, 3), np.int64), np.zeros(0, np.int64)
    own = nb < np.arange(len(s))[:, None]          # -1 (boundary) or the other tet is earlier
    faces = _tables.faces_where(s, nb, 1)
    counts = np.where(nb[own] >= 0, 2, 1).astype(np.int64)
    return faces, counts


def unique_edges(simplices, n: int | None = None) -> np.ndarray:
    """Distinct edges (e, 2) int64, smaller id first, rows in lexicographic order.

    >>> unique_edges([[0, 1, 2, 3]]).tolist()
    [[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]]
    """
    s = _as_tets(simplices)
    if len(s) == 0:
        return np.zeros((0, 2), np.int64)
    return _tables.unique_edges(s, _n(s) if n is None else max(int(n), _n(s)))


def boundary_faces(simplices, *, neighbors=None) -> np.ndarray:
    """The faces held by exactly one tetrahedron, outward oriented, (k, 3) int64.

    >>> boundary_faces([[0, 1, 2, 3]]).shape
    (4, 3)
    """
    s = _as_tets(simplices)
    if len(s) == 0:
        return np.zeros((0, 3), np.int64)
    nb = face_neighbors(s) if neighbors is None else np.ascontiguousarray(neighbors, dtype=np.int64)
    return _tables.faces_where(s, nb, 0)


def face_components(simplices, *, neighbors=None) -> tuple[int, np.ndarray]:
    """Connected components of the tets, two tets being joined when they share a face.

    Returns ``(count, labels)``, ``labels`` (m,) int64 numbered in the order
    of each component's first tet.
    """
    s = _as_tets(simplices)
    if len(s) == 0:
        return 0, np.zeros(0, np.int64)
    nb = face_neighbors(s) if neighbors is None else np.ascontiguousarray(neighbors, dtype=np.int64)
    count, labels = _tables.components(nb)
    return int(count), labels
