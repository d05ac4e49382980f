"""Nodes of a volume at salient voxels.

:func:`volume_nodes` picks about ``target`` voxels of a scalar volume:

1. **Iso-surface crossings.**  The object is ``volume > iso`` (``iso`` by
   Otsu's threshold when not given).  Its surface voxels are the object
   voxels with a 6-neighbour outside it (the array border counts as
   outside): the voxels where the iso-surface crosses.
2. **Gradient-salient interior voxels.**  Among the object voxels that are
   not on the surface, those whose gradient magnitude (central differences)
   is in the top ``100 * (1 - interior_quantile)`` percent: internal
   structure (in the tooth: the enamel / dentin / pulp interfaces).
3. **Thinning to the target count.**  Each candidate set is binned into cubic
   cells of side ``h`` voxels, one voxel kept per occupied cell (the one with
   the largest gradient magnitude; ties by the smaller linear index), and
   ``h`` chosen (by bisection) so the count is closest to its share of
   ``target``: ``(1 - interior_fraction)`` to the surface, the rest inside.

4. **Interior lattice** (``lattice=True``, the solid of :func:`hdmesh.mesh3d`): the body-centred cubic
   lattice of :mod:`hdmesh.tetra3d.interior` over the object's voxel box, spacing
   ``s = max(1, (2 V / n_surface) ** (1/3))`` voxels (``V`` the object's voxel count: about as many
   lattice nodes as surface nodes), kept where the trilinear interpolation is above ``iso`` and the
   Euclidean distance transform of the object (distance to the nearest outside voxel) at the nearest
   voxel exceeds ``s / 2``, so the solid is meshed through its inside, not as a shell; and the surface
   nodes move from their voxel centres toward the iso crossing, at most to the voxel face
   (:func:`_toward_crossing`), so the mesh fills the object's voxels.

The result is a pure function of the array and options (no randomness).
Coordinates are voxel indices ``(x, y, z)``, i.e. array index ``[z, y, x]``.
"""

from __future__ import annotations

import numpy as np

from hdmesh.errors import DegenerateInputError, OptionError

__all__ = ["volume_nodes"]


