"""Rasterize boundary loops: which pixel centres lie inside the object, which on its boundary.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def raster_inside(seg, height, width):
    """Pixels strictly inside the polygon set ``seg`` (k, 4) ``x1 y1 x2 y2`` (even-odd rule)
    and pixels exactly on it: returns ``(inside, on)`` bool (height, width).

    Exact for integer vertices: a crossing abscissa ``x1 + (y - y1) dx / dy``
    is a rational with denominator <= 2^20, so it is an integer exactly when
    its float value is within 1e-7 of one, and otherwise at least 1e-6 away.
    """
    inside = np.zeros((height, width), dtype=np.bool_)
    on = np.zeros((height, width), dtype=np.bool_)
    counts = np.zeros(height + 1, dtype=np.int64)
    for k in range(seg.shape[0]):
        x1, y1, x2, y2 = seg[k, 0], seg[k, 1], seg[k, 2], seg[k, 3]
        if 0 <= y1 < height and 0 <= x1 < width:
            on[y1, x1] = True
        if y1 == y2:
            if 0 <= y1 < height:
                for x in range(max(min(x1, x2), 0), min(max(x1, x2), width - 1) + 1):
                    on[y1, x] = True
            continue
        lo = min(y1, y2); hi = max(y1, y2)
        for y in range(max(lo, 0), min(hi, height - 1) + 1):
            cx = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
            r = np.floor(cx + 0.5)
            if abs(cx - r) < 1e-7 and 0 <= r < width:
                on[y, int(r)] = True
            if y < hi:  # half-open rule for the crossing count
                counts[y + 1] += 1
    for y in range(height):
        counts[y + 1] += counts[y]
    xs = np.empty(counts[height], dtype=np.float64)
    fill = counts[:height].copy()
    for k in range(seg.shape[0]):
        x1, y1, x2, y2 = seg[k, 0], seg[k, 1], seg[k, 2], seg[k, 3]
        if y1 == y2:
            continue
        lo = min(y1, y2); hi = max(y1, y2)
        for y in range(max(lo, 0), min(hi, height)):
            xs[fill[y]] = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
            fill[y] += 1
    for y in range(height):
        row = np.sort(xs[counts[y]:counts[y + 1]])
        for p in range(0, row.shape[0] - 1, 2):
            a = int(np.ceil(row[p] - 1e-7)); b = int(np.floor(row[p + 1] + 1e-7))
            for x in range(max(a, 0), min(b, width - 1) + 1):
                inside[y, x] = True
    for y in range(height):
        for x in range(width):
            if on[y, x]:
                inside[y, x] = False
    return inside, on
