"""The generalized winding number of a triangle surface (Jacobson, Kavan and Sorkine-Hornung 2013).

``w(q) = sum over the triangles (a, b, c) of Omega_abc(q) / (4 pi)``, the signed solid angle each
triangle subtends at ``q`` (Van Oosterom and Strackee 1983: ``tan(Omega / 2) = det[a, b, c] / (|a||b||c| +
(a.b)|c| + (b.c)|a| + (c.a)|b|)`` with ``a, b, c`` the corners relative to ``q``).  For a closed,
consistently oriented surface it is 1 inside and 0 outside; for open, non-manifold or multi-shell
surfaces it degrades gracefully (a hole lowers it smoothly, nested shells add), which is why it is the
field's inside test for real-world surfaces (libigl, fTetWild).  ``w >= 0.5`` is *inside*.

Backends (the numbers are the same up to float rounding; which one ran is in :func:`backend`):

* libigl's Python bindings (a dependency of hdmesh; also ``pip install 'hdmesh[solid]'``): ``igl.fast_winding_number`` (Barnes-Hut:
  far clusters of triangles replaced by a dipole expansion, error about 1e-3 here), and the exact sum
  (``igl.winding_number``) re-evaluated wherever the fast value is within :data:`REFINE` of 0.5, so the
  inside decision is that of the exact sum.
* without libigl: the exact sum in a numba loop, all triangles for every point (fine for the models of
  thousands of faces; slow at 10^5 faces x 10^6 points, where the install hint is printed in
  ``hierarchy.meta``).

Order: callers pass faces in a canonical order (:func:`hdmesh.tetra3d.solid.canonical_faces`), so every
float sum runs in an order that depends on the surface only, not on its rows.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

__all__ = ["winding_numbers", "exact_winding_numbers", "backend", "REFINE", "EXACT_WORK", "HINT"]

#: fast values within this of 0.5 are recomputed exactly (the Barnes-Hut error is about 1e-3)
REFINE = 0.05
#: at most this many query-triangle pairs are summed exactly (serially, about 60 ms) instead of by libigl
EXACT_WORK = 1 << 21
#: this many queries or fewer are always summed exactly (libigl's tree would cost more than the sum)
FEW = 64
#: and this many, in threads (about 0.3 s on two cores), for the exact values near 0.5
EXACT_WORK_PARALLEL = 1 << 25
HINT = "pip install libigl (a dependency of hdmesh that is missing here) for a fast winding number"


def backend() -> str:
    """``"libigl"`` when igl imports, else ``"numba-exact"``."""
    try:
        import igl  # noqa: F401
    except ImportError:
        return "numba-exact"
    return "libigl"


@njit(cache=True)
def _solid_angle_sum(v, f, qx, qy, qz):
    """The sum of the triangles' signed solid angles at ``q`` (Van Oosterom and Strackee)."""
    total = 0.0
    for t in range(len(f)):
        ax = v[f[t, 0], 0] - qx
        ay = v[f[t, 0], 1] - qy
        az = v[f[t, 0], 2] - qz
        bx = v[f[t, 1], 0] - qx
        by = v[f[t, 1], 1] - qy
        bz = v[f[t, 1], 2] - qz
        cx = v[f[t, 2], 0] - qx
        cy = v[f[t, 2], 1] - qy
        cz = v[f[t, 2], 2] - qz
        la = np.sqrt(ax * ax + ay * ay + az * az)
        lb = np.sqrt(bx * bx + by * by + bz * bz)
        lc = np.sqrt(cx * cx + cy * cy + cz * cz)
        det = ax * (by * cz - bz * cy) - ay * (bx * cz - bz * cx) + az * (bx * cy - by * cx)
        den = (la * lb * lc + (ax * bx + ay * by + az * bz) * lc + (bx * cx + by * cy + bz * cz) * la
               + (cx * ax + cy * ay + cz * az) * lb)
        total += 2.0 * np.arctan2(det, den)
    return total


@njit(cache=True)
def _exact_serial(v, f, q):
    out = np.zeros(len(q))
    for i in range(len(q)):
        out[i] = _solid_angle_sum(v, f, q[i, 0], q[i, 1], q[i, 2]) / (4.0 * np.pi)
    return out


@njit(cache=True, parallel=True)
def _exact_parallel(v, f, q):
    out = np.zeros(len(q))
    for i in prange(len(q)):
        out[i] = _solid_angle_sum(v, f, q[i, 0], q[i, 1], q[i, 2]) / (4.0 * np.pi)
    return out


def exact_winding_numbers(vertices, faces, queries) -> np.ndarray:
    """The exact sum (numba), (q,) float64: the reference of the tests and the fallback backend (in
    threads for large jobs; a small one runs serially, which spares the thread pool's start-up)."""
    v = np.ascontiguousarray(vertices, dtype=np.float64)
    f = np.ascontiguousarray(faces, dtype=np.int64)
    q = np.ascontiguousarray(queries, dtype=np.float64).reshape(-1, 3)
    if len(q) == 0 or len(f) == 0:
        return np.zeros(len(q))
    return (_exact_serial if len(q) * len(f) <= EXACT_WORK else _exact_parallel)(v, f, q)


def winding_numbers(vertices, faces, queries) -> np.ndarray:
    """Generalized winding number of the surface ``(vertices, faces)`` at each query point.

    Parameters
    ----------
    vertices : ndarray of shape (n, 3), float
    faces : ndarray of shape (m, 3), int
        Triangles, oriented (counter-clockwise seen from outside gives +1 inside).
    queries : ndarray of shape (q, 3), float

    Returns
    -------
    w : ndarray of shape (q,), float64

    >>> v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    >>> f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    >>> np.round(winding_numbers(v, f, [[0.1, 0.1, 0.1], [2, 2, 2]]), 3).tolist()   # libigl's far field: ~1e-5 off
    [1.0, 0.0]
    """
    v = np.ascontiguousarray(vertices, dtype=np.float64)
    f = np.ascontiguousarray(faces, dtype=np.int64)
    q = np.ascontiguousarray(queries, dtype=np.float64).reshape(-1, 3)
    if len(q) == 0 or len(f) == 0:
        return np.zeros(len(q))
    if len(q) * len(f) <= EXACT_WORK or len(q) <= FEW:
        # a few queries: the exact sum is cheaper than libigl's set-up (a tree of the surface, about
        # 0.1 s at 10^5 faces, built on every call)
        return exact_winding_numbers(v, f, q)
    try:
        import igl
    except ImportError:
        return exact_winding_numbers(v, f, q)
    w = np.asarray(igl.fast_winding_number(v, f, q), dtype=np.float64)
    near = np.flatnonzero(np.abs(w - 0.5) < REFINE)
    if len(near) * len(f) <= EXACT_WORK_PARALLEL:
        # a few points: the numba sum; libigl's exact one first builds a hierarchy of the surface
        # (about 1 s at 2 10^5 faces)
        w[near] = exact_winding_numbers(v, f, q[near])
    elif len(near):
        w[near] = np.asarray(igl.winding_number(v, f, np.ascontiguousarray(q[near])), dtype=np.float64)
    return w
