"""The triangle coder's encoder side (docs/stream.md 6.5): which coarse triangle holds each new node.

The lowest-index closed triangle, as an owner raster of the coarse box gives it
(:func:`hdmesh.codec.coders.lattice._rasterize`), but through a bucket grid: O(triangles + nodes)
instead of O(area) (tests/test_codec_choice.py compares the two on every lattice point of a box).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hdmesh.codec.coders.lattice import _in_closed_ccw, _tri_box


@njit(cache=True)
def _locate(P, tri, pts, x0, y0, w, h, sh):
    """For each point the lowest-index closed triangle holding it (-1: none), as the owner raster
    of :func:`hdmesh.codec.coders.lattice._rasterize` gives it (the same test: the bounding box and
    :func:`~hdmesh.codec.coders.lattice._col_range`'s orientations), but through a bucket
    grid of cell size ``2**sh`` (a shift, not a division) over the box ``[x0, x0 + w) x [y0, y0 + h)``: each triangle is listed in
    the cells its bounding box meets, in index order, so a point's cell lists every triangle that
    can hold it, lowest first.  O(triangles + points) instead of O(area).  Serial: on this shared
    2-core machine a parallel loop gained little idle (0.033 s against 0.047 s for the 10^5-node
    benchmark's layers) and lost several times that under load."""
    gx = ((w - 1) >> sh) + 1
    gy = ((h - 1) >> sh) + 1
    cnt = np.zeros(gx * gy + 1, dtype=np.int64)
    m = tri.shape[0]
    for t in range(m):
        xmin, xmax, ymin, ymax = _tri_box(P, tri[t, 0], tri[t, 1], tri[t, 2])
        for cx in range((xmin - x0) >> sh, ((xmax - x0) >> sh) + 1):
            for cy in range((ymin - y0) >> sh, ((ymax - y0) >> sh) + 1):
                cnt[cx * gy + cy + 1] += 1
    for c in range(gx * gy):
        cnt[c + 1] += cnt[c]
    fill = cnt[:-1].copy()
    rows = np.empty(cnt[-1], dtype=np.int32)
    for t in range(m):
        xmin, xmax, ymin, ymax = _tri_box(P, tri[t, 0], tri[t, 1], tri[t, 2])
        for cx in range((xmin - x0) >> sh, ((xmax - x0) >> sh) + 1):
            for cy in range((ymin - y0) >> sh, ((ymax - y0) >> sh) + 1):
                rows[fill[cx * gy + cy]] = t
                fill[cx * gy + cy] += 1
    out = np.full(pts.shape[0], -1, dtype=np.int64)
    for k in range(pts.shape[0]):
        px, py = pts[k, 0], pts[k, 1]
        if px < x0 or py < y0 or px >= x0 + w or py >= y0 + h:
            continue
        c = ((px - x0) >> sh) * gy + ((py - y0) >> sh)
        for r in range(cnt[c], cnt[c + 1]):
            t = rows[r]
            t0, t1, t2 = tri[t, 0], tri[t, 1], tri[t, 2]
            xmin, xmax, ymin, ymax = _tri_box(P, t0, t1, t2)
            if px < xmin or px > xmax or py < ymin or py > ymax:
                continue
            # _col_range's test without its divisions
            if _in_closed_ccw(P, tri, t, px, py):
                out[k] = t
                break
    return out


def locate_in_triangles(coarse_q, tri, new_q, box=None) -> np.ndarray:
    """Each new node's coarse triangle for the triangle coder (-1: in none): the lowest-index closed
    triangle holding it (int64 inputs, ``tri`` counter-clockwise; ``box``: ``(lo, hi)`` of ``coarse_q``
    when the caller has it)."""
    if len(new_q) == 0 or len(tri) == 0:
        return np.full(len(new_q), -1, dtype=np.int64)
    lo, hi = (coarse_q.min(axis=0), coarse_q.max(axis=0)) if box is None else box  # box: of coarse_q
    ext = hi - lo + 1
    # cells about 1.5x the node spacing: a typical triangle meets a few cells, a cell lists a few (measured
    # on the 10^5-node benchmark: 1.5x the fastest of 0.7x-3x), rounded to a power of two (shifts, no
    # divisions); the answer does not depend on the cell size
    s = max(1.0, 1.5 * np.sqrt(float(ext[0]) * float(ext[1]) / len(coarse_q)))
    sh = max(0, int(np.round(np.log2(s))))
    return _locate(coarse_q, tri, new_q, int(lo[0]), int(lo[1]), int(ext[0]), int(ext[1]), sh)
