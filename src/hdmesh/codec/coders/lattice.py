"""Exact lattice-point counting in triangles (numba): the rank of an integer point among the
lattice points of a closed triangle that lie at least ``sqrt(r2min)`` from its corners, and back.

Shared by the triangle coder (mode 1) and the face coder (mode 4); integers only, so encoder and
decoder agree bit for bit.  The fast paths count columns by floor sums and find the n-th point by a
binary search; tests pin them to the column scans.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

# ---------------------------------------------------------------- 2D: nodes inside coarse triangles
from hdmesh.kernel.canonical import sorted3

_BIG = 1 << 62


@njit(cache=True, inline="always")
def _edge(t0, t1, t2, e):
    """Edge ``e`` (0, 1, 2) of the triangle (t0, t1, t2), in its orientation."""
    if e == 0:
        return t0, t1
    if e == 1:
        return t1, t2
    return t2, t0


@njit(cache=True)
def _col_range(P, t0, t1, t2, x, ymin, ymax):
    """Rows y of column x inside the closed CCW triangle (t0, t1, t2): [lo, hi], exact."""
    lo = ymin
    hi = ymax
    for e in range(3):
        u, v = _edge(t0, t1, t2, e)
        ux, uy, vx, vy = P[u, 0], P[u, 1], P[v, 0], P[v, 1]
        a = vx - ux
        b = a * uy + (vy - uy) * (x - ux)
        # orient(u, v, p) >= 0  <=>  a * py >= b
        if a > 0:
            c = -((-b) // a)
            if c > lo:
                lo = c
        elif a < 0:
            c = b // a
            if c < hi:
                hi = c
        elif b > 0:
            return 1, 0
    return lo, hi


@njit(cache=True)
def _allowed(P, t0, t1, t2, x, y, r2min):
    for v in (t0, t1, t2):
        dx = x - P[v, 0]
        dy = y - P[v, 1]
        if dx * dx + dy * dy < r2min:
            return False
    return True


@njit(cache=True)
def _tri_box(P, t0, t1, t2):
    xmin = min(P[t0, 0], min(P[t1, 0], P[t2, 0]))
    xmax = max(P[t0, 0], max(P[t1, 0], P[t2, 0]))
    ymin = min(P[t0, 1], min(P[t1, 1], P[t2, 1]))
    ymax = max(P[t0, 1], max(P[t1, 1], P[t2, 1]))
    return xmin, xmax, ymin, ymax


@njit(cache=True)
def _isqrt(v):
    r = np.int64(np.sqrt(np.float64(v)))
    while r * r > v:
        r -= 1
    while (r + 1) * (r + 1) <= v:
        r += 1
    return r


@njit(cache=True, inline="always")
def _excl(P, v, x, lo, hi, r2min):
    """Rows [a, b] of column x within [lo, hi] closer than sqrt(r2min) to vertex v (a > b: none)."""
    dx = x - P[v, 0]
    rest = r2min - dx * dx - 1  # excluded: dy * dy <= rest
    if rest < 0:
        return 1, 0
    h = _isqrt(rest)
    return max(lo, P[v, 1] - h), min(hi, P[v, 1] + h)


@njit(cache=True, inline="always")
def _excl_sorted(P, t0, t1, t2, x, lo, hi, r2min):
    """The three vertices' excluded row intervals of column x, sorted by start (empty: a > b)."""
    a0, b0 = _excl(P, t0, x, lo, hi, r2min)
    a1, b1 = _excl(P, t1, x, lo, hi, r2min)
    a2, b2 = _excl(P, t2, x, lo, hi, r2min)
    return _by_start(a0, b0, a1, b1, a2, b2)


@njit(cache=True, inline="always")
def _by_start(a0, b0, a1, b1, a2, b2):
    """Three row intervals ``[a, b]`` sorted by their starts (a sorting network of three)."""
    if a1 < a0:
        a0, b0, a1, b1 = a1, b1, a0, b0
    if a2 < a1:
        a1, b1, a2, b2 = a2, b2, a1, b1
    if a1 < a0:
        a0, b0, a1, b1 = a1, b1, a0, b0
    return a0, b0, a1, b1, a2, b2


