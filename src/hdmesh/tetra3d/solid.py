"""The solid an input bounds, and which Delaunay tetrahedra of a level lie in it (issue 9, item 1).

Two kinds of object (a point cloud has none: it keeps the alpha complex, :mod:`hdmesh.tetra3d.alpha`):

* **surface** (a model with faces): the solid its triangles bound, decided by the generalized winding
  number (:mod:`hdmesh.tetra3d.winding`), robust to open, non-manifold and multi-shell surfaces.  A
  tetrahedron is kept when the winding number at its **centroid** is ``>= 0.5`` (the tie at exactly 0.5
  is kept: half inside is inside, as libigl's and fTetWild's ``w > 0.5`` would not say; either choice is a
  measure-zero set).  The surface is the model's vertices *after* quantization (the nodes themselves),
  its triangles in a canonical order (:func:`canonical_faces`), so the decision depends on the object,
  not on the order of its rows or faces.
* **volume** (raw / .npy / NIfTI): the solid ``f > iso`` of the trilinear interpolation ``f`` of the
  voxels; a tetrahedron is kept when ``f(centroid) > iso``.  Strict, because the object's voxels are
  ``volume > iso`` (the count and the pieces of :func:`volume_solid`'s figures use the same strict rule), so a
  voxel exactly at iso is outside for both.

The kept set is carried by the level as ``{"mode": "mask", "keep": flags}`` (:func:`mask_description`),
one flag per tetrahedron of the level's full Delaunay tetrahedralization in :func:`~hdmesh.tetra3d.alpha.mask_order`:
the decoder never re-evaluates the inside test, it reads the flags.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["Solid", "canonical_faces", "surface_solid", "volume_solid", "mask_description", "surface_sides",
           "renumbered", "tet_volumes", "mesh_volume", "object_pieces"]


@dataclass(frozen=True, eq=False)
class Solid:
    """The object of a level, in the integer frame of the nodes.

    ``kind`` ``"surface"``: ``vertices`` (k, 3) float64 (integer-frame coordinates), ``faces`` (m, 3)
    int64 canonical.  ``kind`` ``"volume"``: ``volume`` (Z, Y, X) float64, ``iso``, ``to_voxel`` (4, 4):
    integer-frame ``(x, y, z, 1)`` to voxel ``(x, y, z, 1)``.  ``figures``: the object's own volume
    (world units) and pieces (:func:`object_pieces`).
    """

    kind: str
    vertices: np.ndarray | None = None
    faces: np.ndarray | None = None
    volume: np.ndarray | None = None
    iso: float = 0.0
    to_voxel: np.ndarray | None = None
    figures: dict = field(default_factory=dict)
    #: the last level's decisions by tetrahedron (sorted global node ids): a coarser level shares most of
    #: its Delaunay tetrahedra with the finer one, and the same four nodes give the same centroid and so the
    #: same answer, so only new tetrahedra are tested (a speed-up that changes no result)
    cache: dict = field(default_factory=dict, repr=False)

    def inside(self, points) -> np.ndarray:
        """The inside test of the module docstring at ``points`` (integer-frame floats), (k,) bool."""
        p = np.asarray(points, np.float64).reshape(-1, 3)
        if self.kind == "surface":
            from hdmesh.tetra3d.winding import winding_numbers

            return winding_numbers(self.vertices, self.faces, p) >= 0.5
        return trilinear(self.volume, p @ self.to_voxel[:3, :3].T + self.to_voxel[:3, 3]) > self.iso


def trilinear(volume, xyz) -> np.ndarray:
    """The trilinear interpolation of ``volume`` (Z, Y, X) at voxel coordinates ``xyz`` (k, 3), clamped
    at the border."""
    from scipy import ndimage

    c = np.asarray(xyz, np.float64)
    return ndimage.map_coordinates(volume, [c[:, 2], c[:, 1], c[:, 0]], order=1, mode="nearest")


def canonical_faces(points, faces):
    """The surface with its rows in an order of positions only: ``(vertices, faces)``.

    Vertices are the distinct rows of ``points`` (integer frame) in lexicographic order; faces index
    them, lose those that collapse (two corners merged by quantization), are rotated so their smallest
    index comes first (the orientation kept), and sorted.
    """
    q = np.asarray(points, dtype=np.int64)
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    uniq, inverse = np.unique(q, axis=0, return_inverse=True)
    f = inverse.ravel()[f]
    f = f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 2] != f[:, 0])]
    shift = np.argmin(f, axis=1)
    rows = np.arange(len(f))[:, None]
    f = f[rows, (shift[:, None] + np.arange(3)[None, :]) % 3]
    f = f[np.lexsort((f[:, 2], f[:, 1], f[:, 0]))]
    return uniq.astype(np.float64), np.ascontiguousarray(f)


def _orient_patches(faces, n):
    """The faces turned so that every two faces sharing an edge (held by those two only) agree: each
    patch joined by such edges takes the orientation of its first face (canonical order), by a
    breadth-first walk.  Files whose triangles face both ways (a convex hull's facets, a soup stitched
    from parts) then have a winding number of +-1 inside instead of noise; a non-orientable patch keeps
    what the walk gives.  Returns ``(faces, how many were turned)``."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import breadth_first_order, connected_components

    f = np.asarray(faces, dtype=np.int64)
    m = len(f)
    if m < 2:
        return f, 0
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    fid = np.tile(np.arange(m), 3)
    key = np.minimum(e[:, 0], e[:, 1]) * n + np.maximum(e[:, 0], e[:, 1])
    o = np.argsort(key, kind="stable")
    ks = key[o]
    starts = np.flatnonzero(np.r_[True, ks[1:] != ks[:-1]])
    sizes = np.diff(np.r_[starts, len(ks)])
    two = starts[sizes == 2]  # manifold edges: exactly two half-edges
    i, j = o[two], o[two + 1]
    same = (e[i, 0] == e[j, 0]).astype(np.int8)  # both a -> b: one of the two faces is turned
    a, b = fid[i], fid[j]
    g = coo_matrix((np.ones(2 * len(a)), (np.r_[a, b], np.r_[b, a])), shape=(m, m)).tocsr()
    pair = np.minimum(a, b) * m + np.maximum(a, b)  # the face pair of each manifold edge
    po = np.argsort(pair, kind="stable")
    pair, same = pair[po], same[po]
    _, comp = connected_components(g, directed=False)
    flip = [0] * m
    for seed in np.unique(comp, return_index=True)[1].tolist():  # each patch's first face
        order, pred = breadth_first_order(g, seed, directed=False, return_predecessors=True)
        t, p = order[1:], pred[order[1:]]
        # whether each tree edge turns: looked up for all at once, then the parities down the tree
        rel = same[np.searchsorted(pair, np.minimum(t, p) * m + np.maximum(t, p))].tolist()
        for x, y, r in zip(t.tolist(), p.tolist(), rel):
            flip[x] = flip[y] ^ r
    flip = np.asarray(flip, np.int8)
    turned = flip.astype(bool)
    f = f.copy()
    f[turned] = f[turned][:, [0, 2, 1]]
    return f, int(turned.sum())


