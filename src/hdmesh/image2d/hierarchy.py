"""The 2D content-based mesh of a video object plane and its Delaunay hierarchy.

Paper sections 1, 2.1-2.3 (Celasun, Melkisetoglu and Tekalp, DGCI 2005);
``docs/method2d.md`` maps every step to the code and lists the open choices.

Level 0 (the finest mesh)
    Boundary nodes at salient contour points of every mask contour (outer
    contours and holes), interior nodes at salient edge and corner points
    (:mod:`hdmesh.image2d.nodes`); the triangles are the canonical constrained
    Delaunay triangulation of the nodes with the contours as constraint loops,
    inside the object only (:func:`level_simplices`).

Level k-1 -> level k (section 2.1: an *independent set* is removed)
    1. Boundary nodes, section 2.2: the chord algorithm with distance
       ``Dmax_k`` marks removable nodes on every loop.  Walking each loop in
       order, a removable node ``v`` (between loop neighbours ``u`` and ``w``)
       goes only when (a) no mesh neighbour of it was already taken
       (independence, so ``u`` and ``w`` stay), (b) the *closed* triangle
       ``u-v-w`` holds no other node of level k-1 (exact integer test), and
       (c) the loop keeps >= 3 nodes and a non-zero area of unchanged sign.
       (b) is the precise reading of "only an independent subset of the
       removable nodes is actually removed": with it the new chord ``u-w``
       cannot cross any other constraint segment or pass through a node, no
       node falls outside the domain, and loops never touch.
    2. Interior nodes, section 2.3: all mesh neighbours of the removed
       boundary nodes are marked; then, in increasing order of the cost
       ``C_n = Ix^2 + Iy^2 + Gamma`` (:func:`hdmesh.image2d.saliency.node_cost`,
       ties by node id), every unmarked interior node of degree
       ``<= max_degree`` is removed and its neighbours marked.
    3. Level k is the canonical constrained Delaunay triangulation of its
       nodes and its simplified loops, :func:`level_simplices` (a rebuild; the
       stream decoder calls the same function, so no topology is stored).

Loops: ``level.loops`` are global node ids in contour order, each starting
at its smallest id, with the object on the *left*: outer loops have positive
signed area in the (x, y) frame of the CCW triangles, holes negative.

Dmax: ``dmax`` gives one value per step (at least ``levels - 1``), or the
automatic schedule: ``Dmax_k = max(median of the chord distances of the
boundary nodes of level k-1, 1.1 * Dmax_(k-1), 0.25)`` rounded to 4 decimals, where a node's chord
distance is its distance to the chord between its two loop neighbours.  It
is data-driven like the paper's values (0.8997, 1.6246, ...) and grows.

Levels: ``levels`` (>= 1) levels, fewer if a step removes nothing; by default
until a step removes nothing or the level has at most
``base_fraction * nodes_0`` nodes (at most 64 levels).
"""

from __future__ import annotations

import math
import os

import numpy as np

from hdmesh.errors import InputError, OptionError
from hdmesh.mesh import Frame, Hierarchy, Level, canonical_simplices

__all__ = ["mesh2d", "level_simplices", "level0_simplices", "initial_nodes", "simplify_step", "local_level_simplices",
           "auto_spacing"]

DMAX_GROWTH = 1.1
DMAX_FLOOR = 0.25
BOUNDARY_SHARE = 0.4
MAX_AUTO_LEVELS = 64
#: contour="paper": a contour point is salient (kept at level 0) when it deviates this far from the chord
PAPER_CONTOUR_TOLERANCE = 3.0
CONTOURS = ("auto", "paper")


