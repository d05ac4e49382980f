"""Node selection for the initial (finest) mesh.

Boundary nodes (salient contour points)
    Start from the crack loops of :func:`hdmesh.image2d.contours.mask_loops`
    (every lattice point of the contour) and simplify them by *iterating the
    chord algorithm of section 2.2* with a small tolerance (``tolerance``,
    default 1 pixel) and a chord length cap (``max_length``): each pass marks
    the removable nodes of every loop, removes an independent subset (no two
    consecutive) whose removal is valid (:func:`valid_removals`), and passes
    repeat until none goes.  What is left are the points of high contour
    curvature, at most ``max_length`` apart along straight runs, in contour
    order.  Validity keeps the loops simple, >= 3 nodes, of non-zero area,
    and pairwise disjoint.

Interior nodes (salient edge and corner points)
    Candidates are the object pixels strictly inside the simplified loops
    (exact even-odd raster, :func:`hdmesh.image2d._geom.raster_inside`).  They
    are ranked: SUSAN corners after non-maximum suppression first (by
    decreasing response), then every other pixel by decreasing gradient
    magnitude (edge points), ties by raster index; a greedy pass keeps a
    candidate when no node (boundary nodes included) is closer than
    ``spacing``, until ``count`` interior nodes are kept.
"""

from __future__ import annotations

import numpy as np

from hdmesh.geometry.chord import chord_removable
from hdmesh.geometry.pointgrid import (PointGrid, select_spaced, select_spaced_pixels, spacing_offsets,
                                      triangle_is_empty)
from hdmesh.image2d.raster import raster_inside
from hdmesh.image2d.contours import loop_signed_area2

__all__ = ["valid_removals", "simplify_loops", "interior_nodes"]


def valid_removals(loop, cand_pos, alive, grid_args, area2, blocked=None, indptr=None,
                   indices=None) -> tuple[list, int]:
    """Filter candidate positions of one loop to an independent, valid subset, in loop order.

    ``loop`` : (n,) int64 point indices of the loop (into the grid's points).
    ``cand_pos`` : increasing positions in ``loop`` that the chord rule made removable.
    A candidate v between loop neighbours u, w goes only when it is not next to
    an accepted one (so u and w stay), the *closed* triangle u-v-w holds no
    other alive point (exact), the loop keeps >= 3 nodes and its signed area
    keeps its sign and stays non-zero.  With a mesh (``blocked`` (N,) bool and
    the CSR adjacency ``indptr``/``indices``), a candidate that is ``blocked``
    is skipped and an accepted one blocks itself and its mesh neighbours, so
    the removed nodes are independent in the mesh.  Returns (accepted
    positions, new area2).
    """
    n = len(loop)
    pts = grid_args[0]
    acc = []
    last = -2
    kept = n
    first_taken = False
    for p in cand_pos:
        p = int(p)
        if p == last + 1:
            continue
        if p == n - 1 and first_taken:
            continue
        if kept - 1 < 3:
            break
        u, v, w = int(loop[p - 1]), int(loop[p]), int(loop[(p + 1) % n])
        if blocked is not None and blocked[v]:
            continue
        if not triangle_is_empty(u, v, w, alive, *grid_args):
            continue
        o = int((pts[v, 0] - pts[u, 0]) * (pts[w, 1] - pts[u, 1]) - (pts[v, 1] - pts[u, 1]) * (pts[w, 0] - pts[u, 0]))
        new = area2 - o
        if new == 0 or (new > 0) != (area2 > 0):
            continue
        area2 = new
        if blocked is not None:
            blocked[indices[indptr[v]:indptr[v + 1]]] = True
            blocked[v] = True
        acc.append(p)
        last = p
        kept -= 1
        if p == 0:
            first_taken = True
    return acc, area2


def simplify_loops(loops_xy, *, tolerance: float = 1.0, max_length: float = np.inf, max_passes: int = 200):
    """Iterated chord simplification of crack loops (see module docstring).

    ``loops_xy`` : list of (n_i, 2) int64 loops.  Returns the list of kept
    vertex arrays, each a sub-sequence of its loop (same start, same order).
    """
    if not loops_xy:
        return []
    pts = np.ascontiguousarray(np.concatenate(loops_xy), dtype=np.int64)
    offs = np.cumsum([0] + [len(lp) for lp in loops_xy])
    loops = [np.arange(offs[i], offs[i + 1], dtype=np.int64) for i in range(len(loops_xy))]
    areas = [loop_signed_area2(lp) for lp in loops_xy]
    alive = np.ones(len(pts), dtype=np.bool_)
    grid = PointGrid(pts, 8)
    gargs = grid.args()
    for _ in range(max_passes):
        removed_any = False
        snapshot = alive.copy()  # validity is judged against the state before the pass
        for li, lp in enumerate(loops):
            rem = chord_removable(pts[lp], float(tolerance), float(max_length))
            cand = np.flatnonzero(rem)
            if len(cand) == 0:
                continue
            acc, areas[li] = valid_removals(lp, cand, snapshot, gargs, areas[li])
            if acc:
                removed_any = True
                alive[lp[acc]] = False
                keep = np.ones(len(lp), dtype=bool)
                keep[acc] = False
                loops[li] = lp[keep]
        if not removed_any:
            break
    return [pts[lp] for lp in loops]


def interior_nodes(mask, loops_xy, *, count: int, spacing: float, corner_response, grad2,
                   corner_distance: int = 2) -> np.ndarray:
    """Select up to ``count`` interior nodes (m, 2) int64 ``(x, y)`` (see module docstring)."""
    from hdmesh.image2d.ranking import corner_peaks, edge_candidates

    h, w = mask.shape
    if count <= 0 or not loops_xy:
        return np.zeros((0, 2), dtype=np.int64)
    seg = np.concatenate([np.column_stack([lp, np.roll(lp, -1, axis=0)]) for lp in loops_xy]).astype(np.int64)
    inside, _on = raster_inside(seg, h, w)
    inside &= mask
    if not inside.any():
        return np.zeros((0, 2), dtype=np.int64)
    # corners (susan_corners of the response inside) by decreasing response, ties by raster index
    response = np.ascontiguousarray(corner_response, dtype=np.float64)
    corners = corner_peaks(response, inside, int(corner_distance))  # raster order
    # then every other pixel by decreasing gradient energy, ties by raster index (a stable sort)
    rest = edge_candidates(inside, corners, grad2)
    ranked = np.concatenate([corners[np.lexsort((corners, -response.ravel()[corners]))], rest])
    fixed = np.ascontiguousarray(np.concatenate(loops_xy), dtype=np.int64)
    offsets = spacing_offsets(float(spacing))
    if len(offsets) <= 64 and fixed.min() >= 0 and fixed[:, 0].max() < w and fixed[:, 1].max() < h:
        # small spacing (the dense case): an occupancy raster, same picks as the bucket grid
        kept = ranked[select_spaced_pixels(ranked, fixed, offsets, int(count), w, h)]
    else:
        cand = np.column_stack([ranked % w, ranked // w]).astype(np.int64)
        kept = ranked[select_spaced(cand, fixed, float(spacing), int(count), w, h)]
    return np.column_stack([kept % w, kept // w]).astype(np.int64)
