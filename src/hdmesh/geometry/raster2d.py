"""Triangles onto the pixel grid (numba): which pixel centres a triangle covers, with what weights.

Shared by the mesh-based motion compensation (:mod:`hdmesh.video.warp`) and the piecewise-linear image
approximation of a 2D level (:mod:`hdmesh.image2d.approximation`).  Float arithmetic: these decide which
pixels are drawn, never mesh topology.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def tri_box(p, a, b, c, h, w):
    """Twice the signed area of triangle (a, b, c) at points ``p`` and its pixel box clipped to (h, w)."""
    ax, ay = p[a, 0], p[a, 1]
    bx, by = p[b, 0], p[b, 1]
    cx, cy = p[c, 0], p[c, 1]
    det = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    x_lo = max(int(np.ceil(min(ax, bx, cx))), 0)
    x_hi = min(int(np.floor(max(ax, bx, cx))), w - 1)
    y_lo = max(int(np.ceil(min(ay, by, cy))), 0)
    y_hi = min(int(np.floor(max(ay, by, cy))), h - 1)
    return det, x_lo, x_hi, y_lo, y_hi


@njit(cache=True, inline="always")
def tri_weights(p, a, b, c, det, x, y):
    """Whether pixel centre (x, y) is in the triangle (edges included, a relative tolerance of 1e-9),
    and its barycentric weights scaled by ``|det|``."""
    ax, ay = p[a, 0], p[a, 1]
    bx, by = p[b, 0], p[b, 1]
    cx, cy = p[c, 0], p[c, 1]
    tol = -1e-9 * abs(det)
    wa = (bx - x) * (cy - y) - (by - y) * (cx - x)
    wb = (cx - x) * (ay - y) - (cy - y) * (ax - x)
    wc = (ax - x) * (by - y) - (ay - y) * (bx - x)
    if det < 0.0:
        wa, wb, wc = -wa, -wb, -wc
    return wa >= tol and wb >= tol and wc >= tol, wa, wb, wc


@njit(cache=True)
def barycentric_fill(p, tris, values, out, covered, owner):
    """Interpolate per-point ``values`` (n, c) linearly over triangles.

    For each triangle of ``tris`` (m, 3) at the points ``p`` (n, 2) (x, y), in order, every pixel centre it
    covers that ``covered`` (H, W) does not mark yet gets ``out[y, x, :]`` (H, W, c) = the barycentric
    combination of its corners' values, ``covered`` set and ``owner[y, x] = t`` (a pixel on a shared edge
    goes to the first triangle; both give the same value there).
    """
    h, w = covered.shape
    for t in range(tris.shape[0]):
        a, b, c = tris[t, 0], tris[t, 1], tris[t, 2]
        det, x_lo, x_hi, y_lo, y_hi = tri_box(p, a, b, c, h, w)
        if det == 0.0:
            continue
        for y in range(y_lo, y_hi + 1):
            for x in range(x_lo, x_hi + 1):
                if covered[y, x]:
                    continue
                inside, wa, wb, wc = tri_weights(p, a, b, c, det, x, y)
                if not inside:
                    continue
                s = wa + wb + wc
                la, lb, lc = wa / s, wb / s, wc / s
                for ch in range(values.shape[1]):
                    out[y, x, ch] = la * values[a, ch] + lb * values[b, ch] + lc * values[c, ch]
                covered[y, x] = True
                owner[y, x] = t
