"""Which side of a surface each tetrahedron's centroid lies on, carried through the mesh from neighbour to
neighbour instead of asked of the winding number one centroid at a time.

Why: the inside test of a surface solid (:mod:`hdmesh.tetra3d.solid`) is the generalized winding number
``w_S`` of the surface ``S`` at every tetrahedron's centroid, level after level.  libigl's fast winding
number costs 3-5 microseconds a query near the surface, which made it half of the solid mesh's time on a
10^5-vertex model.  Neighbouring tetrahedra almost always lie on the same side, and where they do not, a
surface triangle lies between their centroids: counting those crossings is cheaper than a query and, with
filtered signs, exact.

The rule (exact in real arithmetic):

* **Holes capped.**  ``C`` = :func:`hole_caps` of ``S``: one fan of triangles over each loop of the
  surface's boundary chain (the edges whose two orientations do not cancel), from the centroid of that
  loop's vertices.  ``S + C`` is a closed chain (every edge's orientations cancel), so its winding
  number ``W`` is an **integer**, constant off ``S + C`` and changing by +-1 across each of its triangles;
  and since winding numbers add, ``w_S(x) = W(x) - w_C(x)``.
* **Carried.**  ``W`` at two face-neighbouring centroids ``p, q`` differs by the signed count of the
  triangles of ``S + C`` the segment ``p -> q`` crosses (+1 entering a triangle's back, the side its
  normal points away from).  The triangles are found in a uniform grid; every sign is an orientation
  with a floating-point filter (:mod:`hdmesh.tetra3d.sidekernels`), and a segment whose count a sign
  cannot settle is not used (the neighbour is reached another way, or asked directly).
* **Seeded.**  A level's tetrahedra already decided at the finer level (the same four nodes) bring their
  ``W``; the finest level counts the crossings of a segment from beyond every triangle (``W = 0`` there)
  to one centroid, or, where no such count of the first few is sure, asks the winding number at them
  (``W`` = the rounded ``w_S + w_C``, taken where that sum is within 0.1 of an integer).
* **Decided.**  ``w_S = W - w_C`` with ``w_C`` the small cap surface's own winding number (libigl's fast
  one over a few hundred triangles; zero for a closed surface), its exact sum where the fast value is
  within :data:`~hdmesh.tetra3d.winding.REFINE` of 0.5 (as the direct test takes the exact sum of ``S``
  there).  Values within :data:`TIE` of 0.5, and centroids no walk reached, go to the direct test.

So the decisions are the exact sum's, as the direct test's are; only no query of ``S`` is made.
Everything is a function of positions and of the canonical order of the tetrahedra, never of row order.
"""

from __future__ import annotations

import numpy as np

__all__ = ["hole_caps", "SurfaceSides", "INTEGER_TOLERANCE", "MAX_CELLS"]

#: ``w_S + w_C`` must be this close to an integer to seed a side
INTEGER_TOLERANCE = 0.1
#: the triangle grid has at most this many cells (its side grows on large boxes of small triangles)
MAX_CELLS = 1 << 21
#: the grid's cell side in median triangle edges
CELL = 2.0
#: a bound on ``|w_C|`` below this leaves the decision to ``W`` (0.5 - REFINE would do; kept well below)
CAPS_NEGLIGIBLE = 0.25
#: ``w_S`` this close to 0.5 is left to the direct test (a float tie: both sums round)
TIE = 1e-9
#: the walk runs in threads over ranges of at least this many items
THREADS_MIN = 1 << 17
#: the finest level is seeded at one of this many centroids (a ray's crossings, else the winding number)
SEEDS = 16


