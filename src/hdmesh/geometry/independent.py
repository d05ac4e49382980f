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


@njit(cache=True)
def greedy_independent_by_rank(rank, cand, indptr, indices):
    """The set :func:`greedy_independent` takes (no ``limit``), found in id order instead of cost order.

    ``rank`` (n,) int64 is each vertex's position in the cost order; ``cand`` (k,) the sorted ids
    the walk may take (eligible and not marked beforehand).  The walk takes ``v`` exactly when
    ``v`` is a candidate and no neighbour of lower rank was taken, so ``v`` is decided after its
    lower-ranked candidate neighbours (an explicit stack, each vertex decided once).  Visiting
    the candidates in id order keeps neighbours close in memory (ids of a mesh are spatially
    coherent; the cost order is not), and only they are visited.  The adjacency must be
    symmetric (a triangulation's is).  Returns the taken ids, sorted.
    """
    n = rank.shape[0]
    state = np.full(n, 2, dtype=np.int8)  # 0 undecided, 1 taken, 2 not taken (or never a candidate)
    for v in cand:
        state[v] = 0
    stack = np.empty(cand.shape[0] + 1, dtype=np.int64)
    nt = 0
    for v0 in cand:
        if state[v0] != 0:
            continue
        sp = 0
        stack[sp] = v0
        sp += 1
        while sp > 0:
            x = stack[sp - 1]
            rx = rank[x]
            verdict = 1
            for q in range(indptr[x], indptr[x + 1]):
                u = indices[q]
                if rank[u] < rx:
                    s = state[u]
                    if s == 1:
                        verdict = 2
                        break
                    if s == 0:
                        verdict = 0
                        stack[sp] = u
                        sp += 1
                        break
            if verdict != 0:
                state[x] = verdict
                if verdict == 1:
                    nt += 1
                sp -= 1
    out = np.empty(nt, dtype=np.int64)
    k = 0
    for v in cand:
        if state[v] == 1:
            out[k] = v
            k += 1
    return out
