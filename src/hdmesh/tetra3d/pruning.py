"""What a solid level keeps: its largest pieces (:func:`largest_pieces`), and the nodes it leaves in no
tetrahedron taken out of the level's Delaunay mesh locally (:func:`without_nodes`).

A node of a surface or volume solid whose Delaunay tetrahedra all have their centroid outside (a vertex
on a sharp or thin feature) is not a node of the mesh (issue 9: every node of a level is in a
tetrahedron), so the level is meshed again without it.  Meshing again used to be a rebuild of the whole
Delaunay tetrahedralization for a few dozen nodes; here those nodes are removed by the kernel's local
removal (:func:`hdmesh.kernel.api.remove_vertices3d`, equal to a rebuild: tested there), in rounds of
independent sets when some of them share an edge.
"""

from __future__ import annotations

import numpy as np

__all__ = ["without_nodes", "largest_pieces", "restrict_pieces"]


def _independent(tets, lost: np.ndarray) -> np.ndarray:
    """A maximal independent subset of ``lost`` (sorted ids) in the edge graph of ``tets``, taken in
    ascending id order (ids are canonical ranks, so the choice follows positions)."""
    is_lost = np.zeros(int(tets.max()) + 1 if len(tets) else 0, bool)
    is_lost[lost] = True
    touch = tets[is_lost[tets].sum(axis=1) >= 2]
    pairs = np.concatenate([touch[:, [i, j]] for i in range(4) for j in range(i + 1, 4)]) if len(touch) else \
        np.zeros((0, 2), np.int64)
    pairs = pairs[is_lost[pairs[:, 0]] & is_lost[pairs[:, 1]]]
    adj = {}
    for a, b in pairs.tolist():
        adj.setdefault(a, set()).add(b)
        adj.setdefault(b, set()).add(a)
    taken, blocked = [], set()
    for v in lost.tolist():
        if v not in blocked:
            taken.append(v)
            blocked.update(adj.get(v, ()))
    return np.asarray(taken, np.int64)


def without_nodes(points, tets, lost, neighbors=None):
    """The Delaunay tetrahedra of ``points`` without the rows ``lost``, numbered as the rows of
    ``points[~lost]`` (the monotone renumbering keeps the kernel's canonical form).  ``tets`` is the
    Delaunay tetrahedralization of all of ``points``; with its face ``neighbors`` (or None) returns
    ``(tets, neighbors)``, the neighbours updated by the kernel's local removal."""
    from hdmesh.kernel.api import remove_vertices3d

    pts = np.asarray(points)
    t = np.ascontiguousarray(tets, dtype=np.int64)
    todo = np.unique(np.asarray(lost, np.int64))
    nb = neighbors
    while len(todo):
        batch = _independent(t, todo)
        if nb is None:
            t = np.asarray(remove_vertices3d(pts, t, batch), dtype=np.int64)
        else:
            t, nb = remove_vertices3d(pts, t, batch, neighbors=nb)
        todo = np.setdiff1d(todo, batch)
    rank = np.full(len(pts), -1, np.int64)
    keep = np.ones(len(pts), bool)
    keep[np.asarray(lost, np.int64)] = False
    rank[keep] = np.arange(int(keep.sum()))
    t = rank[t]
    return t if neighbors is None else (t, nb)


def largest_pieces(pts, tets, keep, pieces: int, neighbors=None) -> np.ndarray:
    """``keep`` restricted to its ``pieces`` largest face-connected components (by exact volume; ties by
    their smallest node, a position rank): a solid's level never has more pieces than the object.
    ``neighbors``: the face neighbours of ``tets``, when known."""
    return restrict_pieces(pts, tets, keep, pieces, neighbors)[0]


def restrict_pieces(pts, tets, keep, pieces: int, neighbors=None):
    """``(keep, kept, kept_neighbors, count)``: :func:`largest_pieces`' mask, with the kept tetrahedra,
    their face neighbours (``None`` without ``neighbors``) and their count of pieces, which the caller
    would otherwise compute again."""
    from hdmesh.geometry.tables3d import kept_neighbors
    from hdmesh.geometry.topology3d import face_components
    from hdmesh.tetra3d.solid import tet_volumes

    full_nb = None if neighbors is None else np.ascontiguousarray(neighbors, dtype=np.int64)
    kept = np.ascontiguousarray(tets[keep])
    nb = None if full_nb is None else kept_neighbors(full_nb, keep)
    ncomp, labels = face_components(kept, neighbors=nb)
    if ncomp <= pieces:
        return keep, kept, nb, int(ncomp)
    six = np.zeros(ncomp, np.int64)
    np.add.at(six, labels, tet_volumes(pts, kept))
    first = np.full(ncomp, len(pts), np.int64)
    np.minimum.at(first, labels, kept.min(axis=1))
    major = np.lexsort((first, -six))[:pieces]
    out = np.zeros(len(tets), bool)
    out[np.flatnonzero(keep)[np.isin(labels, major)]] = True
    kept = np.ascontiguousarray(tets[out])
    return out, kept, None if full_nb is None else kept_neighbors(full_nb, out), int(pieces)
