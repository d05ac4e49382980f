"""3D: hierarchical alpha-tetrahedral Delaunay meshes (paper sections 3 and 4.2).

Public entry points: :func:`mesh3d` (build a :class:`hdmesh.Hierarchy` of
kind ``"3d"`` from points, a model file or a volume) and
:func:`level_simplices` (rebuild one level's tetrahedra from its nodes and its
``level.info``; the stream decoder calls exactly this).  See
:mod:`hdmesh.tetra3d.hierarchy` for the contract and ``docs/method3d.md``
for the method.

Modules: :mod:`~hdmesh.io.models` (readers), :mod:`~hdmesh.tetra3d.volume`
(nodes of a volume), :mod:`~hdmesh.tetra3d.alpha` (global / local / fixed
alpha, exact circumradius test), :mod:`~hdmesh.tetra3d.density` with
:mod:`~hdmesh.tetra3d.octree` and :mod:`~hdmesh.tetra3d.optimal` (the paper's
local alpha by vertex density, the optimal single alpha),
:mod:`~hdmesh.tetra3d.simplify3d` (which vertices a step removes, ``remove``), :mod:`~hdmesh.tetra3d.boundary` (solid
angles, exact boundary vertices), :mod:`~hdmesh.tetra3d.importance` (IP,
eq. 4), :mod:`~hdmesh.geometry.topology3d` (faces, edges, components).
"""

from hdmesh.tetra3d.hierarchy import level_simplices, mesh3d

__all__ = ["mesh3d", "level_simplices"]