def _shell_labels(faces, n) -> np.ndarray:
    """The shell (piece of the surface joined by shared vertices) of each face, numbered 0.. in the order
    of the faces (canonical, so by position)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    f = np.asarray(faces, np.int64)
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]]])
    g = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n))
    _, labels = connected_components(g, directed=False)
    _, shell = np.unique(labels[f[:, 0]], return_inverse=True)
    return shell.ravel()


def _closed_volume(v, f) -> float:
    """The signed volume of one shell, its holes closed by fans from each hole's centre.

    The divergence theorem about the shell's vertex centroid ``r`` (``sum det[a - r, b - r, c - r] / 6``)
    is exact for a closed shell; an open one (a scan's missing bottom, a model's open neck) is closed
    first: every boundary edge ``a -> b`` (one whose two orientations do not cancel) adds the cap
    triangle ``(b, a, c)``, ``c`` the centroid of that hole's boundary vertices (a flat hole gets a flat
    cap; :func:`hdmesh.tetra3d.sides.hole_caps`).
    """
    from hdmesh.tetra3d.sides import hole_caps

    ref = v[np.unique(f)].mean(axis=0)
    cen, caps = hole_caps(v, f)
    vv = np.concatenate([v, cen]) - ref
    allf = np.concatenate([f, caps])
    a, b, c = vv[allf[:, 0]], vv[allf[:, 1]], vv[allf[:, 2]]
    return math.fsum(np.einsum("ij,ij->i", a, np.cross(b, c)).tolist()) / 6.0


def surface_solid(q, faces, scale: float) -> Solid:
    """The surface object of integer points ``q`` (the model's vertex rows after quantization) and its
    triangles ``faces`` (rows of ``q``).

    **Orientation.**  Real files come with their triangles facing in (``mannequin_6743v.off``) or out; the
    winding number is then -1 or +1 inside.  First every patch of faces joined by manifold edges is
    made to agree with its first face (:func:`_orient_patches`: files whose triangles face both ways).
    Then each shell's signed volume (:func:`_closed_volume`: the
    divergence theorem, holes closed by flat-ish caps) decides: a shell whose volume is negative has its
    faces reversed; then a shell inside an odd number of the
    others (at every one of its vertices: the winding number of the others, rounded) is a cavity and faces in
    (``flipped_shells`` counts both).  Figures: the enclosed ``volume`` (world units, the shells' volumes,
    cavities negative, summed with ``math.fsum``) and ``shells``.
    """
    v, f = canonical_faces(q, faces)
    f, turned = _orient_patches(f, len(v))
    if turned:
        f = canonical_faces(v, f)[1]
    shell = _shell_labels(f, len(v)) if len(f) else np.zeros(0, np.int64)
    n_shells = int(shell.max()) + 1 if len(f) else 0
    vols = []
    flipped = 0
    for k in range(n_shells):
        fk = f[shell == k]
        vol = _closed_volume(v, fk)
        if vol < 0:
            f[shell == k] = fk[:, [0, 2, 1]]
            flipped += 1
        vols.append(abs(vol))
    if n_shells > 1:
        # a shell wholly inside an odd number of others is a cavity (a hollow ball's inner wall): it faces
        # in.  Every vertex must be inside: shells that merely cross (a teapot's spout and handle enter its
        # body) are not cavities
        from hdmesh.tetra3d.winding import winding_numbers

        outward = f.copy()
        for k in range(n_shells):
            probe = v[np.unique(outward[shell == k])]
            depth = np.rint(winding_numbers(v, outward[shell != k], probe)).astype(np.int64)
            if np.all(depth % 2 == 1):
                f[shell == k] = outward[shell == k][:, [0, 2, 1]]
                vols[k] = -vols[k]
                flipped += 1
    if flipped:
        f = canonical_faces(v, f)[1]
    figures = {"kind": "surface", "faces": int(len(f)), "volume": float(math.fsum(vols) * scale ** 3),
               "shells": n_shells, "flipped_shells": flipped, "turned_faces": turned}
    return Solid("surface", vertices=v, faces=f, figures=figures)


def volume_solid(volume, iso: float, to_voxel, voxel_volume: float) -> Solid:
    """The iso-solid of ``volume``; figures: ``volume`` = voxel count x voxel volume, ``pieces`` =
    :func:`scipy.ndimage.label` of ``volume > iso`` (6-connected)."""
    from scipy import ndimage

    v = np.ascontiguousarray(volume, dtype=np.float64)
    inside = v > iso
    _, pieces = ndimage.label(inside)
    figures = {"kind": "volume", "iso": float(iso), "voxels": int(inside.sum()),
               "volume": float(inside.sum() * voxel_volume), "pieces": int(pieces)}
    return Solid("volume", volume=v, iso=float(iso), to_voxel=np.asarray(to_voxel, np.float64), figures=figures)


def object_pieces(solid: Solid) -> int:
    """The object's own count of pieces (surface: shells, volume: labelled pieces)."""
    return int(solid.figures.get("shells", solid.figures.get("pieces", 0)))