@njit(cache=True)
def _col_allowed(P, t0, t1, t2, x, lo, hi, r2min):
    """Allowed rows of column x within [lo, hi]: hi - lo + 1 minus the union of the three
    vertices' excluded intervals."""
    a0, b0, a1, b1, a2, b2 = _excl_sorted(P, t0, t1, t2, x, lo, hi, r2min)
    return _uncovered(a0, b0, a1, b1, a2, b2, lo, hi)


@njit(cache=True, inline="always")
def _uncovered(a0, b0, a1, b1, a2, b2, lo, hi):
    """``hi - lo + 1`` less the union of three intervals sorted by start (empty: a > b)."""
    covered = 0
    end = lo - 1
    if a0 <= b0:
        s0 = max(a0, end + 1)
        if b0 >= s0:
            covered += b0 - s0 + 1
        end = max(end, b0)
    if a1 <= b1:
        s1 = max(a1, end + 1)
        if b1 >= s1:
            covered += b1 - s1 + 1
        end = max(end, b1)
    if a2 <= b2:
        s2 = max(a2, end + 1)
        if b2 >= s2:
            covered += b2 - s2 + 1
    return hi - lo + 1 - covered


@njit(cache=True, parallel=True)
def _tri_counts(P, tri, r2min, out):
    """Number of allowed lattice points (inside, at squared distance >= r2min from the 3 vertices),
    O(1) a column."""
    for t in prange(tri.shape[0]):
        t0, t1, t2 = tri[t, 0], tri[t, 1], tri[t, 2]
        xmin, xmax, ymin, ymax = _tri_box(P, t0, t1, t2)
        n = 0
        for x in range(xmin, xmax + 1):
            lo, hi = _col_range(P, t0, t1, t2, x, ymin, ymax)
            if hi >= lo:
                n += _col_allowed(P, t0, t1, t2, x, lo, hi, r2min)
        out[t] = n


@njit(cache=True)
def _rasterize(P, tri, x0, y0, owner):
    """owner[x - x0, y - y0] = the first triangle (lowest index) holding lattice point (x, y)."""
    for t in range(tri.shape[0]):
        t0, t1, t2 = tri[t, 0], tri[t, 1], tri[t, 2]
        xmin, xmax, ymin, ymax = _tri_box(P, t0, t1, t2)
        for x in range(xmin, xmax + 1):
            lo, hi = _col_range(P, t0, t1, t2, x, ymin, ymax)
            for y in range(lo, hi + 1):
                if owner[x - x0, y - y0] < 0:
                    owner[x - x0, y - y0] = t


@njit(cache=True)
def _rank_in_tri(P, t0, t1, t2, r2min, px, py):
    xmin, xmax, ymin, ymax = _tri_box(P, t0, t1, t2)
    n = 0
    for x in range(xmin, xmax + 1):
        lo, hi = _col_range(P, t0, t1, t2, x, ymin, ymax)
        if hi < lo:
            continue
        if x < px:
            n += _col_allowed(P, t0, t1, t2, x, lo, hi, r2min)
            continue
        if x > px or py < lo or py > hi or not _allowed(P, t0, t1, t2, px, py, r2min):
            return -1
        for y in range(lo, py):
            if _allowed(P, t0, t1, t2, x, y, r2min):
                n += 1
        return n
    return -1


@njit(cache=True)
def _point_in_tri(P, t0, t1, t2, r2min, rank, out):
    xmin, xmax, ymin, ymax = _tri_box(P, t0, t1, t2)
    n = 0
    for x in range(xmin, xmax + 1):
        lo, hi = _col_range(P, t0, t1, t2, x, ymin, ymax)
        if hi < lo:
            continue
        n, found = _take_column(P, t0, t1, t2, x, lo, hi, r2min, _col_allowed(P, t0, t1, t2, x, lo, hi, r2min),
                                rank, n, out)
        if found:
            return True
    return False


@njit(cache=True, inline="always")
def _take_column(P, t0, t1, t2, x, lo, hi, r2min, c, rank, n, out):
    """One column of the search for the allowed point of rank ``rank``: its ``c`` allowed rows counted
    past when the rank lies beyond them, else the point written to ``out``.  Returns ``(n, found)``,
    ``n`` the allowed points before the next column."""
    if n + c <= rank:
        return n + c, False
    for y in range(lo, hi + 1):
        if _allowed(P, t0, t1, t2, x, y, r2min):
            if n == rank:
                out[0] = x
                out[1] = y
                return n, True
            n += 1
    return n, False


