"""The slot count of the triangle coders: the allowed lattice points of each coarse triangle (those at
least ``sqrt(r2min)`` from its corners, :func:`hdmesh.codec.coders.lattice._tri_counts`), for every
triangle of a layer, and the decoder's table-driven point search.

Exact integers, the same numbers as the column scans of :mod:`hdmesh.codec.coders.lattice` (tests pin
them): Pick's theorem minus the corner exclusions on the columns near a corner, or, for a small
counter-clockwise triangle, its lattice points one by one; a serial and a parallel loop, chosen by size
(a numba thread team costs more to start than a small layer's work).  Split from ``lattice.py`` (one job,
and its size).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hdmesh.codec.coders.lattice import (
    _col_allowed,
    _col_range,
    _gcd,
    _isqrt,
    _allowed,
    _by_start,
    _point_in_tri_fast,
    _rank_in_tri_fast,
    _take_column,
    _tri_box,
    _uncovered,
)
from hdmesh.kernel.canonical import sorted3


@njit(cache=True, inline="always")
def _tri_slot(P, t0, t1, t2, r2min, h, hh):
    """What :func:`_tri_counts` counts for one triangle, by Pick's theorem: the closed triangle's lattice points
    ``(2A + B) / 2 + 1`` (2A = |orient|, B = lattice points on the edges), minus the excluded points near the
    corners, counted only on the columns within ``sqrt(r2min)`` (``h = isqrt(r2min - 1)``, -1 for r2min 0) of a
    corner: O(sqrt(r2min)) a triangle.  ``hh`` (:func:`_half_heights`, or empty) holds the excluded
    half-height of each column offset, so a column costs no square root."""
    ax_, ay_ = P[t0, 0], P[t0, 1]
    a2 = (P[t1, 0] - ax_) * (P[t2, 1] - ay_) - (P[t1, 1] - ay_) * (P[t2, 0] - ax_)
    ccw = a2 > 0
    if a2 < 0:
        a2 = -a2
    if a2 == 0:  # a degenerate face holds no node
        return 0
    b = (_gcd(abs(P[t1, 0] - P[t0, 0]), abs(P[t1, 1] - P[t0, 1]))
         + _gcd(abs(P[t2, 0] - P[t1, 0]), abs(P[t2, 1] - P[t1, 1]))
         + _gcd(abs(P[t0, 0] - P[t2, 0]), abs(P[t0, 1] - P[t2, 1])))
    n = (a2 + b) // 2 + 1
    if h >= 0:
        xmin, xmax, ymin, ymax = _tri_box(P, t0, t1, t2)
        if ccw and (xmax - xmin + 1) * (ymax - ymin + 1) <= _ENUM_BOX:
            return _tri_allowed_enum(P, t0, t1, t2, r2min, xmin, xmax, ymin, ymax)
        # the union of the corners' column windows, in x order
        w0, w1, w2 = sorted3(P[t0, 0], P[t1, 0], P[t2, 0])
        x = max(xmin, w0 - h)
        for wc in (w0, w1, w2):
            x = max(x, max(xmin, wc - h))
            end = min(xmax, wc + h)
            if x > end:
                continue
            if not hh.shape[0]:
                while x <= end:
                    lo, hi = _col_range(P, t0, t1, t2, x, ymin, ymax)
                    if hi >= lo:
                        n -= (hi - lo + 1) - _col_allowed(P, t0, t1, t2, x, lo, hi, r2min)
                    x += 1
                continue
            # _col_range column after column without a division: each edge's floor quotient stepped on
            k0, q0, r0, d0, sq0, sr0 = _edge_start(P, t0, t1, x)
            k1, q1, r1, d1, sq1, sr1 = _edge_start(P, t1, t2, x)
            k2, q2, r2, d2, sq2, sr2 = _edge_start(P, t2, t0, x)
            while x <= end:
                lo, hi, empty = _column_bounds(k0, q0, k1, q1, k2, q2, ymin, ymax)
                if not empty and hi >= lo:
                    n -= (hi - lo + 1) - _col_allowed_tab(P, t0, t1, t2, x, lo, hi, h, hh)
                q0, r0 = _edge_step(q0, r0, d0, sq0, sr0)
                q1, r1 = _edge_step(q1, r1, d1, sq1, sr1)
                q2, r2 = _edge_step(q2, r2, d2, sq2, sr2)
                x += 1
    return n


@njit(cache=True, inline="always")
def _edge_start(P, u, v, x):
    """Edge u -> v of :func:`_col_range` at column ``x``: its bound is ``q = floor(N / D)`` with
    ``N = -(a * uy + dy * (x - ux))``, ``D = |a|`` (a = vx - ux, dy = vy - uy): ``-q`` a lower bound
    for ``a > 0`` (the ceil of ``_col_range``), ``q`` an upper one for ``a < 0``; a vertical edge
    (kind 0) empties the column where ``N < 0``.  Returns (kind, q, r, D, step quotient, step rest):
    N - dy per column is ``(q + sq) D + (r + sr)``, a carry when the rest reaches D."""
    ux, uy, vx, vy = P[u, 0], P[u, 1], P[v, 0], P[v, 1]
    a = vx - ux
    dy = vy - uy
    num = -(a * uy + dy * (x - ux))
    if a == 0:
        return 0, num, 0, 1, -dy, 0
    d = a if a > 0 else -a
    q = num // d
    sq = (-dy) // d
    return (1 if a > 0 else -1), q, num - q * d, d, sq, (-dy) - sq * d


@njit(cache=True, inline="always")
def _edge_step(q, r, d, sq, sr):
    q += sq
    r += sr
    if r >= d:
        r -= d
        q += 1
    return q, r


@njit(cache=True, inline="always")
def _edge_bound(kind, q, lo, hi, empty):
    if kind > 0:
        lo = max(lo, -q)
    elif kind < 0:
        hi = min(hi, q)
    elif q < 0:  # vertical edge, N < 0: b > 0, the column is outside
        empty = True
    return lo, hi, empty


@njit(cache=True, inline="always")
def _column_bounds(k0, q0, k1, q1, k2, q2, ymin, ymax):
    """A column's rows ``[lo, hi]`` inside the triangle from its three edges' stepped bounds
    (:func:`_edge_bound` of each, within the box's ``[ymin, ymax]``), and whether an edge empties it."""
    lo, hi, empty = _edge_bound(k0, q0, ymin, ymax, False)
    lo, hi, empty = _edge_bound(k1, q1, lo, hi, empty)
    return _edge_bound(k2, q2, lo, hi, empty)


#: a counter-clockwise triangle whose box holds at most this many lattice points is counted point by point
#: (:func:`_tri_allowed_enum`: a few multiply-adds a point, no interval merging), the others by Pick's theorem
#: and the corner columns; both are :func:`_tri_counts` exactly (a fine level's triangles hold a few points)
_ENUM_BOX = 200


@njit(cache=True, inline="always")
def _tri_allowed_enum(P, t0, t1, t2, r2min, xmin, xmax, ymin, ymax):
    """:func:`_tri_counts` of one counter-clockwise triangle: its lattice points, column by column
    (bounds of :func:`_col_range`, stepped without division), at squared distance >= r2min from all
    three corners."""
    x0, y0, x1, y1, x2, y2 = P[t0, 0], P[t0, 1], P[t1, 0], P[t1, 1], P[t2, 0], P[t2, 1]
    k0, q0, r0, d0, sq0, sr0 = _edge_start(P, t0, t1, xmin)
    k1, q1, r1, d1, sq1, sr1 = _edge_start(P, t1, t2, xmin)
    k2, q2, r2, d2, sq2, sr2 = _edge_start(P, t2, t0, xmin)
    n = 0
    for x in range(xmin, xmax + 1):
        lo, hi, empty = _column_bounds(k0, q0, k1, q1, k2, q2, ymin, ymax)
        if not empty:
            e0 = r2min - (x - x0) * (x - x0)
            e1 = r2min - (x - x1) * (x - x1)
            e2 = r2min - (x - x2) * (x - x2)
            for y in range(lo, hi + 1):
                if (y - y0) * (y - y0) >= e0 and (y - y1) * (y - y1) >= e1 and (y - y2) * (y - y2) >= e2:
                    n += 1
        q0, r0 = _edge_step(q0, r0, d0, sq0, sr0)
        q1, r1 = _edge_step(q1, r1, d1, sq1, sr1)
        q2, r2 = _edge_step(q2, r2, d2, sq2, sr2)
    return n


#: :func:`_half_heights` tables up to this many entries (an exclusion radius of 4096 lattice steps)
_HH_MAX = 4096


@njit(cache=True)
def _half_heights(r2min, h):
    """``hh[k] = isqrt(r2min - 1 - k * k)`` for ``k = 0 .. h`` (``h = isqrt(r2min - 1)``): the rows
    ``|dy| <= hh[k]`` of a column ``k`` away from a corner are closer than ``sqrt(r2min)`` to it, as in
    :func:`_excl`.  Empty where ``h`` is negative or above :data:`_HH_MAX`."""
    if h < 0 or h > _HH_MAX:
        return np.zeros(0, dtype=np.int64)
    hh = np.empty(h + 1, dtype=np.int64)
    for k in range(h + 1):
        hh[k] = _isqrt(r2min - 1 - k * k)
    return hh


@njit(cache=True, inline="always")
def _excl_tab(P, v, x, lo, hi, h, hh):
    """:func:`_excl` by the table: the same interval ([1, 0] when empty)."""
    dx = abs(x - P[v, 0])
    if dx > h:
        return 1, 0
    return max(lo, P[v, 1] - hh[dx]), min(hi, P[v, 1] + hh[dx])


@njit(cache=True)
def _col_allowed_tab(P, t0, t1, t2, x, lo, hi, h, hh):
    """:func:`_col_allowed` with the excluded intervals from the table."""
    a0, b0 = _excl_tab(P, t0, x, lo, hi, h, hh)
    a1, b1 = _excl_tab(P, t1, x, lo, hi, h, hh)
    a2, b2 = _excl_tab(P, t2, x, lo, hi, h, hh)
    a0, b0, a1, b1, a2, b2 = _by_start(a0, b0, a1, b1, a2, b2)
    return _uncovered(a0, b0, a1, b1, a2, b2, lo, hi)


#: the disc path (:func:`_tri_slot_disc`) for exclusion radii up to this (its lanes: 3 x the disc's ~pi r2min
#: points) and boxes below :data:`_DISC_BOX` a side (its 32-bit products stay below 2^31)
_DISC_R2MAX = 64
_DISC_BOX = 1 << 13


def _gcd_table():
    import math

    return np.array([[math.gcd(a, b) for b in range(64)] for a in range(64)], dtype=np.int8).ravel()


#: gcd(a, b) for a, b < 64 (an edge's lattice points, Pick's B; Euclid's divisions cost more than the rest)
_GCD64 = _gcd_table()


@njit(cache=True, inline="always")
def _gcd_small(a, b):
    if a < 64 and b < 64:
        return np.int64(_GCD64[a * 64 + b])
    return _gcd(a, b)


@njit(cache=True)
def _disc_offsets(r2min):
    """The offsets ``d`` with ``|d|^2 < r2min`` (the zero offset included where r2min > 0) as int32 x and y
    arrays: the lattice points a corner excludes.  Empty above :data:`_DISC_R2MAX` (no disc path)."""
    if r2min > _DISC_R2MAX:
        return np.zeros(0, np.int32), np.zeros(0, np.int32)
    h = _isqrt(r2min - 1) if r2min >= 1 else 0
    dx = np.empty((2 * h + 1) ** 2, np.int32)
    dy = np.empty((2 * h + 1) ** 2, np.int32)
    k = 0
    for a in range(-h, h + 1):
        for b in range(-h, h + 1):
            if a * a + b * b < r2min:
                dx[k] = a
                dy[k] = b
                k += 1
    return dx[:k], dy[:k]


@njit(cache=True, inline="always")
def _tri_slot_disc(P, t0, t1, t2, r2min, dx, dy):
    """:func:`_tri_slot` of a counter-clockwise triangle whose box is below :data:`_DISC_BOX` a side, or -1
    (then the caller takes :func:`_tri_slot`): Pick's theorem minus, corner by corner, the offsets ``dx, dy``
    (:func:`_disc_offsets`) that land in the closed triangle (the three edge tests, each linear in the offset)
    and are not closer than ``sqrt(r2min)`` to an earlier corner (counted once).  Branch-free 32-bit lanes the
    compiler vectorises: about 3x the column path's speed on fine levels' triangles."""
    x0, y0, x1, y1, x2, y2 = P[t0, 0], P[t0, 1], P[t1, 0], P[t1, 1], P[t2, 0], P[t2, 1]
    a2w = (x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0)
    if a2w <= 0:
        return -1
    if (max(x0, max(x1, x2)) - min(x0, min(x1, x2)) >= _DISC_BOX
            or max(y0, max(y1, y2)) - min(y0, min(y1, y2)) >= _DISC_BOX):
        return -1
    n = (a2w + _gcd_small(abs(x1 - x0), abs(y1 - y0)) + _gcd_small(abs(x2 - x1), abs(y2 - y1))
         + _gcd_small(abs(x0 - x2), abs(y0 - y2))) // 2 + 1
    a2 = np.int32(a2w)
    r2 = np.int32(r2min)
    e0x, e0y = np.int32(x1 - x0), np.int32(y1 - y0)  # t0 -> t1
    e1x, e1y = np.int32(x2 - x1), np.int32(y2 - y1)  # t1 -> t2
    e2x, e2y = np.int32(x0 - x2), np.int32(y0 - y2)  # t2 -> t0
    cnt = np.int32(0)
    # corner t0 + d inside: left of e0 and of e2 through t0 (orient 0 there), left of e1 (orient a2 at t0)
    for i in range(dx.shape[0]):
        cnt += np.int32((e0x * dy[i] - e0y * dx[i] >= 0) & (e2x * dy[i] - e2y * dx[i] >= 0)
                        & (a2 + e1x * dy[i] - e1y * dx[i] >= 0))
    # corner t1 = t0 + e0: and not within sqrt(r2min) of t0
    for i in range(dx.shape[0]):
        ux = e0x + dx[i]
        uy = e0y + dy[i]
        cnt += np.int32((e1x * dy[i] - e1y * dx[i] >= 0) & (e0x * dy[i] - e0y * dx[i] >= 0)
                        & (a2 + e2x * dy[i] - e2y * dx[i] >= 0) & (ux * ux + uy * uy >= r2))
    # corner t2 = t0 - e2 = t1 + e1: and not within sqrt(r2min) of t0 or t1
    for i in range(dx.shape[0]):
        ux = dx[i] - e2x
        uy = dy[i] - e2y
        vx = e1x + dx[i]
        vy = e1y + dy[i]
        cnt += np.int32((e2x * dy[i] - e2y * dx[i] >= 0) & (e1x * dy[i] - e1y * dx[i] >= 0)
                        & (a2 + e0x * dy[i] - e0y * dx[i] >= 0) & (ux * ux + uy * uy >= r2)
                        & (vx * vx + vy * vy >= r2))
    return n - cnt


@njit(cache=True)
def _block_tables(r2min):
    """For ``1 <= r2min <= 4`` (the excluded disc inside the 3 x 3 block of offsets ``d``, bit
    ``3 (dx + 1) + dy + 1``): the disc's mask, ``dup[7 (ex + 3) + ey + 3]`` = the offsets ``d`` with
    ``e + d`` in the disc (``e`` clamped to [-3, 3]: beyond 2 none), and the 9-bit popcounts."""
    disc = 0
    dup = np.zeros(49, np.int64)
    for dx in range(-1, 2):
        for dy in range(-1, 2):
            bit = np.int64(1) << (3 * (dx + 1) + dy + 1)
            if dx * dx + dy * dy < r2min:
                disc |= bit
            for ex in range(-3, 4):
                for ey in range(-3, 4):
                    if (ex + dx) ** 2 + (ey + dy) ** 2 < r2min:
                        dup[7 * (ex + 3) + ey + 3] |= bit
    pc = np.zeros(512, np.int64)
    for v in range(512):
        for b in range(9):
            pc[v] += (v >> b) & 1
    return disc, dup, pc


@njit(cache=True, inline="always")
def _half_mask(ex, ey):
    """The 3 x 3 block's offsets ``d`` on the closed left of the edge vector ``e``: ``ex dy - ey dx >= 0``."""
    s1 = ex + ey
    s2 = ex - ey
    return ((np.int64(s2 <= 0)) | (np.int64(ey >= 0) << 1) | (np.int64(s1 >= 0) << 2) | (np.int64(ex <= 0) << 3)
            | 16 | (np.int64(ex >= 0) << 5) | (np.int64(s1 <= 0) << 6) | (np.int64(ey <= 0) << 7)
            | (np.int64(s2 >= 0) << 8))


@njit(cache=True, inline="always")
def _far_mask(ox, oy, a2):
    """The block's offsets ``d`` of a corner with ``a2 + ox dy - oy dx >= 0`` (inside the opposite edge)."""
    if a2 >= abs(ox) + abs(oy):
        return np.int64(511)
    m = np.int64(0)
    for dx in range(-1, 2):
        for dy in range(-1, 2):
            if a2 + ox * dy - oy * dx >= 0:
                m |= np.int64(1) << (3 * (dx + 1) + dy + 1)
    return m


@njit(cache=True, inline="always")
def _dup_mask(ex, ey, dup):
    return dup[7 * (min(max(ex, -3), 3) + 3) + min(max(ey, -3), 3) + 3]


@njit(cache=True, inline="always")
def _tri_slot_block(P, t0, t1, t2, disc, dup, pc):
    """:func:`_tri_slot_disc` for ``r2min <= 4`` by 9-bit masks: each corner's excluded offsets are the
    disc's within both edges at it (:func:`_half_mask`, the same test as the disc path's lanes) and the
    opposite one, less those already an earlier corner's (:func:`_dup_mask`).  -1 where it does not apply."""
    x0, y0, x1, y1, x2, y2 = P[t0, 0], P[t0, 1], P[t1, 0], P[t1, 1], P[t2, 0], P[t2, 1]
    a2 = (x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0)
    if a2 <= 0:
        return -1
    e0x, e0y, e1x, e1y, e2x, e2y = x1 - x0, y1 - y0, x2 - x1, y2 - y1, x0 - x2, y0 - y2
    n = (a2 + _gcd_small(abs(e0x), abs(e0y)) + _gcd_small(abs(e1x), abs(e1y))
         + _gcd_small(abs(e2x), abs(e2y))) // 2 + 1
    h0 = _half_mask(e0x, e0y)
    h1 = _half_mask(e1x, e1y)
    h2 = _half_mask(e2x, e2y)
    m0 = h0 & h2 & _far_mask(e1x, e1y, a2) & disc
    m1 = h1 & h0 & _far_mask(e2x, e2y, a2) & disc & ~_dup_mask(e0x, e0y, dup)
    m2 = h2 & h1 & _far_mask(e0x, e0y, a2) & disc & ~_dup_mask(-e2x, -e2y, dup) & ~_dup_mask(e1x, e1y, dup)
    return n - pc[m0] - pc[m1] - pc[m2]


@njit(cache=True)
def _tri_slot_call(P, t0, t1, t2, r2min, h, hh):
    """:func:`_tri_slot` as a call (kept out of the fast paths' loops: the rare triangle they leave)."""
    return _tri_slot(P, t0, t1, t2, r2min, h, hh)


@njit(cache=True)
def _slot_tables(r2min):
    h = _isqrt(r2min - 1) if r2min >= 1 else -1
    dx, dy = _disc_offsets(r2min)
    disc, dup, pc = _block_tables(r2min if 1 <= r2min <= 4 else 0)
    return h, _half_heights(r2min, h), dx, dy, disc, dup, pc


@njit(cache=True, inline="always")
def _slots_range(P, tri, r2min, out, lo, hi, h, hh, dx, dy, disc, dup, pc):
    """``out[lo:hi]``: :func:`_tri_slot` by the block path (``disc`` > 0: r2min <= 4) or the disc path
    (``dx`` non-empty) where they apply, each loop on its own (a loop holding every path runs slower)."""
    if disc > 0:
        for t in range(lo, hi):
            n = _tri_slot_block(P, tri[t, 0], tri[t, 1], tri[t, 2], disc, dup, pc)
            out[t] = n if n >= 0 else _tri_slot_call(P, tri[t, 0], tri[t, 1], tri[t, 2], r2min, h, hh)
    elif dx.shape[0]:
        for t in range(lo, hi):
            n = _tri_slot_disc(P, tri[t, 0], tri[t, 1], tri[t, 2], r2min, dx, dy)
            out[t] = n if n >= 0 else _tri_slot_call(P, tri[t, 0], tri[t, 1], tri[t, 2], r2min, h, hh)
    else:
        for t in range(lo, hi):
            out[t] = _tri_slot(P, tri[t, 0], tri[t, 1], tri[t, 2], r2min, h, hh)


@njit(cache=True, nogil=True)
def _tri_slots_range(P, tri, r2min, out, lo, hi):
    """``out[lo:hi]`` of :func:`_tri_slots_seq` (one thread's chunk: no GIL held)."""
    h, hh, dx, dy, disc, dup, pc = _slot_tables(r2min)
    _slots_range(P, tri, r2min, out, lo, hi, h, hh, dx, dy, disc, dup, pc)


@njit(cache=True)
def _tri_slots_seq(P, tri, r2min, out):
    h, hh, dx, dy, disc, dup, pc = _slot_tables(r2min)
    _slots_range(P, tri, r2min, out, 0, tri.shape[0], h, hh, dx, dy, disc, dup, pc)


#: below this many items a numba ``parallel=True`` loop costs more than it saves: starting its thread team
#: measured 7.5 ms a call on this 2-core machine under load (and ~0.1 ms idle) against ~0.1 us of work an
#: item, so a 2,000-node object's six layers paid ~30 ms for ~1 ms of counting.  Per-item results are
#: independent, so both loops give the same array.
PARALLEL_MIN_ITEMS = 1 << 15


#: the slot count's chunk for a thread (:mod:`hdmesh.kernel.chunks`): a few tens of ns a triangle, so a
#: chunk of 8,192 is ~0.3 ms of work against ~30 us to hand it to a waiting thread
SLOT_CHUNK_MIN = 1 << 13


def _tri_slots_par(P, tri, r2min, out, min_chunk=SLOT_CHUNK_MIN):
    """:func:`_tri_slots_seq` in chunks of at least ``min_chunk`` triangles, one numba thread's worth each,
    run in Python threads (:func:`hdmesh.kernel.chunks.map_ranges`; the chunks write disjoint parts of
    ``out``: the same array)."""
    from hdmesh.kernel.chunks import map_ranges

    map_ranges(lambda lo, hi: _tri_slots_range(P, tri, r2min, out, lo, hi), tri.shape[0], min_chunk)


def _tri_slots(P, tri, r2min, out):
    """``out[t]`` = the allowed lattice points of triangle ``tri[t]`` (:func:`_tri_slot`); in threads only
    for many triangles (:data:`SLOT_CHUNK_MIN` a chunk)."""
    _tri_slots_par(P, tri, r2min, out)


_SCAN_WIDTH = 64


@njit(cache=True)
def _point_in_tri_tab(P, t0, t1, t2, r2min, rank, out, h, hh):
    """:func:`_point_in_tri_fast` with the columns' allowed counts from the half-height table ``hh``
    (:func:`_half_heights` of ``r2min``, ``h = isqrt(r2min - 1)``) where it scans: the same point."""
    xmin, xmax, ymin, ymax = _tri_box(P, t0, t1, t2)
    if (xmax - xmin + 1) * (ymax - ymin + 1) <= _ENUM_BOX and _ccw(P, t0, t1, t2):
        return _point_in_tri_enum(P, t0, t1, t2, r2min, rank, out, xmin, xmax, ymin, ymax)
    # the scan costs O(width) cheap columns, the search O(sqrt(r2min) + log) dear ones: scan below 64
    if not hh.shape[0] or max(3 * (2 * h + 1), _SCAN_WIDTH) < xmax - xmin + 1:
        return _point_in_tri_fast(P, t0, t1, t2, r2min, rank, out)
    n = 0
    # the columns' bounds of _col_range, stepped without division (_edge_start)
    k0, q0, r0, d0, sq0, sr0 = _edge_start(P, t0, t1, xmin)
    k1, q1, r1, d1, sq1, sr1 = _edge_start(P, t1, t2, xmin)
    k2, q2, r2, d2, sq2, sr2 = _edge_start(P, t2, t0, xmin)
    for x in range(xmin, xmax + 1):
        lo, hi, empty = _column_bounds(k0, q0, k1, q1, k2, q2, ymin, ymax)
        q0, r0 = _edge_step(q0, r0, d0, sq0, sr0)
        q1, r1 = _edge_step(q1, r1, d1, sq1, sr1)
        q2, r2 = _edge_step(q2, r2, d2, sq2, sr2)
        if empty or hi < lo:
            continue
        n, found = _take_column(P, t0, t1, t2, x, lo, hi, r2min, _col_allowed_tab(P, t0, t1, t2, x, lo, hi, h, hh),
                                rank, n, out)
        if found:
            return True
    return False


@njit(cache=True)
def _rank_in_tri_tab(P, t0, t1, t2, r2min, px, py, h, hh):
    """:func:`_rank_in_tri_fast` (the rank of ``(px, py)`` among the triangle's allowed points, -1 where it is
    not one) by the tabled column scan where :func:`_point_in_tri_tab` scans: the same rank."""
    xmin, xmax, ymin, ymax = _tri_box(P, t0, t1, t2)
    if (xmax - xmin + 1) * (ymax - ymin + 1) <= _ENUM_BOX and _ccw(P, t0, t1, t2):
        return _rank_in_tri_enum(P, t0, t1, t2, r2min, px, py, xmin, xmax, ymin, ymax)
    if not hh.shape[0] or max(3 * (2 * h + 1), _SCAN_WIDTH) < xmax - xmin + 1:
        return _rank_in_tri_fast(P, t0, t1, t2, r2min, px, py)
    if px < xmin or px > xmax:
        return -1
    n = 0
    k0, q0, r0, d0, sq0, sr0 = _edge_start(P, t0, t1, xmin)
    k1, q1, r1, d1, sq1, sr1 = _edge_start(P, t1, t2, xmin)
    k2, q2, r2, d2, sq2, sr2 = _edge_start(P, t2, t0, xmin)
    for x in range(xmin, px + 1):
        lo, hi, empty = _column_bounds(k0, q0, k1, q1, k2, q2, ymin, ymax)
        q0, r0 = _edge_step(q0, r0, d0, sq0, sr0)
        q1, r1 = _edge_step(q1, r1, d1, sq1, sr1)
        q2, r2 = _edge_step(q2, r2, d2, sq2, sr2)
        if empty or hi < lo:
            continue
        if x < px:
            n += _col_allowed_tab(P, t0, t1, t2, x, lo, hi, h, hh)
            continue
        if py < lo or py > hi or not _allowed(P, t0, t1, t2, px, py, r2min):
            return -1
        return n + (_col_allowed_tab(P, t0, t1, t2, x, lo, py - 1, h, hh) if py > lo else 0)
    return -1


@njit(cache=True, inline="always")
def _ccw(P, t0, t1, t2):
    return (P[t1, 0] - P[t0, 0]) * (P[t2, 1] - P[t0, 1]) - (P[t1, 1] - P[t0, 1]) * (P[t2, 0] - P[t0, 0]) > 0


@njit(cache=True)
def _point_in_tri_enum(P, t0, t1, t2, r2min, rank, out, xmin, xmax, ymin, ymax):
    """:func:`_point_in_tri_fast`'s point of a counter-clockwise triangle whose box holds at most
    :data:`_ENUM_BOX` lattice points: its allowed points counted one by one in column order (as
    :func:`_tri_allowed_enum` counts them) up to ``rank``."""
    x0, y0, x1, y1, x2, y2 = P[t0, 0], P[t0, 1], P[t1, 0], P[t1, 1], P[t2, 0], P[t2, 1]
    k0, q0, r0, d0, sq0, sr0 = _edge_start(P, t0, t1, xmin)
    k1, q1, r1, d1, sq1, sr1 = _edge_start(P, t1, t2, xmin)
    k2, q2, r2, d2, sq2, sr2 = _edge_start(P, t2, t0, xmin)
    n = 0
    for x in range(xmin, xmax + 1):
        lo, hi, empty = _column_bounds(k0, q0, k1, q1, k2, q2, ymin, ymax)
        if not empty:
            e0 = r2min - (x - x0) * (x - x0)
            e1 = r2min - (x - x1) * (x - x1)
            e2 = r2min - (x - x2) * (x - x2)
            for y in range(lo, hi + 1):
                if (y - y0) * (y - y0) >= e0 and (y - y1) * (y - y1) >= e1 and (y - y2) * (y - y2) >= e2:
                    if n == rank:
                        out[0] = x
                        out[1] = y
                        return True
                    n += 1
        q0, r0 = _edge_step(q0, r0, d0, sq0, sr0)
        q1, r1 = _edge_step(q1, r1, d1, sq1, sr1)
        q2, r2 = _edge_step(q2, r2, d2, sq2, sr2)
    return False


@njit(cache=True)
def _rank_in_tri_enum(P, t0, t1, t2, r2min, px, py, xmin, xmax, ymin, ymax):
    """:func:`_rank_in_tri_fast` of a counter-clockwise triangle whose box holds at most :data:`_ENUM_BOX`
    lattice points (-1 where ``(px, py)`` is not one of its allowed points), counted one by one."""
    if px < xmin or px > xmax:
        return -1
    x0, y0, x1, y1, x2, y2 = P[t0, 0], P[t0, 1], P[t1, 0], P[t1, 1], P[t2, 0], P[t2, 1]
    k0, q0, r0, d0, sq0, sr0 = _edge_start(P, t0, t1, xmin)
    k1, q1, r1, d1, sq1, sr1 = _edge_start(P, t1, t2, xmin)
    k2, q2, r2, d2, sq2, sr2 = _edge_start(P, t2, t0, xmin)
    n = 0
    for x in range(xmin, px + 1):
        lo, hi, empty = _column_bounds(k0, q0, k1, q1, k2, q2, ymin, ymax)
        if x == px and (empty or py < lo or py > hi):
            return -1
        if not empty:
            e0 = r2min - (x - x0) * (x - x0)
            e1 = r2min - (x - x1) * (x - x1)
            e2 = r2min - (x - x2) * (x - x2)
            for y in range(lo, hi + 1 if x < px else py + 1):
                if (y - y0) * (y - y0) >= e0 and (y - y1) * (y - y1) >= e1 and (y - y2) * (y - y2) >= e2:
                    if x == px and y == py:
                        return n
                    n += 1
        q0, r0 = _edge_step(q0, r0, d0, sq0, sr0)
        q1, r1 = _edge_step(q1, r1, d1, sq1, sr1)
        q2, r2 = _edge_step(q2, r2, d2, sq2, sr2)
    return -1
