"""Local alpha by vertex density (the paper's local alpha, section 3.1): ``{"mode": "density", ...}``.

**Regions.**  The regions are the leaves of an octree over level 0's integer bounding cube, refined
where the level's nodes are dense: a cell holding more than ``cap`` of the level's nodes is cut into
its 8 octants (down to cells of side 1), so dense parts get small regions and sparse parts large ones
(the paper: "the alpha variable ... is obtained by vertex density", "region with a density of
vertices").  ``cap = ceil(n_0 / regions**3)`` for the level-0 node count ``n_0`` (``regions = 2``:
about 8 regions on level 0, as many as the 8-11 values per level of the paper's Table 5); coarser
levels, with fewer nodes under the same cap, get fewer regions, as Table 5 does.

**Coded** in the description as ``lo`` (3 ints), ``size`` (a power of two, the cube's side) and
``splits``: the octree in preorder, one int per cell, 1 = cut into octants (children in octant order
``x + 2 y + 4 z``, bit set = upper half), 0 = a leaf.  Leaves are numbered in preorder; ``values[j]``
is leaf j's alpha.  A vertex's leaf is found by walking down with integer comparisons only
(:func:`density_regions`), so any decoder finds the same regions from the level's nodes.

**Values.**  Each region's base is its node spacing: the mean, over its vertices, of the distance to
the nearest other node (the shortest Delaunay edge at the vertex; summed with ``math.fsum`` so the
value does not depend on summation order).  A region's alpha is ``clip(t * base, alpha_min, top)``
with ``top = min(alpha_max, a*)`` and ``a*`` the optimal single alpha of the level
(:func:`hdmesh.tetra3d.optimal.optimal_alpha`, CGAL's ``find_optimal_alpha(1)``): so no region exceeds
``a*`` and the mesh never holds more volume than the best single alpha's (a tetrahedron is judged, as in
``local`` mode, by the largest alpha among its four vertices' regions, and every such alpha is at most
``a*``).  ``t`` is the smallest factor (bisection, 24 steps) at which the kept tetrahedra are one
face-connected solid with every node in a tetrahedron; at ``t`` large every region is at ``a*``, which
satisfies both, so a solution always exists when ``a* <= alpha_max``.  Then each region in turn (largest
value first) is lowered by factors of ``2**(-1/4)`` while the mesh stays one solid covering every
node: the detail kept where the density allows it.  The trials of the search compare float circumradii
(only the tetrahedra whose exact fate is open, between ``alpha_min`` and ``top``); the chosen values are
then checked with the exact test, and should rounding have misled the search (a radius within rounding
of a chosen value), every region falls back to ``top``, one solid by construction.  The guarantee (one
solid using every node, no more volume than ``a*``) holds whenever ``alpha_min <= a* <= alpha_max``.  When ``a* > alpha_max`` no alpha within the bounds
connects the cloud: :class:`SparseCloudError` says so, with ``a*``.  When the user's ``alpha_min`` is
above ``a*``, ``alpha_min`` wins (every region at ``alpha_min``): a user bound is never overridden.
"""

from __future__ import annotations

import math

import numpy as np

from hdmesh.errors import OptionError, SparseCloudError
from hdmesh.tetra3d.octree import DENSITY_MAX_CELLS, density_regions, leaf_count, octree_splits

__all__ = ["density_description", "density_grid", "sparse_in_world_units"]

_LOWER_STEP = 2.0 ** -0.25
_BISECTION_STEPS = 24


def sparse_in_world_units(exc: SparseCloudError, scale: float) -> SparseCloudError:
    """The error of :func:`density_description` (integer-frame units) restated in world units."""
    need = float(exc.needed) * scale
    return SparseCloudError(f"points: too sparse for one solid within the alpha bounds: it needs alpha >= "
                            f"{need:.6g} world units (the optimal single alpha); raise --alpha-max to at least "
                            "that, or use --alpha global", need)


