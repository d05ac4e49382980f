"""Nested constrained Delaunay triangulations of a growing point set, by continued insertion.

Private: the stream decoder (:mod:`hdmesh.codec.levels`) uses it to rebuild the levels of a 2D
hierarchy coarse to fine.  The levels are nested (level *k* is the ids ``0 .. n_k - 1``), so the
*unconstrained* Delaunay triangulation of the next finer level is the current one with the new
nodes inserted (:func:`hdmesh.kernel.triangulate2d.insert_points`, the kernel's own Bowyer-Watson loop):
all levels together cost one build of the finest level, not one build each.  Each level's
constrained triangulation is then a copy of that triangulation with the level's loops inserted
(:func:`hdmesh.kernel.cdt.insert_segments`) and the even-odd domain cut out, exactly as
:func:`hdmesh.constrained_delaunay2d` does from scratch.

Why the result equals a from-scratch build: the Delaunay triangulation of the symbolically
perturbed points is unique whatever the insertion order, and the perturbation is driven by the
lexicographic order of the coordinates, which a common translation does not change; so the
triangulation reached by continued insertion, in the frame of the whole stream, is the one the
kernel computes for the level alone.  The decoder's tests compare the two on every level.

Anything unusual (coordinates beyond the kernel's exact range, a kernel status other than OK,
segments that do not validate) raises :class:`Unsupported`: the caller then builds that level
from scratch, which reports the fault with the kernel's own message.
"""

from __future__ import annotations

import numpy as np

from hdmesh.kernel import cdt as _cdt
from hdmesh.kernel import triangulate2d as k2
from hdmesh.kernel import predicates2d as predicates

__all__ = ["IncrementalCDT", "Unsupported"]


class Unsupported(Exception):
    """The continued insertion cannot take this input; build the level from scratch instead."""


class IncrementalCDT:
    """The Delaunay triangulation of ``points[:n]``, grown by :meth:`add`, cut by :meth:`level`.

    Points are given in a fixed frame with non-negative coordinates below
    ``2**predicates.MAX_EXTENT_BITS`` (the stream's offsets from its bounding box).  Internally the
    points are numbered in insertion order (the first batch in the kernel's BRIO order, later ones
    along a Hilbert curve), as
    :func:`hdmesh.kernel.triangulate2d.delaunay_local` does, so consecutive insertions touch nearby memory.
    """

    def __init__(self):
        self.n = 0
        self.xs = np.zeros(0, np.int64)   # internal id -> coordinates
        self.ys = np.zeros(0, np.int64)
        self.to_global = np.zeros(0, np.int64)
        self.to_internal = np.zeros(0, np.int64)
        self.tv = self.tn = None
        self.ntri = 0
        self.last = 0

    def add(self, new_points) -> None:
        """Insert the points that get the global ids ``n .. n + len(new_points) - 1``."""
        q = np.asarray(new_points, dtype=np.int64)
        k = len(q)
        if k == 0:
            return
        if q.ndim != 2 or q.shape[1] != 2 or q.min() < 0 or q.max() >= 2**predicates.MAX_EXTENT_BITS:
            raise Unsupported("coordinates outside the kernel's exact range")
        lo, hi = self.n, self.n + k
        qx, qy = np.ascontiguousarray(q[:, 0]), np.ascontiguousarray(q[:, 1])
        if self.tv is None:  # from scratch: the kernel's BRIO order
            brio = k2.insertion_order(qx, qy).astype(np.int64)
        else:
            # into an existing triangulation: one Hilbert sweep, every walk starts next to its point.
            # (BRIO's sparse early rounds walk far across the big mesh: 2x slower, measured at 10^6)
            brio = np.argsort(k2._hilbert_keys(qx, qy, 12), kind="stable").astype(np.int64)
        self.xs = np.concatenate([self.xs, q[brio, 0]])
        self.ys = np.concatenate([self.ys, q[brio, 1]])
        self.to_global = np.concatenate([self.to_global, lo + brio])
        inv = np.empty(k, np.int64)
        inv[brio] = np.arange(lo, hi)
        self.to_internal = np.concatenate([self.to_internal, inv])
        order = np.arange(hi, dtype=np.int64)
        cap = 2 * hi + 4
        if self.tv is None:
            status, tv, tn, ntri, _, _ = k2.start_triangulation(self.xs, self.ys, order, hi, cap)
            if status != k2.OK:
                raise Unsupported(f"kernel status {status}")
            self.tv, self.tn, self.ntri, first = tv, tn, ntri, 3
        else:
            tv = np.full((cap, 3), -2, np.int32)
            tn = np.full((cap, 3), -2, np.int32)
            tv[: self.ntri] = self.tv[: self.ntri]
            tn[: self.ntri] = self.tn[: self.ntri]
            self.tv, self.tn, first = tv, tn, lo
        # start_triangulation may have swapped the third point: order then says who goes when
        status, self.ntri, self.last, _, _ = k2.insert_points(self.xs, self.ys, order, first, hi, self.tv, self.tn,
                                                               self.ntri, self.last)
        if status != k2.OK:
            self.tv = None
            raise Unsupported(f"kernel status {status}")
        self.n = hi

    def level(self, loops, *, keep: bool = True) -> np.ndarray:
        """The constrained Delaunay triangles of all points so far with ``loops`` (global ids), inside
        the loops by the even-odd rule, as (m, 3) global ids in canonical order.

        ``keep=False`` lets the constraint insertion work on the triangulation itself (the last level:
        no more points will come), saving a copy.
        """
        from hdmesh.kernel.validate import _as_segments
        from hdmesh.kernel.canonical import canonical_simplices

        if self.tv is None or not len(loops):
            raise Unsupported("no triangulation")
        seg = np.concatenate([np.column_stack([lp, np.roll(lp, -1)]) for lp in loops]).astype(np.int64)
        try:
            seg = _as_segments(seg, self.n)  # the from-scratch path's checks: closed loops, no repeats
        except Exception as exc:  # noqa: BLE001 - the rebuild reports it properly
            raise Unsupported(str(exc)) from None
        seg = self.to_internal[seg]
        tv, tn = (self.tv.copy(), self.tn.copy()) if keep else (self.tv, self.tn)
        status, tc, _, _, _ = _cdt.insert_segments(self.xs, self.ys, tv, tn, self.ntri, seg)
        if not keep:
            self.tv = None
        if status != _cdt.OK:
            raise Unsupported(f"constraint status {status}")
        tri = self.to_global[_cdt.inside_triangles(tv, tn, tc, self.ntri)]
        return canonical_simplices(tri)