def level_simplices(points, node_ids, loops) -> np.ndarray:
    """The triangles of a level: CDT of its nodes with its loops as constraints.

    ``points`` : (N, 2) int64 all nodes (``hierarchy.points``);
    ``node_ids`` : (n,) sorted global ids of the level; ``loops`` : sequence of
    int64 arrays of global ids (closed loops).  Returns (m, 3) int64 global
    ids, counter-clockwise, in :func:`hdmesh.mesh.canonical_simplices` form;
    only triangles inside the loops (even-odd) are returned.

    >>> pts = np.array([[0, 0], [4, 0], [4, 4], [0, 4], [2, 1]])
    >>> level_simplices(pts, np.arange(5), [np.array([0, 1, 2, 3])])
    array([[0, 1, 4],
           [0, 4, 3],
           [1, 2, 4],
           [2, 3, 4]])
    """
    from hdmesh.kernel import constrained_delaunay2d

    pts = np.asarray(points, dtype=np.int64)
    ids = np.asarray(node_ids, dtype=np.int64)
    if not len(loops):
        raise InputError("a 2D level needs at least one boundary loop")
    seg = np.concatenate([np.column_stack([lp, np.roll(lp, -1)]) for lp in loops]).astype(np.int64)
    local = np.searchsorted(ids, seg)
    if np.any(local >= len(ids)) or np.any(ids[np.minimum(local, len(ids) - 1)] != seg):
        raise InputError("loops refer to nodes that are not in node_ids")
    if len(ids) == len(pts) and (not len(ids) or (ids[0] == 0 and ids[-1] == len(ids) - 1)):
        # sorted distinct ids covering every point (level 0): the identity, no gathers
        return canonical_simplices(np.asarray(constrained_delaunay2d(pts, local), dtype=np.int64))
    tri = np.asarray(constrained_delaunay2d(pts[ids], local), dtype=np.int64)
    return canonical_simplices(ids[tri])


def level0_simplices(points, loops) -> np.ndarray:
    """``level_simplices(points, arange(N), loops)`` for :func:`mesh2d`'s own level 0, faster
    (:func:`hdmesh.image2d.level0.trusted_level0`); whatever that declines goes through
    :func:`level_simplices`, which raises its usual error."""
    from hdmesh.image2d.level0 import trusted_level0

    simp = trusted_level0(points, loops)
    if simp is not None:
        return simp
    return level_simplices(points, np.arange(len(points), dtype=np.int64), loops)


