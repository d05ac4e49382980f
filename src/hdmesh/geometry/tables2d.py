"""Combinatorial tables of a 2D triangulation (numba loops): CSR vertex adjacency.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hdmesh.kernel.csr import counts_to_offsets


@njit(cache=True)
def triangle_adjacency(simplices, n, seg_from, seg_to):
    """CSR vertex adjacency of a triangulated domain, without sorting.

    Every directed edge ``a -> b`` of a CCW triangle gives ``b`` as a neighbour
    of ``a``; an interior edge appears in both directions.  A boundary edge
    appears once, as the loop segment ``u -> v`` (object on the left), so ``u``
    is added to ``v``'s list from the segments ``seg_from -> seg_to``.
    Returns ``(indptr (n+1,) int64, indices int32)``; each list holds distinct ids (int32: half
    the memory traffic of the largest per-level table; ids of a 2D level are far below 2^31).
    """
    cnt = np.zeros(n + 1, dtype=np.int64)
    m = simplices.shape[0]
    for t in range(m):
        for i in range(3):
            cnt[simplices[t, i] + 1] += 1
    for s in range(seg_to.shape[0]):
        cnt[seg_to[s] + 1] += 1
    fill = counts_to_offsets(cnt)
    out = np.empty(cnt[n], dtype=np.int32)
    for t in range(m):
        for i in range(3):
            a = simplices[t, i]
            out[fill[a]] = simplices[t, (i + 1) % 3]
            fill[a] += 1
    for s in range(seg_to.shape[0]):
        v = seg_to[s]
        out[fill[v]] = seg_from[s]
        fill[v] += 1
    return cnt, out