def mask_description(points, simplices, solid: Solid, ids=None, *, with_keep: bool = False, neighbors=None,
                     order=None):
    """``{"mode": "mask", "keep": flags}``: the tetrahedra whose centroid is inside ``solid``.

    ``ids`` (the global ids of ``points``' rows) lets the decisions of the previous call be reused, and
    for a surface solid the sides be carried through the mesh (:mod:`hdmesh.tetra3d.sides`; ``neighbors``
    are the face neighbours of ``simplices``, computed when not given); ``with_keep`` also returns the
    decisions in the order of ``simplices`` (what ``keep_mask`` gives back); ``order``: the tetrahedra's
    :func:`~hdmesh.tetra3d.alpha.mask_order` when the caller has it."""
    from hdmesh.tetra3d.alpha import mask_order

    p = np.asarray(points, dtype=np.int64)
    s = np.asarray(simplices, dtype=np.int64).reshape(-1, 4)
    keep = np.zeros(len(s), bool)
    todo = np.arange(len(s))
    sids = None  # the cache's rows: each tetrahedron's sorted global ids
    side = np.zeros(len(s), np.int64)
    known = np.zeros(len(s), bool)
    if ids is not None:
        from hdmesh.tetra3d.kernels import sorted_id_rows

        sids = sorted_id_rows(np.ascontiguousarray(ids, dtype=np.int64), np.ascontiguousarray(s))
        if not _grouped(sids):
            sids = None  # ids not ascending: no merge with the cache, and nothing cached
        old = solid.cache.get("ids")
        if old is not None and len(old) and sids is not None:
            from hdmesh.tetra3d.kernels import match_sorted_rows

            pos = match_sorted_rows(old, np.ascontiguousarray(sids))
            hit = pos >= 0
            keep[hit] = solid.cache["vals"][pos[hit]]
            side[hit] = solid.cache["side"][pos[hit]]
            known[hit] = solid.cache["known"][pos[hit]]
            todo = np.flatnonzero(~hit)
        if len(todo) and solid.kind == "surface":
            if neighbors is None:
                from hdmesh.geometry.topology3d import face_neighbors

                neighbors = face_neighbors(s)
            decided, inside = surface_sides(solid).decide(p, s, neighbors, side, known, todo)
            keep[todo[decided]] = inside[decided]
            todo = todo[~decided]
    if len(todo):
        keep[todo] = solid.inside(p[s[todo]].astype(np.float64).mean(axis=1))
    if sids is not None:
        solid.cache.update(ids=np.ascontiguousarray(sids), vals=keep, side=side, known=known)
    desc = {"mode": "mask", "keep": np.ascontiguousarray(keep[mask_order(p, s) if order is None else order])}
    return (desc, keep) if with_keep else desc


