"""What encoder and decoder both derive from a level, so that the two sides compute it alike.

The boundary flags a stream does not store (2D: the loops' nodes; 3D: nodes on a face held by one
tetrahedron, or in none) and the base layer's coarser "level" (the loops' nodes alone and their
constrained Delaunay triangles, which the triangle coder predicts from).
"""

from __future__ import annotations

import numpy as np

from hdmesh.codec.coders.faces import boundary_faces
from hdmesh.codec.coders.points import morton_keys
from hdmesh.kernel.canonical import canonical_simplices


def loops_boundary(lv) -> np.ndarray:
    if not lv.loops:
        return np.zeros(lv.n_nodes, dtype=bool)
    return np.isin(lv.node_ids, np.concatenate(lv.loops))


def tets_boundary(node_ids: np.ndarray, simplices: np.ndarray) -> np.ndarray:
    """3D boundary flags derived from the tetrahedra: a node on a face that only one tetrahedron
    holds (:func:`hdmesh.codec.coders.faces.boundary_faces`, which the decoder's mode 4 shares), or in no
    tetrahedron (tetra3d's solid-angle rule, decided the same way)."""
    ids = np.asarray(node_ids, dtype=np.int64)
    flags = np.ones(len(ids), dtype=bool)
    # any integer array as it is: a copy (int32 -> int64) would miss boundary_faces' cache of the
    # decoder's read-only levels, whose faces mode 4 of the next layer already computed
    s = simplices if isinstance(simplices, np.ndarray) and simplices.dtype.kind in "iu" else \
        np.asarray(simplices, dtype=np.int64)
    if len(s) == 0:
        return flags
    if ids[0] == 0 and ids[-1] == len(ids) - 1 and np.all(ids[1:] > ids[:-1]):
        loc = s  # ids 0..n-1 (the decoder's levels): global = local, and the same array for the cache
    else:
        loc = np.searchsorted(ids, s)  # local ids 0..n-1
    used = np.zeros(len(ids), dtype=bool)
    used[loc.reshape(-1)] = True
    on = np.zeros(len(ids), dtype=bool)
    on[boundary_faces(loc)[0].reshape(-1)] = True
    flags[used] = on[used]
    return flags


def derived_boundary(kind: str, lv) -> np.ndarray:
    return loops_boundary(lv) if kind == "2d" else tets_boundary(lv.node_ids, lv.simplices)


def base_loop_mesh_input(loop_q, loop_rows, bits):
    """The base level's loop nodes alone, distinct and ordered by Morton key, and each loop as
    indices into them (``loop_rows[i]``: the rows of ``loop_q`` that loop ``i`` visits)."""
    keys = morton_keys(loop_q, bits)
    _, first, inv = np.unique(keys, return_index=True, return_inverse=True)
    inv = inv.reshape(-1)
    return loop_q[first], [inv[r] for r in loop_rows]


def loop_triangles(func, lq, lloops, info, bmin) -> np.ndarray:
    """CDT of the base loops' nodes alone (the base layer's coarser 'level'), by the rebuild method."""
    tri = func(lq + bmin, np.arange(len(lq)), tuple(lloops), info)
    return canonical_simplices(np.asarray(tri, dtype=np.int64))
