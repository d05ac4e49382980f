"""Stable orders of non-negative integer keys by an LSD radix sort (numba).

For the decoder's per-layer sorts (a layer's Hilbert keys before insertion, its packed lexicographic
keys before numbering): tens of thousands of keys of at most a few tens of bits, where a comparison
sort (numba's ``argsort``) costs ~60-90 ns a key and two or three counting passes ~10.  Stable, so the
order is exactly a stable ``argsort``'s.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def radix_order(keys):
    """Stable ascending order (n,) int64 of the non-negative int64 ``keys``: LSD passes of 11-bit digits
    (16-bit from 2**17 keys), as many as the largest key's bit length needs, a digit all keys share
    skipped.

    Examples
    --------
    >>> radix_order(np.array([5, 3, 5, 0, 3], dtype=np.int64))
    array([3, 1, 4, 0, 2])
    """
    n = keys.shape[0]
    idx = np.arange(n, dtype=np.int64)
    if n < 2:
        return idx
    top = np.int64(0)
    for i in range(n):
        if keys[i] > top:
            top = keys[i]
    nbits = 0
    while top > 0:
        top >>= 1
        nbits += 1
    width = 16 if n >= 1 << 17 else 11
    size = 1 << width
    mask = np.int64(size - 1)
    cur = keys.copy()
    idx2 = np.empty(n, dtype=np.int64)
    cur2 = np.empty(n, dtype=np.int64)
    cnt = np.empty(size, dtype=np.int64)
    for shift in range(0, nbits, width):
        cnt[:] = 0
        for i in range(n):
            cnt[(cur[i] >> shift) & mask] += 1
        if cnt[(cur[0] >> shift) & mask] == n:  # one digit value: the pass would keep the order
            continue
        s = 0
        for b in range(size):
            c = cnt[b]
            cnt[b] = s
            s += c
        for i in range(n):
            v = cur[i]
            b = (v >> shift) & mask
            j = cnt[b]
            cnt[b] = j + 1
            idx2[j] = idx[i]
            cur2[j] = v
        idx, idx2 = idx2, idx
        cur, cur2 = cur2, cur
    return idx
