"""Fast exact level meshes for the decoder: one build of the finest level, local removals down.

The levels of a stream are nested: in canonical ids (``docs/stream.md`` section 4) level *k* holds
the ids ``0 .. n_k - 1``, and the coarser level is the finer one minus the ids ``n_k .. n_{k+1} - 1``,
which the builders chose as an *independent set* (paper section 2.1).  Both builders already have
exact local removals that equal a rebuild (tested by their owners):

* 2D (``"cdt2d"``): :func:`hdmesh.image2d.hierarchy.local_level_simplices` on the finer level's constrained
  Delaunay triangles, with the coarser level's loops and the removed boundary nodes;
* 3D (``"alpha3d"``): :func:`hdmesh.kernel.api.remove_vertices3d` on the finer level's *full* Delaunay
  tetrahedra, followed by the coarser level's alpha filter
  (:func:`hdmesh.tetra3d.alpha.keep_mask` of ``info["alpha"]``, exactly what
  :func:`hdmesh.tetra3d.level_simplices` applies).

:class:`Deriver` objects do one of two things per level: ``build`` (the rebuild the header names,
from scratch) or ``derive`` (from the next finer level's state).  ``derive`` raises
:class:`NotDerivable` when a precondition of the local removal does not hold for this stream (the
removed set is not independent in the finer mesh, a new loop appears, a removed boundary node's
triangle holds another node, ...); the decoder then falls back to ``build`` for that level.
Each derived result is also checked cheaply (2D: every constraint segment is an edge, triangle count
by Euler's formula) before it is accepted.
"""

from __future__ import annotations

import contextlib

import numpy as np
from numba import njit

from hdmesh.kernel.canonical import as_canonical, canonical_simplices

__all__ = ["NotDerivable", "get_deriver", "get_incremental", "level_paths", "rebuild_only", "DEFAULT_PATHS"]


class NotDerivable(Exception):
    """A precondition of the local removal fails: rebuild this level instead."""


