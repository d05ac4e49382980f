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
from numba import njit

from hdmesh.kernel import cdt as _cdt
from hdmesh.kernel import predicates2d as predicates
from hdmesh.kernel import triangulate2d as k2
from hdmesh.kernel.canonical import bucket_insert
from hdmesh.kernel.sorting import radix_order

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

    def __init__(self, capacity: int = 0):
        self.n = 0
        # internal id -> coordinates and global id, global id -> internal id: buffers of ``_cap`` entries, the
        # first ``n`` in use (``xs`` ... are views), so a layer's points are written in place, not appended
        # by a copy of everything so far; :meth:`reserve` sizes them (and the triangle arrays) once
        self._cap = 0
        self._xb = self._yb = self._gb = self._ib = np.zeros(0, np.int64)
        self.tv = self.tn = None
        self.ntri = 0
        self.last = 0
        self.reserve(capacity)

    xs = property(lambda self: self._xb[:self.n])
    ys = property(lambda self: self._yb[:self.n])
    to_global = property(lambda self: self._gb[:self.n])
    to_internal = property(lambda self: self._ib[:self.n])

    def reserve(self, capacity: int) -> None:
        """Room for ``capacity`` points (the triangle arrays for ``2 capacity + 4`` triangles), so that
        adding up to that many costs no regrowth copies (the decoder knows its stream's node count)."""
        if capacity <= self._cap:
            return
        n = self.n
        for name in ("_xb", "_yb", "_gb", "_ib"):
            buf = np.empty(capacity, np.int64)
            buf[:n] = getattr(self, name)[:n]
            setattr(self, name, buf)
        self._cap = capacity
        if self.tv is not None and self.tv.shape[0] < 2 * capacity + 4:
            self.tv, self.tn = _grown(self.tv, self.tn, self.ntri, 2 * capacity + 4)

    def _room(self, hi) -> None:
        """Buffers for ``hi`` points and triangle arrays for ``2 hi + 4`` triangles."""
        if hi > self._cap:
            self.reserve(hi)
        if self.tv is not None and self.tv.shape[0] < 2 * hi + 4:
            self.tv, self.tn = _grown(self.tv, self.tn, self.ntri, 2 * hi + 4)

    def add(self, new_points) -> None:
        """Insert the points that get the global ids ``n .. n + len(new_points) - 1``."""
        q = np.asarray(new_points, dtype=np.int64)
        k = len(q)
        if k == 0:
            return
        if q.ndim != 2 or q.shape[1] != 2 or q.min() < 0 or q.max() >= 2**predicates.MAX_EXTENT_BITS:
            raise Unsupported("coordinates outside the kernel's exact range")
        lo, hi = self.n, self.n + k
        self._room(hi)
        if self.tv is not None:
            # into an existing triangulation: one compiled call (the Hilbert sweep, the insertion), as the
            # steps below do one by one for the first batch
            ids = np.arange(lo, hi, dtype=np.int64)
            self._insert(np.ascontiguousarray(q), ids, lo)
            return
        qx, qy = np.ascontiguousarray(q[:, 0]), np.ascontiguousarray(q[:, 1])
        brio = k2.insertion_order(qx, qy).astype(np.int64)  # from scratch: the kernel's BRIO order
        self._xb[lo:hi] = q[brio, 0]
        self._yb[lo:hi] = q[brio, 1]
        self._gb[lo:hi] = lo + brio
        self._ib[lo + brio] = np.arange(lo, hi)
        order = np.arange(hi, dtype=np.int64)
        status, tv, tn, ntri, _, _ = k2.start_triangulation(self._xb, self._yb, order, hi, 2 * self._cap + 4)
        if status != k2.OK:
            raise Unsupported(f"kernel status {status}")
        self.tv, self.tn, self.ntri = tv, tn, ntri
        # start_triangulation may have swapped the third point: order then says who goes when
        status, self.ntri, self.last, _, _ = k2.insert_points(self._xb, self._yb, order, 3, hi, self.tv, self.tn,
                                                               self.ntri, self.last)
        if status != k2.OK:
            self.tv = None
            raise Unsupported(f"kernel status {status}")
        self.n = hi

    def _insert(self, q, ids, lo) -> None:
        """:func:`_continue` of the points ``q`` with global ids ``ids`` after the ``lo`` points so far."""
        status, self.ntri, self.last = _continue(self._xb, self._yb, self._gb, self._ib, lo, self.tv, self.tn,
                                                 self.ntri, self.last, q, ids)
        if status != k2.OK:
            self.tv = None
            raise Unsupported(f"kernel status {status}")
        self.n = lo + len(q)

    def extend_renumbered(self, new_ids, q_all) -> None:
        """Renumber the points so far (global id ``g`` becomes ``new_ids[g]``, distinct) and insert the
        rows of ``q_all`` that no point has yet, each with its row number as id: afterwards the
        triangulation is the Delaunay triangulation of all of ``q_all``, numbered by row -- what
        :meth:`add` of ``q_all`` from scratch gives (it is unique, whatever the insertion order).  Lets
        a decoder continue a triangulation of a subset (the base layer's loop nodes) to the whole level.
        Raises :class:`Unsupported` where ``q_all`` disagrees with the points so far."""
        q = np.ascontiguousarray(q_all, dtype=np.int64)
        new_ids = np.asarray(new_ids, dtype=np.int64)
        n_all = len(q)
        if (self.tv is None or new_ids.shape != (self.n,) or q.ndim != 2 or q.shape[1] != 2 or not n_all
                or q.min() < 0 or q.max() >= 2**predicates.MAX_EXTENT_BITS or new_ids.min() < 0
                or new_ids.max() >= n_all):
            raise Unsupported("cannot renumber")
        to_global = new_ids[self.to_global]
        if (len(np.unique(new_ids)) != len(new_ids) or not np.array_equal(q[to_global, 0], self.xs)
                or not np.array_equal(q[to_global, 1], self.ys)):
            raise Unsupported("the points so far are not those rows")
        have = np.zeros(n_all, dtype=bool)
        have[new_ids] = True
        rest = np.flatnonzero(~have)
        n = self.n
        self._room(n_all)
        self._gb[:n] = to_global
        self._ib[to_global] = np.arange(n)
        if len(rest):
            self._insert(np.ascontiguousarray(q[rest]), rest, n)

    def level(self, loops, *, keep: bool = True, checked=None) -> np.ndarray:
        """The constrained Delaunay triangles of all points so far with ``loops`` (global ids), inside
        the loops by the even-odd rule, as (m, 3) global ids in canonical order.

        ``keep=False`` lets the constraint insertion work on the triangulation itself (the last level:
        no more points will come), saving a copy.  ``checked``: ``(concatenation, lengths)`` of
        ``loops`` where the caller knows what :func:`loop_segments` checks (every loop at least 3
        ids in ``[0, n)``, no id twice): the segments are then formed without checking again.
        """
        if self.tv is None or not len(loops):
            raise Unsupported("no triangulation")
        seg = None
        if checked is None:
            seg = loop_segments(loops, self.n)
        if checked is None and seg is None:  # not simple disjoint loops: the from-scratch checks name the fault
            from hdmesh.kernel.validate import _as_segments

            seg = np.concatenate([np.column_stack([lp, np.roll(lp, -1)]) for lp in loops]).astype(np.int64)
            try:
                seg = _as_segments(seg, self.n)
            except Exception as exc:  # noqa: BLE001 - the rebuild reports it properly
                raise Unsupported(str(exc)) from None
        # two compiled calls a level: copy, constraint insertion and the even-odd parities; then the domain's
        # triangles in global ids and canonical order, into an array allocated here
        if checked is not None:  # the segments formed in the compiled call
            cat, lens = checked
            status, tv, par, m = _cut_loops(self.xs, self.ys, self.tv, self.tn, self.ntri, np.ascontiguousarray(cat),
                                            np.ascontiguousarray(lens), self.to_internal, keep)
        else:
            status, tv, par, m = _cut_level(self.xs, self.ys, self.tv, self.tn, self.ntri, self.to_internal[seg],
                                            keep)
        if not keep:
            self.tv = None
        if status != _cdt.OK:
            raise Unsupported(f"constraint status {status}")
        tri = np.empty((m, 3), dtype=np.int64)
        from hdmesh.kernel.chunks import workers_for

        parts = workers_for(m, FILL_CHUNK_MIN)
        if parts > 1:
            _fill_canonical_threads(tv, par, self.ntri, self.to_global, self.n, tri, parts)
        else:
            _fill_canonical(tv, par, self.ntri, self.to_global, self.n, tri)
        return tri


