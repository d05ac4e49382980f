"""Greedy independent sets on a vertex graph (paper sections 2.1, 2.3 and 3.1).

One routine serves the 2D and the 3D hierarchies: walk the candidates in cost order, take an
eligible unmarked vertex and mark its neighbours, so no two taken vertices share an edge (the
removed nodes of a level form an independent set, which keeps every level Delaunay).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def greedy_independent(order, eligible, indptr, indices, marked, limit=-1):
    """Walk ``order``; take an ``eligible`` vertex that is not marked and mark it and its neighbours.

    ``indptr``/``indices`` are the CSR adjacency, ``marked`` (n,) bool is updated in place; ``limit``
    >= 0 stops after that many (the paper's "a certain percentage"), -1 walks the whole order.
    Returns the taken ids in the order taken.
    """
    out = np.empty(order.shape[0], dtype=np.int64)
    k = 0
    for t in range(order.shape[0]):
        if k == limit:
            break
        v = order[t]
        if marked[v] or not eligible[v]:
            continue
        out[k] = v
        k += 1
        marked[v] = True
        for q in range(indptr[v], indptr[v + 1]):
            marked[indices[q]] = True
    return out[:k]
