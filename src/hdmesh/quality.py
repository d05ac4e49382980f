"""Mesh quality measures of the paper's section 4.2, per simplex and summarised.

* **Volume Test**: the mean over the tetrahedra of ``3 r / R`` (``r`` the
  inradius, ``R`` the circumradius): 1 for a regular tetrahedron, 0 for a
  sliver.  :func:`radius_ratio` gives the per-tetrahedron values.
* **Angle Test**: the mean over the angles of the triangles of
  ``|angle - 60 deg|``.  The paper says "each angle of each triangle in the 3D
  mesh"; we report it over **all distinct faces** of the tetrahedra
  (``angle_test``, each shared face counted once) and over the **boundary
  faces** only (``angle_test_boundary``, the faces held by one tetrahedron,
  i.e. the surface a renderer draws).  :func:`angle_deviation` gives the
  per-angle values.

Per cell, as the level files carry them (:func:`cell_quality`): :func:`triangle_radius_ratio`
(``2 r / R``), :func:`min_angle` (the smallest angle of each triangle), :func:`radius_ratio`
(``3 r / R``) and :func:`min_dihedral_angle` (the smallest dihedral angle of each tetrahedron),
from :mod:`hdmesh.geometry.cellquality`.

Also the minimum / maximum and fixed-bin histograms that TetGen and VTK users
expect.  The per-simplex loops are numba kernels (:mod:`hdmesh.geometry.measures3d`):
``3 r / R`` from the edge vectors, angles by the law of cosines (clamped);
:func:`circumradius`, :func:`inradius` and :func:`triangle_angles` are plain
numpy versions.  Functions take ``points`` (n, 3) (any real dtype; integer frames are
exact up to the float64 evaluation) and ``simplices`` / ``triangles`` as ids.

>>> import numpy as np
>>> pts = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]])
>>> round(float(radius_ratio(pts, [[0, 1, 2, 3]])[0]), 12)
1.0
>>> float(angle_deviation(pts, [[0, 1, 2]]).max()) < 1e-9
True
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "circumradius",
    "inradius",
    "radius_ratio",
    "triangle_angles",
    "angle_deviation",
    "volume_test",
    "angle_test",
    "quality_summary",
    "cell_quality",
    "triangle_radius_ratio",
    "min_angle",
    "min_dihedral_angle",
    "VOLUME_BINS",
    "ANGLE_BINS",
]

VOLUME_BINS = np.linspace(0.0, 1.0, 11)
ANGLE_BINS = np.linspace(0.0, 120.0, 13)


def _tet_vectors(points, simplices):
    p = np.asarray(points, dtype=np.float64)
    s = np.asarray(simplices, dtype=np.int64).reshape(-1, 4)
    a = p[s[:, 0]]
    return a, p[s[:, 1]] - a, p[s[:, 2]] - a, p[s[:, 3]] - a


def circumradius(points, simplices) -> np.ndarray:
    """Circumradius of each tetrahedron, (m,) float64 (inf for a flat one).

    ``R = |b^2 (c x d) + c^2 (d x b) + d^2 (b x c)| / (2 |det[b, c, d]|)``
    with ``b, c, d`` the edge vectors from the first vertex.

    Examples
    --------
    >>> circumradius([[0, 0, 0], [2, 0, 0], [0, 2, 0], [0, 0, 2]], [[0, 1, 2, 3]]).round(4)
    array([1.7321])
    """
    _, b, c, d = _tet_vectors(points, simplices)
    det = np.einsum("ij,ij->i", b, np.cross(c, d))
    num = ((b * b).sum(1)[:, None] * np.cross(c, d) + (c * c).sum(1)[:, None] * np.cross(d, b)
           + (d * d).sum(1)[:, None] * np.cross(b, c))
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.linalg.norm(num, axis=1) / (2.0 * np.abs(det))
    return np.where(det == 0, np.inf, r)


def _face_areas(points, simplices):
    a, b, c, d = _tet_vectors(points, simplices)
    area = 0.5 * (np.linalg.norm(np.cross(b, c), axis=1) + np.linalg.norm(np.cross(c, d), axis=1)
                  + np.linalg.norm(np.cross(d, b), axis=1) + np.linalg.norm(np.cross(c - b, d - b), axis=1))
    vol6 = np.abs(np.einsum("ij,ij->i", b, np.cross(c, d)))
    return area, vol6


def inradius(points, simplices) -> np.ndarray:
    """Inradius ``r = 3 V / (sum of the face areas)`` of each tetrahedron, (m,) float64.

    Examples
    --------
    >>> inradius([[0, 0, 0], [2, 0, 0], [0, 2, 0], [0, 0, 2]], [[0, 1, 2, 3]]).round(4)
    array([0.4226])
    """
    area, vol6 = _face_areas(points, simplices)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = (vol6 / 2.0) / area
    return np.where(area > 0, r, 0.0)


def radius_ratio(points, simplices) -> np.ndarray:
    """``3 r / R`` per tetrahedron, (m,) float64 in [0, 1]: 1 regular, 0 sliver (numba loop).

    Examples
    --------
    >>> regular = [[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]]
    >>> radius_ratio(regular, [[0, 1, 2, 3]]).round(6)
    array([1.])
    """
    from hdmesh.geometry.measures3d import radius_ratio as kernel

    p = np.ascontiguousarray(points, dtype=np.float64)
    s = np.ascontiguousarray(np.asarray(simplices, dtype=np.int64).reshape(-1, 4))
    return kernel(p, s)


def _as_3d(points) -> np.ndarray:
    """float64 points with three columns: 2D points get z = 0 (the angle measures are 3D loops)."""
    p = np.asarray(points, dtype=np.float64)
    return np.column_stack([p, np.zeros(len(p))]) if p.ndim == 2 and p.shape[1] == 2 else p


def triangle_angles(points, triangles) -> np.ndarray:
    """The three interior angles (degrees) of each triangle, (t, 3) float64; angle j at vertex j.

    Examples
    --------
    >>> triangle_angles([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]]).round(6)
    array([[90., 45., 45.]])
    >>> triangle_angles([[0, 0], [1, 0], [0, 1]], [[0, 1, 2]]).round(6)   # 2D points: z = 0
    array([[90., 45., 45.]])
    """
    p = _as_3d(points)
    t = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    out = np.empty((len(t), 3))
    for j in range(3):
        o = p[t[:, j]]
        u = p[t[:, (j + 1) % 3]] - o
        v = p[t[:, (j + 2) % 3]] - o
        # atan2(|u x v|, u.v) is accurate for angles near 0 and 180 where arccos is not
        out[:, j] = np.degrees(np.arctan2(np.linalg.norm(np.cross(u, v), axis=1), (u * v).sum(1)))
    return out


def angle_deviation(points, triangles) -> np.ndarray:
    """``|angle - 60|`` in degrees for every angle of every triangle, (t, 3) float64 (numba loop).

    Examples
    --------
    >>> angle_deviation([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]]).round(6)
    array([[30., 15., 15.]])
    >>> angle_deviation([[0, 0], [1, 0], [0, 1]], [[0, 1, 2]]).round(6)   # 2D points: z = 0
    array([[30., 15., 15.]])
    """
    from hdmesh.geometry.measures3d import angle_deviation as kernel

    p = np.ascontiguousarray(_as_3d(points))
    t = np.ascontiguousarray(np.asarray(triangles, dtype=np.int64).reshape(-1, 3))
    return kernel(p, t)


def _stats(values: np.ndarray, bins: np.ndarray) -> dict:
    if values.size == 0:
        return {"mean": None, "min": None, "max": None, "histogram": [0] * (len(bins) - 1),
                "bins": [float(b) for b in bins], "count": 0}
    hist, _ = np.histogram(np.clip(values, bins[0], bins[-1]), bins=bins)
    return {"mean": float(values.mean()), "min": float(values.min()), "max": float(values.max()),
            "histogram": [int(h) for h in hist], "bins": [float(b) for b in bins], "count": int(values.size)}


def volume_test(points, simplices) -> dict:
    """The Volume Test: ``mean`` of 3r/R over the tetrahedra, with ``min``, ``max``, ``histogram``.

    Examples
    --------
    >>> volume_test([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], [[0, 1, 2, 3]])["mean"]
    1.0
    """
    return _stats(radius_ratio(points, simplices), VOLUME_BINS)


def angle_test(points, simplices, *, faces: str = "all", neighbors=None) -> dict:
    """The Angle Test: ``mean`` of ``|angle - 60 deg|`` over the angles of the chosen faces.

    ``faces='all'``: every distinct face of the tetrahedra, once;
    ``faces='boundary'``: the faces held by exactly one tetrahedron.

    Examples
    --------
    >>> regular = [[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]]
    >>> round(angle_test(regular, [[0, 1, 2, 3]])["mean"], 9)
    0.0
    """
    from hdmesh.geometry.topology3d import boundary_faces, unique_faces

    if faces == "all":
        tri = unique_faces(simplices, neighbors=neighbors)[0]
    elif faces == "boundary":
        tri = boundary_faces(simplices, neighbors=neighbors)
    else:
        from hdmesh.errors import OptionError

        raise OptionError(f"faces must be 'all' or 'boundary', got {faces!r}")
    return _stats(angle_deviation(points, tri).ravel(), ANGLE_BINS)


def quality_summary(points, simplices, *, neighbors=None) -> dict:
    """Everything of section 4.2 for one mesh, JSON-able.

    Keys: ``volume_test`` (mean 3r/R), ``volume_test_min``,
    ``volume_histogram``, ``angle_test`` (all faces), ``angle_test_boundary``,
    ``angle_test_max``, ``angle_histogram`` (all faces), ``histogram_bins``.
    ``neighbors`` (:func:`hdmesh.geometry.topology3d.face_neighbors`) may be passed when known.

    Examples
    --------
    >>> regular = [[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]]
    >>> s = quality_summary(regular, [[0, 1, 2, 3]])
    >>> round(s["volume_test"], 6), round(s["angle_test"], 6)
    (1.0, 0.0)
    """
    from hdmesh.geometry.topology3d import face_neighbors

    from hdmesh.geometry.topology3d import unique_faces

    nb = face_neighbors(simplices) if neighbors is None else neighbors
    v = volume_test(points, simplices)
    tri, counts = unique_faces(simplices, neighbors=nb)
    dev = angle_deviation(points, tri)
    a = _stats(dev.ravel(), ANGLE_BINS)
    ab = _stats(dev[counts == 1].ravel(), ANGLE_BINS)
    return {
        "volume_test": v["mean"],
        "volume_test_min": v["min"],
        "volume_histogram": v["histogram"],
        "angle_test": a["mean"],
        "angle_test_boundary": ab["mean"],
        "angle_test_max": a["max"],
        "angle_histogram": a["histogram"],
        "histogram_bins": {"volume": v["bins"], "angle": a["bins"]},
    }


def triangle_radius_ratio(points, triangles) -> np.ndarray:
    """``2 r / R`` per triangle, (t,) float64 in [0, 1]: 1 equilateral, 0 flat.

    Examples
    --------
    >>> float(triangle_radius_ratio([[0, 0], [1, 0], [0.5, 3 ** 0.5 / 2]], [[0, 1, 2]])[0]) > 1 - 1e-12
    True
    """
    from hdmesh.geometry.cellquality import triangle_radius_ratio as measure

    return measure(points, triangles)


def min_angle(points, triangles) -> np.ndarray:
    """The smallest interior angle (degrees) of each triangle, (t,) float64 (the minimum of
    :func:`triangle_angles`).

    Examples
    --------
    >>> min_angle([[0, 0], [4, 0], [0, 4]], [[0, 1, 2]]).round(9).tolist()
    [45.0]
    """
    from hdmesh.geometry.cellquality import triangle_min_angle

    return triangle_min_angle(points, triangles)


def min_dihedral_angle(points, simplices) -> np.ndarray:
    """The smallest dihedral angle (degrees) of each tetrahedron, (m,) float64: 70.53 regular, 0 sliver.

    Examples
    --------
    >>> min_dihedral_angle([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], [[0, 1, 2, 3]]).round(6).tolist()
    [54.73561]
    """
    from hdmesh.geometry.cellquality import tetra_min_dihedral

    return tetra_min_dihedral(points, simplices)


def cell_quality(points, simplices) -> dict:
    """The per-cell arrays of the level files, name -> (m,) float64.

    Triangles: ``radius_ratio`` (2r/R) and ``min_angle``; tetrahedra: ``radius_ratio`` (3r/R, as
    :func:`radius_ratio`) and ``min_dihedral_angle``, in degrees.

    Examples
    --------
    >>> sorted(cell_quality([[0, 0], [4, 0], [0, 4]], [[0, 1, 2]]))
    ['min_angle', 'radius_ratio']
    """
    from hdmesh.geometry.cellquality import cell_quality as measures

    return measures(points, simplices)
