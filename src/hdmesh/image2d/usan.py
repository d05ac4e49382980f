"""USAN area loops of the SUSAN corner detector (Smith and Brady 1997), numba.

The 37-pixel circular mask, with a look-up table for integer images and the float form otherwise;
:mod:`hdmesh.image2d.saliency` turns the areas into the corner response.

Both loops run *row by row and offset by offset*: for one image row, the mask offsets are taken in
their fixed order and each adds its term to the whole row of sums.  Every pixel therefore sums its
37 terms in exactly the offset order (the same float result, bit for bit, as a per-pixel loop), while
the inner loop reads two contiguous rows (about twice as fast as a pixel-by-pixel gather).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def usan_lut(pad, lut, span, offsets, lo, hi, outside=0.0, g=0.0):
    """SUSAN USAN areas of an integer image padded by 3 (``lut[d + span] = exp(-(d/t)^6)``), at
    columns ``lo[y] <= x < hi[y]`` of each row ``y`` (``outside`` elsewhere).  ``g > 0``: the
    response ``g - n`` where ``n < g``, else 0, instead of the area ``n`` (:func:`_finish_row`)."""
    h = pad.shape[0] - 6
    w = pad.shape[1] - 6
    out = np.zeros((h, w), dtype=np.float64)
    for y in range(h):
        acc = out[y]
        c = pad[y + 3, 3:3 + w]
        for k in range(offsets.shape[0]):
            row = pad[y + 3 + offsets[k, 0]]
            o = 3 + offsets[k, 1]
            for x in range(lo[y], hi[y]):
                acc[x] += lut[np.int64(row[x + o]) - np.int64(c[x]) + span]
        _finish_row(acc, lo[y], hi[y], outside, g)
    return out


@njit(cache=True, inline="always")
def _finish_row(acc, lo, hi, outside, g):
    """One row done: ``outside`` where it was not computed; with ``g > 0`` the computed areas ``n``
    become the response ``g - n if n < g else 0`` (``np.where(n < g, g - n, 0.0)``, the same float
    operation), so no whole-image passes follow."""
    for x in range(lo):
        acc[x] = outside
    for x in range(hi, acc.shape[0]):
        acc[x] = outside
    if g > 0:
        for x in range(lo, hi):
            n = acc[x]
            acc[x] = g - n if n < g else 0.0


@njit(cache=True)
def usan_float(pad, t, offsets, lo, hi, outside=0.0, g=0.0):
    """SUSAN USAN areas of a float image padded by 3, at columns ``lo[y] <= x < hi[y]``; ``outside``
    and ``g`` as in :func:`usan_lut`."""
    h = pad.shape[0] - 6
    w = pad.shape[1] - 6
    out = np.zeros((h, w), dtype=np.float64)
    for y in range(h):
        acc = out[y]
        c = pad[y + 3, 3:3 + w]
        for k in range(offsets.shape[0]):
            row = pad[y + 3 + offsets[k, 0]]
            o = 3 + offsets[k, 1]
            for x in range(lo[y], hi[y]):
                d = (row[x + o] - c[x]) / t
                acc[x] += np.exp(-(d ** 6))
        _finish_row(acc, lo[y], hi[y], outside, g)
    return out