def local_level_simplices(points, simplices, removed_ids, loops, boundary_removed=None, *, coords=None) -> np.ndarray:
    """The next level's triangles by local re-triangulation of the holes of an independent set.

    ``loops`` are the next level's (simplified) loops; ``boundary_removed``
    (N,) bool marks the removed boundary nodes (default: every removed node,
    the safe choice); ``coords`` (optional) is ``(x, y)`` of ``points`` as contiguous int64
    columns, made once per hierarchy by the caller.  Each hole is filled
    with constrained Delaunay ears (:func:`hdmesh.kernel.cdt_removal.remove_from_cdt`;
    a hole where no ear qualifies is triangulated by the kernel as a polygon
    of its own), then Lawson flips from the new triangles restore the
    constrained Delaunay property where a removed *reflex* boundary node let
    nodes see each other across the new chord.  The result equals
    :func:`level_simplices` of the remaining nodes and loops (the CDT is
    unique under the kernel's perturbation); the tests compare the two on
    every level.
    """
    from hdmesh.kernel import constrained_delaunay2d
    from hdmesh.kernel.cdt_removal import (assemble_level, assemble_near_seeds, lawson_flip, merge_kept_unsorted,
                                          merge_rows, remove_from_cdt)

    n = len(points)
    removed = np.zeros(n, dtype=np.bool_)
    removed[removed_ids] = True
    if boundary_removed is None:
        boundary_removed = removed
    if coords is None:
        coords = (np.ascontiguousarray(points[:, 0]), np.ascontiguousarray(points[:, 1]))
    xs, ys = coords
    keep, new, src, failed = remove_from_cdt(simplices, removed, xs, ys)
    parts = [new]
    for v in failed.tolist():
        nxt = {}
        for t in simplices[(simplices == v).any(axis=1)].tolist():
            i = t.index(v)
            nxt[t[(i + 1) % 3]] = t[(i + 2) % 3]
        tails = set(nxt.values())
        start = next((h for h in nxt if h not in tails), next(iter(nxt)))
        poly = [start]
        while poly[-1] in nxt and nxt[poly[-1]] != start and len(poly) <= len(nxt):
            poly.append(nxt[poly[-1]])
        poly = np.array(poly, dtype=np.int64)
        loc = np.arange(len(poly))
        parts.append(poly[constrained_delaunay2d(points[poly], np.column_stack([loc, np.roll(loc, -1)]))])
    nxt_loop = np.full(n, -1, dtype=np.int64)
    for lp in loops:
        nxt_loop[lp] = np.roll(lp, -1)
    # seeds: the holes of removed boundary nodes (a reflex one lets nodes see each other across the
    # new chord) and the kernel-filled holes; interior holes are final (their ears are constrained
    # Delaunay and their link edges stay locally Delaunay); the tests check every level against a rebuild
    extra = new if len(parts) == 1 else np.ascontiguousarray(np.concatenate(parts), dtype=np.int64)
    extra_seed = np.ones(len(extra), dtype=np.bool_)
    extra_seed[:len(new)] = boundary_removed[src]
    if n >= 1 << 21:
        tri = np.ascontiguousarray(np.concatenate([simplices[keep], extra]), dtype=np.int64)
        seed = np.concatenate([np.zeros(int(keep.sum()), dtype=np.bool_), extra_seed])
        if lawson_flip(tri, seed, nxt_loop, xs, ys, n, np.zeros(len(tri), dtype=np.bool_)) < 0:
            raise AssertionError("local re-triangulation lost its orientation")  # pragma: no cover
        return canonical_simplices(tri)
    if 16 * int(extra_seed.sum()) <= len(simplices):
        # few seeds (the usual case: only boundary holes): flips on the rows near them, kept rows merged in place
        keep2, drows, dkeys, flips = assemble_near_seeds(simplices, keep, extra, extra_seed, nxt_loop, xs, ys, n)
        if flips >= 0:
            # filled in place: a numpy-owned array, which a Level can then hold without a copy; the changed
            # rows sorted by a counting sort on their smallest id inside (argsort's order of dkeys)
            out = np.empty((np.count_nonzero(keep2) + len(dkeys), 3), dtype=np.int64)
            merge_kept_unsorted(simplices, keep2, n, drows, out)
            return out
        if flips != -2:  # pragma: no cover
            raise AssertionError("local re-triangulation lost its orientation")
    clean, ckeys, drows, dkeys, flips = assemble_level(simplices, keep, extra, extra_seed, nxt_loop, xs, ys, n)
    if flips < 0:  # pragma: no cover
        raise AssertionError("local re-triangulation lost its orientation")
    order = np.argsort(dkeys)
    return merge_rows(clean, ckeys, drows[order], dkeys[order])


def auto_spacing(area: int, nodes: int) -> float:
    """Default minimum node spacing: ``max(1, 0.8 * sqrt(area / nodes))`` pixels."""
    return max(1.0, 0.8 * math.sqrt(area / max(nodes, 1)))