class CDT2DDeriver:
    """2D: state = the level's canonical constrained Delaunay triangles (global ids = prefix ids)."""

    def build(self, points, n, loops, info):
        from hdmesh.image2d.hierarchy import level_simplices

        simp = as_canonical(level_simplices(points, np.arange(n), loops))
        return simp, simp

    def derive(self, points, n_c, n_f, fine_state, fine_loops, coarse_loops, info):
        from hdmesh.image2d.hierarchy import local_level_simplices

        fine = fine_state
        pts = np.ascontiguousarray(points[:n_f], dtype=np.int64)
        new = fine >= n_c
        # independence in the finer CDT: no edge joins two removed nodes (a new loop fails here too)
        if np.any((new[:, 0] & new[:, 1]) | (new[:, 1] & new[:, 2]) | (new[:, 2] & new[:, 0])):
            raise NotDerivable("removed nodes share an edge of the finer mesh")
        if len(coarse_loops) != len(fine_loops) or not len(coarse_loops):
            raise NotDerivable("the loops change in number")
        for lp in coarse_loops:
            if len(lp) < 3 or int(lp.max()) >= n_c:
                raise NotDerivable("a coarse loop holds a removed node")
        loop_f = np.concatenate(fine_loops)
        bnd = np.zeros(len(pts), dtype=np.bool_)
        bnd[loop_f[loop_f >= n_c]] = True
        removed_b = np.flatnonzero(bnd)
        if len(removed_b):
            self._check_boundary_triangles(pts, fine_loops, removed_b)
        removed = np.arange(n_c, len(pts), dtype=np.int64)
        simp = local_level_simplices(pts, fine, removed, list(coarse_loops), bnd)
        simp = as_canonical(simp)
        self._check_result(simp, fine, n_c, len(pts), fine_loops, coarse_loops)
        return simp, simp

    def insert(self, points, n_c, n_f, coarse, coarse_loops, fine_loops, located):
        """The finer level's triangles from the coarser level's by inserting the new nodes.

        ``located`` (n_f - n_c,) int64: for each new node (id ``n_c + j``) the row of ``coarse`` whose
        closed triangle holds it (the triangle coder's own location, 6.5), -1 for new loop nodes.
        An interior node splits its triangle (3 triangles; 4 with the neighbour when it lies on an
        unconstrained edge); a new loop node ``v`` between its loop neighbours ``a``, ``b`` either adds
        the triangle ``a v b`` outside the coarse domain, or splits the coarse triangle on ``a-b`` into
        ``a v c``, ``v b c``.  Then Lawson flips from the new triangles (the builders'
        :func:`hdmesh.image2d._geom.lawson_flip`, the kernel's perturbed ``incircle``): a constrained
        triangulation whose free edges are all locally Delaunay is the unique CDT, so the result
        equals :func:`hdmesh.image2d.hierarchy.level_simplices`.  Raises :class:`NotDerivable` where the
        start triangulation cannot be formed this way (a node outside the coarse triangles, two new
        nodes in one triangle, adjacent new loop nodes, a new loop, ...).
        """
        from hdmesh.kernel.cdt_removal import assemble_level, lawson_flip, merge_rows

        pts = np.ascontiguousarray(points[:n_f], dtype=np.int64)
        if len(fine_loops) != len(coarse_loops):
            raise NotDerivable("new loops")
        C = coarse
        new_ids = np.arange(n_c, n_f, dtype=np.int64)
        loc = np.asarray(located, dtype=np.int64)
        nxt = np.full(n_f, -1, dtype=np.int64)
        prv = np.full(n_f, -1, dtype=np.int64)
        for lp in fine_loops:
            nxt[lp] = np.roll(lp, -1)
            prv[lp] = np.roll(lp, 1)
        on_loop = nxt[new_ids] >= 0
        if np.any(loc[on_loop] >= 0) or np.any(loc[~on_loop] < 0):
            raise NotDerivable("a new interior node lies outside the coarse triangles")
        x, y = pts[:, 0], pts[:, 1]

        def orient(a, b, c):
            return (x[b] - x[a]) * (y[c] - y[a]) - (y[b] - y[a]) * (x[c] - x[a])

        touched, new_tris = [], []
        # interior nodes
        v = new_ids[~on_loop]
        t = loc[~on_loop]
        a, b, c = C[t, 0], C[t, 1], C[t, 2]
        o = np.stack([orient(b, c, v), orient(c, a, v), orient(a, b, v)], axis=1)  # edge opposite corner k
        if np.any(o < 0):
            raise NotDerivable("a located node is outside its triangle")
        strict = np.all(o > 0, axis=1)
        touched.append(t[strict])
        vs, as_, bs, cs = v[strict], a[strict], b[strict], c[strict]
        new_tris += [np.column_stack([vs, as_, bs]), np.column_stack([vs, bs, cs]), np.column_stack([vs, cs, as_])]
        edge_nodes = np.flatnonzero(~strict)
        # new loop nodes: v between a = prev and b = next (both coarse nodes, a -> b a coarse segment)
        lv = new_ids[on_loop]
        la, lb = prv[lv], nxt[lv]
        if np.any(la >= n_c) or np.any(lb >= n_c):
            raise NotDerivable("adjacent new loop nodes")
        cn = np.full(n_c, -1, dtype=np.int64)
        for lp in coarse_loops:
            cn[lp] = np.roll(lp, -1)
        if len(lv) and np.any(cn[la] != lb):
            raise NotDerivable("a new loop node is not between the two ends of a coarse segment")
        need_edges = len(edge_nodes) > 0 or len(lv) > 0
        if need_edges:  # directed edge (u, w) -> its triangle and the opposite corner
            C = np.ascontiguousarray(C, dtype=np.int64)
            vt_ptr, vt_rows = _vertex_triangles(C, n_f)

            def find(u, w):
                return _find_edges(C, vt_ptr, vt_rows, np.ascontiguousarray(u, dtype=np.int64),
                                   np.ascontiguousarray(w, dtype=np.int64))
        if len(edge_nodes):
            ev, et = v[edge_nodes], t[edge_nodes]
            k = np.argmin(o[edge_nodes], axis=1)  # the zero: v on the edge opposite corner k
            p = C[et, k]
            u, w = C[et, (k + 1) % 3], C[et, (k + 2) % 3]
            if np.any((nxt[u] == w) | (nxt[w] == u)):
                raise NotDerivable("a new interior node lies on a constraint segment")
            t2, q = find(w, u)
            if np.any(t2 < 0):
                raise NotDerivable("no neighbour across the edge a new node lies on")
            touched += [et, t2]
            new_tris += [np.column_stack([ev, p, u]), np.column_stack([ev, w, p]),
                         np.column_stack([ev, u, q]), np.column_stack([ev, q, w])]
        if len(lv):
            ol = orient(la, lb, lv)
            out = ol < 0
            new_tris.append(np.column_stack([la[out], lv[out], lb[out]]))
            ia, iv, ib = la[~out], lv[~out], lb[~out]
            t2, q = find(ia, ib)
            if np.any(t2 < 0):
                raise NotDerivable("a coarse loop segment is not a triangle edge")
            simple = (orient(ib, q, iv) > 0) & (orient(q, ia, iv) > 0)
            for j in np.flatnonzero(~simple).tolist():  # the dent a v b reaches past the triangle on a-b
                dent_rows, dent_tris = self._dent(pts, C, find, int(t2[j]), int(ia[j]), int(ib[j]), int(iv[j]))
                touched.append(dent_rows)
                new_tris.append(dent_tris)
            t2, q, ia, ib, iv = t2[simple], q[simple], ia[simple], ib[simple], iv[simple]
            touched.append(t2)
            new_tris += [np.column_stack([ia, iv, q]), np.column_stack([iv, ib, q])]
            if np.any(out):  # the added triangle a v b must hold no other node (the builder's rule)
                self._check_boundary_triangles(pts, fine_loops, lv[out])
        touched = np.concatenate(touched) if touched else np.zeros(0, dtype=np.int64)
        if len(np.unique(touched)) != len(touched):
            raise NotDerivable("two new nodes change the same coarse triangle")
        extra = np.ascontiguousarray(np.concatenate(new_tris), dtype=np.int64)
        if len(extra) and np.any(orient(extra[:, 0], extra[:, 1], extra[:, 2]) <= 0):
            raise NotDerivable("a start triangle is not counter-clockwise")
        keep = np.ones(len(C), dtype=np.bool_)
        keep[touched] = False
        self._check_area(pts, extra, C[touched], fine_loops, coarse_loops)
        xs, ys = np.ascontiguousarray(x), np.ascontiguousarray(y)
        seed = np.ones(len(extra), dtype=np.bool_)
        if n_f >= 1 << 21:
            tri = np.ascontiguousarray(np.concatenate([C[keep], extra]), dtype=np.int64)
            flag = np.concatenate([np.zeros(int(keep.sum()), dtype=np.bool_), seed])
            if lawson_flip(tri, flag, nxt, xs, ys, n_f, np.zeros(len(tri), dtype=np.bool_)) < 0:
                raise NotDerivable("the flips lost the orientation")
            simp = canonical_simplices(tri)
            return simp, simp
        clean, ckeys, drows, dkeys, flips = assemble_level(np.ascontiguousarray(C), keep, extra, seed, nxt,
                                                                 xs, ys, n_f)
        if flips < 0:
            raise NotDerivable("the flips lost the orientation")
        order = np.argsort(dkeys)
        simp = merge_rows(clean, ckeys, drows[order], dkeys[order])
        return simp, simp

    @staticmethod
    def _dent(pts, C, find, t0, a, b, v, cap=64):
        """A new loop node ``v`` inside the coarse domain whose triangle ``a v b`` (no node in it) is not
        inside the coarse triangle ``t0`` on the segment ``a -> b``: the coarse triangles whose interior
        meets that of ``a b v`` (found by a walk from ``t0``, exact separating-edge tests) form a
        polygon; it loses ``a b v`` and is re-triangulated by the kernel's CDT (the Lawson flips
        afterwards make the whole constrained Delaunay).  Returns (rows of C replaced, new triangles)."""
        from hdmesh.kernel import constrained_delaunay2d

        x, y = pts[:, 0], pts[:, 1]

        def o(p, q, r):
            return int((x[q] - x[p]) * (y[r] - y[p]) - (y[q] - y[p]) * (x[r] - x[p]))

        region = (a, b, v)

        def meets(t):  # open interiors of two CCW triangles intersect: no separating edge
            tri = tuple(int(u) for u in C[t])
            for P, Q in ((tri, region), (region, tri)):
                for k in range(3):
                    if all(o(P[k], P[(k + 1) % 3], r) <= 0 for r in Q):
                        return False
            return True

        seen, todo = {t0}, [t0]
        while todo:
            t = todo.pop()
            for k in range(3):
                u, w = int(C[t, k]), int(C[t, (k + 1) % 3])
                t2, _ = find(np.array([w]), np.array([u]))
                t2 = int(t2[0])
                on_edge = o(u, w, v) == 0 and min(x[u], x[w]) <= x[v] <= max(x[u], x[w]) and \
                    min(y[u], y[w]) <= y[v] <= max(y[u], y[w])  # v on this edge: take both sides
                if t2 >= 0 and t2 not in seen and (on_edge or meets(t2)):
                    seen.add(t2)
                    todo.append(t2)
                    if len(seen) > cap:
                        raise NotDerivable("a boundary dent crosses too many triangles")
        ts = np.array(sorted(seen), dtype=np.int64)
        edges = {(int(C[t, k]), int(C[t, (k + 1) % 3])) for t in ts.tolist() for k in range(3)}
        nxt = {}
        for u, w in edges:
            if (w, u) not in edges:
                if u in nxt:
                    raise NotDerivable("the triangles a boundary dent crosses pinch")
                nxt[u] = w
        if nxt.get(a) != b:
            raise NotDerivable("a boundary dent's polygon does not hold its segment")
        poly, u = [a, v], b
        while u != a:
            poly.append(u)
            u = nxt.get(u, a)
            if len(poly) > len(nxt) + 1:
                raise NotDerivable("a boundary dent's polygon is not one loop")
        if len(poly) != len(nxt) + 1:
            raise NotDerivable("a boundary dent's polygon is not one loop")
        poly = np.array(poly, dtype=np.int64)
        loc = np.arange(len(poly))
        tri = constrained_delaunay2d(pts[poly], np.column_stack([loc, np.roll(loc, -1)]))
        return ts, poly[np.asarray(tri, dtype=np.int64)]

    @staticmethod
    def _check_area(pts, extra, replaced, fine_loops, coarse_loops):
        """The start triangulation covers exactly the finer domain: the coarse triangles cover the
        coarse domain, so twice the area the new triangles add (exact integers) must equal the change
        of the loops' area (object on the left: outer loops positive, holes negative)."""
        x, y = pts[:, 0], pts[:, 1]

        def area2(t):
            a, b, c = t[:, 0], t[:, 1], t[:, 2]
            return (x[b] - x[a]) * (y[c] - y[a]) - (y[b] - y[a]) * (x[c] - x[a])

        def loops2(loops):
            return sum(int(np.sum(x[lp] * y[np.roll(lp, -1)] - x[np.roll(lp, -1)] * y[lp])) for lp in loops)

        d_new, d_old = area2(extra), area2(replaced)
        big = (1 << 62) // max(1, len(d_new) + len(d_old))
        if (len(d_new) and int(d_new.max()) >= big) or (len(d_old) and int(d_old.max()) >= big):
            raise NotDerivable("areas too large for an exact int64 sum")
        if int(d_new.sum()) - int(d_old.sum()) != loops2(fine_loops) - loops2(coarse_loops):
            raise NotDerivable("the start triangulation does not cover the domain exactly")


    @staticmethod
    def _check_boundary_triangles(pts, fine_loops, removed_b):
        """The builder's rule (hierarchy2d, step 1b): the closed triangle u-v-w of a removed boundary
        node v and its loop neighbours holds no other node of the finer level."""
        from hdmesh.geometry.pointgrid import PointGrid, triangle_is_empty

        prev = np.full(len(pts), -1, dtype=np.int64)
        nxt = np.full(len(pts), -1, dtype=np.int64)
        for lp in fine_loops:
            prev[lp] = np.roll(lp, 1)
            nxt[lp] = np.roll(lp, -1)
        u, w = prev[removed_b], nxt[removed_b]
        span = np.maximum(np.abs(pts[u] - pts[removed_b]).max(axis=1), np.abs(pts[w] - pts[removed_b]).max(axis=1))
        grid = PointGrid(pts, max(1, int(np.median(span))))
        alive = np.ones(len(pts), dtype=np.bool_)
        for a, v, b in zip(u.tolist(), removed_b.tolist(), w.tolist()):
            if not triangle_is_empty(a, v, b, alive, *grid.args()):
                raise NotDerivable(f"removed boundary node {v}: its loop triangle holds another node")

    @staticmethod
    def _check_result(simp, fine, n_c, n_f, fine_loops, coarse_loops):
        # Euler: T = 2V - B - 2 chi on a triangulated domain holding every node; chi is the same for
        # both levels (same loops, refined), so the counts must differ by 2 dV - dB
        b_f = sum(len(lp) for lp in fine_loops)
        b_c = sum(len(lp) for lp in coarse_loops)
        if len(simp) - len(fine) != 2 * (n_c - n_f) - (b_c - b_f):
            raise NotDerivable("the local removal's triangle count disagrees with Euler's formula")
        if len(simp) and int(simp.max()) >= n_c:
            raise NotDerivable("the local removal kept a removed node")
        # every coarse constraint segment is an edge of the result
        e = np.concatenate([simp[:, [0, 1]], simp[:, [1, 2]], simp[:, [2, 0]]])
        ek = np.unique(np.minimum(e[:, 0], e[:, 1]) * n_c + np.maximum(e[:, 0], e[:, 1]))
        seg = np.concatenate([np.column_stack([lp, np.roll(lp, -1)]) for lp in coarse_loops])
        sk = np.minimum(seg[:, 0], seg[:, 1]) * n_c + np.maximum(seg[:, 0], seg[:, 1])
        at = np.minimum(np.searchsorted(ek, sk), len(ek) - 1)
        if len(ek) == 0 or np.any(ek[at] != sk):
            raise NotDerivable("a coarse loop segment is not an edge of the local removal's result")


