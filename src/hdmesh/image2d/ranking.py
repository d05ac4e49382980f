"""Compiled passes of the interior node ranking (numba): SUSAN corner peaks and the edge-point order.

:func:`hdmesh.image2d.nodes.interior_nodes` ranks the candidate pixels (corners first by decreasing
response, then every other pixel by decreasing gradient energy, ties by raster index).  The numpy
forms of these passes (a separable window max and min over the whole frame, a three-key
``lexsort`` of every candidate) cost about 1/3 of one Delaunay build at 10^6 nodes; these loops give
the same results exactly:

* :func:`corner_peaks` is :func:`hdmesh.image2d.saliency.susan_corners` of
  ``where(inside, response, 0)``, visiting only pixels with a positive response (few on natural and
  smooth images) and their windows;
* :func:`descending_order` is a stable LSD radix sort of the float keys' bit patterns (for
  non-negative floats the bit pattern orders as the value does), so equal keys keep their input
  (raster) order, as ``lexsort((raster, -key))`` does; :func:`ascending_order` and
  :func:`raster_order` are the same sort for the levels' cost order and the nodes' raster order.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hdmesh.errors import InputError

__all__ = ["corner_peaks", "edge_candidates", "descending_order", "ascending_order", "raster_order", "radix_order"]


@njit(cache=True)
def corner_peaks(response, inside, d):
    """Raster indices (k,) int64, in raster order, of the non-maximum-suppressed SUSAN corners.

    A pixel is a peak when it is ``inside``, its response is > 0 and no inside pixel of its
    ``(2d+1)^2`` window has a larger one; of peaks sharing a window the first in raster order
    stays (the plateau rule of :func:`hdmesh.image2d.saliency.susan_corners`).
    """
    h, w = response.shape
    peak = np.zeros((h, w), dtype=np.bool_)
    n = 0
    for y in range(h):
        for x in range(w):
            v = response[y, x]
            if not (inside[y, x] and v > 0):
                continue
            ok = True
            for yy in range(max(y - d, 0), min(y + d + 1, h)):
                for xx in range(max(x - d, 0), min(x + d + 1, w)):
                    if inside[yy, xx] and response[yy, xx] > v:
                        ok = False
                        break
                if not ok:
                    break
            if ok:
                peak[y, x] = True
                n += 1
    out = np.empty(n, dtype=np.int64)
    k = 0
    for y in range(h):
        for x in range(w):
            if not peak[y, x]:
                continue
            first = True  # no earlier peak (raster order) in the window
            for yy in range(max(y - d, 0), y + 1):
                hi = min(x + d + 1, w) if yy < y else x
                for xx in range(max(x - d, 0), hi):
                    if peak[yy, xx]:
                        first = False
                        break
                if not first:
                    break
            if first:
                out[k] = y * w + x
                k += 1
    return out[:k]


@njit(cache=True)
def _edge_keys(inside, corners, energy, idx, keys):
    """The inside pixels that are not ``corners`` (sorted raster indices), in raster order, and their
    sort keys: the complement of the bit pattern of ``energy + 0.0`` (ascending key = decreasing
    energy); ``ok`` is False when an energy is negative or NaN.  ``idx``, ``keys``: the caller's
    arrays with room for every inside pixel (numpy's: huge pages, fewer first-touch faults)."""
    h, w = inside.shape
    flat = energy.ravel()
    bits = flat.view(np.uint64)
    ok = True
    k = 0
    c = 0
    for y in range(h):
        for x in range(w):
            if not inside[y, x]:
                continue
            r = y * w + x
            while c < corners.shape[0] and corners[c] < r:
                c += 1
            if c < corners.shape[0] and corners[c] == r:
                continue
            v = flat[r]
            if not v >= 0:
                ok = False
            idx[k] = r
            keys[k] = ~bits[r] if v != 0 else ~np.uint64(0)  # -0.0 counts as 0.0

            k += 1
    return idx[:k], keys[:k], ok


def edge_candidates(inside, corners, energy) -> np.ndarray:
    """Raster indices of the ``inside`` (H, W) pixels not in ``corners`` (sorted raster indices), by
    decreasing ``energy`` (H, W) float64 >= 0, ties by raster index: one pass instead of a mask,
    two gathers and :func:`descending_order`'s temporaries, the same order.

    >>> edge_candidates(np.ones((2, 2), bool), np.array([1]), np.array([[0.5, 9.0], [0.5, 2.0]])).tolist()
    [3, 0, 2]
    """
    inside = np.ascontiguousarray(inside, dtype=np.bool_)
    n = int(np.count_nonzero(inside))
    idx, keys, ok = _edge_keys(inside, np.ascontiguousarray(corners, dtype=np.int64),
                               np.ascontiguousarray(energy, dtype=np.float64), np.empty(n, dtype=np.int64),
                               np.empty(n, dtype=np.uint64))
    if not ok:
        raise InputError("edge_candidates needs non-negative, non-NaN energies")
    return idx[_stable_order(keys)]


def radix_order(keys):
    """Stable ascending order (n,) int64 of uint64 ``keys``: an LSD radix sort with 16-bit digits
    (a digit all keys share is skipped).  The buffers are numpy's (huge pages), the passes compiled."""
    keys = np.ascontiguousarray(keys, dtype=np.uint64)
    n = keys.shape[0]
    return _radix(keys, np.arange(n, dtype=np.int64), keys.copy(), np.empty(n, dtype=np.int64),
                  np.empty(n, dtype=np.uint64))


@njit(cache=True)
def _radix(keys, idx, cur, idx2, cur2):
    """:func:`radix_order`'s passes: ``idx`` = arange, ``cur`` = a copy of ``keys``, two scratch arrays."""
    n = keys.shape[0]
    cnt = np.zeros((4, 65536), dtype=np.int64)
    mask = np.uint64(0xFFFF)
    for i in range(n):
        v = keys[i]
        for p in range(4):
            cnt[p, np.int64((v >> np.uint64(16 * p)) & mask)] += 1
    for p in range(4):
        c = cnt[p]
        if c.max() == n:
            continue
        s = 0
        for b in range(65536):
            t = c[b]
            c[b] = s
            s += t
        sh = np.uint64(16 * p)
        for i in range(n):
            v = cur[i]
            b = np.int64((v >> sh) & mask)
            j = c[b]
            c[b] = j + 1
            idx2[j] = idx[i]
            cur2[j] = v
        idx, idx2 = idx2, idx
        cur, cur2 = cur2, cur
    return idx


@njit(cache=True)
def _few_keys_order(keys, cap, ids, out):
    """Stable ascending order of uint64 ``keys`` holding at most ``cap`` distinct values, or an
    empty array when they hold more: one hash pass numbers the distinct keys, they are sorted
    alone, and one counting pass places every row (3 passes instead of the radix sort's 8).
    ``ids``, ``out``: the caller's (n,) int64 scratch and result (numpy's: huge pages)."""
    n = keys.shape[0]
    size = 16
    while size < 4 * cap:
        size *= 2
    shift = np.uint64(64 - int(np.log2(size)))
    used = np.zeros(size, dtype=np.bool_)
    tkey = np.empty(size, dtype=np.uint64)
    tid = np.empty(size, dtype=np.int64)
    vals = np.empty(cap, dtype=np.uint64)
    nd = 0
    golden = np.uint64(0x9E3779B97F4A7C15)
    for i in range(n):
        k = keys[i]
        h = np.int64((k * golden) >> shift)
        while used[h] and tkey[h] != k:
            h = (h + 1) & (size - 1)
        if not used[h]:
            if nd == cap:
                return np.zeros(0, dtype=np.int64)
            used[h] = True
            tkey[h] = k
            tid[h] = nd
            vals[nd] = k
            nd += 1
        ids[i] = tid[h]
    rank = np.empty(nd, dtype=np.int64)
    rank[np.argsort(vals[:nd])] = np.arange(nd)
    start = np.zeros(nd + 1, dtype=np.int64)
    for i in range(n):
        start[rank[ids[i]] + 1] += 1
    for r in range(nd):
        start[r + 1] += start[r]
    for i in range(n):
        r = rank[ids[i]]
        out[start[r]] = i
        start[r] += 1
    return out


def _stable_order(keys) -> np.ndarray:
    """Stable ascending order of uint64 keys: by distinct values when there are few, else radix."""
    if len(keys) >= 1 << 16:
        out = _few_keys_order(keys, max(len(keys) // 16, 1), np.empty(len(keys), dtype=np.int64),
                              np.empty(len(keys), dtype=np.int64))
        if len(out):
            return out
    return radix_order(keys)


def descending_order(values) -> np.ndarray:
    """Stable order (n,) int64 of non-negative float64 ``values`` by decreasing value.

    Equal values keep their input order; ``-0.0`` counts as ``0.0``.

    >>> descending_order(np.array([0.5, 2.0, 0.5, 0.0, 2.0])).tolist()
    [1, 4, 0, 2, 3]
    """
    v = np.ascontiguousarray(values, dtype=np.float64) + 0.0  # -0.0 + 0.0 is +0.0
    if len(v) and not v.min() >= 0:
        raise InputError("descending_order needs non-negative, non-NaN values")
    return _stable_order(~v.view(np.uint64))


def ascending_order(values) -> np.ndarray:
    """Stable order (n,) int64 of float64 ``values`` by increasing value: ``lexsort((arange(n), values))``.

    ``-0.0`` and ``0.0`` tie, as they compare equal; with a NaN the order is numpy's lexsort.

    >>> ascending_order(np.array([0.5, -2.0, 0.5, 0.0, -0.0])).tolist()
    [1, 3, 4, 0, 2]
    """
    v = np.ascontiguousarray(values, dtype=np.float64) + 0.0  # -0.0 + 0.0 is +0.0
    if np.isnan(v).any():
        return np.lexsort((np.arange(len(v)), v)).astype(np.int64)
    bits = v.view(np.uint64)
    neg = v < 0
    # the usual float -> unsigned map: negatives flipped whole, positives get the sign bit
    key = np.where(neg, ~bits, bits | np.uint64(1 << 63))
    return _stable_order(key)


def raster_order(xy) -> np.ndarray:
    """Stable order (n,) int64 of integer points ``xy`` (n, 2) by (y, x): ``lexsort((x, y))``.

    >>> raster_order(np.array([[3, 1], [0, 2], [1, 1], [3, 1]])).tolist()
    [2, 0, 3, 1]
    """
    p = np.asarray(xy, dtype=np.int64)
    if len(p) == 0:
        return np.zeros(0, dtype=np.int64)
    x = p[:, 0] - p[:, 0].min()
    y = p[:, 1] - p[:, 1].min()
    span = int(x.max()) + 1
    if (int(y.max()) + 1) * span >= 1 << 62:  # pragma: no cover - beyond any image
        return np.lexsort((p[:, 0], p[:, 1])).astype(np.int64)
    return _stable_order((y * span + x).astype(np.uint64))
