"""The 3D hierarchy of alpha-filtered Delaunay tetrahedral meshes.

Contract (stable: the codec relies on it)
-----------------------------------------
``mesh3d(points_or_path, **options) -> hdmesh.Hierarchy`` of kind ``"3d"``:

* ``hierarchy.points`` (N, 3) int64: the nodes in the integer frame of
  :func:`hdmesh.quantize` (duplicates after quantization merged);
  ``hierarchy.frame`` maps them back to world units.
* ``levels[0]`` finest .. ``levels[-1]`` base; ``level.node_ids`` sorted
  global ids, each level's a subset of the finer one's.
* ``level.simplices`` (m, 4) int64 global ids, positively oriented, in
  :func:`hdmesh.mesh.canonical_simplices` form, and **always equal to**
  ``level_simplices(hierarchy.points, level.node_ids, level.info)``: the
  canonical Delaunay tetrahedralization of the level's nodes, filtered by the
  alpha description ``level.info["alpha"]`` (see :mod:`hdmesh.tetra3d.alpha`
  for its keys: ``mode`` in ``hull`` / ``global`` / ``fixed`` / ``local`` / ``density``,
  ``value`` or ``grid`` + ``lo`` + ``extent`` + ``values``, integer-frame units).
  The decision is exact integer arithmetic, so it is the same on any machine.
* ``level.is_boundary``: solid-angle sum below 4 pi, decided exactly
  (:mod:`hdmesh.tetra3d.boundary`).
* ``level.info`` (JSON-able): ``alpha`` (the description above), ``components``
  (face-connected components of the kept tets), ``isolated_nodes`` (nodes in
  no kept tet), ``volume_test``, ``volume_test_min``, ``angle_test`` (all
  faces), ``angle_test_boundary``, ... (:func:`hdmesh.quality.quality_summary`);
  for k >= 1 also ``removed_boundary``, ``removed_interior`` and ``dmax`` (world
  units) of the step from level k - 1.

One simplification step (level k -> k + 1), all on the edge graph of level
k's kept tetrahedra:

1. **Boundary vertices** (the 3D form of the paper's sequential chord test):
   for a boundary vertex ``v`` let ``F(v)`` be its boundary faces (held by one
   kept tet, outward oriented) and ``U(v)`` the other vertices of those faces.
   The surface ``U(v)`` spans without ``v`` is taken as their *average plane*:
   through the centroid of ``U(v)``, normal to the area-weighted sum of the
   normals of ``F(v)`` (Schroeder, Zarge and Lorensen's decimation criterion).
   ``v`` is removable when its distance to that plane is below ``Dmax_{k+1}``
   (world units); ``Dmax_j = dmax * dmax_growth ** (j - 1)``, or the j-th entry
   of a list.  Removable vertices are taken greedily, smallest distance first
   (ties by node id), each taken one marking its neighbours.
2. **Interior vertices**: unmarked interior vertices by IP (eq. 4,
   :mod:`hdmesh.tetra3d.importance`) smallest first, ties by node id, each
   taken one marking its neighbours, until none is left unmarked.

With ``remove`` (a fraction per step) the two passes together stop at
``floor(fraction * n + 1/2)`` vertices (:mod:`hdmesh.tetra3d.simplify3d`).
So the removed set is independent in level k's edge graph.  The next level is
the canonical Delaunay tetrahedralization of the remaining nodes with the
alpha filter applied again (global alpha is recomputed per level; local alpha
recomputed per level on the region grid of level 0; a fixed alpha stays).
The hierarchy stops early (fewer levels) when a step removes nothing or the
alpha keeps no tetrahedron; ``hierarchy.meta["stopped"]`` says why.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np

from hdmesh.errors import DegenerateInputError, InputError, OptionError, SparseCloudError
from hdmesh.kernel.canonical import lexicographic_order
from hdmesh.mesh import Frame, Hierarchy, Level
from hdmesh.tetra3d.alpha import describe_alpha, keep_mask, region_grid
from hdmesh.tetra3d.boundary import boundary_vertices
from hdmesh.tetra3d.density import sparse_in_world_units
from hdmesh.tetra3d.importance import importance
from hdmesh.tetra3d.simplify3d import (DEFAULT_DMAX_FRACTION, DEFAULT_DMAX_GROWTH, boundary_distances,  # noqa: F401
                                       choose_removed, dmax_schedule, greedy_independent_3d as _greedy_independent,
                                       remove_schedule)
from hdmesh.geometry.topology3d import boundary_faces, face_components, face_neighbors
from hdmesh.tetra3d.checks import _check_not_coplanar, _check_not_flat_within_step, _dedup, _validate_points
from hdmesh.tetra3d.inputs import read_object, solid_for
from hdmesh.tetra3d.pruning import restrict_pieces, without_nodes
from hdmesh.tetra3d.solid import Solid, mask_description, mesh_volume, object_pieces, renumbered

__all__ = ["mesh3d", "level_simplices", "DEFAULT_BITS", "DEFAULT_LEVELS"]

#: 16 bits: 1/65536 of the largest extent (far below scanner noise), and every
#: exact predicate of the kernel stays on its fast small-integer path.
DEFAULT_BITS = 16
DEFAULT_LEVELS = 4


def _delaunay3d(points):
    from hdmesh.kernel.api import delaunay3d

    return np.asarray(delaunay3d(points), dtype=np.int64)


def _delaunay3d_with_neighbors(points):
    """``(delaunay3d(points), neighbors)`` for points :func:`mesh3d` has validated already (distinct
    int64 rows, not coplanar, extents below 2**20): the kernel tracks the face neighbours while it builds,
    and the simplices are those of :func:`hdmesh.kernel.api.delaunay3d` (the same frame and builder)."""
    from hdmesh.kernel.tetrahedralize import tetrahedralize_with_neighbors

    p = np.asarray(points, dtype=np.int64)
    return tetrahedralize_with_neighbors(np.ascontiguousarray(p - p.min(axis=0)))


def level_simplices(points, node_ids, info) -> np.ndarray:
    """Rebuild a level's tetrahedra from its nodes and ``level.info`` (the decoder's entry point).

    Parameters
    ----------
    points : ndarray of shape (N, 3), int
        ``hierarchy.points`` (integer frame).
    node_ids : ndarray of shape (n,), int
        The level's global node ids.
    info : dict
        ``level.info``; only ``info["alpha"]`` is read.

    Returns
    -------
    simplices : ndarray of shape (m, 4), int64
        Global ids, canonical form (:func:`hdmesh.mesh.canonical_simplices`).

    Examples
    --------
    >>> level_simplices(8 * np.vstack([np.zeros(3), np.eye(3)]), np.arange(4), {"alpha": {"mode": "hull"}})
    array([[0, 1, 2, 3]])
    """
    pts = np.asarray(points, dtype=np.int64)
    ids = np.asarray(node_ids, dtype=np.int64)
    sub = pts[ids]
    tets = _delaunay3d(sub)
    keep = keep_mask(sub, tets, info["alpha"])
    return _canonical(ids[tets[keep]])


# ---------------------------------------------------------------- helpers
def _canonical(simplices: np.ndarray) -> np.ndarray:
    """:func:`hdmesh.mesh.canonical_simplices`, skipped where the rows are already in that form (the kernel
    returns canonical rows and ``node_ids`` ascend, so ``node_ids[kept]`` usually is; an exact O(m) check)."""
    from hdmesh.kernel.canonical import as_canonical

    return as_canonical(np.ascontiguousarray(simplices, dtype=np.int64))


def _remove_locally(cur, removed, left):
    """``(tets, neighbors)``: the next level's full Delaunay tets (ids into ``cur.pts[left]``) by the
    kernel's local removal, and their face neighbours, updated locally from ``cur.full_nb``.

    ``removed`` is independent in ``cur.full_tets``; the kernel returns the canonical tets of the
    remaining points, equal to a rebuild (tested there and by this module's invariant tests), and the
    monotone renumbering keeps the canonical form (and so the rows the neighbours name).
    """
    from hdmesh.kernel.api import remove_vertices3d

    tets, nb = remove_vertices3d(cur.pts, cur.full_tets, np.asarray(removed, dtype=np.int64),
                                 neighbors=cur.full_neighbors())
    rank = np.full(len(cur.pts), -1, np.int64)
    rank[left] = np.arange(len(left))
    return rank[np.asarray(tets, dtype=np.int64)], nb


def _quantize(pts, bits):
    from hdmesh.kernel.quantization import quantize

    return quantize(pts, bits)


class _LevelMesh:
    """One level's geometry while building (local ids 0..n-1 into ``pts``).

    ``tets`` (the level's full Delaunay tetrahedralization) is built here when not given; ``full_nb``
    are its face neighbours when known (the kernel's, on a build or a local removal).
    ``step_tables=False`` (the last level) skips the adjacency and kept edges that only a further
    simplification step reads (``indptr``, ``indices``, ``edges`` are then None).
    """

    def __init__(self, pts, ids, alpha_opt, grid, alpha_min, alpha_max, level, tets=None, full_nb=None,
                 step_tables=True):
        self.pts, self.ids = pts, ids
        self.kept = self.nb = self.components = None  # a solid's filter sets them on the way
        from hdmesh.geometry.tables3d import edge_tables, kept_edge_mask, kept_neighbors

        if tets is None:
            tets, full_nb = _delaunay3d_with_neighbors(pts)
        tets = np.ascontiguousarray(tets, dtype=np.int64)
        self.full_tets = tets
        self.n_full = len(tets)
        self.level = level
        # the full edge list (global / local alpha), its adjacency (the independent sets) and, after
        # the filter, the kept edges (IP), all from one edge map.  A solid's mask does not read them, so
        # there they are built in a thread beside it (nogil loops; no change to what either computes)
        if isinstance(alpha_opt, Solid):
            with ThreadPoolExecutor(1) as beside:
                tables = beside.submit(edge_tables, tets, len(pts), step_tables)
                keep, full_nb = self._solid_keep(pts, ids, tets, full_nb, alpha_opt)
                full_edges, edge_src, edge_id, (self.indptr, self.indices) = tables.result()
        else:
            full_edges, edge_src, edge_id, (self.indptr, self.indices) = edge_tables(tets, len(pts), step_tables)
            keep, full_nb = self._alpha_keep(pts, tets, full_nb, full_edges, alpha_opt, grid, alpha_min, alpha_max)
        self.full_edges = full_edges
        self.full_nb = full_nb  # None where no step needed them (then the next removal matches faces)
        self.keep = keep
        if self.kept is None:
            self.kept = np.ascontiguousarray(tets[keep])
        if self.nb is None and full_nb is not None:
            self.nb = kept_neighbors(np.ascontiguousarray(full_nb, dtype=np.int64), keep)
        elif self.nb is None:
            self.nb = face_neighbors(self.kept)
        self.edges = None
        if step_tables:
            # edges of the kept tets, in the same lexicographic order as unique_edges(kept)
            self.edges = full_edges[kept_edge_mask(edge_src, edge_id, keep, len(full_edges))]

    def _solid_keep(self, pts, ids, tets, full_nb, solid):
        """``(keep, full_nb)``: the tetrahedra inside the solid (``self.alpha``: their mask), at most the
        object's count of pieces."""
        if full_nb is None and solid.kind == "surface":
            full_nb = face_neighbors(tets)  # the sides walk and the kept neighbours share them
        from hdmesh.tetra3d.alpha import mask_order

        order = mask_order(pts, tets)
        self.alpha, keep = mask_description(pts, tets, solid, ids, with_keep=True, neighbors=full_nb, order=order)
        restricted, self.kept, self.nb, self.components = restrict_pieces(pts, tets, keep,
                                                                          max(1, object_pieces(solid)), full_nb)
        if restricted is not keep:
            keep = restricted
            self.alpha = {"mode": "mask", "keep": np.ascontiguousarray(keep[order])}
        return keep, full_nb

    def _alpha_keep(self, pts, tets, full_nb, full_edges, alpha_opt, grid, alpha_min, alpha_max):
        """``(keep, full_nb)``: the tetrahedra the alpha filter keeps (``self.alpha``: its description)."""
        if alpha_opt == "density":
            from hdmesh.tetra3d.density import density_description

            full_nb = face_neighbors(tets) if full_nb is None else full_nb
            self.alpha = density_description(pts, tets, full_nb, full_edges, lo=grid["lo"], size=grid["size"],
                                             cap=grid["cap"], alpha_min=alpha_min, alpha_max=alpha_max)
        else:
            self.alpha = describe_alpha(pts, tets, alpha_opt, grid=grid, alpha_min=alpha_min, alpha_max=alpha_max,
                                        edges=full_edges)
        return keep_mask(pts, tets, self.alpha), full_nb

    def full_neighbors(self) -> np.ndarray:
        """The face neighbours of ``full_tets`` (what a local removal carries to the next level)."""
        if self.full_nb is None:
            self.full_nb = face_neighbors(self.full_tets)
        return self.full_nb

    def unused(self) -> np.ndarray:
        """Local ids of the nodes in no kept tetrahedron."""
        used = np.zeros(len(self.pts), bool)
        used[self.kept.ravel()] = True
        return np.flatnonzero(~used)


def mesh3d(points_or_path, *, bits: int = DEFAULT_BITS, levels: int = DEFAULT_LEVELS, alpha="global",
           alpha_min: float | None = None, alpha_max: float | None = None, regions: int = 2, dmax=None,
           dmax_growth: float = DEFAULT_DMAX_GROWTH, duplicates: str = "merge", shape=None, dtype=None,
           volume_target: int = 2000, iso: float | None = None, quality: bool = True,
           independent_in: str = "delaunay", remove=None, solid="auto", progress=None) -> Hierarchy:
    """Build the 3D hierarchy of alpha-filtered Delaunay tetrahedral meshes.

    Parameters
    ----------
    points_or_path : ndarray of shape (n, 3), a 3-D volume array (Z, Y, X), or a path
        Points (the vertices of a model are its nodes) or a volume, whose nodes are then picked by
        :func:`hdmesh.tetra3d.volume.volume_nodes` (in voxel coordinates; a NIfTI file's nodes are
        mapped to world coordinates by its affine).  Files: see :mod:`hdmesh.io.models`.
    bits : int, 1..20
        Quantization of the coordinates (:func:`hdmesh.quantize`); default 16.
    levels : int >= 1
        Number of levels L (level 0 finest); fewer if the simplification stops.
    alpha : 'global', 'density', 'local', 0 or float
        'global': the mean Delaunay edge length of each level (the paper);
        'density': the paper's local alpha, one value per region of an
        octree refined by vertex density, chosen so the level is one solid
        using every node and never more volume than the optimal single
        alpha (:mod:`hdmesh.tetra3d.density`); 'local': per cell of a fixed
        ``regions**3`` grid from the vertex spacing, clamped to
        [alpha_min, alpha_max]; 0: the convex hull; a float: a fixed radius
        in world units.
    alpha_min, alpha_max : float, optional
        Clamp of the local / density alpha, world units; default 1x and 2x
        ('local'), 0.5x and 8x ('density') the level's global alpha.
        'density' raises :class:`hdmesh.errors.SparseCloudError` on level 0
        when the optimal single alpha exceeds alpha_max.
    regions : int
        Local alpha regions per axis (``regions ** 3`` in all; 'density':
        the octree's node cap is ``ceil(n_0 / regions**3)``).
    dmax : float or sequence of float, optional
        Dmax of level 1 (world units; grows by ``dmax_growth`` per level), or one value per level
        1..L-1.  Default: 0.1 x the mean boundary edge length of level 0.
    duplicates : 'merge' or 'error'
        What to do with points that coincide after quantization.
    shape, dtype : raw volume layout (Z, Y, X) and numpy dtype.
    volume_target, iso : node count and iso value for volume input.
    quality : bool
        Compute the Volume / Angle Tests into ``level.info``.
    independent_in : 'delaunay' or 'mesh'
        The graph in which the removed set must be independent: the level's
        full Delaunay tetrahedralization (default; de Berg's condition, and it
        lets the kernel remove the set locally instead of rebuilding), or only
        the alpha-filtered mesh (removes a few more vertices per level, every
        level rebuilt from scratch).  Both give levels equal to
        :func:`~hdmesh.tetra3d.level_simplices`.
    remove : float or sequence of float, optional
        The fraction of a level's nodes each step removes (the paper's "a
        certain percentage"), each in (0, 1): one for all steps or one per
        step (the last repeated).  Default None: every independent candidate
        (:mod:`hdmesh.tetra3d.simplify3d`).
    solid : 'auto', True or False
        'auto' (default): a surface with faces and a volume are meshed as the solid they bound
        (:mod:`hdmesh.tetra3d.solid`: interior lattice nodes added, the tetrahedra inside kept, each
        level's ``info["alpha"]`` a ``mask``; ``alpha`` and its options are then not used), a point set
        by its alpha complex.  False: the alpha complex of the nodes whatever the input
        (``--points-only``).  True: as 'auto', but a file without faces is an error.
    progress : callable(str), optional
        Called with a short message after each level (the library never prints).

    Returns
    -------
    hdmesh.Hierarchy
        ``kind == "3d"``; see the module docstring for the contract.

    Examples
    --------
    >>> h = mesh3d(np.random.default_rng(0).random((300, 3)), levels=3)
    >>> [lv.n_nodes for lv in h.levels][0], h.levels[0].info["alpha"]["mode"]
    (300, 'global')
    """
    if independent_in not in ("delaunay", "mesh"):
        raise OptionError(f"independent_in must be 'delaunay' or 'mesh', got {independent_in!r}")
    if duplicates not in ("merge", "error"):
        raise OptionError(f"duplicates must be 'merge' or 'error', got {duplicates!r}")
    if not isinstance(bits, (int, np.integer)) or not 1 <= int(bits) <= 20:
        raise OptionError(f"bits must be an integer in 1..20, got {bits!r}")
    if not isinstance(levels, (int, np.integer)) or int(levels) < 1:
        raise OptionError(f"levels must be an integer >= 1, got {levels!r}")
    if not isinstance(regions, (int, np.integer)) or not 1 <= int(regions) <= 16:
        raise OptionError(f"regions must be an integer in 1..16, got {regions!r}")
    if not np.isfinite(dmax_growth) or dmax_growth <= 0:
        raise OptionError(f"dmax_growth must be a positive number, got {dmax_growth!r}")
    bits, levels = int(bits), int(levels)
    if not isinstance(alpha, str):
        try:
            alpha_world = float(alpha)
        except (TypeError, ValueError):
            raise OptionError(f"alpha must be 'global', 'local', 'density' or a number >= 0, got {alpha!r}") from None
        if not np.isfinite(alpha_world) or alpha_world < 0:
            raise OptionError(f"alpha must be 'global', 'local' or a finite number >= 0, got {alpha!r}")
    elif alpha not in ("global", "local", "density"):
        raise OptionError(f"alpha must be 'global', 'local', 'density' or a number >= 0, got {alpha!r}")
    for name, val in (("alpha_min", alpha_min), ("alpha_max", alpha_max)):
        if val is not None and (not np.isfinite(val) or val < 0):
            raise OptionError(f"{name} must be a finite number >= 0, got {val!r}")

    remove_sched = remove_schedule(remove, levels)
    if solid not in ("auto", True, False):
        raise OptionError(f"solid must be 'auto', True or False, got {solid!r}")
    raw, source, prep = read_object(points_or_path, shape, dtype, volume_target, iso, solid)
    pts_world = _validate_points(raw)
    quant = _quantize(pts_world, bits)
    q = np.asarray(quant.points, dtype=np.int64)
    obj = None
    if prep is not None:
        # the solid is decided on the quantized input (so on the nodes themselves); its interior lattice
        # nodes are appended after the input's rows, already in the integer frame
        obj, lattice = solid_for(prep, q, np.asarray(quant.origin, np.float64).reshape(3),
                                 float(np.asarray(quant.scale, dtype=np.float64).reshape(-1)[0]))
        q = np.concatenate([q, lattice])
    on_surface = np.zeros(len(q), bool)
    on_surface[:len(pts_world)] = obj is not None and obj.kind == "surface"
    n_rows = len(q)
    if getattr(quant, "n_merged", 1) or obj is not None:
        q, kept_rows, pairs = _dedup(q, duplicates, bits)
        on_surface = on_surface[kept_rows]
    else:
        pairs = []
    n_distinct = len(q)
    if len(q) < 4:
        raise DegenerateInputError(f"points: only {len(q)} distinct points after quantization to {bits} bits; "
                                   "a tetrahedral mesh needs 4")
    _check_not_coplanar(q)
    _check_not_flat_within_step(q, bits)
    scale = float(np.asarray(quant.scale, dtype=np.float64).reshape(-1)[0])
    frame = Frame(np.asarray(quant.origin, dtype=np.float64).reshape(3), scale)

    to_int = (lambda v: None if v is None else float(v) / scale)
    alpha_opt = alpha if isinstance(alpha, str) else float(alpha) / scale
    if obj is not None:
        alpha_opt = obj
        alpha = "mask"
    grid = _grid(q, alpha, regions)
    amin, amax = to_int(alpha_min), to_int(alpha_max)
    if amin is not None and amax is not None and amax < amin:
        raise OptionError(f"alpha_max ({alpha_max:g}) is below alpha_min ({alpha_min:g})")

    # every tie (removal order, equal costs) and every float sum (alpha) runs in the canonical order of
    # the quantized points, so the levels are a function of the point set, not of the input's row order;
    # the levels are mapped back to the input's rows at the end
    dropped = 0
    order = lexicographic_order(q)
    qc = q[order]
    try:
        cur = _LevelMesh(qc, np.arange(len(q), dtype=np.int64), alpha_opt, grid, amin, amax, 0,
                         step_tables=levels > 1)
    except SparseCloudError as exc:
        raise sparse_in_world_units(exc, scale) from None
    while True:
        if len(cur.kept) == 0:
            raise InputError(_nothing_kept_message(alpha, cur, scale) if obj is None else
                             "the solid keeps no tetrahedron of the nodes' Delaunay tetrahedralization "
                             "(is the surface closed and oriented, or the iso value right?)")
        lost = cur.unused() if obj is not None else []
        if len(lost) == 0:
            break
        # a node of the solid in no tetrahedron inside it (a vertex on a sharp or thin feature whose
        # Delaunay tetrahedra all have their centroid outside), or only in a stray piece beyond the object's
        # own count of pieces, is not a node of the mesh: drop it, mesh again (locally: the rows stay in
        # lexicographic order, so the others only shift down)
        gone = np.zeros(len(qc), bool)
        gone[lost] = True
        drop = np.zeros(len(q), bool)
        drop[order[lost]] = True
        q, on_surface, dropped = q[~drop], on_surface[~drop], dropped + len(lost)
        if len(q) < 4:
            raise DegenerateInputError("the solid keeps fewer than 4 nodes")
        rank = np.full(len(qc), -1, np.int64)
        rank[~gone] = np.arange(len(q))
        renumbered(obj, rank)
        q_rank = np.cumsum(~drop) - 1
        order, qc = q_rank[order[~gone]], qc[~gone]
        cur = _LevelMesh(qc, np.arange(len(q), dtype=np.int64), alpha_opt, grid, amin, amax, 0,
                         *without_nodes(cur.pts, cur.full_tets, lost, cur.full_neighbors()), step_tables=levels > 1)
    # the surface's own vertices (canonical ids) are never removed as interior nodes (IP): they go by the
    # chord test, as boundary nodes
    surface_node = on_surface[order]

    out_levels = []
    stopped = None
    dmax_sched = None
    step_info = {}
    for k in range(levels):
        n = len(cur.ids)
        is_b, isolated = boundary_vertices(cur.pts, cur.kept, n, neighbors=cur.nb)
        ncomp = cur.components if cur.components is not None else face_components(cur.kept, neighbors=cur.nb)[0]
        info = {"alpha": cur.alpha, "components": int(ncomp), "isolated_nodes": int(isolated.sum()),
                "delaunay_tetrahedra": int(cur.n_full), "volume": mesh_volume(cur.pts, cur.kept, scale)}
        info.update(step_info)
        if quality:
            from hdmesh.quality import quality_summary

            info.update(quality_summary(cur.pts.astype(np.float64) * scale, cur.kept, neighbors=cur.nb))
        out_levels.append(Level(k, cur.ids, _canonical(cur.ids[cur.kept]), is_b, (), info))
        if progress is not None:
            progress(f"level {k}: {n} nodes, {len(cur.kept)} tetrahedra")
        if k == levels - 1:
            break
        edges = cur.edges
        if dmax_sched is None:
            bf = boundary_faces(cur.kept, neighbors=cur.nb)
            be = np.concatenate([bf[:, [0, 1]], bf[:, [1, 2]], bf[:, [2, 0]]])
            blen = float(np.linalg.norm(cur.pts[be[:, 0]] - cur.pts[be[:, 1]].astype(np.float64), axis=1).mean())
            dmax_sched = dmax_schedule(dmax, dmax_growth, levels, blen * scale)
        dmax_k = dmax_sched[k]
        if independent_in == "delaunay":
            indptr, indices = cur.indptr, cur.indices
        else:
            from hdmesh.geometry.tables3d import csr_from_edges

            indptr, indices = csr_from_edges(np.ascontiguousarray(edges, dtype=np.int64), int(n))
        ip = importance(cur.pts, cur.kept, n, edges=edges)
        frac = None if remove_sched is None else remove_sched[k]
        # a surface vertex inside the kept mesh is still a boundary node for the step (never IP-removed)
        roles = is_b | surface_node[cur.ids]
        rem_b, rem_i = choose_removed(cur, roles, isolated, dmax_k, scale, indptr, indices, ip, frac)
        removed = np.concatenate([rem_b, rem_i])
        if len(removed) == 0:
            stopped = f"level {k + 1}: no removable vertex (raise dmax?)"
            break
        gone = np.zeros(n, bool)
        gone[removed] = True
        left = np.flatnonzero(~gone)
        if len(left) < 4:
            stopped = f"level {k + 1}: fewer than 4 nodes would remain"
            break
        # the step's tables are spent: freed before the next level's arrays are made (the peak memory)
        edges = indptr = indices = ip = None
        cur.full_edges = cur.edges = cur.indptr = cur.indices = cur.nb = cur.kept = cur.keep = None
        try:
            tets_next, nb_next = _remove_locally(cur, removed, left) if independent_in == "delaunay" else (None, None)
            nxt = _LevelMesh(cur.pts[left], cur.ids[left], alpha_opt, grid, amin, amax, k + 1, tets_next, nb_next,
                             step_tables=k + 2 < levels)
        except DegenerateInputError as exc:
            stopped = f"level {k + 1}: {exc}"
            break
        except SparseCloudError as exc:
            stopped = f"level {k + 1}: {sparse_in_world_units(exc, scale)}"
            break
        if len(nxt.kept) == 0:
            stopped = f"level {k + 1}: the alpha keeps no tetrahedron"
            break
        n_lost = 0
        while obj is not None and len(nxt.unused()):
            # nodes the coarser solid leaves in no tetrahedron (or in a stray piece beyond the object's own
            # count) leave this level too, counted apart
            keep_loc = np.setdiff1d(np.arange(len(nxt.ids)), nxt.unused())
            if len(keep_loc) < 4:
                break
            n_lost += len(nxt.ids) - len(keep_loc)
            nxt = _LevelMesh(nxt.pts[keep_loc], nxt.ids[keep_loc], alpha_opt, grid, amin, amax, k + 1,
                             *without_nodes(nxt.pts, nxt.full_tets, nxt.unused(), nxt.full_neighbors()),
                             step_tables=k + 2 < levels)
        # level_simplices works on global points; keep the pts of a level = q[ids]
        step_info = {"removed_boundary": int(len(rem_b)), "removed_interior": int(len(rem_i)),
                     "dmax": float(dmax_k)}
        if obj is not None:
            step_info["removed_unused"] = int(n_lost)
        cur = nxt

    params = {"bits": bits, "levels": levels, "alpha": alpha if isinstance(alpha, str) else float(alpha),
              "alpha_min": alpha_min, "alpha_max": alpha_max, "regions": int(regions),
              "dmax": dmax if dmax is None or np.ndim(dmax) == 0 else [float(v) for v in dmax],
              "dmax_growth": float(dmax_growth), "duplicates": duplicates, "independent_in": independent_in,
              "remove": None if remove is None else (float(remove) if np.ndim(remove) == 0
                                                     else [float(v) for v in remove]), "solid": solid}
    meta = {"source": source, "input_points": int(len(pts_world)), "nodes": int(len(q)),
            "merged_duplicates": int(n_rows - n_distinct), "duplicate_pairs": pairs, "stopped": stopped,
            "dmax_schedule": [float(v) for v in (dmax_sched or [])]}
    if obj is not None:
        from hdmesh.tetra3d.winding import HINT, backend

        meta["object"] = dict(obj.figures, dropped_nodes=int(dropped))
        if obj.kind == "surface":
            meta["object"]["winding"] = backend()
            if backend() != "libigl":
                meta["object"]["hint"] = HINT
    # each level back in the input's rows, one at a time (in threads the sorts' arrays would all be alive
    # at once: +25 % peak memory at 10^6 points for a few per cent of time)
    return Hierarchy("3d", q, tuple(_to_input_rows(lv, order) for lv in out_levels), frame, params, meta)


def _to_input_rows(lv: Level, order: np.ndarray) -> Level:
    """A level built on canonical ids (ranks in :func:`hdmesh.kernel.canonical.lexicographic_order`) with the
    input's row ids."""
    rows = order[lv.node_ids]
    by_row = np.argsort(rows, kind="stable")
    return Level(lv.level, rows[by_row], _canonical(order[lv.simplices]), lv.is_boundary[by_row], lv.loops, lv.info)


def _grid(q, alpha, regions):
    """Level 0's region layout: the fixed grid ('local') or the octree's cube and node cap ('density')."""
    if alpha == "local":
        return region_grid(q, int(regions))
    if alpha == "density":
        from hdmesh.tetra3d.density import density_grid

        return density_grid(q, int(regions))
    return None


def _nothing_kept_message(alpha, cur, scale):
    from hdmesh.quality import circumradius

    tets = _delaunay3d(cur.pts)
    rmin = float(circumradius(cur.pts, tets).min()) * scale
    return (f"alpha={alpha!r} keeps no tetrahedron (the smallest circumradius is {rmin:.6g} world units); "
            f"use a larger --alpha, or --alpha global / local")


def alpha_variants(hierarchy: Hierarchy, *, regions: int = 2, alpha_min=None, alpha_max=None,
                   names=("global", "local")) -> dict:
    """Level 0 of ``hierarchy`` under global and under local alpha (Fig. 3 and the component counts).

    Returns ``{"global": {...}, "local": {...}}`` (the modes in ``names``), each with ``simplices``
    (global ids), ``tetrahedra``, ``components``, ``boundary_nodes`` and
    ``alpha`` (world units: a value, or the non-empty regions' values).
    """
    from hdmesh.tetra3d.alpha import alpha_values_world

    scale = hierarchy.frame.scale
    q = hierarchy.points
    ids = hierarchy.levels[0].node_ids
    ids = ids[lexicographic_order(q[ids])]  # canonical order: the same sums whatever the rows' order
    to_int = (lambda v: None if v is None else float(v) / scale)
    out = {}
    pts = q[ids]
    tets, nb = _delaunay3d_with_neighbors(pts)
    p = hierarchy.params
    same = (p.get("regions") == int(regions) and p.get("alpha_min") == alpha_min and p.get("alpha_max") == alpha_max)
    for name in names:
        lv0 = hierarchy.levels[0]
        if same and p.get("alpha") == name and name == "density":
            # the hierarchy's own level 0 (the density search is the costly one: not run twice)
            out[name] = {"simplices": lv0.simplices, "tetrahedra": int(len(lv0.simplices)),
                         "components": int(lv0.info["components"]), "boundary_nodes": int(lv0.n_boundary),
                         "alpha": alpha_values_world(lv0.info["alpha"], scale)}
            continue
        lm = _LevelMesh(pts, ids, name, _grid(pts, name, regions), to_int(alpha_min), to_int(alpha_max), 0, tets, nb, step_tables=False)
        is_b, _ = boundary_vertices(lm.pts, lm.kept, len(ids), neighbors=lm.nb)
        out[name] = {"simplices": _canonical(ids[lm.kept]), "tetrahedra": int(len(lm.kept)),
                     "components": int(face_components(lm.kept, neighbors=lm.nb)[0]),
                     "boundary_nodes": int(is_b.sum()), "alpha": alpha_values_world(lm.alpha, scale)}
    return out
