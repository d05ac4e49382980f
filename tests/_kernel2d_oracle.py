"""Independent oracles for the 2D kernel tests (Python integers and fractions only).

Nothing here calls hdmesh: these are the references the kernel is checked
against.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np


def orient(p, q, r) -> int:
    return (int(q[0]) - int(p[0])) * (int(r[1]) - int(p[1])) - (int(q[1]) - int(p[1])) * (int(r[0]) - int(p[0]))


def _det(m):
    """Exact determinant of a small square matrix (Fraction / int entries), by elimination."""
    m = [[Fraction(v) for v in row] for row in m]
    n = len(m)
    det = Fraction(1)
    for c in range(n):
        piv = next((r for r in range(c, n) if m[r][c] != 0), None)
        if piv is None:
            return Fraction(0)
        if piv != c:
            m[c], m[piv] = m[piv], m[c]
            det = -det
        det *= m[c][c]
        for r in range(c + 1, n):
            f = m[r][c] / m[c][c]
            if f:
                for k in range(c, n):
                    m[r][k] -= f * m[c][k]
    return det


def incircle_det(a, b, c, d) -> int:
    """The 4x4 lifted determinant, rows (x, y, x^2 + y^2, 1): > 0 when d is inside circle(a, b, c) (CCW)."""
    # subtract row d and expand along the column of ones (cofactor +1)
    dx, dy = int(d[0]), int(d[1])
    (ax, ay), (bx, by), (cx, cy) = ((int(p[0]) - dx, int(p[1]) - dy) for p in (a, b, c))
    al, bl, cl = ax * ax + ay * ay, bx * bx + by * by, cx * cx + cy * cy
    return al * (bx * cy - by * cx) - bl * (ax * cy - ay * cx) + cl * (ax * by - ay * bx)


def perturbed_incircle_fraction(a, b, c, d, eps_exp: int = 1) -> int:
    """Sign of the lifted determinant after raising each lift by eps**(rank+1) with an explicit rational eps.

    rank = position in the lexicographic order of the four points (smallest
    first gets the largest perturbation).  eps is chosen small enough that the
    sign equals the limit eps -> 0 (it is below 1 / (1 + sum of |cofactors|)).
    """
    pts = [tuple(int(v) for v in p) for p in (a, b, c, d)]
    order = sorted(range(4), key=lambda i: pts[i])
    rank = {i: r for r, i in enumerate(order)}
    bound = 1
    for i in range(4):
        others = [pts[j] for j in range(4) if j != i]
        bound += abs(orient(*others))
    eps = Fraction(1, 4 * bound) ** eps_exp
    rows = []
    for i, (x, y) in enumerate(pts):
        rows.append([x, y, x * x + y * y + eps ** (rank[i] + 1), 1])
    det = _det(rows)
    return (det > 0) - (det < 0)


def sos_incircle(a, b, c, d) -> int:
    """Perturbed incircle sign by the cofactor rule (Python integers)."""
    det = incircle_det(a, b, c, d)
    if det:
        return 1 if det > 0 else -1
    pts = [tuple(int(v) for v in p) for p in (a, b, c, d)]
    cof = [orient(pts[1], pts[2], pts[3]), -orient(pts[0], pts[2], pts[3]), orient(pts[0], pts[1], pts[3]), -orient(pts[0], pts[1], pts[2])]
    for i in sorted(range(4), key=lambda i: pts[i]):
        if cof[i]:
            return 1 if cof[i] > 0 else -1
    return 0


def hull_twice_area(points) -> int:
    """Twice the area of the convex hull (Andrew's monotone chain, Python integers)."""
    pts = sorted(set((int(x), int(y)) for x, y in np.asarray(points).tolist()))
    if len(pts) < 3:
        return 0

    def half(seq):
        h = []
        for p in seq:
            while len(h) >= 2 and orient(h[-2], h[-1], p) <= 0:
                h.pop()
            h.append(p)
        return h

    lower = half(pts)
    upper = half(reversed(pts))
    hull = lower[:-1] + upper[:-1]
    return sum(hull[i][0] * hull[(i + 1) % len(hull)][1] - hull[(i + 1) % len(hull)][0] * hull[i][1] for i in range(len(hull)))


def hull_boundary_points(points) -> set:
    """Indices of the points on the boundary of the convex hull (vertices and points inside hull edges)."""
    p = [(int(x), int(y)) for x, y in np.asarray(points).tolist()]
    srt = sorted(set(p))

    def half(seq):
        h = []
        for q in seq:
            while len(h) >= 2 and orient(h[-2], h[-1], q) <= 0:
                h.pop()
            h.append(q)
        return h

    hull = half(srt)[:-1] + half(list(reversed(srt)))[:-1]
    out = set()
    for i, q in enumerate(p):
        for k in range(len(hull)):
            a, b = hull[k], hull[(k + 1) % len(hull)]
            if orient(a, b, q) == 0 and min(a[0], b[0]) <= q[0] <= max(a[0], b[0]) and min(a[1], b[1]) <= q[1] <= max(a[1], b[1]):
                out.add(i)
                break
    return out


def triangle_set(points, simplices) -> frozenset:
    """The triangles as a set of point triples, independent of ids and row order.

    Each point is named by its rank in the lexicographic order of the point
    set, so two calls on the same point set (any row order) are comparable.
    """
    P = np.asarray(points)
    _, rank = np.unique(P, axis=0, return_inverse=True)
    rank = rank.ravel()
    t = np.sort(rank[np.asarray(simplices, dtype=np.int64)], axis=1)
    return frozenset(map(tuple, t.tolist()))


def edge_structure(simplices, n):
    """Directed edges of CCW triangles. Returns (interior pairs, boundary directed edges).

    interior: array of (t, i, t2, i2): triangle t's edge opposite vertex i is
    shared with triangle t2's edge opposite i2.  Raises AssertionError if a
    directed edge occurs twice (overlap / inconsistent orientation).
    """
    s = np.asarray(simplices, dtype=np.int64)
    m = len(s)
    a = np.concatenate([s[:, 1], s[:, 2], s[:, 0]])
    b = np.concatenate([s[:, 2], s[:, 0], s[:, 1]])
    tid = np.tile(np.arange(m), 3)
    iid = np.repeat(np.arange(3), m)
    key = a * n + b
    order = np.argsort(key)
    sk = key[order]
    assert not np.any(sk[1:] == sk[:-1]), "a directed edge appears twice"
    rkey = b * n + a
    pos = np.searchsorted(sk, rkey)
    pos = np.minimum(pos, len(sk) - 1)
    has = sk[pos] == rkey
    other = order[pos]
    interior = np.stack([tid[has], iid[has], tid[other[has]], iid[other[has]]], axis=1)
    boundary = np.stack([a[~has], b[~has]], axis=1)
    return interior, boundary