@njit(cache=True)
def _vertex_triangles(C, n):
    """CSR lists vertex -> the rows of C holding it (counting sort, O(m))."""
    indptr = np.zeros(n + 1, dtype=np.int64)
    for t in range(C.shape[0]):
        for k in range(3):
            indptr[C[t, k] + 1] += 1
    for v in range(n):
        indptr[v + 1] += indptr[v]
    fill = indptr[:n].copy()
    tris = np.empty(indptr[n], dtype=np.int64)
    for t in range(C.shape[0]):
        for k in range(3):
            v = C[t, k]
            tris[fill[v]] = t
            fill[v] += 1
    return indptr, tris


@njit(cache=True)
def _find_edges(C, indptr, tris, us, ws):
    """For each directed edge (u, w): the row of C holding it in CCW order and its third corner, or -1."""
    t_out = np.empty(len(us), dtype=np.int64)
    q_out = np.empty(len(us), dtype=np.int64)
    for j in range(len(us)):
        t_out[j] = -1
        q_out[j] = -1
        u, w = us[j], ws[j]
        for r in range(indptr[u], indptr[u + 1]):
            t = tris[r]
            for k in range(3):
                if C[t, k] == u and C[t, (k + 1) % 3] == w:
                    t_out[j] = t
                    q_out[j] = C[t, (k + 2) % 3]
    return t_out, q_out


