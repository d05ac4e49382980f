"""A uniform grid of points for spacing and empty-triangle queries (numba loops).

Shared by the 2D node selection (minimum spacing) and the level rebuilders (a triangle is empty of
the remaining nodes).
"""

from __future__ import annotations

import numpy as np
from numba import njit


class PointGrid:
    """A uniform bucket grid over integer points for small-window queries."""

    def __init__(self, points, cell: int):
        pts = np.ascontiguousarray(points, dtype=np.int64)
        self.points = pts
        self.cell = max(1, int(cell))
        if len(pts):
            self.x0, self.y0 = int(pts[:, 0].min()), int(pts[:, 1].min())
            self.nx = int((pts[:, 0].max() - self.x0) // self.cell) + 1
            self.ny = int((pts[:, 1].max() - self.y0) // self.cell) + 1
        else:
            self.x0 = self.y0 = 0
            self.nx = self.ny = 1
        cx = (pts[:, 0] - self.x0) // self.cell
        cy = (pts[:, 1] - self.y0) // self.cell
        cid = cy * self.nx + cx
        # a counting sort: argsort(cid, kind="stable") and its bucket starts, in O(n + cells)
        self.order, self.start = _bucket_order(np.ascontiguousarray(cid, dtype=np.int64), self.nx * self.ny)

    def args(self):
        return (self.points, self.order, self.start, self.x0, self.y0, self.nx, self.ny, self.cell)


@njit(cache=True)
def _bucket_order(cid, ncell):
    """Stable order of the points by cell id and each cell's first position (``ncell + 1`` starts)."""
    start = np.zeros(ncell + 1, dtype=np.int64)
    for i in range(cid.shape[0]):
        start[cid[i] + 1] += 1
    for c in range(ncell):
        start[c + 1] += start[c]
    fill = start[:ncell].copy()
    order = np.empty(cid.shape[0], dtype=np.int64)
    for i in range(cid.shape[0]):
        c = cid[i]
        order[fill[c]] = i
        fill[c] += 1
    return order, start


@njit(cache=True)
def _orient(ax, ay, bx, by, cx, cy):
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


@njit(cache=True)
def triangle_is_empty(u, v, w, alive, points, order, start, x0, y0, nx, ny, cell):
    """True when no alive point other than u, v, w lies in the *closed* triangle u-v-w.

    A degenerate (collinear) triangle is the segment hull of its corners.
    """
    ux, uy = points[u, 0], points[u, 1]
    vx, vy = points[v, 0], points[v, 1]
    wx, wy = points[w, 0], points[w, 1]
    s = _orient(ux, uy, vx, vy, wx, wy)
    lox = min(ux, vx, wx); hix = max(ux, vx, wx)
    loy = min(uy, vy, wy); hiy = max(uy, vy, wy)
    c0x = max((lox - x0) // cell, 0); c1x = min((hix - x0) // cell, nx - 1)
    c0y = max((loy - y0) // cell, 0); c1y = min((hiy - y0) // cell, ny - 1)
    for cy in range(c0y, c1y + 1):
        for cx in range(c0x, c1x + 1):
            c = cy * nx + cx
            for t in range(start[c], start[c + 1]):
                p = order[t]
                if p == u or p == v or p == w or not alive[p]:
                    continue
                px = points[p, 0]; py = points[p, 1]
                if px < lox or px > hix or py < loy or py > hiy:
                    continue
                if s == 0:
                    if _orient(ux, uy, wx, wy, px, py) == 0 and _orient(ux, uy, vx, vy, px, py) == 0:
                        return False
                    continue
                o1 = _orient(ux, uy, vx, vy, px, py)
                o2 = _orient(vx, vy, wx, wy, px, py)
                o3 = _orient(wx, wy, ux, uy, px, py)
                if s > 0:
                    if o1 >= 0 and o2 >= 0 and o3 >= 0:
                        return False
                else:
                    if o1 <= 0 and o2 <= 0 and o3 <= 0:
                        return False
    return True


@njit(cache=True)
def select_spaced(cand, fixed, spacing, max_count, width, height):
    """Greedy spaced selection: walk ``cand`` (m, 2) in order, keep a point when no kept or
    ``fixed`` point is closer than ``spacing``; stop after ``max_count``.  Returns kept rows."""
    cell = max(spacing, 1.0)
    nx = int(width / cell) + 2
    ny = int(height / cell) + 2
    head = -np.ones(nx * ny, dtype=np.int64)
    nfix = fixed.shape[0]
    total = nfix + cand.shape[0]
    nxt = -np.ones(total, dtype=np.int64)
    px = np.empty(total, dtype=np.float64)
    py = np.empty(total, dtype=np.float64)
    s2 = spacing * spacing
    cnt = 0
    for i in range(nfix):
        x = float(fixed[i, 0]); y = float(fixed[i, 1])
        c = int(y / cell) * nx + int(x / cell)
        px[cnt] = x; py[cnt] = y
        nxt[cnt] = head[c]; head[c] = cnt
        cnt += 1
    kept = np.empty(cand.shape[0], dtype=np.int64)
    nk = 0
    for i in range(cand.shape[0]):
        if nk >= max_count:
            break
        x = float(cand[i, 0]); y = float(cand[i, 1])
        gx = int(x / cell); gy = int(y / cell)
        ok = True
        for yy in range(max(gy - 1, 0), min(gy + 2, ny)):
            if not ok:
                break
            for xx in range(max(gx - 1, 0), min(gx + 2, nx)):
                q = head[yy * nx + xx]
                while q >= 0:
                    if (px[q] - x) ** 2 + (py[q] - y) ** 2 < s2:
                        ok = False
                        break
                    q = nxt[q]
                if not ok:
                    break
        if ok:
            c = gy * nx + gx
            px[cnt] = x; py[cnt] = y
            nxt[cnt] = head[c]; head[c] = cnt
            cnt += 1
            kept[nk] = i
            nk += 1
    return kept[:nk]


def spacing_offsets(spacing: float) -> np.ndarray:
    """Integer offsets (k, 2) ``(dx, dy)`` with ``dx^2 + dy^2 < spacing^2``: the pixels a node at
    ``spacing`` forbids (the same float test as :func:`select_spaced`)."""
    r = int(np.ceil(spacing))
    d = np.arange(-r, r + 1, dtype=np.int64)
    dx, dy = np.meshgrid(d, d)
    keep = dx.astype(np.float64) ** 2 + dy.astype(np.float64) ** 2 < float(spacing) * float(spacing)
    return np.column_stack([dx[keep], dy[keep]]).astype(np.int64)


@njit(cache=True)
def select_spaced_pixels(cand, fixed, offsets, max_count, width, height):
    """:func:`select_spaced` for pixels and a small spacing: ``cand`` (m,) are raster indices
    ``y * width + x`` of pixels of the ``width x height`` frame, ``fixed`` (k, 2) ``(x, y)`` points
    inside it.  An occupancy raster replaces the bucket lists, so each candidate costs
    ``len(offsets)`` lookups in one compact array (no pointer chasing).  ``offsets`` from
    :func:`spacing_offsets`; the kept positions are those :func:`select_spaced` keeps."""
    r = 0
    for k in range(offsets.shape[0]):
        r = max(r, abs(offsets[k, 0]), abs(offsets[k, 1]))
    ww = width + 2 * r
    occ = np.zeros((height + 2 * r) * ww, dtype=np.bool_)
    rel = np.empty(offsets.shape[0], dtype=np.int64)
    for k in range(offsets.shape[0]):
        rel[k] = offsets[k, 1] * ww + offsets[k, 0]
    for i in range(fixed.shape[0]):
        occ[(fixed[i, 1] + r) * ww + fixed[i, 0] + r] = True
    kept = np.empty(cand.shape[0], dtype=np.int64)
    nk = 0
    for i in range(cand.shape[0]):
        if nk >= max_count:
            break
        y = cand[i] // width
        c = (y + r) * ww + cand[i] - y * width + r
        ok = True
        for k in range(rel.shape[0]):
            if occ[c + rel[k]]:
                ok = False
                break
        if ok:
            occ[c] = True
            kept[nk] = i
            nk += 1
    return kept[:nk]
