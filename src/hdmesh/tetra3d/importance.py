"""Importance of interior vertices, equation 4 of the paper.

``IP(n) = degree(n) * sum_{i in N(n)} volume(i) / volume(n)`` where
``degree(n)`` is the number of mesh edges at ``n``, ``N(n)`` its neighbours
along those edges, and ``volume(v)`` the total volume of the (kept)
tetrahedra incident to ``v``.  A small own volume against large neighbour
volumes marks a detailed region: such vertices score high and are kept; the
interior removal takes the smallest IP first (:mod:`hdmesh.tetra3d.hierarchy`).
"""

from __future__ import annotations

import numpy as np

from hdmesh.geometry.topology3d import unique_edges

__all__ = ["vertex_volumes", "importance"]


def vertex_volumes(points, simplices, n: int) -> np.ndarray:
    """Total volume of the tetrahedra incident to each vertex, (n,) float64."""
    from hdmesh.geometry.measures3d import vertex_volumes as kernel

    p = np.ascontiguousarray(points, dtype=np.float64)
    s = np.ascontiguousarray(np.asarray(simplices, dtype=np.int64).reshape(-1, 4))
    return kernel(p, s, int(n))


def importance(points, simplices, n: int | None = None, *, edges=None) -> np.ndarray:
    """IP of every vertex ``0..n-1`` (eq. 4), (n,) float64; ``inf`` for a vertex in no tetrahedron.

    ``edges`` (e, 2) may be passed when already known (the edges of ``simplices``).

    >>> import numpy as np
    >>> pts = np.array([[0, 0, 0], [9, 0, 0], [0, 9, 0], [0, 0, 9], [2, 2, 2]])
    >>> tets = np.array([[4, 1, 2, 3], [0, 4, 2, 3], [0, 1, 4, 3], [0, 1, 2, 4]])
    >>> float(importance(pts, tets)[4])   # degree 4, each neighbour holds 3 of the 4 tets
    12.0
    """
    n = len(points) if n is None else int(n)
    s = np.asarray(simplices, dtype=np.int64).reshape(-1, 4)
    e = unique_edges(s) if edges is None else np.asarray(edges, dtype=np.int64)
    vol = vertex_volumes(points, s, n)
    degree = np.bincount(e.ravel(), minlength=n)[:n].astype(np.float64)
    nbr = (np.bincount(e[:, 0], weights=vol[e[:, 1]], minlength=n)[:n]
           + np.bincount(e[:, 1], weights=vol[e[:, 0]], minlength=n)[:n])
    with np.errstate(divide="ignore", invalid="ignore"):
        ip = degree * nbr / vol
    return np.where(vol > 0, ip, np.inf)
