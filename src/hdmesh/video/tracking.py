"""Tracking the nodes of a 2D hierarchy through a sequence, coarse to fine.

Positions are exact integers: ``q = 4 * (x, y)``, i.e. quarter-pixel
precision as in the MPEG-4 2D mesh object.  Every mesh that is checked for
fold-over, warped, measured and coded is the quantized one, so what the
motion codec's decoder reconstructs is exactly what the encoder measured
(encoder = decoder).  The estimator alone starts each frame from the
tracker's unrounded positions (within 1/8 pixel of the coded ones), so that
rounding does not accumulate into drift.

One frame step, frame t-1 -> t (:func:`track_step`), for the levels from the
base ``L-1`` down to the finest ``0``; at each level only the nodes that the
level adds to the coarser one (its *new* nodes; every node of the base) move:

1. **Prediction.**  A new node's displacement is predicted from the coarser
   mesh's motion: the piecewise-affine interpolation, in the coarser triangle
   that contains the node (at frame t-1), of the displacements of that
   triangle's nodes (:func:`predict_from_coarser`, exact integer barycentric
   weights, so encoder and decoder agree bit for bit).  A node outside every
   coarser triangle takes the displacement of its nearest coarser node.  Base
   nodes are predicted by their own displacement in the previous frame.
2. **Refinement** by the motion estimator (pyramidal Lucas-Kanade started at
   the prediction, its window restricted to the object as tracked to frame
   t-1, i.e. the finest mesh's area, so contour nodes follow the object and
   not the background).  Where the estimator cannot be trusted (flat window) the
   prediction stands (base level: the least-squares affine motion of the base
   nodes that were tracked).  Then the node takes whichever of no motion, the
   prediction and the estimate matches its window best (smallest SSD; ties go
   to no motion, then to the prediction): on a static background the
   estimator's small noise would otherwise make the mesh predict worse than
   no motion at all.  Positions are rounded to quarter pixels and
   clipped to the frame.  Two settings (``_C2F``, measured in docs/video.md)
   make the hierarchy pay: each level's LK window is scaled to its node
   spacing (a coarse node stands for a larger patch), and a finer node's
   choice adds ``lam`` times the bits of its residual against the prediction
   to the SSD (it leaves the coarser mesh's motion only where that pays).
3. **No fold-over** (:func:`correct_fold_overs`): every triangle of this and
   the coarser levels must keep a strictly positive orientation (exact
   integer determinant).  While some triangle is not, the displacement of its
   offending node (of its nodes that moved, new ones first, the one that
   deviates most from the other two) is bisected towards the frame's common
   motion (the median displacement: a translation keeps every orientation),
   and, if that does not suffice, towards zero motion (frame t-1 is valid).
   Every halving strictly shrinks an integer distance, so this ends, with
   every triangle of every level counter-clockwise.  The triangles that needed it
   are counted (``fold_overs``).

The topology (every level's simplices) never changes over time.

``motion="single"`` (:func:`track_step`) is the reference without the
hierarchy: every node estimated on its own from its previous displacement,
15 x 15 windows, then one fold-over correction over every level.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hdmesh.video import motion as _motion

__all__ = ["QUARTER", "new_nodes_per_level", "point_rank", "predict_from_coarser", "orientations", "correct_fold_overs",
           "track_step", "MOTIONS"]

#: positions are integers in units of 1 / QUARTER pixel
QUARTER = 4


def new_nodes_per_level(hierarchy) -> list[np.ndarray]:
    """For each level k, the global ids of its nodes that level k+1 lacks (the base: all its nodes),
    in :func:`point_rank` order (the order the motion codec codes them in)."""
    rank = point_rank(hierarchy.points)
    out = []
    n_levels = hierarchy.n_levels
    for k in range(n_levels):
        ids = hierarchy.levels[k].node_ids
        if k < n_levels - 1:
            ids = ids[~np.isin(ids, hierarchy.levels[k + 1].node_ids)]
        ids = np.asarray(ids, dtype=np.int64)
        out.append(ids[np.argsort(rank[ids], kind="stable")])
    return out


@njit(cache=True)
def _tri_grid(q, tris, cell):
    """Bucket the triangles by the grid cells their bounding boxes overlap (rows in increasing order)."""
    m = tris.shape[0]
    x0 = q[tris[0, 0], 0]
    y0 = q[tris[0, 0], 1]
    x1 = x0
    y1 = y0
    for t in range(m):
        for v in range(3):
            x0 = min(x0, q[tris[t, v], 0])
            y0 = min(y0, q[tris[t, v], 1])
            x1 = max(x1, q[tris[t, v], 0])
            y1 = max(y1, q[tris[t, v], 1])
    nx = (x1 - x0) // cell + 1
    ny = (y1 - y0) // cell + 1
    count = np.zeros(nx * ny + 1, dtype=np.int64)
    for pass_ in range(2):
        if pass_ == 1:
            for c in range(1, nx * ny + 1):
                count[c] += count[c - 1]
            items = np.empty(count[nx * ny], dtype=np.int64)
            fill = count[:-1].copy()
        for t in range(m):
            a, b, c = tris[t, 0], tris[t, 1], tris[t, 2]
            cx0 = (min(q[a, 0], q[b, 0], q[c, 0]) - x0) // cell
            cx1 = (max(q[a, 0], q[b, 0], q[c, 0]) - x0) // cell
            cy0 = (min(q[a, 1], q[b, 1], q[c, 1]) - y0) // cell
            cy1 = (max(q[a, 1], q[b, 1], q[c, 1]) - y0) // cell
            for gy in range(cy0, cy1 + 1):
                for gx in range(cx0, cx1 + 1):
                    if pass_ == 0:
                        count[gy * nx + gx + 1] += 1
                    else:
                        items[fill[gy * nx + gx]] = t
                        fill[gy * nx + gx] += 1
    return x0, y0, nx, ny, count, items


@njit(cache=True)
def _predict(qprev, disp, tris, coarse_ids, rank, targets, cell, out):
    x0, y0, nx, ny, start, items = _tri_grid(qprev, tris, cell)
    for j in range(targets.shape[0]):
        n = targets[j]
        px = qprev[n, 0]
        py = qprev[n, 1]
        found = False
        gx = (px - x0) // cell
        gy = (py - y0) // cell
        if 0 <= gx < nx and 0 <= gy < ny:
            g = gy * nx + gx
            for it in range(start[g], start[g + 1]):
                t = items[it]
                a, b, c = tris[t, 0], tris[t, 1], tris[t, 2]
                ax, ay = qprev[a, 0], qprev[a, 1]
                bx, by = qprev[b, 0], qprev[b, 1]
                cx, cy = qprev[c, 0], qprev[c, 1]
                wa = (bx - px) * (cy - py) - (by - py) * (cx - px)
                if wa < 0:
                    continue
                wb = (cx - px) * (ay - py) - (cy - py) * (ax - px)
                if wb < 0:
                    continue
                wc = (ax - px) * (by - py) - (ay - py) * (bx - px)
                if wc < 0:
                    continue
                den = wa + wb + wc
                if den <= 0:
                    continue
                for d in range(2):
                    num = wa * disp[a, d] + wb * disp[b, d] + wc * disp[c, d]
                    out[j, d] = (2 * num + den) // (2 * den)  # round half up, exact
                found = True
                break
        if not found:
            best = -1
            bestd = 0
            for i in range(coarse_ids.shape[0]):
                m = coarse_ids[i]
                dx = qprev[m, 0] - px
                dy = qprev[m, 1] - py
                dd = dx * dx + dy * dy
                if best < 0 or dd < bestd or (dd == bestd and rank[m] < rank[best]):
                    best = m
                    bestd = dd
            out[j, 0] = disp[best, 0]
            out[j, 1] = disp[best, 1]


def point_rank(points) -> np.ndarray:
    """Rank (N,) int64 of each node in the lexicographic (x, y) order of ``points``.

    Node ids are a numbering, not data (a stream decoder may number nodes
    otherwise); everything the motion codec orders or breaks ties by uses this
    rank of the frame-0 positions, which any decoder can rebuild.
    """
    pts = np.asarray(points, dtype=np.int64)
    order = np.lexsort((pts[:, 1], pts[:, 0]))
    rank = np.empty(len(pts), dtype=np.int64)
    rank[order] = np.arange(len(pts), dtype=np.int64)
    return rank


def predict_from_coarser(qprev, disp, coarse_level, targets, rank=None):
    """Exact piecewise-affine prediction of ``targets``' displacements from a coarser level.

    Parameters
    ----------
    qprev : ndarray of shape (N, 2), int64
        All node positions at frame t-1 (quarter pixels).
    disp : ndarray of shape (N, 2), int64
        Displacements t-1 -> t; only the coarser level's nodes are read.
    coarse_level : :class:`hdmesh.Level`
        The coarser level (its CCW simplices, global ids).
    targets : ndarray of shape (n,), int64
        Global ids of the nodes to predict.
    rank : ndarray of shape (N,), int64, optional
        Tie-break order for the nearest-node fallback (:func:`point_rank`;
        default: node id).

    Returns
    -------
    ndarray of shape (n, 2), int64
        ``round(sum_i w_i d_i / sum_i w_i)`` with the exact integer barycentric
        weights ``w_i`` of the first (lowest row) coarser triangle that holds
        the node, or the displacement of the nearest coarser node (lowest rank
        on ties) when none holds it.  Which holding triangle is used does not
        matter: on a shared edge both give the same exact rational value.

    Examples
    --------
    >>> from hdmesh.mesh import Level
    >>> lv = Level(1, [0, 1, 2], [[0, 1, 2]], [True, True, True])
    >>> q = np.array([[0, 0], [8, 0], [0, 8], [2, 2]])
    >>> d = np.array([[4, 0], [8, 0], [4, 4], [0, 0]])
    >>> predict_from_coarser(q, d, lv, np.array([3])).tolist()
    [[5, 1]]
    """
    targets = np.ascontiguousarray(targets, dtype=np.int64)
    out = np.zeros((len(targets), 2), dtype=np.int64)
    if rank is None:
        rank = np.arange(len(qprev), dtype=np.int64)
    tris = np.ascontiguousarray(coarse_level.simplices, dtype=np.int64)
    if len(targets) and len(tris):
        qprev = np.ascontiguousarray(qprev, dtype=np.int64)
        span = qprev[coarse_level.node_ids].max(axis=0) - qprev[coarse_level.node_ids].min(axis=0) + 1
        cell = max(1, int(2 * np.sqrt(float(span[0]) * float(span[1]) / len(tris))))  # ~ 2 triangle sizes
        _predict(qprev, np.ascontiguousarray(disp, dtype=np.int64), tris,
                 np.ascontiguousarray(coarse_level.node_ids, dtype=np.int64),
                 np.ascontiguousarray(rank, dtype=np.int64), targets, cell, out)
    elif len(targets):
        raise ValueError("predict_from_coarser: the coarser level has no triangle")
    return out


def orientations(q, simplices) -> np.ndarray:
    """Exact ``det[b - a, c - a]`` (int64) of each triangle at integer positions ``q`` (> 0: CCW)."""
    s = np.asarray(simplices, dtype=np.int64).reshape(-1, 3)
    q = np.asarray(q, dtype=np.int64)
    a, b, c = q[s[:, 0]], q[s[:, 1]], q[s[:, 2]]
    return (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])


@njit(cache=True)
def _correct(qprev, disp, tris, is_new, rank, target, folded, touched, max_rounds):
    mark = np.zeros(qprev.shape[0], dtype=np.bool_)
    for _ in range(max_rounds):
        any_bad = False
        for t in range(tris.shape[0]):
            a, b, c = tris[t, 0], tris[t, 1], tris[t, 2]
            ax = qprev[a, 0] + disp[a, 0]
            ay = qprev[a, 1] + disp[a, 1]
            bx = qprev[b, 0] + disp[b, 0]
            by = qprev[b, 1] + disp[b, 1]
            cx = qprev[c, 0] + disp[c, 0]
            cy = qprev[c, 1] + disp[c, 1]
            if (bx - ax) * (cy - ay) - (by - ay) * (cx - ax) > 0:
                continue
            any_bad = True
            folded[t] = True
            # the offender: among the vertices that may move (new ones first), the one whose displacement
            # deviates most from the mean of the other two (exact: |2 d_i - d_j - d_k|_1; ties by rank)
            best = -1
            best_dev = -1
            for pref in range(2):
                for v_i in range(3):
                    v = tris[t, v_i]
                    if disp[v, 0] == target[v, 0] and disp[v, 1] == target[v, 1]:
                        continue
                    if pref == 0 and not is_new[v]:
                        continue
                    o1 = tris[t, (v_i + 1) % 3]
                    o2 = tris[t, (v_i + 2) % 3]
                    dev = (abs(2 * disp[v, 0] - disp[o1, 0] - disp[o2, 0])
                           + abs(2 * disp[v, 1] - disp[o1, 1] - disp[o2, 1]))
                    if dev > best_dev or (dev == best_dev and rank[v] < rank[best]):
                        best = v
                        best_dev = dev
                if best >= 0:
                    break
            if best >= 0:
                mark[best] = True
        if not any_bad:
            return True
        progress = False
        for v in range(qprev.shape[0]):
            if mark[v]:
                # halve the distance to the target (integer, towards it): strictly shrinks a nonzero distance
                disp[v, 0] = target[v, 0] + int((disp[v, 0] - target[v, 0]) / 2)
                disp[v, 1] = target[v, 1] + int((disp[v, 1] - target[v, 1]) / 2)
                mark[v] = False
                touched[v] = True
                progress = True
        if not progress:  # every vertex of every folded triangle sits on its target
            return False
    return False


def correct_fold_overs(qprev, disp, simplices, is_new, rank=None, translation=None, shape=None):
    """Damp displacements in place until every triangle of ``simplices`` is CCW at ``qprev + disp``.

    In each round, every triangle that is not CCW damps one vertex, its
    *offender*: of its vertices that can still move, preferring those
    ``is_new``, the one whose displacement deviates most from the mean of the
    other two (exact ``|2 d_i - d_j - d_k|_1``; ties: lowest ``rank``, default
    node id).  Damping halves the distance of its displacement to a target:

    1. first to ``translation`` (an integer (2,) vector, the common motion of
       the frame, e.g. the median displacement): a triangle whose three nodes
       all move by one translation keeps its orientation, so a folded sliver
       ends up moving with the object instead of stopping dead (nodes that
       this would carry out of the ``shape`` (H, W) frame aim at zero instead);
    2. then, for whatever is still folded, to zero motion: frame t-1 is valid,
       so this always ends with every triangle CCW.

    Every round strictly shrinks an integer distance, so both stages end.
    ``qprev`` must be valid.  Returns ``(folded, touched)``: the triangles that
    were not CCW at some point (bool per row) and the nodes whose displacement
    was damped (bool per node).
    """
    tris = np.ascontiguousarray(simplices, dtype=np.int64).reshape(-1, 3)
    q = np.ascontiguousarray(qprev, dtype=np.int64)
    n = len(q)
    if rank is None:
        rank = np.arange(n, dtype=np.int64)
    rank = np.ascontiguousarray(rank, dtype=np.int64)
    is_new = np.ascontiguousarray(is_new, dtype=np.bool_)
    folded = np.zeros(len(tris), dtype=np.bool_)
    touched = np.zeros(n, dtype=np.bool_)
    zero = np.zeros((n, 2), dtype=np.int64)
    if translation is not None and np.any(translation):
        target = np.repeat(np.asarray(translation, dtype=np.int64).reshape(1, 2), n, axis=0)
        if shape is not None:
            h, w = shape
            moved = q + target
            out = ((moved[:, 0] < 0) | (moved[:, 0] > QUARTER * (w - 1))
                   | (moved[:, 1] < 0) | (moved[:, 1] > QUARTER * (h - 1)))
            target[out] = 0
        if _correct(q, disp, tris, is_new, rank, target, folded, touched, 1_000_000):
            return folded, touched
    if not _correct(q, disp, tris, is_new, rank, zero, folded, touched, 1_000_000):
        # cannot happen for a valid qprev (each round shrinks an integer displacement, zero is valid)
        raise RuntimeError("fold-over correction did not converge: the previous frame's mesh is folded")
    return folded, touched


def _affine_fallback(points, flow, ok):
    """Least-squares affine motion of the tracked points, evaluated at all points."""
    if np.count_nonzero(ok) >= 3:
        design = np.column_stack([points[ok], np.ones(np.count_nonzero(ok))])
        if np.linalg.matrix_rank(design) == 3:
            sol, *_ = np.linalg.lstsq(design, flow[ok], rcond=None)
            return np.column_stack([points, np.ones(len(points))]) @ sol
    if np.any(ok):
        return np.repeat(np.median(flow[ok], axis=0)[None, :], len(points), axis=0)
    return np.zeros_like(flow)


#: how node motion is estimated: each finer level predicted by the coarser one, or every node on its own
MOTIONS = ("coarse-to-fine", "single")


#: coarse-to-fine settings, chosen by measurement (docs/video.md, docs/scripts/video_hierarchy.py):
#: ``radius_frac`` -- each level's LK window half-size is this fraction of the level's node spacing
#: (``sqrt(area / nodes)`` at frame 0), clipped to 7 .. ``max_radius`` pixels: a coarse node stands for a
#: larger patch, so it is estimated on a larger patch; ``lam`` -- a finer node takes the candidate of smallest
#: ``SSD + lam * bits``, the bits being those of its residual against the coarse prediction (what the motion
#: codec codes), so that it departs from the coarser mesh's motion only where that pays for itself.
#: 0 / 7 / 0 give the plain coarse-to-fine tracker (fixed 15 x 15 windows, smallest SSD).
_C2F = {"radius_frac": 0.5, "max_radius": 10, "lam": 80.0}

#: single level's windows: False (15 x 15 for every node, the reference) or True (each node's window that of the
#: coarsest level it belongs to, by ``_C2F``'s rule): the ablation that separates the scaled windows from the
#: coarse prediction (docs/scripts/video_hierarchy.py)
_SINGLE = {"scaled_windows": False}


def _residual_bits(r):
    """Approximate coded bits (n,) of quarter-pixel residuals ``r`` (n, 2) (docs/stream_motion.md: a zero flag,
    then a sign, and Exp-Golomb of |r| >= 1: 2 e + 1 bits, e = floor(log2 |r|))."""
    a = np.abs(np.asarray(r, dtype=np.int64))
    e = np.floor(np.log2(np.maximum(a, 1))).astype(np.int64)
    return np.where(a == 0, 1, 3 + 2 * e).sum(axis=-1)


def _estimate_nodes(ids, pred, *, base, refine, fprev, qprev, pyr_prev, pyr_cur, shape, estimator, support,
                    radius=7, lam=0.0):
    """Estimate, check and quantize the motion of the nodes ``ids`` from their predicted displacements
    ``pred`` (quarter pixels): step 2 of the module docstring, with an LK window of half-size ``radius`` (an
    int, or one per node) and the rate weight ``lam`` of the candidate choice (0: smallest SSD).  Returns
    (target positions in pixels, quantized displacements)."""
    h, w = shape
    pts = fprev[ids]
    init = pred / QUARTER
    radii = np.broadcast_to(np.asarray(radius, dtype=np.int64), (len(ids),))
    flow = np.zeros_like(pts)
    ok = np.zeros(len(ids), dtype=bool)
    for r in np.unique(radii):  # one estimator call per window size (each node is estimated alone)
        sel = radii == r
        flow[sel], ok[sel] = _motion.estimate(pyr_prev, pyr_cur, pts[sel], init[sel], method=estimator,
                                              refine=refine, support=support, radius=int(r))
    bad = ~ok | ~np.all(np.isfinite(flow), axis=1)
    if np.any(bad):
        if base:
            flow[bad] = _affine_fallback(pts, flow, ~bad)[bad]
        else:
            flow[bad] = init[bad]
    # keep the estimate only where it matches better than the prediction and than no motion (with ``lam``:
    # better by more than its extra bits cost; ties go to the earlier candidate)
    cands = np.stack([np.zeros_like(flow), init, flow], axis=1)
    ssd = _motion.window_ssd(pyr_prev, pyr_cur, pts, cands, support=support)
    if lam > 0:
        qc = np.rint((pts[:, None, :] + cands) * QUARTER).astype(np.int64) - qprev[ids][:, None, :]
        ssd = ssd + lam * _residual_bits(qc - pred[:, None, :])
    flow = cands[np.arange(len(ids)), np.argmin(ssd, axis=1)]
    target = pts + flow
    target[:, 0] = np.clip(target[:, 0], 0.0, w - 1.0)
    target[:, 1] = np.clip(target[:, 1], 0.0, h - 1.0)
    return target, np.rint(target * QUARTER).astype(np.int64) - qprev[ids]


def track_step(hierarchy, new_ids, level_tris, qprev, dprev, pyr_prev, pyr_cur, shape, *, estimator="lk",
               support=None, fprev=None, motion="coarse-to-fine"):
    """Move every node from frame t-1 to frame t (see the module docstring).

    Parameters
    ----------
    new_ids : list of ndarray
        :func:`new_nodes_per_level` of ``hierarchy``.
    level_tris : list of ndarray
        For each level k, the simplices of levels k .. L-1 stacked (checked for fold-over).
    qprev : ndarray of shape (N, 2), int64
        Positions at t-1 (quarter pixels), every level valid.
    dprev : ndarray of shape (N, 2), int64
        Displacements t-2 -> t-1 (zeros for t = 1).
    shape : (H, W)
    support : ndarray of shape (H, W), bool, optional
        The object at t-1 (the finest mesh's area): LK windows count only its pixels.
    fprev : ndarray of shape (N, 2), float64, optional
        The tracker's own sub-quarter-pixel positions at t-1 (default ``qprev / 4``).
        The estimator starts from them so that rounding to quarter pixels does
        not accumulate from frame to frame (a uniform motion of 1.2 px/frame
        would otherwise drift by 0.05 px every frame); what is measured, coded
        and decoded is ``qprev + disp`` alone.
    motion : {"coarse-to-fine", "single"}
        ``"coarse-to-fine"`` (the module docstring): level by level from the base, each finer level's new
        nodes predicted by the coarser level's motion and refined with the estimator's short range.
        ``"single"``: every node at once as if the hierarchy were its finest level alone (predicted by its
        own previous displacement, the estimator's full range, the base's affine fallback), then one
        fold-over correction over every level's triangles: the like-for-like reference the hierarchy is
        measured against (docs/video.md).

    Returns
    -------
    disp : ndarray of shape (N, 2), int64
        Displacements t-1 -> t (``qprev + disp`` is every level valid).
    fnew : ndarray of shape (N, 2), float64
        The tracker's positions at t (within 1/8 pixel of ``(qprev + disp) / 4``).
    fold_overs : int
        Triangles that the raw estimate folded and that were corrected, counted
        once per level they were checked at (a coarser triangle folded by the
        damping of its nodes counts again).
    corrected : int
        Nodes whose displacement was damped.
    """
    if motion not in MOTIONS:
        from hdmesh.errors import OptionError

        raise OptionError(f"motion must be one of {', '.join(MOTIONS)}, got {motion!r}")
    n_levels = hierarchy.n_levels
    n = len(qprev)
    rank = point_rank(hierarchy.points)
    if fprev is None:
        fprev = qprev / QUARTER
    disp = np.zeros((n, 2), dtype=np.int64)
    fnew = np.array(fprev, dtype=np.float64, copy=True)
    fold_overs = 0
    corrected = np.zeros(n, dtype=bool)
    common_kw = dict(fprev=fprev, qprev=qprev, pyr_prev=pyr_prev, pyr_cur=pyr_cur, shape=shape,
                     estimator=estimator, support=support)
    spacing = [float(np.sqrt(np.abs(orientations(hierarchy.points, lv.simplices)).sum() / 2.0 / max(lv.n_nodes, 1)))
               for lv in hierarchy.levels]
    radius = [int(min(max(7, round(_C2F["radius_frac"] * sp)), _C2F["max_radius"])) for sp in spacing]
    if motion == "single":
        # one batch of every node, in a fixed order (the codec's: levels from the base, then rank); each node
        # is estimated alone, the fold-over correction breaks ties by rank
        batches = [(np.concatenate(new_ids[::-1]), 0, True)]
    else:
        batches = [(new_ids[k], k, k == n_levels - 1) for k in range(n_levels - 1, -1, -1)]
    for ids, k, base in batches:
        if len(ids) == 0:
            continue
        if base:
            pred = dprev[ids]
        else:
            pred = predict_from_coarser(qprev, disp, hierarchy.levels[k + 1], ids, rank)
        kw = {}
        if motion == "coarse-to-fine":
            kw["radius"] = radius[k]
            if not base:
                kw["lam"] = float(_C2F["lam"])
        elif _SINGLE["scaled_windows"]:
            kw["radius"] = np.concatenate([np.full(len(new_ids[j]), radius[j]) for j in range(n_levels - 1, -1, -1)])
        fnew[ids], disp[ids] = _estimate_nodes(ids, pred, base=base, refine=not base, **kw, **common_kw)
        is_new = np.zeros(n, dtype=bool)
        is_new[ids] = True
        known = np.concatenate([new_ids[j] for j in range(k, n_levels)])
        common = np.rint(np.median(disp[known], axis=0)).astype(np.int64)
        folded, touched = correct_fold_overs(qprev, disp, level_tris[k], is_new, rank, common, shape)
        fold_overs += int(np.count_nonzero(folded))
        corrected |= touched
    # a damped node restarts from its coded position
    fnew[corrected] = (qprev[corrected] + disp[corrected]) / QUARTER
    return disp, fnew, fold_overs, int(np.count_nonzero(corrected))