def hole_caps(vertices, faces):
    """The caps that close a surface's holes: ``(centres (k, 3) float64, caps (c, 3) int64)``, the cap
    triangles indexing ``concatenate([vertices, centres])``.

    The boundary chain is every edge ``a -> b`` with its net count (uses ``a -> b`` less uses ``b -> a``),
    repeated that many times; each connected loop of it gets the centroid ``c`` of its vertices and, for
    each of its edges ``a -> b``, the triangle ``(b, a, c)``, which cancels the edge.  No holes: ``k = c =
    0``.

    >>> v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    >>> cen, caps = hole_caps(v, [[0, 2, 1], [0, 1, 3], [0, 3, 2]])   # a tetrahedron without its face 123
    >>> np.round(cen, 3).tolist(), caps.tolist()
    ([[0.333, 0.333, 0.333]], [[1, 2, 4], [3, 1, 4], [2, 3, 4]])
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    v = np.asarray(vertices, np.float64)
    f = np.asarray(faces, np.int64).reshape(-1, 3)
    n = len(v)
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    key = np.minimum(e[:, 0], e[:, 1]) * n + np.maximum(e[:, 0], e[:, 1])
    uniq, inverse = np.unique(key, return_inverse=True)
    net = np.zeros(len(uniq), np.int64)
    np.add.at(net, inverse.ravel(), np.where(e[:, 0] < e[:, 1], 1, -1))
    sel = np.flatnonzero(net)
    if len(sel) == 0:
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64)
    lo, hi, m = uniq[sel] // n, uniq[sel] % n, net[sel]
    rep = np.abs(m)
    src = np.repeat(np.where(m > 0, lo, hi), rep)
    dst = np.repeat(np.where(m > 0, hi, lo), rep)
    g = coo_matrix((np.ones(len(src)), (src, dst)), shape=(n, n))
    _, lab = connected_components(g, directed=False)
    verts = np.unique(np.concatenate([src, dst]))
    loops, loop_of_vertex = np.unique(lab[verts], return_inverse=True)
    loop_of_vertex = loop_of_vertex.ravel()
    cnt = np.bincount(loop_of_vertex, minlength=len(loops))
    cen = np.stack([np.bincount(loop_of_vertex, weights=v[verts, d], minlength=len(loops)) for d in range(3)],
                   axis=1) / cnt[:, None]
    caps = np.stack([dst, src, n + np.searchsorted(loops, lab[src])], axis=1)
    return cen, np.ascontiguousarray(caps, dtype=np.int64)


class SurfaceSides:
    """The closed chain ``S + C`` of a surface (the module docstring), its triangle grid, and the walk.

    ``vertices`` (k, 3) float64 and ``faces`` (m, 3) int64: the solid's surface (integer frame,
    canonical, oriented).
    """

    def __init__(self, vertices, faces):
        from hdmesh.tetra3d.sidekernels import triangle_grid, triangle_tables

        self.vertices = np.ascontiguousarray(vertices, np.float64)
        self.faces = np.ascontiguousarray(faces, np.int64)
        cen, caps = hole_caps(self.vertices, self.faces)
        self.cap_vertices = np.concatenate([self.vertices, cen])
        self.cap_faces = caps
        # each cap's ball (its centre, the farthest of its corners) and area: far from every cap, w_C is
        # too small to matter (:meth:`caps_matter`)
        loop = caps[:, 2] - len(self.vertices)
        corners = self.cap_vertices[caps]
        reach = np.linalg.norm(corners - cen[loop][:, None, :], axis=2).max(axis=1)
        self.cap_centres = cen
        self.cap_radii = np.zeros(len(cen))
        np.maximum.at(self.cap_radii, loop, reach)
        area = 0.5 * np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1)
        self.cap_areas = np.bincount(loop, weights=area, minlength=len(cen))
        tri = np.ascontiguousarray(self.cap_vertices[np.concatenate([self.faces, caps])])
        self.tri = tri
        lo, hi = tri.min(axis=(0, 1)), tri.max(axis=(0, 1))
        edges = np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2).max(axis=1)
        # cells about two triangles wide: a short segment meets a few cells of a few triangles each
        h = max(CELL * float(np.median(edges)) if len(edges) else 1.0, 1.0)
        h = max(h, float(np.prod(np.maximum(hi - lo, 1.0)) / MAX_CELLS) ** (1.0 / 3.0))
        self.lo, self.h = lo, h
        self.dims = (np.floor((hi - lo) / h).astype(np.int64) + 1)
        self.start, self.items = triangle_grid(tri, lo, h, self.dims)
        self.planes, self.boxes = triangle_tables(tri)

    def caps_winding(self, x, *, exact: bool = False) -> np.ndarray:
        """``w_C`` at the points ``x`` (zero without holes): the exact sum (numba) when asked for or when
        the work is small (a libigl call costs about 8 ms of set-up), else libigl's fast one."""
        x = np.ascontiguousarray(x, np.float64).reshape(-1, 3)
        if len(self.cap_faces) == 0 or len(x) == 0:
            return np.zeros(len(x))
        from hdmesh.tetra3d.winding import EXACT_WORK, exact_winding_numbers

        if exact or len(x) * len(self.cap_faces) <= EXACT_WORK:
            return exact_winding_numbers(self.cap_vertices, self.cap_faces, x)
        try:
            import igl
        except ImportError:
            return exact_winding_numbers(self.cap_vertices, self.cap_faces, x)
        return np.asarray(igl.fast_winding_number(self.cap_vertices, self.cap_faces, x), dtype=np.float64)

    def caps_matter(self, x) -> np.ndarray:
        """Where ``|w_C|`` may reach :data:`CAPS_NEGLIGIBLE`, (k,) bool: a triangle at distance ``d`` subtends at
        most its area over ``d**2``, so a cap of area ``A`` in a ball of radius ``r`` adds at most
        ``A / (4 pi (D - r)**2)`` at distance ``D > r`` from the ball's centre.  Elsewhere ``w_S = W -
        w_C`` is within ``CAPS_NEGLIGIBLE`` of the integer ``W``, and the decision is ``W >= 1``."""
        x = np.asarray(x, np.float64).reshape(-1, 3)
        bound = np.zeros(len(x))
        out = np.zeros(len(x), bool)
        for c, r, a in zip(self.cap_centres, self.cap_radii, self.cap_areas):
            d = x - c
            gap = np.sqrt(np.einsum("ij,ij->i", d, d)) - r
            out |= gap <= 0
            bound += a / (4.0 * np.pi * np.maximum(gap, 1e-100) ** 2)
        return out | (bound >= CAPS_NEGLIGIBLE)

    def seed(self, centroids):
        """``(W (k,) int64, sure (k,) bool)`` asked directly at ``centroids`` (the exact sums)."""
        from hdmesh.tetra3d.winding import winding_numbers

        total = winding_numbers(self.vertices, self.faces, centroids) + self.caps_winding(centroids, exact=True)
        w = np.rint(total)
        return w.astype(np.int64), np.abs(total - w) < INTEGER_TOLERANCE

    def seed_items(self, centres, side, known) -> None:
        """Give one of the first :data:`SEEDS` items its ``W`` (in place): by the crossings of a segment
        from beyond the triangles (:func:`~hdmesh.tetra3d.sidekernels.ray_seed`; a few cells, where the
        winding number's sum visits every triangle), else by :meth:`seed`."""
        from hdmesh.tetra3d.sidekernels import ray_seed

        rows = np.arange(min(SEEDS, len(centres)), dtype=np.int64)
        a, w = ray_seed(centres, rows, self.tri, self.planes, self.boxes, self.lo, self.h, self.dims,
                        self.start, self.items)
        if a >= 0:
            side[a], known[a] = w, True
            return
        w, sure = self.seed(centres[rows])
        side[rows[sure]] = w[sure]
        known[rows[sure]] = True

    def carry(self, centres, neighbors, side, known) -> None:
        """Carry ``side`` (W) from the ``known`` items at ``centres`` to the rest along ``neighbors``
        (in place).  Many items: first in :data:`THREADS_MIN`-or-more-item ranges of the (spatial) item
        order, one thread each, each range seeded by a ray where it has no known item; then one sweep
        over all (what crosses a range's ends).  ``W`` is exact whichever path reaches an item, so the
        split changes no side.  What no sure segment reaches is, in practice, a centroid lying on a
        triangle of the surface (a tie of the inside test itself): it is left to the direct test."""
        from hdmesh.tetra3d.sidekernels import ray_seed, sweep

        if not known.any() or known.all():
            return
        c = np.ascontiguousarray(centres, np.float64)
        nb = np.ascontiguousarray(neighbors, np.int64)
        grid = (self.tri, self.planes, self.boxes, self.lo, self.h, self.dims, self.start, self.items)
        from hdmesh.kernel.chunks import chunk_bounds, run_all, workers_for

        workers = workers_for(len(c), THREADS_MIN)
        if workers > 1:
            bounds = chunk_bounds(len(c), workers)
            for lo, hi in zip(bounds[:-1], bounds[1:]):
                if not known[lo:hi].any():
                    a, w = ray_seed(c, np.arange(lo, min(hi, lo + SEEDS), dtype=np.int64), *grid)
                    if a >= 0:
                        side[a], known[a] = w, True
            run_all([(sweep, c, nb, side, known, *grid, bounds[k], bounds[k + 1]) for k in range(workers)])
        sweep(c, nb, side, known, *grid)

    def decide(self, points, tets, neighbors, side, known, todo):
        """``(decided, inside)`` for the rows ``todo`` of ``tets`` (their centroids; ``neighbors``: face
        neighbours): :meth:`decide_items`."""
        from hdmesh.tetra3d.kernels import tet_centroids

        p = np.ascontiguousarray(points, np.float64)
        t = np.ascontiguousarray(np.asarray(tets, np.int64).reshape(-1, 4))
        # the centroids: a sum of four, then a quarter (exact for integer corners)
        return self.decide_items(tet_centroids(p, t), neighbors, side, known, todo)

    def decide_items(self, centres, neighbors, side, known, todo):
        """``(decided, inside)`` for the items ``todo`` (points ``centres`` joined by ``neighbors``):
        ``side``/``known`` (W of every item, updated in place) are seeded where nothing is known,
        carried, and turned into ``w_S = W - w_C``."""
        from hdmesh.tetra3d.winding import REFINE

        centres = np.ascontiguousarray(centres, np.float64)
        todo = np.asarray(todo, np.int64)
        if not known.any() and len(centres):
            self.seed_items(centres, side, known)
        self.carry(centres, neighbors, side, known)
        decided = np.zeros(len(todo), bool)
        inside = np.zeros(len(todo), bool)
        rows = np.flatnonzero(known[todo])
        if len(rows):
            x = centres[todo[rows]]
            w = side[todo[rows]].astype(np.float64)
            near = np.flatnonzero(self.caps_matter(x)) if len(self.cap_faces) else np.zeros(0, np.int64)
            w[near] -= self.caps_winding(x[near])
            # near 0.5 the caps' fast value may be off: their exact sum (a few hundred triangles) instead
            band = near[np.abs(w[near] - 0.5) < REFINE]
            if len(band):
                w[band] = side[todo[rows[band]]] - self.caps_winding(x[band], exact=True)
            sure = np.abs(w - 0.5) > TIE
            decided[rows[sure]] = True
            inside[rows[sure]] = w[sure] >= 0.5
        return decided, inside

    def inside_points(self, points, neighbors) -> np.ndarray:
        """The inside test at ``points`` joined by ``neighbors`` (a graph whose edges are short, like a
        lattice's), (k,) bool: walked where it can be, asked directly elsewhere."""
        from hdmesh.tetra3d.winding import winding_numbers

        n = len(points)
        side = np.zeros(n, np.int64)
        known = np.zeros(n, bool)
        todo = np.arange(n)
        decided, inside = self.decide_items(points, neighbors, side, known, todo)
        rest = np.flatnonzero(~decided)
        if len(rest):
            inside[rest] = winding_numbers(self.vertices, self.faces, np.asarray(points, np.float64)[rest]) >= 0.5
        return inside
