"""Fast exact level meshes for the decoder: one build of the finest level, local removals down.

The levels of a stream are nested: in canonical ids (``docs/stream.md`` section 4) level *k* holds
the ids ``0 .. n_k - 1``, and the coarser level is the finer one minus the ids ``n_k .. n_{k+1} - 1``,
which the builders chose as an *independent set* (paper section 2.1).  Both builders already have
exact local removals that equal a rebuild (tested by their owners):

* 2D (``"cdt2d"``): :func:`hdmesh.hierarchy2d.local_level_simplices` on the finer level's constrained
  Delaunay triangles, with the coarser level's loops and the removed boundary nodes;
* 3D (``"alpha3d"``): :func:`hdmesh.delaunay.remove_vertices3d` on the finer level's *full* Delaunay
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

import numpy as np

from hdmesh.mesh import canonical_simplices

__all__ = ["NotDerivable", "get_deriver"]


class NotDerivable(Exception):
    """A precondition of the local removal fails: rebuild this level instead."""


def _canonical(s: np.ndarray) -> np.ndarray:
    from hdmesh.codec.decoder import _canonical as canon

    return canon(np.asarray(s, dtype=np.int64))


class CDT2DDeriver:
    """2D: state = the level's canonical constrained Delaunay triangles (global ids = prefix ids)."""

    def build(self, points, n, loops, info):
        from hdmesh.hierarchy2d import level_simplices

        simp = _canonical(level_simplices(points, np.arange(n), loops))
        return simp, simp

    def derive(self, points, n_c, n_f, fine_state, fine_loops, coarse_loops, info):
        from hdmesh.hierarchy2d import local_level_simplices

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
        simp = _canonical(simp)
        self._check_result(simp, fine, n_c, len(pts), fine_loops, coarse_loops)
        return simp, simp

    @staticmethod
    def _check_boundary_triangles(pts, fine_loops, removed_b):
        """The builder's rule (hierarchy2d, step 1b): the closed triangle u-v-w of a removed boundary
        node v and its loop neighbours holds no other node of the finer level."""
        from hdmesh.image2d import _geom

        prev = np.full(len(pts), -1, dtype=np.int64)
        nxt = np.full(len(pts), -1, dtype=np.int64)
        for lp in fine_loops:
            prev[lp] = np.roll(lp, 1)
            nxt[lp] = np.roll(lp, -1)
        u, w = prev[removed_b], nxt[removed_b]
        span = np.maximum(np.abs(pts[u] - pts[removed_b]).max(axis=1), np.abs(pts[w] - pts[removed_b]).max(axis=1))
        grid = _geom.PointGrid(pts, max(1, int(np.median(span))))
        alive = np.ones(len(pts), dtype=np.bool_)
        for a, v, b in zip(u.tolist(), removed_b.tolist(), w.tolist()):
            if not _geom.triangle_is_empty(a, v, b, alive, *grid.args()):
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


class Alpha3DDeriver:
    """3D: state = the level's full canonical Delaunay tetrahedra (before the alpha filter)."""

    @staticmethod
    def _filter(pts, tets, info):
        from hdmesh.tetra3d.alpha import keep_mask

        return _canonical(tets[keep_mask(pts, tets, info["alpha"])])

    def build(self, points, n, loops, info):
        from hdmesh.delaunay import delaunay3d

        pts = np.ascontiguousarray(points[:n], dtype=np.int64)
        tets = np.asarray(delaunay3d(pts), dtype=np.int64)
        return self._filter(pts, tets, info), tets

    def derive(self, points, n_c, n_f, fine_state, fine_loops, coarse_loops, info):
        from hdmesh.delaunay import remove_vertices3d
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


def get_deriver(name: str):
    """The :class:`Deriver` for the built-in rebuild method ``name``, or None (registered rebuilders
    are always called as they are)."""
    from hdmesh.codec.registry import _REGISTERED

    if name in _REGISTERED or name not in _DERIVERS:
        return None
    return _DERIVERS[name]()


def reference_simplices(name, points, n, loops, info):
    """The rebuild the header names, from scratch (for tests): ``level_simplices`` of ids 0..n-1."""
    from hdmesh.codec.registry import get_rebuilder

    return canonical_simplices(np.asarray(get_rebuilder(name)(points, np.arange(n), loops, info)))