def loop_segments(loops, n):
    """The segments ``(lp[i], lp[i + 1 mod len])`` of every loop, loops in order, as (k, 2) int64 -- or
    None unless the loops are what :func:`hdmesh.kernel.validate._as_segments` accepts as closed loops:
    each at least 3 ids in ``[0, n)``, no id twice in all of them.  (That is the same condition: a
    repeated id is an end of 4 segments, a loop of 2 repeats its segment, a loop of 1 has zero length.)
    Vectorised over the loops: O(1) numpy calls, not O(loops)."""
    lens = np.fromiter((len(lp) for lp in loops), dtype=np.int64, count=len(loops))
    if lens.min() < 3:
        return None
    cat = np.concatenate(loops)
    if cat.dtype.kind not in "iu":
        return None
    cat = cat.astype(np.int64, copy=False)
    if cat.min() < 0 or cat.max() >= n or np.bincount(cat, minlength=n).max() > 1:
        return None
    return np.column_stack([cat, cat[_next_in_loops(lens)]])


def _next_in_loops(lens):
    """Index of each entry's successor in its loop, loops of ``lens`` (all > 0) concatenated."""
    ends = np.cumsum(lens)
    nxt = np.arange(1, int(ends[-1]) + 1)
    nxt[ends - 1] = ends - lens  # each loop's last id is followed by its first
    return nxt