def _thin(cand: np.ndarray, grad: np.ndarray, shape, target: int) -> np.ndarray:
    """Linear indices of one voxel per cell, cell side chosen so the count is closest to ``target``."""
    if len(cand) <= target or target <= 0:
        return cand if target > 0 else cand[:0]
    zyx = np.stack(np.unravel_index(cand, shape), axis=1)
    # order candidates by (gradient desc, index asc) so the first of each cell is the one kept
    order = np.lexsort((cand, -grad[cand]))
    cand, zyx = cand[order], zyx[order]

    def pick(h):
        cells = zyx // h
        key = (cells[:, 0] * (shape[1] // h + 1) + cells[:, 1]) * (shape[2] // h + 1) + cells[:, 2]
        _, first = np.unique(key, return_index=True)
        return first

    lo, hi = 1, int(max(shape))
    best = pick(1)
    while lo < hi:
        mid = (lo + hi) // 2
        first = pick(mid)
        if abs(len(first) - target) < abs(len(best) - target):
            best = first
        if len(first) > target:
            lo = mid + 1
        else:
            hi = mid
    first = pick(lo)
    if abs(len(first) - target) < abs(len(best) - target):
        best = first
    return np.sort(cand[best])


def _toward_crossing(v, inside, idx, iso):
    """Voxel-centre coordinates (x, y, z) of the surface voxels ``idx`` moved toward the iso-surface: along
    each axis direction whose neighbour is outside, by the linear crossing fraction
    ``(v_in - iso) / (v_in - v_out)`` capped at 1/2 (the voxel's face, where the voxel count's own boundary
    lies; a neighbour beyond the array border counts as a crossing at the face), the offsets averaged over
    those directions."""
    zyx = np.stack(np.unravel_index(idx, v.shape), axis=1)
    off = np.zeros((len(zyx), 3))
    count = np.zeros(len(zyx), np.int64)
    vin = v.ravel()[idx]
    for axis in range(3):
        for step in (-1, 1):
            nb = zyx.copy()
            nb[:, axis] += step
            inside_arr = (nb[:, axis] >= 0) & (nb[:, axis] < v.shape[axis])
            t = np.full(len(zyx), 0.5)
            ok = np.flatnonzero(inside_arr)
            vout = v[nb[ok, 0], nb[ok, 1], nb[ok, 2]]
            out = ~inside[nb[ok, 0], nb[ok, 1], nb[ok, 2]]
            with np.errstate(divide="ignore", invalid="ignore"):
                frac = np.where(vin[ok] > vout, (vin[ok] - iso) / (vin[ok] - vout), 0.5)
            t[ok] = np.where(out, np.minimum(frac, 0.5), 0.0)
            off[:, axis] += step * t
            count += (t > 0) | ~inside_arr
    # the mean over the outside directions, not the sum: a staircase's mean surface passes through the
    # voxel's centre + (1/2, 1/2) / 2 where two directions are outside (the sum would overshoot by half)
    return (zyx + off / np.maximum(count, 1)[:, None])[:, ::-1]


def _lattice(v, inside, iso, n_surface):
    from scipy import ndimage

    from hdmesh.tetra3d.interior import bcc_lattice, lattice_spacing

    s = lattice_spacing(float(inside.sum()), n_surface, 1.0)
    zyx = np.argwhere(inside)
    lo, hi = zyx.min(axis=0)[::-1], zyx.max(axis=0)[::-1]
    lat = bcc_lattice(lo, hi, s)
    edt = ndimage.distance_transform_edt(inside)
    near = np.clip(np.rint(lat).astype(np.int64), 0, np.array(v.shape[::-1]) - 1)
    ok = edt[near[:, 2], near[:, 1], near[:, 0]] > s / 2
    lat = lat[ok]
    f = ndimage.map_coordinates(v, [lat[:, 2], lat[:, 1], lat[:, 0]], order=1, mode="nearest")
    return lat[f > iso], s


def volume_nodes(volume, *, target: int = 2000, iso: float | None = None, interior_fraction: float = 0.2,
                 interior_quantile: float = 0.9, lattice: bool = False):
    """Select about ``target`` salient voxels of ``volume`` as mesh nodes.

    Parameters
    ----------
    volume : ndarray of shape (Z, Y, X)
        Scalar values, any real dtype.
    target : int
        Wanted number of nodes (the result is close to it, not exact).
    iso : float, optional
        Iso value separating object (``> iso``) from background; Otsu's by default.
    interior_fraction : float in [0, 1)
        Share of ``target`` given to gradient-salient interior voxels.
    interior_quantile : float in [0, 1)
        Gradient quantile above which an interior voxel is salient.

    Returns
    -------
    points : ndarray of shape (n, 3), float64
        Voxel coordinates ``(x, y, z)``.
    info : dict
        ``iso``, ``surface_candidates``, ``interior_candidates``, ``surface_nodes``, ``interior_nodes``
        (and with ``lattice``: ``lattice_nodes``, ``lattice_spacing`` in voxels).

    >>> import numpy as np
    >>> z, y, x = np.mgrid[:20, :20, :20]
    >>> ball = ((x - 9.5) ** 2 + (y - 9.5) ** 2 + (z - 9.5) ** 2 < 49).astype(np.uint8) * 200
    >>> pts, info = volume_nodes(ball, target=100)
    >>> 60 <= len(pts) <= 140, info["interior_nodes"] >= 0
    (True, True)
    """
    from scipy import ndimage

    vol = np.asarray(volume)
    if vol.ndim != 3:
        raise OptionError(f"volume must be a 3-D array (Z, Y, X), got shape {vol.shape}")
    if not np.issubdtype(vol.dtype, np.number) or np.issubdtype(vol.dtype, np.complexfloating):
        raise OptionError(f"volume must hold real numbers, got {vol.dtype}")
    v = vol.astype(np.float64)
    if not np.all(np.isfinite(v)):
        raise DegenerateInputError("volume contains NaN or infinite values")
    if not (0 <= interior_fraction < 1) or not (0 <= interior_quantile < 1):
        raise OptionError("interior_fraction and interior_quantile must be in [0, 1)")
    if int(target) < 4:
        raise OptionError(f"target must be at least 4 nodes, got {target}")
    if v.min() == v.max():
        raise DegenerateInputError("volume is constant: there is no surface to put nodes on")
    if iso is None:
        from skimage.filters import threshold_otsu

        iso = float(threshold_otsu(v))
    inside = v > iso
    if not inside.any():
        raise DegenerateInputError(f"volume: no voxel is above the iso value {iso:g} (the largest is {v.max():g})")
    if inside.all():
        raise DegenerateInputError(f"volume: every voxel is above the iso value {iso:g} (the smallest is "
                                   f"{v.min():g}): there is no surface")
    core = ndimage.binary_erosion(inside, border_value=0)
    surface = inside & ~core
    gz, gy, gx = np.gradient(v)
    grad = np.sqrt(gx * gx + gy * gy + gz * gz).ravel()
    surf_c = np.flatnonzero(surface.ravel())
    core_c = np.flatnonzero(core.ravel())
    if len(core_c):
        thr = np.quantile(grad[core_c], interior_quantile)
        core_c = core_c[grad[core_c] > thr] if thr > 0 else core_c[grad[core_c] > 0]
    n_in = int(round(target * interior_fraction)) if len(core_c) else 0
    n_surf = int(target) - n_in
    picks_s = _thin(surf_c, grad, vol.shape, n_surf)
    picks_i = _thin(core_c, grad, vol.shape, n_in)
    idx = np.union1d(picks_s, picks_i)
    zyx = np.stack(np.unravel_index(idx, vol.shape), axis=1)
    pts = zyx[:, ::-1].astype(np.float64)
    info = {"iso": float(iso), "surface_candidates": int(len(surf_c)), "interior_candidates": int(len(core_c)),
            "surface_nodes": int(len(picks_s)), "interior_nodes": int(len(picks_i))}
    if lattice:
        # the solid: surface nodes at the iso crossing (capped at the voxel face), so the mesh fills the
        # object's voxels instead of stopping half a voxel short at their centres
        moved = np.isin(idx, picks_s)
        pts[moved] = _toward_crossing(v, inside, idx[moved], iso)
        lat, s = _lattice(v, inside, iso, len(picks_s))
        pts = np.concatenate([pts, lat])
        info.update(lattice_nodes=int(len(lat)), lattice_spacing=float(s))
    return pts, info
