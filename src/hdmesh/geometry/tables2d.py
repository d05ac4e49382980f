"""Combinatorial tables of a 2D triangulation (numba loops): CSR vertex adjacency.
"""

from __future__ import annotations

import numpy as np
from numba import njit


def triangle_adjacency(simplices, n, seg_from, seg_to):
    """CSR vertex adjacency of a triangulated domain, without sorting.

    Every directed edge ``a -> b`` of a CCW triangle gives ``b`` as a neighbour
    of ``a``; an interior edge appears in both directions.  A boundary edge
    appears once, as the loop segment ``u -> v`` (object on the left), so ``u``
    is added to ``v``'s list from the segments ``seg_from -> seg_to``.
    Returns ``(indptr (n+1,) int64, indices int32)``; each list holds distinct ids (int32: half
    the memory traffic of the largest per-level table; ids of a 2D level are far below 2^31).
    The arrays are numpy's (numpy asks for huge pages on big blocks, numba's allocator does not:
    fewer first-touch page faults), filled by two compiled passes.
    """
    cnt = np.zeros(n + 1, dtype=np.int64)
    _count(simplices, seg_to, cnt)
    fill = cnt[:n].copy()
    out = np.empty(int(cnt[n]), dtype=np.int32)
    _fill(simplices, seg_from, seg_to, fill, out)
    return cnt, out


@njit(cache=True)
def _count(simplices, seg_to, cnt):
    """Each vertex's list length, then the offsets (in place)."""
    m = simplices.shape[0]
    for t in range(m):
        for i in range(3):
            cnt[simplices[t, i] + 1] += 1
    for s in range(seg_to.shape[0]):
        cnt[seg_to[s] + 1] += 1
    for v in range(cnt.shape[0] - 1):
        cnt[v + 1] += cnt[v]


@njit(cache=True)
def _fill(simplices, seg_from, seg_to, fill, out):
    """The lists, in the order the triangles and then the segments give them."""
    m = simplices.shape[0]
    for t in range(m):
        for i in range(3):
            a = simplices[t, i]
            out[fill[a]] = simplices[t, (i + 1) % 3]
            fill[a] += 1
    for s in range(seg_to.shape[0]):
        v = seg_to[s]
        out[fill[v]] = seg_from[s]
        fill[v] += 1