def initial_nodes(luma, mask, *, nodes, spacing, boundary_tolerance, boundary_spacing, corner_response, grad2,
                  contour: str = "auto"):
    """Level-0 nodes: ``(points (N, 2) int64 in raster order, is_boundary (N,), loops of global ids,
    the contour tolerance used)``.

    ``contour="auto"``: the contour simplified at the smallest tolerance (from 1 px) that leaves at most
    ``BOUNDARY_SHARE`` of the nodes on it.  ``contour="paper"``: no simplification beyond the paper's
    "salient points": every contour point deviating ``PAPER_CONTOUR_TOLERANCE`` px or more from the chord,
    plus points at most ``perimeter / (BOUNDARY_SHARE * nodes)`` apart along the contour, so that the
    boundary nodes keep the small chord distances that the paper's Dmax values act on.
    """
    from hdmesh.image2d.contours import mask_loops
    from hdmesh.image2d.nodes import interior_nodes, simplify_loops
    from hdmesh.image2d.ranking import raster_order

    raw = mask_loops(mask)
    if not raw:
        raise InputError("mask: the object has no 2x2 block of object pixels (1-pixel-wide or single-pixel "
                         "objects cannot be meshed)")
    if contour == "paper":
        tol = float(boundary_tolerance) if boundary_tolerance is not None else PAPER_CONTOUR_TOLERANCE
        cap = sum(len(lp) for lp in raw) / (BOUNDARY_SHARE * nodes)
        loops_xy = simplify_loops(raw, tolerance=tol, max_length=cap)
    elif boundary_tolerance is None:
        # auto: the smallest tolerance 1.0 * 1.25^i (<= 8 px) leaving at most BOUNDARY_SHARE of the nodes
        # (each round continues from the previous round's valid loops)
        tol = 1.0
        loops_xy = simplify_loops(raw, tolerance=tol, max_length=boundary_spacing)
        while sum(len(lp) for lp in loops_xy) > BOUNDARY_SHARE * nodes and tol * 1.25 <= 8.0:
            tol = float(np.float32(tol * 1.25))
            # the chord length cap grows with the tolerance (many small components need it)
            loops_xy = simplify_loops(loops_xy, tolerance=tol, max_length=boundary_spacing * tol)
    else:
        tol = float(boundary_tolerance)
        loops_xy = simplify_loops(raw, tolerance=tol, max_length=boundary_spacing)
    nb = sum(len(lp) for lp in loops_xy)
    inner = interior_nodes(mask, loops_xy, count=max(int(nodes) - nb, 0), spacing=spacing,
                           corner_response=corner_response, grad2=grad2)
    bpts = np.concatenate(loops_xy)
    allpts = np.concatenate([bpts, inner]).astype(np.int64)
    is_b = np.zeros(len(allpts), dtype=bool)
    is_b[:nb] = True
    order = raster_order(allpts)  # y, then x (a stable radix sort: lexsort's order, faster)
    rank = np.empty(len(order), dtype=np.int64)
    rank[order] = np.arange(len(order))
    points = allpts[order]
    is_boundary = is_b[order]
    loops, off = [], 0
    for lp in loops_xy:
        ids = rank[off:off + len(lp)]
        off += len(lp)
        s = int(np.argmin(ids))
        loops.append(np.roll(ids, -s))
    return points, is_boundary, loops, tol


def simplify_step(points, level: Level, *, dmax: float, cost_order, max_degree: int, grid_args, alive,
                  remove: float | None = None, rank=None):
    """Choose the nodes removed going from ``level`` to the next one (sections 2.2-2.3).

    ``alive`` (N,) bool must be True exactly on ``level.node_ids`` (it is not
    changed); ``cost_order`` is every node id sorted by (cost, id).  ``remove``
    (a fraction in (0, 1), optional) caps the step at ``round(remove * n)``
    nodes of the level's ``n``: the boundary nodes the chord test takes count
    first, the interior greedy stops when the total is reached (or earlier,
    when the independence and degree rules leave no candidate).  ``rank`` (N,), optional, is the
    inverse of ``cost_order`` (``rank[cost_order] = arange(N)``): with it and no ``remove`` the
    same interior set is found in id order (:func:`~hdmesh.geometry.independent.greedy_independent_by_rank`,
    cache-friendly).  Returns ``(removed boundary ids, removed interior ids, new loops)``.
    """
    from hdmesh.geometry.chord import chord_removable
    from hdmesh.geometry.independent import greedy_independent, greedy_independent_by_rank
    from hdmesh.geometry.tables2d import triangle_adjacency
    from hdmesh.image2d.contours import loop_signed_area2
    from hdmesh.image2d.nodes import valid_removals

    n = len(points)
    if n >= 1 << 31:  # pragma: no cover - the adjacency holds int32 ids
        raise InputError(f"a 2D hierarchy holds at most 2^31 - 1 nodes, got {n}")
    seg = level.segments
    indptr, indices = triangle_adjacency(level.simplices, n, np.ascontiguousarray(seg[:, 0]),
                                               np.ascontiguousarray(seg[:, 1]))
    blocked = np.zeros(n, dtype=np.bool_)
    removed_b = []
    new_loops = []
    for lp in level.loops:
        rem = chord_removable(points[lp], float(dmax), np.inf)
        cand = np.flatnonzero(rem)
        taken, _area = valid_removals(lp, cand, alive, grid_args, loop_signed_area2(points[lp]),
                                      blocked, indptr, indices)
        removed_b.extend(int(lp[p]) for p in taken)
        keep = np.ones(len(lp), dtype=bool)
        keep[taken] = False
        new_loops.append(lp[keep])
    # section 2.3: marked = neighbours of removed boundary nodes; boundary nodes never go here
    marked = blocked.copy()
    ids = level.node_ids
    marked[ids[level.is_boundary]] = True
    interior = ids[~level.is_boundary]
    small = interior[indptr[interior + 1] - indptr[interior] <= max_degree]  # degree at the level's nodes only
    if remove is None and rank is not None:
        removed_i = greedy_independent_by_rank(rank, small[~marked[small]], indptr, indices)
        return np.array(sorted(removed_b), dtype=np.int64), removed_i, new_loops
    eligible = np.zeros(n, dtype=np.bool_)
    eligible[small] = True
    limit = -1 if remove is None else max(0, removal_target(level.n_nodes, remove) - len(removed_b))
    # only the eligible ids, still in cost order (the greedy skips the others anyway)
    removed_i = greedy_independent(cost_order[eligible[cost_order]], eligible, indptr, indices, marked, limit)
    return np.array(sorted(removed_b), dtype=np.int64), np.sort(removed_i), new_loops


