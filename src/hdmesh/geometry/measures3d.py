"""Float measures of tetrahedra (numba loops): volumes, radius ratio 3r/R, face angle deviation, solid angles.

They never decide topology; the 3D hierarchy and :mod:`hdmesh.quality` report them.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _sub(p, i, j):
    return p[i, 0] - p[j, 0], p[i, 1] - p[j, 1], p[i, 2] - p[j, 2]


@njit(cache=True, inline="always")
def _cross(u0, u1, u2, v0, v1, v2):
    return u1 * v2 - u2 * v1, u2 * v0 - u0 * v2, u0 * v1 - u1 * v0


@njit(cache=True)
def vertex_volumes(pts, tets, n):
    """Sum of |volume| of the tets at each vertex."""
    out = np.zeros(n)
    for t in range(tets.shape[0]):
        a = tets[t, 0]
        b0, b1, b2 = _sub(pts, tets[t, 1], a)
        c0, c1, c2 = _sub(pts, tets[t, 2], a)
        d0, d1, d2 = _sub(pts, tets[t, 3], a)
        x0, x1, x2 = _cross(c0, c1, c2, d0, d1, d2)
        vol = abs(b0 * x0 + b1 * x1 + b2 * x2) / 6.0
        for i in range(4):
            out[tets[t, i]] += vol
    return out


@njit(cache=True)
def radius_ratio(pts, tets):
    """3 r / R per tet (float64, 0 for a flat one)."""
    m = tets.shape[0]
    out = np.empty(m)
    for t in range(m):
        a = tets[t, 0]
        b0, b1, b2 = _sub(pts, tets[t, 1], a)
        c0, c1, c2 = _sub(pts, tets[t, 2], a)
        d0, d1, d2 = _sub(pts, tets[t, 3], a)
        x0, x1, x2 = _cross(c0, c1, c2, d0, d1, d2)
        y0, y1, y2 = _cross(d0, d1, d2, b0, b1, b2)
        z0, z1, z2 = _cross(b0, b1, b2, c0, c1, c2)
        det = b0 * x0 + b1 * x1 + b2 * x2
        if det == 0:
            out[t] = 0.0
            continue
        bb = b0 * b0 + b1 * b1 + b2 * b2
        cc = c0 * c0 + c1 * c1 + c2 * c2
        dd = d0 * d0 + d1 * d1 + d2 * d2
        n0 = bb * x0 + cc * y0 + dd * z0
        n1 = bb * x1 + cc * y1 + dd * z1
        n2 = bb * x2 + cc * y2 + dd * z2
        big_r = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2) / (2 * abs(det))
        w0, w1, w2 = _cross(c0 - b0, c1 - b1, c2 - b2, d0 - b0, d1 - b1, d2 - b2)
        area = 0.5 * (math.sqrt(x0 * x0 + x1 * x1 + x2 * x2) + math.sqrt(y0 * y0 + y1 * y1 + y2 * y2)
                      + math.sqrt(z0 * z0 + z1 * z1 + z2 * z2) + math.sqrt(w0 * w0 + w1 * w1 + w2 * w2))
        r = 0.5 * abs(det) / area
        q = 3 * r / big_r
        out[t] = min(max(q, 0.0), 1.0)
    return out


@njit(cache=True)
def angle_deviation(pts, tris):
    """|angle - 60| (degrees) at each corner of each triangle, (t, 3); angle j at vertex j.

    Law of cosines on the squared side lengths (clamped), one acos per corner.
    """
    k = tris.shape[0]
    out = np.empty((k, 3))
    for t in range(k):
        p0, p1, p2 = tris[t, 0], tris[t, 1], tris[t, 2]
        u0, u1, u2 = _sub(pts, p1, p2)
        v0, v1, v2 = _sub(pts, p2, p0)
        w0, w1, w2 = _sub(pts, p0, p1)
        a2 = u0 * u0 + u1 * u1 + u2 * u2   # opposite vertex 0
        b2 = v0 * v0 + v1 * v1 + v2 * v2   # opposite vertex 1
        c2 = w0 * w0 + w1 * w1 + w2 * w2   # opposite vertex 2
        a, b, c = math.sqrt(a2), math.sqrt(b2), math.sqrt(c2)
        for j in range(3):
            if j == 0:
                num, den = b2 + c2 - a2, 2 * b * c
            elif j == 1:
                num, den = a2 + c2 - b2, 2 * a * c
            else:
                num, den = a2 + b2 - c2, 2 * a * b
            cs = num / den if den > 0 else 1.0
            cs = min(1.0, max(-1.0, cs))
            out[t, j] = abs(math.degrees(math.acos(cs)) - 60.0)
    return out


@njit(cache=True)
def solid_angles(pts, tets):
    """Van Oosterom-Strackee solid angle of each tet at each vertex, (m, 4)."""
    m = tets.shape[0]
    out = np.empty((m, 4))
    for t in range(m):
        for i in range(4):
            o = tets[t, i]
            j0 = tets[t, (i + 1) % 4]
            j1 = tets[t, (i + 2) % 4]
            j2 = tets[t, (i + 3) % 4]
            a0, a1, a2 = _sub(pts, j0, o)
            b0, b1, b2 = _sub(pts, j1, o)
            c0, c1, c2 = _sub(pts, j2, o)
            la = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
            lb = math.sqrt(b0 * b0 + b1 * b1 + b2 * b2)
            lc = math.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
            x0, x1, x2 = _cross(b0, b1, b2, c0, c1, c2)
            num = abs(a0 * x0 + a1 * x1 + a2 * x2)
            ab = a0 * b0 + a1 * b1 + a2 * b2
            ac = a0 * c0 + a1 * c1 + a2 * c2
            bc = b0 * c0 + b1 * c1 + b2 * c2
            den = la * lb * lc + ab * lc + ac * lb + bc * la
            out[t, i] = 2.0 * math.atan2(num, den)
    return out