class Alpha3DDeriver:
    """3D: state = the level's full canonical Delaunay tetrahedra (before the alpha filter)."""

    @staticmethod
    def _keep(pts, tets, info, neighbors=None):
        """Which of the full tetrahedra ``tets`` the level's alpha description keeps (``neighbors``: their
        face neighbours where the caller has them)."""
        from hdmesh.codec.coders.alpha_params import CodedMask
        from hdmesh.tetra3d.alpha import keep_mask, mask_order

        desc = info["alpha"]
        if isinstance(desc.get("keep"), CodedMask):  # format 1.2: decoded once the full tetrahedra are known
            order = mask_order(pts, tets)  # sorted once: the decoding and the flags' rows both need it
            desc["keep"] = desc["keep"].flags(pts, tets, order, neighbors)
            keep = np.empty(len(tets), bool)
            keep[order] = desc["keep"]
            return keep
        return keep_mask(pts, tets, desc)

    @staticmethod
    def _filter(pts, tets, info, canonical=False):
        """The kept tetrahedra, canonical.  ``canonical``: ``tets`` is already in canonical form and
        order (a fresh array, as the incremental builder collects it), and so is any subset of its rows
        in order: no copy where all are kept, no check."""
        keep = Alpha3DDeriver._keep(pts, tets, info)
        if canonical:
            return tets if keep.all() else tets[keep]
        return as_canonical(tets[keep])

    def build(self, points, n, loops, info):
        from hdmesh.kernel.api import delaunay3d

        pts = np.ascontiguousarray(points[:n], dtype=np.int64)
        tets = np.asarray(delaunay3d(pts), dtype=np.int64)
        return self._filter(pts, tets, info), tets

    def derive(self, points, n_c, n_f, fine_state, fine_loops, coarse_loops, info):
        from hdmesh.kernel.api import remove_vertices3d
        from hdmesh.errors import HdmeshError

        full = fine_state
        pts = np.ascontiguousarray(points[:n_f], dtype=np.int64)
        try:  # the kernel checks independence in the full tetrahedralization itself
            tets = np.asarray(remove_vertices3d(pts, full, np.arange(n_c, n_f, dtype=np.int64)), dtype=np.int64)
        except HdmeshError as exc:  # not independent, too few or coplanar points left
            raise NotDerivable(str(exc)) from None
        if len(tets) == 0 or int(tets.max()) >= n_c:
            raise NotDerivable("the local removal kept a removed node")
        return self._filter(pts[:n_c], tets, info), tets


