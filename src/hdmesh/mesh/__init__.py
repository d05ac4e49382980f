"""The data model: :class:`Level`, :class:`Hierarchy` and the one-level view :class:`LevelMesh`.

Index contract
--------------
A hierarchy holds the nodes of its finest level once, and every level refers
to them by *global node id* (a row of ``points``); a node keeps its id in every
level it belongs to.

``hierarchy.points`` : ndarray of shape (N, d), int64
    Every node of level 0 in the integer frame the kernel works in (2D: pixel
    column ``x`` and row ``y``; 3D: the quantized frame of
    :func:`hdmesh.quantize`).  ``d`` is 2 or 3.
``hierarchy.frame`` : :class:`Frame`
    ``world = frame.origin + frame.scale * points`` (the identity for pixels).
``hierarchy.levels[k]`` : :class:`Level`, ``k = 0`` (finest) .. ``L - 1`` (base)
    as in the paper: level 0 is the original mesh M_0, level L-1 the base.
``level.node_ids`` : ndarray of shape (n_k,), int64
    Sorted ascending; ``levels[k + 1].node_ids`` is a subset of
    ``levels[k].node_ids``.
``level.simplices`` : ndarray of shape (m_k, d + 1), int64
    Global node ids (index ``hierarchy.points`` with them directly).
    Triangles are counter-clockwise (``det[b - a, c - a] > 0``), tetrahedra
    positively oriented (``det[b - a, c - a, d - a] > 0``).  Rows are sorted
    (lexicographically, after rotating each row so that its smallest id comes
    first in 2D, or sorting ids in 3D with orientation restored), so equal
    meshes are equal arrays.
``level.is_boundary`` : ndarray of shape (n_k,), bool
    Aligned with ``node_ids``.
``level.loops`` : tuple of ndarray of int64 (2D only, else empty)
    The constraint loops (object contours) of the level, each the global ids
    of its boundary nodes in contour order; consecutive ids (and last-first)
    are constraint segments.
``level.info`` : dict
    JSON-able per-level facts: ``dmax``, ``removed_boundary``,
    ``removed_interior`` (k >= 1), ``alpha`` (3D), quality measures ...
    Whatever a decoder needs to rebuild the simplices (3D: ``alpha``) lives
    here and is carried by the stream.

``level.segments`` (the loops as (k, 2) pairs) is derived on demand.  Arrays
stored on these frozen objects are made read-only.

One level as a standalone mesh (scipy's names)
----------------------------------------------
``hierarchy.mesh(k)`` returns a :class:`LevelMesh` of ``levels[k]`` (``k`` is a
position in ``levels``, negative counting from the base; it is the level
number unless the hierarchy is a :meth:`Hierarchy.coarsest` slice), whose
arrays index each other the way :class:`scipy.spatial.Delaunay`'s do:

``mesh.points`` : ndarray of shape (n_k, d), float64
    The level's nodes in world units (``frame.to_world``), row ``i`` being node
    ``node_ids[i]``.
``mesh.simplices`` : ndarray of shape (m_k, d + 1), int64
    Rows of ``mesh.points`` (``points[simplices[i, j]]``), in the order and
    orientation of ``level.simplices``.
``mesh.neighbors`` : ndarray of shape (m_k, d + 1), int64, computed on first use
    ``neighbors[i, j]`` is the simplex across the face opposite vertex ``j``
    of simplex ``i``, -1 on the boundary (cached, read-only).
``mesh.node_ids``, ``mesh.is_boundary`` : ndarray of shape (n_k,)
    The level's global ids and flags, aligned with ``mesh.points``.
``mesh.coarsest_level`` : ndarray of shape (n_k,), int64
    For each node the number of the coarsest level that holds it.

:meth:`Hierarchy.to_meshio` and :meth:`Hierarchy.to_pyvista` build on it (with
:mod:`hdmesh.mesh.levelfile`: cell quality, field data); they keep image
coordinates for 2D unless given ``y_up=True``, the frame of the level files
(``x = column, y = -row``).

Equality
--------
``h1 == h2`` holds when the two hold the same hierarchy whatever their node
numbering: the same kind, frame, ``params`` and ``meta``, the same point set, and
level by level the same number, node set, boundary flags, simplices (as sets
of points), loops and ``info`` (documents compared as canonical JSON, so a
tuple equals a list and NaN equals NaN).  It compares the
:meth:`Hierarchy.canonical` forms; ``hash`` uses only counts, so it agrees
with ``==``.  ``Level == Level`` is the same test in the levels' own ids.
"""

from hdmesh.kernel.canonical import canonical_simplices
from hdmesh.mesh.model import Frame, Hierarchy, Level, LevelMesh, coarsest_levels, load
from hdmesh.mesh.npz import NPZ_FORMAT, NPZ_VERSION

__all__ = ["Frame", "Level", "LevelMesh", "Hierarchy", "load", "canonical_simplices", "coarsest_levels",
           "NPZ_FORMAT", "NPZ_VERSION"]