def density_grid(points, regions: int) -> dict:
    """Level 0's cube and the octree's node cap: ``{"lo", "size", "cap"}`` with
    ``cap = ceil(n_0 / regions**3)`` (``regions`` per axis: about ``regions**3`` leaves on level 0)."""
    from hdmesh.tetra3d.octree import _cube

    lo, size = _cube(points)
    return {"lo": lo, "size": size, "cap": max(1, -(-len(points) // int(regions) ** 3))}


def _spacing(points, edges, regions, n_regions):
    """Per region: mean nearest-node distance of its vertices (``math.fsum``), and its vertex count."""
    p = np.asarray(points, dtype=np.float64)
    e = np.asarray(edges, dtype=np.int64)
    ln = np.sqrt(((p[e[:, 0]] - p[e[:, 1]]) ** 2).sum(1))  # exact squares of integers, sqrt correctly rounded
    nn = np.full(len(p), np.inf)
    np.minimum.at(nn, e[:, 0], ln)
    np.minimum.at(nn, e[:, 1], ln)
    base = np.zeros(n_regions)
    count = np.bincount(regions, minlength=n_regions)
    order = np.lexsort((nn, regions))
    bounds = np.searchsorted(regions[order], np.arange(n_regions + 1))
    for r in range(n_regions):
        vals = nn[order[bounds[r]:bounds[r + 1]]]
        if len(vals):
            base[r] = math.fsum(vals.tolist()) / len(vals)
    return base, count


def density_description(points, tets, neighbors, edges, *, lo, size, cap, alpha_min=None, alpha_max=None,
                        global_value=None, optimal=None) -> dict:
    """The ``density`` alpha description of one level (integer-frame units).

    ``points`` the level's nodes in canonical order, ``tets``/``neighbors``/``edges`` their full Delaunay
    tetrahedralization, ``lo``/``size`` level 0's cube, ``cap`` the octree's node cap.  ``alpha_min`` /
    ``alpha_max`` default to 0.5x and 8x the level's global alpha.  Raises :class:`SparseCloudError` when
    the optimal single alpha exceeds ``alpha_max``.
    """
    from hdmesh.tetra3d.alpha import circumradius_within, global_alpha
    from hdmesh.tetra3d.optimal import circumradii, optimal_alpha, solid_check

    pts = np.ascontiguousarray(points, dtype=np.int64)
    s = np.ascontiguousarray(tets, dtype=np.int64)
    n = len(pts)
    ga = global_alpha(pts, s, edges=edges) if global_value is None else float(global_value)
    # a default bound never crosses the user's other one (alpha_max alone below 0.5x global, say)
    amin = float(alpha_min) if alpha_min is not None else (
        0.5 * ga if alpha_max is None else min(0.5 * ga, float(alpha_max)))
    amax = float(alpha_max) if alpha_max is not None else max(8.0 * ga, amin)
    star = optimal_alpha(pts, s, neighbors=neighbors) if optimal is None else float(optimal)
    if star > amax:
        raise SparseCloudError(f"no alpha up to alpha_max={amax:.6g} makes the points one solid using every "
                               f"point: that needs alpha >= {star:.6g}", star)
    lo, size, splits = octree_splits(pts, cap, lo=lo, size=size)
    if len(splits) > DENSITY_MAX_CELLS:
        raise OptionError(f"density alpha: the octree of {n} nodes with at most {cap} a region needs "
                          f"{len(splits)} cells (at most {DENSITY_MAX_CELLS}); use fewer regions")
    desc = {"mode": "density", "lo": lo, "size": size, "splits": splits}
    reg = density_regions(pts, desc)
    nreg = leaf_count(splits)
    base, count = _spacing(pts, edges, reg, nreg)
    top = max(min(amax, star), amin)
    tet_reg = reg[s]

    def values_at(t):
        return np.clip(t * base, amin, top)

    # every region's alpha is in [amin, top]: tetrahedra within amin are kept and those beyond top dropped
    # whatever the values (decided exactly), so a trial looks only at the ones in between; trials compare
    # float radii (the search only), and the chosen values are then checked with the exact test
    always = circumradius_within(pts, s, amin)
    open_ = np.flatnonzero(~always & circumradius_within(pts, s, top))
    r_open = circumradii(pts, s[open_])
    ro = [np.ascontiguousarray(tet_reg[open_, j]) for j in range(4)]

    def solid(vals, exact=False):
        keep = always.copy()
        a = np.maximum(np.maximum(vals[ro[0]], vals[ro[1]]), np.maximum(vals[ro[2]], vals[ro[3]]))
        keep[open_] = circumradius_within(pts, s[open_], a) if exact else r_open <= a
        return solid_check(s, neighbors, keep, n) == (1, 0)

    live = base[count > 0]
    hi_t = top / live.min() if live.size and live.min() > 0 else 1.0
    if amin >= top or solid(values_at(0.0)):
        vals = values_at(0.0)
    else:
        lo_t = 0.0
        for _ in range(_BISECTION_STEPS):  # lo_t: not solid; hi_t: solid (every region at top)
            mid = 0.5 * (lo_t + hi_t)
            if solid(values_at(mid)):
                hi_t = mid
            else:
                lo_t = mid
        vals = values_at(hi_t)
        if not solid(vals):  # hi_t was never tested when the loop only lowered lo_t
            vals = np.full(nreg, top)
        # lower each region while the mesh stays one solid: largest value first, ties by region number
        for r in np.lexsort((np.arange(nreg), -vals)):
            if count[r] == 0:
                continue
            while vals[r] > amin:
                trial = vals.copy()
                trial[r] = max(amin, vals[r] * _LOWER_STEP)
                if not solid(trial):
                    break
                vals = trial
    vals = np.where(count > 0, vals, amin)
    if not solid(vals, exact=True):
        # a float radius within rounding of a chosen value misled the search: the optimal single alpha
        # everywhere is one solid by construction (optimal_alpha checked it exactly)
        vals = np.where(count > 0, top, amin)
    desc.update(values=[float(v) for v in vals], counts=[int(c) for c in count], alpha_min=float(amin),
                alpha_max=float(amax), optimal=float(star))
    desc["global"] = float(ga)
    return desc