_DERIVERS = {"cdt2d": CDT2DDeriver, "alpha3d": Alpha3DDeriver}
#: which local paths are on by default.  ``cdt2d`` (the builders' local removal and the Lawson-flip
#: insertion, :class:`CDT2DDeriver`) is off: measured on the benchmark's 10^6-node hierarchy both lose
#: to a from-scratch build (7.5 s and 11-15 s against 5-7 s for all levels; their flips are
#: memory-bound); they stay exact and tested (``level_paths(cdt2d=True)``).  ``incremental2d`` (on)
#: grows one unconstrained Delaunay triangulation coarse to fine with the kernel's own insertion and
#: cuts each level's CDT from a copy (:mod:`hdmesh.kernel.incremental2d`); it is used where ``cdt2d`` is off.
#: ``incremental3d`` (on) does the same in 3D (:mod:`hdmesh.kernel.incremental3d` + the alpha filter) and
#: takes precedence over ``alpha3d`` (finest built once, coarser by local removal), which it beats
#: (measured: all levels of the benchmark's 10^5-node hierarchy 1.4x one build against 3x).
DEFAULT_PATHS = {"cdt2d": False, "alpha3d": True, "incremental2d": True, "incremental3d": True}
_PATHS = [dict(DEFAULT_PATHS)]