def removal_target(n_nodes: int, fraction: float) -> int:
    """The number of nodes a step removes from a level of ``n_nodes`` under ``--remove fraction``
    (half-way cases rounded up: ``floor(fraction * n + 1/2)``)."""
    return int(math.floor(fraction * n_nodes + 0.5))


def simplify_levels(points, level0: Level, cost, *, levels=None, dmax=None, max_degree: int = 6,
                    spacing: float = 4.0, base_fraction: float = 0.25, rebuild: bool = False, progress=None,
                    remove=None):
    """The coarser levels of a hierarchy from its level 0 (sections 2.1-2.3).

    ``cost`` (N,) float is the saliency C_n of every node (smallest removed
    first, ties by node id); ``levels``, ``dmax``, ``max_degree``,
    ``base_fraction``, ``rebuild``, ``progress`` and ``remove`` mean what they mean in
    :func:`mesh2d`, ``spacing`` is the level-0 node spacing (it sizes the
    point grid).  Returns ``(levels, stopped)``: the list of :class:`Level`,
    level 0 first, and why the hierarchy stopped.  :func:`mesh2d` calls this;
    so does :func:`hdmesh.video.saliency.rebuild_with_cost` with a cost that
    includes motion activity.
    """
    from hdmesh.geometry.chord import chord_distances
    from hdmesh.geometry.pointgrid import PointGrid
    from hdmesh.image2d.ranking import ascending_order

    n = len(points)
    cost_order = ascending_order(cost)  # by (cost, id): lexsort's order by a stable radix sort
    rank = np.empty(n, dtype=np.int64)
    rank[cost_order] = np.arange(n, dtype=np.int64)
    coords = (np.ascontiguousarray(points[:, 0]), np.ascontiguousarray(points[:, 1]))  # once, not per level
    lv = level0
    out = [lv]
    sp = float(spacing)
    cell = max(4, int(2 * sp))
    grid = PointGrid(points, cell)
    gargs = grid.args()
    is_boundary_global = np.zeros(n, dtype=bool)
    is_boundary_global[level0.node_ids[level0.is_boundary]] = True
    dlist = None if dmax is None else [float(v) for v in dmax]
    rlist = None if remove is None else ([float(remove)] if np.ndim(remove) == 0 else [float(v) for v in remove])
    if levels is not None:
        n_levels = int(levels)
    elif dlist is not None:
        n_levels = len(dlist) + 1
    else:
        n_levels = MAX_AUTO_LEVELS
    base = math.ceil(base_fraction * n) if levels is None else 0
    stopped = "levels reached"
    prev_d = 0.0
    alive = np.zeros(n, dtype=np.bool_)
    alive[level0.node_ids] = True
    for k in range(1, n_levels):
        if levels is None and dlist is None and lv.n_nodes <= base:
            stopped = "base size reached"
            break
        if dlist is not None:
            d = dlist[k - 1]
        else:
            dist = np.concatenate([chord_distances(points[lp]) for lp in lv.loops])
            d = max(float(np.median(dist)), DMAX_GROWTH * prev_d, DMAX_FLOOR)
            d = round(d, 4)  # four decimals, as in the paper's tables
        prev_d = d
        frac = None if rlist is None else rlist[min(k - 1, len(rlist) - 1)]
        rb, ri, new_loops = simplify_step(points, lv, dmax=d, cost_order=cost_order, max_degree=int(max_degree),
                                          grid_args=gargs, alive=alive, remove=frac, rank=rank)
        if len(rb) + len(ri) == 0:
            stopped = "nothing removable"
            break
        alive[rb] = False
        alive[ri] = False
        ids = lv.node_ids[alive[lv.node_ids]]
        if rebuild:
            simp = level_simplices(points, ids, new_loops)
        else:
            bmask = np.zeros(n, dtype=np.bool_)
            bmask[rb] = True
            simp = local_level_simplices(points, lv.simplices, np.concatenate([rb, ri]), new_loops, bmask,
                                         coords=coords)
        isb = is_boundary_global[ids]
        for a in (ids, simp, isb):  # fresh arrays that own their data: the Level shares them (no copy)
            if a.base is None:
                a.setflags(write=False)
        lv = Level(k, ids, simp, isb, tuple(new_loops),
                   {"dmax": d, "removed_boundary": int(len(rb)), "removed_interior": int(len(ri))})
        out.append(lv)
        if progress is not None:
            progress(k, lv)
    else:
        if levels is None and dlist is None:
            stopped = "level limit reached"

    return out, stopped


