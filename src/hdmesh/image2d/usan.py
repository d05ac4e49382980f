"""USAN area loops of the SUSAN corner detector (Smith and Brady 1997), numba.

The 37-pixel circular mask, with a look-up table for 8-bit images and the float form otherwise;
:mod:`hdmesh.image2d.saliency` turns the areas into the corner response.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def usan_lut(pad, lut, span, offsets):
    """SUSAN USAN areas of an integer image padded by 3 (``lut[d + span] = exp(-(d/t)^6)``)."""
    h = pad.shape[0] - 6
    w = pad.shape[1] - 6
    out = np.zeros((h, w), dtype=np.float64)
    for y in range(h):
        for x in range(w):
            c0 = pad[y + 3, x + 3]
            acc = 0.0
            for k in range(offsets.shape[0]):
                acc += lut[pad[y + 3 + offsets[k, 0], x + 3 + offsets[k, 1]] - c0 + span]
            out[y, x] = acc
    return out


@njit(cache=True)
def usan_float(pad, t, offsets):
    """SUSAN USAN areas of a float image padded by 3."""
    h = pad.shape[0] - 6
    w = pad.shape[1] - 6
    out = np.zeros((h, w), dtype=np.float64)
    for y in range(h):
        for x in range(w):
            c0 = pad[y + 3, x + 3]
            acc = 0.0
            for k in range(offsets.shape[0]):
                d = (pad[y + 3 + offsets[k, 0], x + 3 + offsets[k, 1]] - c0) / t
                acc += np.exp(-(d ** 6))
            out[y, x] = acc
    return out
