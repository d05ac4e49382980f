"""The layer coders of the stream: position prediction and residual coding, one module per coder.

Positions are integer offsets ``q = p - bbox_min`` (all >= 0).  The coders,
each an ``encode_*`` / ``decode_*`` pair over a shared range coder, are
specified in ``docs/stream.md`` (section 6); the encoder tries every one that
applies to a layer and keeps the smallest:

* :func:`~hdmesh.codec.coders.triangles.encode_in_triangles` (2D, mode 1): a finer level's node lies in a hole
  of the coarser Delaunay mesh (paper 2.1: removed nodes are an independent
  set), away from the coarse nodes: per coarse triangle the number of new nodes
  inside, then each one's rank among the triangle's lattice points that are at
  least ``sqrt(r2min)`` from its corners.  The decoder uses the coarse level's
  rebuilt triangles.
* :func:`~hdmesh.codec.coders.holes.encode_in_holes` (2D, mode 5, format 1.4): mode 1 with the coarse mesh's
  holes: the triangles visited largest first, one occupancy bit each; a triangle next to a decoded node's
  triangle whose circumcircle holds that node is in its hole and codes nothing.
* :func:`~hdmesh.codec.coders.kdtrie.encode_kd_set` (mode 3): a kd-tree (Morton trie) set coder whose split
  decisions take contexts from the coarser level's nodes in each half.
* :func:`~hdmesh.codec.coders.kdbox.encode_kdbox` (mode 6, format 1.3): per-axis value tables of the
  layer's nodes where they pay (mesh nodes repeat coordinates), then a kd tree over the tables' ranks
  (:mod:`~hdmesh.codec.coders.kdaxis`: coded cut axes, empty-half flags, the coarser level as contexts).
* :func:`~hdmesh.codec.coders.points.encode_point_set` (mode 2): Morton (Z-order) key gaps, no reference.
* :func:`~hdmesh.codec.coders.children.encode_children` (mode 0): offsets from the nearest coarse node (the
  coarse mesh's Voronoi dual), contexts from the parent's spacing class.
* :func:`~hdmesh.codec.coders.chains.encode_chain`: a closed 2D loop (base level, or a loop appearing at a
  finer level): first point, then steps.
* :func:`~hdmesh.codec.coders.chains.encode_loop_refinement`: 2D boundary nodes a finer level inserts into a
  coarser loop: per coarse segment how many, then offsets from the chord (paper
  2.2: removed boundary nodes lie within Dmax of it).
* :func:`~hdmesh.codec.coders.faces.encode_on_faces` (3D, mode 4): a new node by the coarse
  boundary face it lies near (count per face, rank of its projection, offset from the plane).

Shared pieces: :mod:`~hdmesh.codec.coders.lattice` (exact lattice ranks in triangles, modes 1 and 4)
and :mod:`~hdmesh.codec.coders.ranks` (rank entropy coding).  Each coder is an ``encode_*``/``decode_*``
pair; the mode numbers and contexts live in :mod:`hdmesh.codec.syntax`.
"""