def surface_sides(solid: Solid):
    """The surface solid's :class:`~hdmesh.tetra3d.sides.SurfaceSides` (built on first use)."""
    sides = solid.cache.get("sides")
    if sides is None:
        from hdmesh.tetra3d.sides import SurfaceSides

        sides = solid.cache["sides"] = SurfaceSides(solid.vertices, solid.faces)
    return sides


def _grouped(sids) -> bool:
    """Whether the rows come in non-decreasing order of their first id (what the cache's merge needs; a
    level's canonical tetrahedra in global ids do, since the ids ascend with the local ones)."""
    return bool(len(sids) == 0 or (np.diff(sids[:, 0]) >= 0).all())


def renumbered(solid: Solid, rank=None) -> None:
    """The caller renumbers its nodes: ``rank`` (old id -> new id, -1 for a node gone; monotone) maps the
    decisions cached by node id (:func:`mask_description`'s ``ids``), dropping those of tetrahedra with
    a node gone; without ``rank`` they are forgotten."""
    c = solid.cache
    if c.get("ids") is None or rank is None:
        for key in ("ids", "vals", "side", "known"):
            c.pop(key, None)
        return
    new = np.asarray(rank, np.int64)[c["ids"]]
    ok = (new >= 0).all(axis=1)
    # a monotone map keeps each row sorted and the rows' order by their first id
    c.update(ids=np.ascontiguousarray(new[ok]), vals=c["vals"][ok], side=c["side"][ok], known=c["known"][ok])


def tet_volumes(points, simplices) -> np.ndarray:
    """Six times the signed volume of each tetrahedron of integer ``points``, exact (int64: coordinate
    differences below 2**20 keep every product below 2**60; a numba loop,
    :func:`hdmesh.tetra3d.kernels.six_volumes`)."""
    from hdmesh.tetra3d.kernels import six_volumes

    p = np.ascontiguousarray(points, dtype=np.int64)
    s = np.ascontiguousarray(np.asarray(simplices, dtype=np.int64).reshape(-1, 4))
    return six_volumes(p, s)


def mesh_volume(points, simplices, scale: float) -> float:
    """The volume of the tetrahedra in world units: the exact integer sum of the exact determinants (in
    any order the same), rounded once."""
    six = tet_volumes(points, simplices)
    # high and low 26 bits summed apart: each partial sum fits int64, the total is a Python int
    total = int((six >> 26).sum()) * (1 << 26) + int((six & ((1 << 26) - 1)).sum())
    return total / 6.0 * scale ** 3