def _check_remove(remove, levels):
    if remove is None:
        return
    vals = [remove] if np.ndim(remove) == 0 else list(remove)
    try:
        vals = [float(v) for v in vals]
    except (TypeError, ValueError):
        raise OptionError(f"remove must be a fraction in (0, 1) or one per step, got {remove!r}") from None
    if not vals or any(not (0 < v < 1) for v in vals):
        raise OptionError(f"remove fractions must be in (0, 1) (exclusive), got {remove!r}")
    if np.ndim(remove) != 0 and levels is not None and len(vals) < levels - 1:
        raise OptionError(f"remove gives {len(vals)} fraction(s) but {levels} levels need {levels - 1}")


def _check_options(nodes, levels, dmax, max_degree, spacing, boundary_tolerance, boundary_spacing, base_fraction):
    if isinstance(nodes, bool) or not isinstance(nodes, (int, np.integer)):
        raise OptionError(f"nodes must be an integer, got {nodes!r}")
    if nodes < 3:
        raise OptionError(f"nodes must be >= 3, got {nodes}")
    if levels is not None and (not isinstance(levels, (int, np.integer)) or isinstance(levels, bool) or levels < 1):
        raise OptionError(f"levels must be an integer >= 1, got {levels!r}")
    if dmax is not None:
        if isinstance(dmax, (str, bytes)) or not hasattr(dmax, "__len__"):
            raise OptionError(f"dmax must be a sequence of numbers (one per step), got {dmax!r}")
        try:
            d = [float(v) for v in dmax]
        except (TypeError, ValueError):
            raise OptionError(f"dmax must be a sequence of numbers (one per step), got {dmax!r}") from None
        if any(not (v > 0 and math.isfinite(v)) for v in d):
            raise OptionError(f"dmax values must be positive and finite, got {list(dmax)}")
        if levels is not None and len(d) < levels - 1:
            raise OptionError(f"dmax gives {len(d)} value(s) but {levels} levels need {levels - 1} "
                              "(one per simplification step)")
    if not isinstance(max_degree, (int, np.integer)) or max_degree < 3:
        raise OptionError(f"max_degree must be an integer >= 3, got {max_degree!r}")
    if spacing is not None and not (spacing >= 1 and math.isfinite(spacing)):
        raise OptionError(f"spacing must be >= 1 pixel, got {spacing}")
    if boundary_tolerance is not None and not (boundary_tolerance > 0 and math.isfinite(boundary_tolerance)):
        raise OptionError(f"boundary_tolerance must be > 0, got {boundary_tolerance}")
    if boundary_spacing is not None and not boundary_spacing >= 1:
        raise OptionError(f"boundary_spacing must be >= 1 pixel, got {boundary_spacing}")
    if not 0 <= base_fraction < 1:
        raise OptionError(f"base_fraction must be in [0, 1), got {base_fraction}")


