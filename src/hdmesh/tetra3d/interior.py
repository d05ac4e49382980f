"""Interior nodes of a solid: a body-centred cubic lattice clipped to the inside, kept off the surface.

The paper's models carry interior vertices (55 % of the Cat's); a surface alone gives a Delaunay mesh
whose tetrahedra all touch the surface (slivers spanning the solid).  The rule here:

* **Lattice.**  Body-centred cubic (BCC): the corners ``lo + s (i, j, k)`` and the centres
  ``lo + s (i + 1/2, j + 1/2, k + 1/2)``; its Delaunay tetrahedra are congruent and well shaped
  (dihedral angles 60 and 90 degrees), the usual seed of tetrahedral meshers (Labelle and Shewchuk's
  isosurface stuffing).  ``lo`` is the lower corner of the object's bounding box: positions follow the
  object, not the order of its rows.
* **Spacing.**  ``s = max(edge, (2 V / (ratio n_surface)) ** (1/3))``: about ``ratio`` interior nodes per
  surface node (a BCC cell of side s holds 2 nodes), and never finer than the surface's median edge
  length ``edge``.  Default ratio 1 (about half the nodes inside, like the Cat).
* **Clipping.**  A lattice point is kept when the object's inside test holds there and its distance to
  the surface is above ``s / 2`` (so no interior node crowds a surface node into a sliver).  Distances
  go to a sampling of the surface: its vertices, plus points on each triangle whose longest edge exceeds
  ``s / 2``, every ``s / 2`` along it (exact enough for a rule that only spaces nodes).

Everything is a float rule that places nodes; it decides no topology (the nodes are quantized onto the
integer frame with the surface's own vertices, and the kernel's exact predicates take over).
"""

from __future__ import annotations

import numpy as np

__all__ = ["bcc_lattice", "bcc_neighbors", "lattice_spacing", "surface_samples", "interior_nodes"]


def bcc_lattice(lo, hi, s: float) -> np.ndarray:
    """The BCC lattice points in the box ``[lo, hi]`` (cube corners then centres, each in (z, y, x) order).

    >>> bcc_lattice([0, 0, 0], [1, 1, 1], 1.0).shape
    (9, 3)
    """
    lo = np.asarray(lo, np.float64)
    hi = np.asarray(hi, np.float64)
    n = np.floor((hi - lo) / s).astype(np.int64) + 1
    axes = [lo[i] + s * np.arange(n[i]) for i in range(3)]
    zc, yc, xc = np.meshgrid(axes[2], axes[1], axes[0], indexing="ij")
    corners = np.stack([xc.ravel(), yc.ravel(), zc.ravel()], axis=1)
    cen = corners + s / 2
    cen = cen[(cen <= hi).all(axis=1)]
    return np.concatenate([corners, cen])


def bcc_neighbors(lo, hi, s: float) -> np.ndarray:
    """The lattice graph of :func:`bcc_lattice` (same rows): each corner joined to the corners one step
    along each axis and to the centre of its cell, each centre to the centres one step along each axis
    and to its cell's corner; (k, 7) int64, -1 for none.  Its edges are short (``s`` or ``s sqrt(3) /
    2``), what the inside test's walk (:meth:`hdmesh.tetra3d.sides.SurfaceSides.inside_points`) needs."""
    lo = np.asarray(lo, np.float64)
    hi = np.asarray(hi, np.float64)
    n = np.floor((hi - lo) / s).astype(np.int64) + 1
    nx, ny, nz = (int(v) for v in n)
    corner = np.arange(nx * ny * nz).reshape(nz, ny, nx)
    zc, yc, xc = np.meshgrid(lo[2] + s * np.arange(nz), lo[1] + s * np.arange(ny), lo[0] + s * np.arange(nx),
                             indexing="ij")
    cen_ok = ((xc + s / 2 <= hi[0]) & (yc + s / 2 <= hi[1]) & (zc + s / 2 <= hi[2]))
    centre = np.full((nz, ny, nx), -1, np.int64)
    centre[cen_ok] = nx * ny * nz + np.arange(int(cen_ok.sum()))

    def shifted(a, axis, step):
        out = np.full_like(a, -1)
        src = [slice(None)] * 3
        dst = [slice(None)] * 3
        if step > 0:
            src[axis], dst[axis] = slice(1, None), slice(None, -1)
        else:
            src[axis], dst[axis] = slice(None, -1), slice(1, None)
        out[tuple(dst)] = a[tuple(src)]
        return out

    cols_c = [shifted(corner, ax, st) for ax in (2, 1, 0) for st in (1, -1)] + [centre]
    cols_m = [shifted(centre, ax, st) for ax in (2, 1, 0) for st in (1, -1)] + [corner]
    nb_c = np.stack([c.ravel() for c in cols_c], axis=1)
    nb_m = np.stack([c[cen_ok] for c in cols_m], axis=1)
    return np.concatenate([nb_c, nb_m]).astype(np.int64)


def lattice_spacing(volume: float, n_surface: int, edge: float, ratio: float = 1.0) -> float:
    """The spacing rule of the module docstring."""
    if volume <= 0 or n_surface <= 0 or ratio <= 0:
        return float(edge)
    return float(max(edge, (2.0 * volume / (ratio * n_surface)) ** (1.0 / 3.0)))


def surface_samples(vertices, faces, step: float) -> np.ndarray:
    """The vertices plus points every ``step`` on the triangles that are larger than ``step``."""
    v = np.asarray(vertices, np.float64)
    f = np.asarray(faces, np.int64).reshape(-1, 3)
    if len(f) == 0:
        return v
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    longest = np.maximum.reduce([np.linalg.norm(b - a, axis=1), np.linalg.norm(c - b, axis=1),
                                 np.linalg.norm(a - c, axis=1)])
    n = np.ceil(longest / step).astype(np.int64)
    out = [v]
    for k in np.unique(n[n > 1]):
        sel = np.flatnonzero(n == k)
        i, j = np.meshgrid(np.arange(k + 1), np.arange(k + 1), indexing="ij")
        ok = (i + j) <= k
        u, w = i[ok] / k, j[ok] / k
        pa, pb, pc = a[sel], b[sel], c[sel]
        pts = (pa[:, None, :] * (1 - u - w)[None, :, None] + pb[:, None, :] * u[None, :, None]
               + pc[:, None, :] * w[None, :, None])
        out.append(pts.reshape(-1, 3))
    return np.concatenate(out)


def interior_nodes(inside, lo, hi, s: float, samples) -> np.ndarray:
    """The lattice points of spacing ``s`` in ``[lo, hi]`` that ``inside(points, neighbors)`` puts
    inside and that lie more than ``s / 2`` from every surface sample, (k, 3) float64.  ``inside``
    decides the whole lattice at once along its graph (:func:`bcc_neighbors`; the side walk of
    :meth:`hdmesh.tetra3d.sides.SurfaceSides.inside_points`)."""
    from scipy.spatial import cKDTree

    lat = bcc_lattice(lo, hi, s)
    if len(lat) == 0:
        return lat
    lat = lat[np.asarray(inside(lat, bcc_neighbors(lo, hi, s)), dtype=bool)]
    # only "is any sample within s / 2" matters: the bound lets the tree stop early (inf beyond it); only
    # the inside points are asked
    d, _ = cKDTree(np.asarray(samples, np.float64)).query(lat, k=1, distance_upper_bound=s / 2)
    return lat[d > s / 2]
