"""Simplex neighbours in scipy.spatial.Delaunay's convention, for triangles and tetrahedra alike.

Plain numpy (one sort of all faces), so it needs no compiled kernel and works for any ids.
"""

from __future__ import annotations

import numpy as np

from hdmesh.errors import InvalidShapeError

__all__ = ["simplex_neighbors"]


def simplex_neighbors(simplices) -> np.ndarray:
    """The simplex across each face: ``neighbors[i, j]`` is opposite vertex ``j`` of simplex ``i``.

    Parameters
    ----------
    simplices : array_like of shape (m, d + 1), int
        Triangles (d = 2) or tetrahedra (d = 3) of a conforming mesh: every face
        is shared by at most two simplices.

    Returns
    -------
    neighbors : ndarray of shape (m, d + 1), int64
        The row of the simplex that shares the face made of every vertex of
        simplex ``i`` but ``simplices[i, j]``, or -1 where that face is on the
        boundary: the convention of :attr:`scipy.spatial.Delaunay.neighbors`.

    Examples
    --------
    Two triangles sharing the edge 1-2, which is opposite vertex 0 (column 0)
    of the first and vertex 3 (column 1) of the second:

    >>> simplex_neighbors([[0, 1, 2], [1, 3, 2]]).tolist()
    [[1, -1, -1], [-1, 0, -1]]
    """
    s = np.asarray(simplices, dtype=np.int64)
    if s.ndim != 2 or s.shape[1] not in (3, 4):
        raise InvalidShapeError(f"simplices must have shape (m, 3) or (m, 4), got {s.shape}")
    m, c = s.shape
    # face j of simplex i (all vertices but j), as a sorted row; row i * c + j of the table
    faces = np.sort(np.stack([np.delete(s, j, axis=1) for j in range(c)], axis=1).reshape(m * c, c - 1), axis=1)
    order = np.lexsort(faces.T[::-1])
    f = faces[order]
    same = np.all(f[1:] == f[:-1], axis=1)
    a, b = order[:-1][same], order[1:][same]
    nb = np.full(m * c, -1, dtype=np.int64)
    nb[a] = b // c
    nb[b] = a // c
    return nb.reshape(m, c)
