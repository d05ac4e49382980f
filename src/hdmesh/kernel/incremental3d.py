"""Nested Delaunay tetrahedralizations of a growing point set, by continued insertion.

Private: the stream decoder (:mod:`hdmesh.codec.levels`) uses it to rebuild the levels of a 3D
hierarchy coarse to fine, the 3D counterpart of :mod:`hdmesh.kernel.incremental2d`.  Level *k* holds the
ids ``0 .. n_k - 1``, so the full Delaunay tetrahedralization of the next finer level is the current
one with the new nodes inserted (:func:`hdmesh.kernel.tetrahedralize._insert_range`, the kernel's own
Bowyer-Watson loop); each level's tetrahedra are then collected in canonical form and order and
the level's alpha filter is applied, exactly as :func:`hdmesh.tetra3d.level_simplices` does.

The result equals a from-scratch build: the Delaunay tetrahedralization of the symbolically
perturbed points is unique whatever the insertion order, and the perturbation follows the
lexicographic order of the points, which the stream's common frame does not change.  The
infinite vertex is the constant :data:`INF` (above every point id) instead of the point count,
so the point array can grow.  Anything unusual raises :class:`Unsupported` and the caller builds
from scratch.
"""

from __future__ import annotations

import numpy as np

from hdmesh.kernel.spacecurve import hilbert_keys, insertion_order
from hdmesh.kernel.tetrahedralize import _collect_canonical_inf, _insert_range, _start
from hdmesh.kernel.incremental2d import Unsupported
from hdmesh.kernel.predicates3d import MAX_EXTENT_BITS

__all__ = ["IncrementalDelaunay3D", "Unsupported", "INF"]

#: the infinite vertex: the kernel takes at most 2**26 points, so no point id reaches it
INF = 1 << 26


class IncrementalDelaunay3D:
    """The Delaunay tetrahedralization of ``points[:n]``, grown by :meth:`add`.

    Points are offsets in a fixed frame, non-negative and below ``2**MAX_EXTENT_BITS``.
    """

    def __init__(self):
        self.P = np.zeros((0, 3), np.int64)
        self.state = None  # the kernel's (tv, tn, mark, ntet, free, nfree, last)

    @property
    def n(self) -> int:
        return len(self.P)

    def add(self, new_points) -> None:
        """Insert the points that get the global ids ``n .. n + len(new_points) - 1``."""
        q = np.ascontiguousarray(new_points, dtype=np.int64)
        k = len(q)
        if k == 0:
            return
        if q.ndim != 2 or q.shape[1] != 3 or q.min() < 0 or q.max() >= 1 << MAX_EXTENT_BITS:
            raise Unsupported("coordinates outside the kernel's exact range")
        lo = self.n
        if lo + k >= INF:
            raise Unsupported("too many points for the kernel")
        P = np.concatenate([self.P, q])
        if self.state is None:
            if k < 4:
                raise Unsupported("fewer than 4 points")
            order = insertion_order(q)  # from scratch: the kernel's BRIO order
            ok, tv, tn, mark, a, b, c, d = _start(P, order, k, INF, 7 * k + 64)
            if not ok:
                raise Unsupported("the first points are coplanar")
            state = (tv, tn, mark, 5, np.empty(256, np.int32), 0, 0)
        else:
            # into an existing tetrahedralization: one Hilbert sweep (walks start next to their point)
            order = lo + np.argsort(hilbert_keys(q), kind="stable").astype(np.int64)
            a = b = c = d = -1
            state = self.state
        tv, tn, mark, ntet, free, nfree, last = state
        self.state = _insert_range(P, order, 0, k, INF, tv, tn, mark, ntet, free, nfree, last, a, b, c, d)
        self.P = P

    def full_tetrahedra(self, neighbors: bool = False):
        """The canonical Delaunay tetrahedra of all points so far, (m, 4) int64; with ``neighbors``,
        ``(simplices, neighbors)`` (``neighbors[i, k]`` across the face opposite ``simplices[i, k]``,
        -1 on the hull)."""
        if self.state is None:
            raise Unsupported("no tetrahedralization")
        from hdmesh.kernel.chunks import workers_for

        tv, tn, _, ntet = self.state[:4]
        parts = workers_for(ntet, COLLECT_CHUNK_MIN)
        if parts > 1:  # the same arrays in threads (hdmesh.kernel.collect3d)
            from hdmesh.kernel.collect3d import collect_canonical_threads

            out = collect_canonical_threads(tv[:ntet], tn[:ntet], self.n, INF, neighbors, parts)
        else:
            out = _collect_canonical_inf(tv[:ntet], tn[:ntet], self.n, INF, neighbors)
        return out if neighbors else out[0]


#: tetrahedra a thread's chunk of the canonical collection holds (each row ~0.1 us a pass)
COLLECT_CHUNK_MIN = 1 << 16
