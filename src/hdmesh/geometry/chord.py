"""The chord test of paper section 2.2 on a closed polygon (numba loops).

A chord from an initial node to a chord node; every node between them whose distance to the chord
is below ``dmax`` is removable, the farthest one at or above it is kept and starts the next chord.
Shared by the 2D node selection (contour simplification) and the 2D hierarchy (boundary removal).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def _seg_dist(px, py, ax, ay, bx, by):
    dx = bx - ax
    dy = by - ay
    l2 = dx * dx + dy * dy
    if l2 == 0.0:
        return np.sqrt((px - ax) ** 2 + (py - ay) ** 2)
    t = ((px - ax) * dx + (py - ay) * dy) / l2
    if t < 0.0:
        t = 0.0
    elif t > 1.0:
        t = 1.0
    qx = ax + t * dx - px
    qy = ay + t * dy - py
    return np.sqrt(qx * qx + qy * qy)


@njit(cache=True)
def chord_removable(xy, dmax, max_len):
    """Section 2.2 on one closed loop ``xy`` (n, 2): which nodes become removable.

    Node 0 is the initial node.  A chord runs from the initial node ``i`` to
    the chord node ``j`` (first ``i + 2``); if every node strictly between is
    at distance ``< dmax`` from the chord (segment distance), ``j`` advances;
    otherwise the in-between node of largest distance (the first one on a
    tie) is retained, the nodes between it and ``i`` become removable, and it
    is the next initial node.  The loop closes at node ``n`` = node 0.
    ``max_len`` (> 0) additionally retains ``j - 1`` when the chord would be
    longer than it (used for the initial node selection only; ``inf`` off);
    the loop edges left are then at most ``max_length + 2 dmax`` long.
    """
    n = xy.shape[0]
    rem = np.zeros(n, dtype=np.bool_)
    if n < 4:
        return rem
    ml2 = max_len * max_len
    i = 0
    j = 2
    while j <= n:
        ax = float(xy[i, 0]); ay = float(xy[i, 1])
        jj = j % n
        bx = float(xy[jj, 0]); by = float(xy[jj, 1])
        if (bx - ax) ** 2 + (by - ay) ** 2 > ml2:
            for k in range(i + 1, j - 1):
                rem[k] = True
            i = j - 1
            j = i + 2
            continue
        best = -1.0
        m = -1
        for k in range(i + 1, j):
            d = _seg_dist(float(xy[k, 0]), float(xy[k, 1]), ax, ay, bx, by)
            if d > best:
                best = d
                m = k
        if best >= dmax:
            for k in range(i + 1, m):
                rem[k] = True
            i = m
            j = m + 2
        else:
            j += 1
    for k in range(i + 1, n):
        rem[k] = True
    return rem


@njit(cache=True)
def chord_distances(xy):
    """Distance of every loop node to the chord between its two loop neighbours (float64 (n,))."""
    n = xy.shape[0]
    out = np.zeros(n, dtype=np.float64)
    for k in range(n):
        a = (k - 1) % n
        b = (k + 1) % n
        out[k] = _seg_dist(float(xy[k, 0]), float(xy[k, 1]), float(xy[a, 0]), float(xy[a, 1]),
                           float(xy[b, 0]), float(xy[b, 1]))
    return out