def mesh2d(image, *, mask=None, nodes: int = 250, levels: int | None = None, dmax=None, max_degree: int = 6,
           spacing: float | None = None, boundary_tolerance: float | None = None, boundary_spacing: float | None = None,
           susan_t: float = 20.0, susan_geometric: float = 0.5, base_fraction: float = 0.25,
           size=None, frame: int | None = None, progress=None, rebuild: bool = False, remove=None,
           contour: str = "auto", saliency: str = "unit") -> Hierarchy:
    """Build the content-based 2D mesh of a video object plane and its Delaunay hierarchy.

    Parameters
    ----------
    image : array (H, W[, C]) or path
        The frame (see :func:`hdmesh.image2d.read_image`; ``size``/``frame``
        for raw I420 ``.yuv`` files).
    mask : array (H, W) or path, optional
        Object mask (nonzero = object); default: the whole frame.
    nodes : int
        Target number of level-0 nodes (boundary + interior).
    levels : int, optional
        Number of levels (level 0 included); default: see the module docstring.
    dmax : sequence of float, optional
        Dmax of each step (section 2.2); default: the automatic schedule.
    max_degree : int
        An interior node is removed only if its degree is at most this (6).
    spacing : float, optional
        Minimum distance between level-0 nodes; default :func:`auto_spacing`.
    boundary_tolerance, boundary_spacing : float
        Chord tolerance and chord length cap of the level-0 contour
        simplification.  Default tolerance: the smallest of 1, 1.25, 1.5625,
        ... (at most 8) pixels that leaves at most 40% of ``nodes`` on the
        boundary, the cap growing by the same factor; default cap
        ``2 * spacing``.
    susan_t, susan_geometric : float
        SUSAN brightness threshold and geometric threshold fraction.
    base_fraction : float
        Default stop: a level with at most this fraction of the level-0 nodes.
    progress : callable, optional
        Called as ``progress(k, level)`` after each level is built.
    rebuild : bool
        Build every level from scratch with :func:`~hdmesh.image2d.hierarchy.level_simplices` instead of
        re-triangulating the holes locally (same result, slower).
    saliency : 'unit' or 'object'
        The scales of the two terms of ``C_n`` (:func:`hdmesh.image2d.saliency.node_cost`): 'unit' (the
        gradient term as it is, the corner term in [0, 1]) or 'object' (each scaled to [0, 1] over the
        object, so both matter).
    contour : 'auto' or 'paper'
        Level-0 boundary nodes: 'auto' simplifies the contour at the smallest
        tolerance (from 1 px) that leaves at most 40% of ``nodes`` on it (few,
        well-spread boundary nodes); 'paper' keeps the contour's salient
        points as the paper does (corners deviating 3 px or more, and points
        every ``perimeter / (0.4 * nodes)`` along it), so that the paper's Dmax
        values (0.90, 1.62, ...) remove boundary nodes as in its Table 1
        (docs/results2d.md).  ``boundary_tolerance`` overrides the 3 px.
    remove : float or sequence of float, optional
        The paper's control, "a certain percentage of nodes": each step removes
        ``round(remove * n)`` of its level's ``n`` nodes (one fraction for
        every step, or one per step, the last repeated), boundary nodes by the
        chord test first, then interior nodes lowest ``C_n`` first, always
        within the independence and degree rules (a step may fall short where
        they leave no candidate).  Default: no cap, every step removes all it
        can (about 25% of the nodes).

    Returns
    -------
    Hierarchy
        ``kind="2d"``, integer pixel ``points`` (x = column, y = row),
        ``Frame.identity(2)``; level info ``dmax``, ``removed_boundary``,
        ``removed_interior`` for k >= 1.

    Examples
    --------
    >>> img = np.zeros((40, 50), dtype=np.uint8); img[10:30, 15:35] = 200
    >>> h = mesh2d(img, nodes=60, levels=3)
    >>> [lv.n_nodes for lv in h.levels] == sorted((lv.n_nodes for lv in h.levels), reverse=True)
    True
    """
    from hdmesh.io.images import read_image, read_mask
    from hdmesh.image2d.saliency import SALIENCY_SCALES, cost_from_terms, gradient_energy, susan_response

    _check_options(nodes, levels, dmax, max_degree, spacing, boundary_tolerance, boundary_spacing, base_fraction)
    _check_remove(remove, levels)
    if contour not in CONTOURS:
        raise OptionError(f"contour must be one of {', '.join(CONTOURS)}, got {contour!r}")
    if saliency not in SALIENCY_SCALES:
        raise OptionError(f"saliency must be one of {', '.join(SALIENCY_SCALES)}, got {saliency!r}")
    luma = read_image(image, size=size, frame=frame)
    if mask is None:
        m = np.ones(luma.shape, dtype=bool)
    else:
        m = read_mask(mask, luma.shape)
    area = int(np.count_nonzero(m))
    if area == 0:
        raise InputError("mask is empty: it has no object pixel (nonzero value)")
    sp = float(spacing) if spacing is not None else auto_spacing(area, int(nodes))
    bsp = float(boundary_spacing) if boundary_spacing is not None else 2.0 * sp

    # SUSAN only where it is read: object pixels and their 8 neighbours (boundary nodes may sit on a
    # background pixel next to the object; corners, costs and the 'object' scale read only these)
    near = m.copy()
    near[1:] |= m[:-1]
    near[:-1] |= m[1:]
    near[:, 1:] |= near[:, :-1].copy()
    near[:, :-1] |= near[:, 1:].copy()
    r = susan_response(luma, t=susan_t, geometric=susan_geometric, where=near)
    grad2 = gradient_energy(luma)  # = gx * gx + gy * gy of gradient(luma), one pass

    points, is_b, loops, tol = initial_nodes(luma, m, nodes=int(nodes), spacing=sp, boundary_tolerance=boundary_tolerance,
                                        boundary_spacing=bsp, corner_response=r, grad2=grad2, contour=contour)
    n = len(points)
    cost = cost_from_terms(grad2, r, susan_geometric, scaling=saliency, mask=m, at=(points[:, 1], points[:, 0]))
    ids0 = np.arange(n, dtype=np.int64)
    simp0 = level0_simplices(points, loops)
    for a in (ids0, simp0, is_b, points):  # fresh arrays that own their data: shared, not copied
        if a.base is None:
            a.setflags(write=False)
    lv = Level(0, ids0, simp0, is_b, tuple(loops), {})
    if progress is not None:
        progress(0, lv)

    out, stopped = simplify_levels(points, lv, cost, levels=levels, dmax=dmax, max_degree=max_degree,
                                   spacing=sp, base_fraction=base_fraction, rebuild=rebuild, progress=progress,
                                   remove=remove)
    dlist = None if dmax is None else [float(v) for v in dmax]

    src = os.fspath(image) if isinstance(image, (str, os.PathLike)) else "array"
    msrc = None if mask is None else (os.fspath(mask) if isinstance(mask, (str, os.PathLike)) else "array")
    params = {
        "nodes": int(nodes), "levels": None if levels is None else int(levels),
        "dmax": "auto" if dlist is None else dlist, "max_degree": int(max_degree),
        "spacing": sp, "boundary_tolerance": tol, "boundary_spacing": bsp,
        "susan_t": float(susan_t), "susan_geometric": float(susan_geometric), "base_fraction": float(base_fraction),
    }
    if remove is not None:  # only when given, so that earlier results keep their bytes
        params["remove"] = float(remove) if np.ndim(remove) == 0 else [float(v) for v in remove]
    if contour != "auto":
        params["contour"] = contour
    if saliency != "unit":
        params["saliency"] = saliency
    meta = {"image": src, "mask": msrc, "width": int(luma.shape[1]), "height": int(luma.shape[0]),
            "object_pixels": area, "stopped": stopped}
    if size is not None:
        meta["size"] = list(size) if not isinstance(size, str) else size
        meta["frame"] = 0 if frame is None else int(frame)
    return Hierarchy("2d", points, out, Frame.identity(2), params, meta)
