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
  (raster) order, as ``lexsort((raster, -key))`` does.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hdmesh.errors import InputError

__all__ = ["corner_peaks", "descending_order"]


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
def _radix_order(keys):
    """Stable ascending order of uint64 ``keys`` (16-bit digits; a digit all keys share is skipped)."""
    n = keys.shape[0]
    cnt = np.zeros((4, 65536), dtype=np.int64)
    mask = np.uint64(0xFFFF)
    for i in range(n):
        v = keys[i]
        for p in range(4):
            cnt[p, np.int64((v >> np.uint64(16 * p)) & mask)] += 1
    idx = np.arange(n, dtype=np.int64)
    cur = keys.copy()
    idx2 = np.empty(n, dtype=np.int64)
    cur2 = np.empty(n, dtype=np.uint64)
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


def descending_order(values) -> np.ndarray:
    """Stable order (n,) int64 of non-negative float64 ``values`` by decreasing value.

    Equal values keep their input order; ``-0.0`` counts as ``0.0``.

    >>> descending_order(np.array([0.5, 2.0, 0.5, 0.0, 2.0])).tolist()
    [1, 4, 0, 2, 3]
    """
    v = np.ascontiguousarray(values, dtype=np.float64) + 0.0  # -0.0 + 0.0 is +0.0
    if len(v) and not v.min() >= 0:
        raise InputError("descending_order needs non-negative, non-NaN values")
    return _radix_order(~v.view(np.uint64))