@contextlib.contextmanager
def level_paths(**enabled):
    """Within this block, turn the local paths of the named rebuild methods on or off
    (``level_paths(cdt2d=True)``; for tests and benchmarks)."""
    unknown = set(enabled) - set(DEFAULT_PATHS)
    if unknown:
        raise ValueError(f"no local path for {sorted(unknown)}")
    _PATHS.append({**_PATHS[-1], **{k: bool(v) for k, v in enabled.items()}})
    try:
        yield
    finally:
        _PATHS.pop()


def rebuild_only():
    """Within this block the decoder rebuilds every level from scratch (the reference path, for the
    benchmark's before/after and the tests' fast = rebuild comparisons)."""
    return level_paths(**{k: False for k in DEFAULT_PATHS})


def get_deriver(name: str):
    """The deriver for the built-in rebuild method ``name`` when its local paths are on, else None
    (registered rebuilders are always called as they are)."""
    from hdmesh.codec.registry import _REGISTERED

    if name in _REGISTERED or name not in _DERIVERS or not _PATHS[-1].get(name, False):
        return None
    return _DERIVERS[name]()


class _IncrementalLevels:
    """The decoder's view of an incremental builder ``self.inc`` (``n``, ``add(q)``)."""

    def __init__(self, inc):
        self.inc = inc

    @property
    def n(self):
        return self.inc.n

    def add(self, q):
        self.inc.add(q)

    def reserve(self, n):
        """Room for ``n`` nodes in all, where the builder takes the hint (no regrowth copies)."""
        if hasattr(self.inc, "reserve"):
            self.inc.reserve(int(n))