@njit(cache=True, inline="always")
def _in_closed_ccw(P, tri, t, px, py):
    """Whether ``(px, py)`` lies in the closed counter-clockwise triangle ``tri[t]`` of points ``P``:
    ``orient(u, v, p) >= 0`` on each edge (integer products, no division)."""
    for e in range(3):
        u, v = tri[t, e], tri[t, (e + 1) % 3]
        if (P[v, 0] - P[u, 0]) * (py - P[u, 1]) - (P[v, 1] - P[u, 1]) * (px - P[u, 0]) < 0:
            return False
    return True


@njit(cache=True)
def _gcd(a, b):
    while b:
        a, b = b, a % b
    return a


@njit(cache=True)
def _floor_sum(n, m, a, b):
    """``sum(floor((a * i + b) / m) for i in range(n))`` for ``m > 0``, in O(log m) (the Euclid-like
    reduction of the AtCoder Library); exact in int64 for the face sizes mode 4 allows (at most 18
    bits an axis: every term stays below 2**55)."""
    ans = 0
    if a < 0:
        a2 = a % m
        ans -= (n * (n - 1) // 2) * ((a2 - a) // m)
        a = a2
    if b < 0:
        b2 = b % m
        ans -= n * ((b2 - b) // m)
        b = b2
    while True:
        if a >= m:
            ans += (n * (n - 1) // 2) * (a // m)
            a %= m
        if b >= m:
            ans += n * (b // m)
            b %= m
        y_max = a * n + b
        if y_max < m:
            break
        n = y_max // m
        b = y_max % m
        m, a = a, m
    return ans


@njit(cache=True)
def _closed_before(P, t0, t1, t2, xmin, x):
    """Lattice points of the closed CCW triangle in the columns ``xmin .. x - 1`` (``x <= xmax``):
    the sum of ``hi - lo + 1`` of :func:`_col_range` by floor sums along its edges.  The edges going
    right (``vx > ux``) are the lower chain and tile ``[xmin, xmax)`` half-open, those going left the
    upper chain; on each, ``lo = ceil(b / a)`` / ``hi = floor(b / a)`` exactly as in ``_col_range``
    (the chains are the max / min of their lines on a convex polygon, and never leave the box)."""
    tot = x - xmin
    for e in range(3):
        u, v = _edge(t0, t1, t2, e)
        ux, uy, vx, vy = P[u, 0], P[u, 1], P[v, 0], P[v, 1]
        a = vx - ux
        dy = vy - uy
        if a > 0:  # lower: sum of ceil(b / a) = -sum of floor(-b / a)
            c0 = ux
            c1 = min(vx, x)
            if c1 > c0:
                tot += _floor_sum(c1 - c0, a, -dy, -dy * (c0 - ux) - a * uy)
        elif a < 0:  # upper: sum of floor(b / a) = floor(-b / -a)
            c0 = vx
            c1 = min(ux, x)
            if c1 > c0:
                tot += _floor_sum(c1 - c0, -a, -dy, -a * uy - dy * (c0 - ux))
    return tot


@njit(cache=True)
def _nth_allowed_row(P, t0, t1, t2, x, lo, hi, r2min, j):
    """The ``j``-th (from 0) allowed row of column ``x`` within ``[lo, hi]``, ascending, or ``lo - 1``."""
    a0, b0, a1, b1, a2, b2 = _excl_sorted(P, t0, t1, t2, x, lo, hi, r2min)
    y = lo  # the next candidate row
    for k in range(3):
        if k == 0:
            ea, eb = a0, b0
        elif k == 1:
            ea, eb = a1, b1
        else:
            ea, eb = a2, b2
        if ea > eb or eb < y:
            continue
        free = ea - y  # allowed rows y .. ea - 1
        if free > 0:
            if j < free:
                return y + j
            j -= free
        y = eb + 1
    if y + j <= hi:
        return y + j
    return lo - 1


@njit(cache=True)
def _corner_columns(P, t0, t1, t2, r2min, h, xmin, xmax, ymin, ymax):
    """The columns within ``h = isqrt(r2min - 1)`` of a corner (merged, ascending) and the prefix sums
    of their excluded points: ``(cols, pre, nc)``."""
    w0, w1, w2 = sorted3(P[t0, 0], P[t1, 0], P[t2, 0])
    cols = np.empty(3 * (2 * h + 1), dtype=np.int64)
    pre = np.zeros(3 * (2 * h + 1) + 1, dtype=np.int64)
    nc = 0
    x = xmin
    for wc in (w0, w1, w2):
        x = max(x, max(xmin, wc - h))
        end = min(xmax, wc + h)
        while x <= end:
            lo, hi = _col_range(P, t0, t1, t2, x, ymin, ymax)
            ex = 0
            if hi >= lo:
                ex = (hi - lo + 1) - _col_allowed(P, t0, t1, t2, x, lo, hi, r2min)
            cols[nc] = x
            pre[nc + 1] = pre[nc] + ex
            nc += 1
            x += 1
    return cols, pre, nc


@njit(cache=True)
def _allowed_before(P, t0, t1, t2, xmin, cols, pre, nc, x):
    """Allowed points in the columns ``xmin .. x - 1``: the closed triangle's minus the excluded."""
    k = 0
    while k < nc and cols[k] < x:
        k += 1
    return _closed_before(P, t0, t1, t2, xmin, x) - pre[k]


@njit(cache=True)
def _point_in_tri_fast(P, t0, t1, t2, r2min, rank, out):
    """:func:`_point_in_tri` in O(sqrt(r2min) + log(width) log(size)): the column by a binary search
    on the allowed points before it (floor sums for the closed triangle, the few columns within
    ``sqrt(r2min)`` of a corner counted one by one), then the row within the column.  The same point
    (tested against the scan); falls back to the scan where the corner windows cover the triangle."""
    xmin, xmax, ymin, ymax = _tri_box(P, t0, t1, t2)
    h = _isqrt(r2min - 1) if r2min >= 1 else -1
    if h < 0 or 3 * (2 * h + 1) >= xmax - xmin + 1:
        return _point_in_tri(P, t0, t1, t2, r2min, rank, out)
    cols, pre, nc = _corner_columns(P, t0, t1, t2, r2min, h, xmin, xmax, ymin, ymax)
    # the last column x with allowed_before(x) <= rank
    a = xmin
    b = xmax + 1
    while b - a > 1:
        mid = (a + b) // 2
        if _allowed_before(P, t0, t1, t2, xmin, cols, pre, nc, mid) <= rank:
            a = mid
        else:
            b = mid
    lo, hi = _col_range(P, t0, t1, t2, a, ymin, ymax)
    if hi < lo:
        return False
    y = _nth_allowed_row(P, t0, t1, t2, a, lo, hi, r2min, rank - _allowed_before(P, t0, t1, t2, xmin, cols, pre,
                                                                                  nc, a))
    if y < lo:
        return False
    out[0] = a
    out[1] = y
    return True


@njit(cache=True)
def _rank_in_tri_fast(P, t0, t1, t2, r2min, px, py):
    """:func:`_rank_in_tri` (-1: not an allowed point) without the column scan, as
    :func:`_point_in_tri_fast`."""
    xmin, xmax, ymin, ymax = _tri_box(P, t0, t1, t2)
    h = _isqrt(r2min - 1) if r2min >= 1 else -1
    if h < 0 or 3 * (2 * h + 1) >= xmax - xmin + 1:
        return _rank_in_tri(P, t0, t1, t2, r2min, px, py)
    if px < xmin or px > xmax:
        return -1
    lo, hi = _col_range(P, t0, t1, t2, px, ymin, ymax)
    if py < lo or py > hi or not _allowed(P, t0, t1, t2, px, py, r2min):
        return -1
    cols, pre, nc = _corner_columns(P, t0, t1, t2, r2min, h, xmin, xmax, ymin, ymax)
    below = _col_allowed(P, t0, t1, t2, px, lo, py - 1, r2min) if py > lo else 0
    return _allowed_before(P, t0, t1, t2, xmin, cols, pre, nc, px) + below