@njit(cache=True)
def _cut_loops(xs, ys, tv, tn, ntri, cat, lens, to_internal, keep):
    """:func:`_cut_level` of checked loops given as their concatenation ``cat`` and lengths ``lens``:
    the segments ``(lp[i], lp[i + 1 mod len])`` in internal ids, formed here."""
    seg = np.empty((cat.shape[0], 2), np.int64)
    s = 0
    for lp in range(lens.shape[0]):
        for j in range(lens[lp]):
            seg[s + j, 0] = to_internal[cat[s + j]]
            seg[s + j, 1] = to_internal[cat[s + j + 1 if j + 1 < lens[lp] else s]]
        s += lens[lp]
    return _cut_level(xs, ys, tv, tn, ntri, seg, keep)


@njit(cache=True)
def _cut_level(xs, ys, tv, tn, ntri, seg, keep):
    """The first half of :meth:`IncrementalCDT.level`: the segments (internal ids) inserted into a copy of
    ``tv``, ``tn`` (into themselves when ``keep`` is False) and each triangle's even-odd parity
    (:func:`_parities`).  Returns ``(status, tv, parities, triangles in the domain)``; :func:`_fill_canonical`
    writes them out."""
    if keep:  # the triangles in use (segment insertion flips edges: it never adds a triangle)
        tv = tv[:ntri].copy()
        tn = tn[:ntri].copy()
    status, tc, _, _, _ = _cdt.insert_segments(xs, ys, tv, tn, ntri, seg)
    if status != _cdt.OK:
        return status, tv, np.zeros(0, np.int8), 0
    par = _parities(tv, tn, tc, ntri, seg.shape[0])
    m = 0
    for t in range(ntri):
        if par[t] == 1:
            m += 1
    return status, tv, par, m


@njit(cache=True)
def _parities(tv, tn, tc, ntri, nseg):
    """Each triangle's even-odd parity (1: in the domain), as :func:`hdmesh.kernel.cdt.inside_triangles`
    finds it: 0 on the ghost triangles, flipped across each constraint edge.  Where the ``nseg``
    (distinct) segments are exactly the hull edges (a loop around the whole node set: a full frame) that
    walk is known beforehand: every finite triangle is in."""
    hull = 0
    on_hull = True
    for t in range(ntri):
        if tv[t, 2] < 0:  # a ghost (u, v, INF): its hull edge is opposite INF
            hull += 1
            on_hull = on_hull and tc[t, 2] != 0
    if on_hull and hull == nseg:
        par = np.empty(ntri, np.int8)
        for t in range(ntri):
            par[t] = 1 if tv[t, 2] >= 0 else 0
        return par
    return _cdt.even_odd_parities(tv, tn, tc, ntri)


@njit(cache=True)
def _fill_canonical(tv, par, ntri, to_global, n, out):
    """``out`` (m, 3) = ``hdmesh.kernel.canonical.sorted_triangles_min_first`` of the domain's triangles
    (parity 1) in global ids, in O(m + n) without intermediate (m, 3) arrays: each triangle's smallest id
    found once (a bucket count, :func:`_fill_mins`), then each triangle rotated to start there and placed
    in its bucket, sorted there by the other two ids (:func:`_fill_place`; rows are distinct: the
    canonical order exactly).  ``out`` is the caller's (a plain numpy array, so a frozen Level holds it
    without a copy).  :func:`_fill_canonical_threads` does the same in threads."""
    start = np.zeros(n + 1, dtype=np.int64)
    amin = np.empty(ntri, dtype=np.int64)
    _fill_mins(tv, par, to_global, amin, start, 0, ntri)
    for v in range(n):
        start[v + 1] += start[v]
    fill = start[:n].copy()
    _fill_place(tv, amin, to_global, start, fill, out, 0, n)