class _Incremental2DLevels(_IncrementalLevels):
    """:class:`hdmesh.kernel.incremental2d.IncrementalCDT`; a level is its loops' CDT."""

    def __init__(self):
        from hdmesh.kernel.incremental2d import IncrementalCDT

        super().__init__(IncrementalCDT())

    def level(self, points, loops, info, last, checked=None):
        return self.inc.level(loops, keep=not last, checked=checked)


class _Incremental3DLevels(_IncrementalLevels):
    """:class:`hdmesh.kernel.incremental3d.IncrementalDelaunay3D` plus the level's alpha filter
    (:func:`hdmesh.tetra3d.alpha.keep_mask` of ``info["alpha"]``, as ``tetra3d.level_simplices``)."""

    def __init__(self):
        from hdmesh.kernel.incremental3d import IncrementalDelaunay3D

        super().__init__(IncrementalDelaunay3D())

    def level(self, points, loops, info, last, checked=None):
        from hdmesh.kernel.incremental2d import Unsupported

        if not isinstance(info, dict) or "alpha" not in info:
            raise Unsupported("no alpha")
        from hdmesh.codec.coders.faces import faces_from_neighbors, seed_boundary_faces

        pts = np.ascontiguousarray(points[: self.inc.n], dtype=np.int64)
        tets, nb = self.full()  # canonical (collected so): subsets stay so
        keep = Alpha3DDeriver._keep(pts, tets, info, nb)
        kept = tets
        if not keep.all():  # the kept subset and its neighbours: a dropped one is none
            kept = tets[keep]
            new = np.where(keep, np.cumsum(keep) - 1, -1)
            nb = nb[keep]
            nb = np.where(nb >= 0, new[np.maximum(nb, 0)], -1)
        # mode 4 of the next layer and the level's boundary flags read these faces: from the neighbours,
        # not by sorting all 4m faces
        kept.flags.writeable = False
        seed_boundary_faces(kept, *faces_from_neighbors(kept, nb))
        return kept

    def full(self):
        """``(tetrahedra, neighbors)``: the full canonical Delaunay tetrahedra of the points so far,
        collected once per size (the encoder packs a mask level's flags against them, then
        :meth:`level` filters them)."""
        n, res = getattr(self, "_full", (-1, None))
        if n != self.inc.n:
            res = self.inc.full_tetrahedra(neighbors=True)
            self._full = (self.inc.n, res)
        return res


_INCREMENTAL = {"cdt2d": ("incremental2d", _Incremental2DLevels), "alpha3d": ("incremental3d", _Incremental3DLevels)}


def get_incremental(name: str):
    """The coarse-to-fine incremental builder for the built-in rebuild ``name`` (``"cdt2d"``,
    ``"alpha3d"``) when its path is on (2D: and the opt-in ``cdt2d`` Lawson paths are off), else None.
    Its ``add(q)`` inserts the next layer's nodes, ``level(points, loops, info, last)`` returns the
    level's canonical simplices; both raise :class:`hdmesh.kernel.incremental2d.Unsupported` where the
    decoder must build from scratch instead."""
    from hdmesh.codec.registry import _REGISTERED

    paths = _PATHS[-1]
    if name not in _INCREMENTAL or name in _REGISTERED:
        return None
    key, cls = _INCREMENTAL[name]
    if not paths.get(key) or (name == "cdt2d" and paths.get("cdt2d")):
        return None
    return cls()


def reference_simplices(name, points, n, loops, info):
    """The rebuild the header names, from scratch (for tests): ``level_simplices`` of ids 0..n-1."""
    from hdmesh.codec.registry import get_rebuilder

    return canonical_simplices(np.asarray(get_rebuilder(name)(points, np.arange(n), loops, info)))