@njit(cache=True, nogil=True)
def _fill_mins(tv, par, to_global, amin, count, lo, hi):
    """Triangles ``lo .. hi - 1``: ``amin`` their smallest global id (-1 outside the domain), and
    ``count[a + 1]`` incremented for each smallest id ``a``."""
    for t in range(lo, hi):
        amin[t] = -1
        if par[t] == 1:
            a = min(to_global[tv[t, 0]], min(to_global[tv[t, 1]], to_global[tv[t, 2]]))
            amin[t] = a
            count[a + 1] += 1


@njit(cache=True, nogil=True)
def _fill_place(tv, amin, to_global, start, fill, out, a_lo, a_hi):
    """Every triangle whose smallest id is in ``[a_lo, a_hi)``, rotated to start there, into its bucket of
    ``out`` (sorted within it): one thread's id range writes only its own buckets."""
    for t in range(amin.shape[0]):
        a = amin[t]
        if a < a_lo or a >= a_hi:
            continue
        x, y, z = to_global[tv[t, 0]], to_global[tv[t, 1]], to_global[tv[t, 2]]
        if y == a:
            b, c = z, x
        elif z == a:
            b, c = x, y
        else:
            b, c = y, z
        bucket_insert(out, start, fill, a, b, c)


#: triangles a thread's chunk of the canonical fill holds (a few tens of ns each)
FILL_CHUNK_MIN = 1 << 15


def _fill_canonical_threads(tv, par, ntri, to_global, n, out, parts):
    """:func:`_fill_canonical` in ``parts`` threads: the smallest ids by chunks of triangles (a count array
    each), then the placement by ranges of smallest ids holding about as many rows each (each thread scans
    every triangle's smallest id but moves only its own rows).  The same array: a bucket's sorted content
    does not depend on the order its rows arrive in."""
    from hdmesh.kernel.chunks import chunk_bounds, run_all

    amin = np.empty(ntri, dtype=np.int64)
    counts = [np.zeros(n + 1, dtype=np.int64) for _ in range(parts)]
    b = chunk_bounds(ntri, parts)
    run_all([(_fill_mins, tv, par, to_global, amin, counts[k], int(b[k]), int(b[k + 1])) for k in range(parts)])
    start = np.cumsum(np.sum(counts, axis=0))
    fill = start[:n].copy()
    cuts = np.searchsorted(start[:n], np.arange(1, parts) * (out.shape[0] / parts)).tolist()
    ids = [0] + cuts + [n]
    run_all([(_fill_place, tv, amin, to_global, start, fill, out, ids[k], ids[k + 1]) for k in range(parts)])


@njit(cache=True)
def _grown(tv, tn, ntri, cap):
    """The triangle arrays with ``cap`` rows, the first ``ntri`` copied (the rest unused, -2)."""
    ntv = np.full((cap, 3), -2, np.int32)
    ntn = np.full((cap, 3), -2, np.int32)
    ntv[:ntri] = tv[:ntri]
    ntn[:ntri] = tn[:ntri]
    return ntv, ntn


@njit(cache=True)
def _continue(xb, yb, gb, ib, lo, tv, tn, ntri, last, q, ids):
    """:meth:`IncrementalCDT.add` into an existing triangulation: the new points ``q`` (global ids ``ids``)
    sorted along a Hilbert curve (one sweep: every walk starts next to its point; BRIO's sparse early rounds
    walk far across the big mesh, 2x slower measured at 10^6), written after the ``lo`` points so far into
    the buffers (coordinates ``xb``, ``yb``, internal -> global ``gb``, global -> internal ``ib``; all with
    room for them, and ``tv``, ``tn`` for ``2 (lo + len(q)) + 4`` triangles) and inserted.  Returns
    ``(status, ntri, last)``."""
    k = q.shape[0]
    hi = lo + k
    qx = q[:, 0].copy()
    qy = q[:, 1].copy()
    brio = radix_order(k2._hilbert_keys(qx, qy, 12))  # stable: mergesort's order, 24-bit keys in 3 passes
    for j in range(k):
        xb[lo + j] = q[brio[j], 0]
        yb[lo + j] = q[brio[j], 1]
        gb[lo + j] = ids[brio[j]]
        ib[ids[brio[j]]] = lo + j
    order = np.arange(hi).astype(np.int64)
    status, ntri2, last2, _, _ = k2.insert_points(xb, yb, order, lo, hi, tv, tn, ntri, last)
    return status, ntri2, last2
