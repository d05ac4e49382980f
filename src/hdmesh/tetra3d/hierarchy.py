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
  for its keys: ``mode`` in ``hull`` / ``global`` / ``fixed`` / ``local``,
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

So the removed set is independent in level k's edge graph.  The next level is
the canonical Delaunay tetrahedralization of the remaining nodes with the
alpha filter applied again (global alpha is recomputed per level; local alpha
recomputed per level on the region grid of level 0; a fixed alpha stays).
The hierarchy stops early (fewer levels) when a step removes nothing or the
alpha keeps no tetrahedron; ``hierarchy.meta["stopped"]`` says why.
"""

from __future__ import annotations

import os

import numpy as np

from hdmesh.errors import (DegenerateInputError, DuplicatePointsError, InputError, InvalidShapeError,
                           NonFiniteError, OptionError)
from hdmesh.kernel.canonical import lexicographic_order
from hdmesh.mesh import Frame, Hierarchy, Level
from hdmesh.tetra3d.alpha import describe_alpha, keep_mask, region_grid
from hdmesh.tetra3d.boundary import boundary_vertices
from hdmesh.tetra3d.importance import importance
from hdmesh.geometry.topology3d import boundary_faces, face_components, face_neighbors

__all__ = ["mesh3d", "level_simplices", "DEFAULT_BITS", "DEFAULT_LEVELS"]

#: 16 bits: 1/65536 of the largest extent (far below scanner noise), and every
#: exact predicate of the kernel stays on its fast small-integer path.
DEFAULT_BITS = 16
DEFAULT_LEVELS = 4
#: default Dmax of level 1, as a fraction of the mean boundary edge length of level 0
DEFAULT_DMAX_FRACTION = 0.1
DEFAULT_DMAX_GROWTH = 1.5


def _delaunay3d(points):
    from hdmesh.kernel.api import delaunay3d

    return np.asarray(delaunay3d(points), dtype=np.int64)


def _delaunay3d_with_neighbors(points):
    """``(delaunay3d(points), neighbors)`` for points :func:`mesh3d` has validated already.

    The kernel tracks the face neighbours while it builds, so taking them costs
    almost nothing; the simplices are those of :func:`hdmesh.kernel.api.delaunay3d`
    (which translates to the same local frame and calls the same builder).
    ``points``: distinct int64 rows, not coplanar, extents below 2**20.
    """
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
def _csr(edges: np.ndarray, n: int):
    from hdmesh.geometry.tables3d import csr_from_edges

    return csr_from_edges(np.ascontiguousarray(edges, dtype=np.int64), int(n))


def _canonical(simplices: np.ndarray) -> np.ndarray:
    """:func:`hdmesh.mesh.canonical_simplices`, skipped where the rows are already in that form.

    The kernel returns canonical rows and ``node_ids`` are ascending, so
    ``node_ids[kept]`` usually is canonical; the check is exact and cheap.
    """
    from hdmesh.kernel.canonical import as_canonical

    return as_canonical(np.ascontiguousarray(simplices, dtype=np.int64))


def _greedy_independent(order, indptr, indices, marked):
    """Take vertices in ``order`` unless marked; each taken one marks itself and its neighbours."""
    from hdmesh.geometry.independent import greedy_independent

    eligible = np.ones(len(marked), dtype=np.bool_)
    return greedy_independent(np.ascontiguousarray(order, np.int64), eligible, indptr, indices, marked)


def boundary_distances(points, kept, n: int, *, neighbors=None) -> np.ndarray:
    """Distance of each boundary vertex to the average plane of its boundary neighbours (eq. of step 1).

    (n,) float64 in the units of ``points``; ``inf`` for non-boundary vertices
    and where the plane is undefined (zero normal).
    """
    p = np.asarray(points, dtype=np.float64)
    f = boundary_faces(kept, neighbors=neighbors)
    dist = np.full(n, np.inf)
    if len(f) == 0:
        return dist
    from hdmesh.tetra3d.kernels import boundary_plane_sums

    # area-weighted normal sums and the boundary neighbours' count and coordinate sums, per vertex
    normal, cnt, cen = boundary_plane_sums(np.ascontiguousarray(p), np.ascontiguousarray(f, dtype=np.int64), n)
    has = cnt > 0
    cen[has] /= cnt[has, None]
    norm = np.linalg.norm(normal, axis=1)
    ok = has & (norm > 0)
    dist[ok] = np.abs(((p[ok] - cen[ok]) * normal[ok]).sum(1)) / norm[ok]
    return dist


def _remove_locally(cur, removed, left):
    """The next level's full Delaunay tets (ids into ``cur.pts[left]``) by the kernel's local removal.

    ``removed`` is independent in ``cur.full_tets``; the kernel returns the canonical tets of the
    remaining points, equal to a rebuild (tested there and by this module's invariant tests), and the
    monotone renumbering keeps the canonical form.
    """
    from hdmesh.kernel.api import remove_vertices3d

    tets = remove_vertices3d(cur.pts, cur.full_tets, np.asarray(removed, dtype=np.int64))
    rank = np.full(len(cur.pts), -1, np.int64)
    rank[left] = np.arange(len(left))
    return rank[np.asarray(tets, dtype=np.int64)]


def _validate_points(pts) -> np.ndarray:
    arr = np.asarray(pts)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise InvalidShapeError(f"points must have shape (n, 3), got {arr.shape}")
    if not np.issubdtype(arr.dtype, np.number) or np.issubdtype(arr.dtype, np.complexfloating):
        raise InvalidShapeError(f"points must be real numbers, got dtype {arr.dtype}")
    arr = arr.astype(np.float64)
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        raise NonFiniteError(f"points: row {int(np.flatnonzero(bad)[0])} has a NaN or infinite coordinate "
                             f"({int(bad.sum())} such rows)")
    if len(arr) < 4:
        raise DegenerateInputError(f"points: a tetrahedral mesh needs at least 4 points, got {len(arr)}")
    return arr


def _quantize(pts, bits):
    from hdmesh.kernel.quantization import quantize

    return quantize(pts, bits)


def _dedup(q: np.ndarray, policy: str, bits: int):
    """Merge equal rows (first occurrence kept, input order otherwise). Returns (unique, kept_rows, pairs)."""
    _, first, inverse = np.unique(q, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    if len(first) == len(q):
        return q, np.arange(len(q)), []
    dup_rows = np.setdiff1d(np.arange(len(q)), first)
    pairs = [[int(first[inverse[r]]), int(r)] for r in dup_rows[:10]]
    if policy == "error":
        raise DuplicatePointsError(
            f"points: {len(dup_rows)} rows coincide with earlier ones after quantization to {bits} bits "
            f"(e.g. rows {pairs[0][0]} and {pairs[0][1]}); raise bits or allow merging", pairs)
    keep = np.sort(first)
    return q[keep], keep, pairs


def _check_not_coplanar(p: np.ndarray):
    """Exact test that the integer points (coordinates in [0, 2**20]) span 3-D.

    int64 is exact here: differences < 2**20, the normal's entries < 2**41, each product < 2**61.
    """
    d = p - p[0]
    nz = np.flatnonzero(np.any(d != 0, axis=1))
    if len(nz) == 0:
        raise DegenerateInputError("points: all points coincide")
    u = d[nz[0]]
    cr = np.cross(d, u)
    cand = np.flatnonzero(np.any(cr != 0, axis=1))
    if len(cand) == 0:
        raise DegenerateInputError("points: all points are collinear (a tetrahedral mesh needs 3-D extent)")
    if not np.any(d @ cr[cand[0]] != 0):
        raise DegenerateInputError("points: all points are coplanar (a tetrahedral mesh needs 3-D extent)")


# Rounding moves each point by at most half a step per axis, so points that were on one plane (line) in the
# world lie within sqrt(3) steps of a plane (line) after quantization: more than that is real 3-D extent.
_FLAT_WIDTH_STEPS = 2.0


def _check_not_flat_within_step(p: np.ndarray, bits: int):
    """Reject points whose 3-D extent is no more than quantization rounding.

    The exact test (:func:`_check_not_coplanar`) sees the rounded points, and rounding lifts a collinear or
    coplanar input off its line or plane by up to half a step per axis: the kernel would then tetrahedralize
    that rounding noise into slivers.  The widths are measured along the principal axes of the points (a float
    measure used only to refuse an input, never to decide topology); a set flatter than ``_FLAT_WIDTH_STEPS``
    grid steps has no shape at this resolution.
    """
    x = p.astype(np.float64)
    x -= x.mean(axis=0)
    _, vecs = np.linalg.eigh(x.T @ x)          # ascending eigenvalues: column 0 is the thinnest direction
    proj = x @ vecs
    width = proj.max(axis=0) - proj.min(axis=0)
    if width[1] <= _FLAT_WIDTH_STEPS:
        radial = np.sqrt(proj[:, 0] ** 2 + proj[:, 1] ** 2).max()
        if radial <= _FLAT_WIDTH_STEPS:
            raise DegenerateInputError(
                f"points: all points are collinear at the {bits}-bit quantization (within {radial:.2g} grid steps "
                "of one line); a tetrahedral mesh needs 3-D extent")
    if width[0] <= _FLAT_WIDTH_STEPS:
        raise DegenerateInputError(
            f"points: all points are coplanar at the {bits}-bit quantization (within {width[0]:.2g} grid steps "
            "of one plane); a tetrahedral mesh needs 3-D extent")


def _dmax_schedule(dmax, growth, levels, base_length):
    if dmax is None:
        d1 = DEFAULT_DMAX_FRACTION * base_length
        return [d1 * growth ** (j - 1) for j in range(1, levels)]
    if np.ndim(dmax) == 0:
        d1 = float(dmax)
        if not np.isfinite(d1) or d1 < 0:
            raise OptionError(f"dmax must be a finite number >= 0, got {dmax!r}")
        return [d1 * growth ** (j - 1) for j in range(1, levels)]
    vals = [float(v) for v in dmax]
    if any(not np.isfinite(v) or v < 0 for v in vals):
        raise OptionError(f"dmax values must be finite and >= 0, got {dmax!r}")
    if len(vals) < levels - 1:
        vals = vals + [vals[-1]] * (levels - 1 - len(vals)) if vals else [0.0] * (levels - 1)
    return vals[: levels - 1]


class _LevelMesh:
    """One level's geometry while building (local ids 0..n-1 into ``pts``).

    ``tets`` (the level's full Delaunay tetrahedralization) is built here when
    not given; ``full_nb`` are its face neighbours when known (the kernel's, on
    a fresh build), else the kept tets' neighbours are matched here.
    ``step_tables=False`` (the last level) skips the adjacency and kept edges
    that only a further simplification step reads (``indptr``, ``indices``,
    ``edges`` are then None).
    """

    def __init__(self, pts, ids, alpha_opt, grid, alpha_min, alpha_max, level, tets=None, full_nb=None,
                 step_tables=True):
        self.pts, self.ids = pts, ids
        from hdmesh.geometry.tables3d import csr_from_sorted_edges, edge_table, kept_edge_mask, kept_neighbors

        if tets is None:
            tets, full_nb = _delaunay3d_with_neighbors(pts)
        tets = np.ascontiguousarray(tets, dtype=np.int64)
        self.full_tets = tets
        self.n_full = len(tets)
        self.level = level
        # the full edge list (global / local alpha), its adjacency (the independent sets) and, after
        # the filter, the kept edges (IP), all from one edge map
        full_edges, edge_src, edge_id = edge_table(tets, len(pts))
        self.full_edges = full_edges
        self.indptr = self.indices = self.edges = None
        if step_tables:
            self.indptr, self.indices = csr_from_sorted_edges(full_edges, len(pts))
        self.alpha = describe_alpha(pts, tets, alpha_opt, grid=grid, alpha_min=alpha_min, alpha_max=alpha_max,
                                    edges=full_edges)
        keep = keep_mask(pts, tets, self.alpha)
        self.keep = keep
        self.kept = np.ascontiguousarray(tets[keep])
        if full_nb is not None:
            self.nb = kept_neighbors(np.ascontiguousarray(full_nb, dtype=np.int64), keep)
        else:
            self.nb = face_neighbors(self.kept)
        if step_tables:
            # edges of the kept tets, in the same lexicographic order as unique_edges(kept)
            self.edges = full_edges[kept_edge_mask(edge_src, edge_id, keep, len(full_edges))]


def _as_points(points_or_path, shape, dtype, volume_target, iso):
    source = {}
    affine = None
    if isinstance(points_or_path, (str, os.PathLike)):
        from hdmesh.io.models import is_nifti, read_input, read_nifti

        if is_nifti(points_or_path):
            kind, (data, affine) = "volume", read_nifti(points_or_path)
        else:
            kind, data = read_input(points_or_path, shape=shape, dtype=dtype)
        source["input"] = os.path.basename(os.fspath(points_or_path))
    else:
        data = np.asarray(points_or_path)
        kind = "volume" if data.ndim == 3 else "points"
    if kind == "volume":
        from hdmesh.tetra3d.volume import volume_nodes

        data, vinfo = volume_nodes(data, target=volume_target, iso=iso)
        if affine is not None:
            # voxel (x, y, z) -> the scanner's world coordinates (NIfTI affine; anisotropic voxels)
            data = data @ affine[:3, :3].T + affine[:3, 3]
            vinfo["affine"] = affine.tolist()
        source["volume"] = vinfo
    source["kind"] = kind
    return data, source


def mesh3d(points_or_path, *, bits: int = DEFAULT_BITS, levels: int = DEFAULT_LEVELS, alpha="global",
           alpha_min: float | None = None, alpha_max: float | None = None, regions: int = 2, dmax=None,
           dmax_growth: float = DEFAULT_DMAX_GROWTH, duplicates: str = "merge", shape=None, dtype=None,
           volume_target: int = 2000, iso: float | None = None, quality: bool = True,
           independent_in: str = "delaunay", progress=None) -> Hierarchy:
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
    alpha : 'global', 'local', 0 or float
        'global': the mean Delaunay edge length of each level (the paper);
        'local': per-region values from the vertex density, clamped to
        [alpha_min, alpha_max]; 0: the convex hull; a float: a fixed radius
        in world units.
    alpha_min, alpha_max : float, optional
        Clamp of the local alpha, world units; default 1x and 2x the level's
        global alpha (so the local mesh never has a gap the global one fills).
    regions : int
        Local alpha regions per axis (``regions ** 3`` in all).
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
            raise OptionError(f"alpha must be 'global', 'local' or a number >= 0, got {alpha!r}") from None
        if not np.isfinite(alpha_world) or alpha_world < 0:
            raise OptionError(f"alpha must be 'global', 'local' or a finite number >= 0, got {alpha!r}")
    elif alpha not in ("global", "local"):
        raise OptionError(f"alpha must be 'global', 'local' or a number >= 0, got {alpha!r}")
    for name, val in (("alpha_min", alpha_min), ("alpha_max", alpha_max)):
        if val is not None and (not np.isfinite(val) or val < 0):
            raise OptionError(f"{name} must be a finite number >= 0, got {val!r}")

    raw, source = _as_points(points_or_path, shape, dtype, volume_target, iso)
    pts_world = _validate_points(raw)
    quant = _quantize(pts_world, bits)
    q = np.asarray(quant.points, dtype=np.int64)
    if getattr(quant, "n_merged", 1):
        q, kept_rows, pairs = _dedup(q, duplicates, bits)
    else:
        pairs = []
    if len(q) < 4:
        raise DegenerateInputError(f"points: only {len(q)} distinct points after quantization to {bits} bits; "
                                   "a tetrahedral mesh needs 4")
    _check_not_coplanar(q)
    _check_not_flat_within_step(q, bits)
    scale = float(np.asarray(quant.scale, dtype=np.float64).reshape(-1)[0])
    frame = Frame(np.asarray(quant.origin, dtype=np.float64).reshape(3), scale)

    to_int = (lambda v: None if v is None else float(v) / scale)
    alpha_opt = alpha if isinstance(alpha, str) else float(alpha) / scale
    grid = region_grid(q, int(regions)) if alpha == "local" else None
    amin, amax = to_int(alpha_min), to_int(alpha_max)
    if amin is not None and amax is not None and amax < amin:
        raise OptionError(f"alpha_max ({alpha_max:g}) is below alpha_min ({alpha_min:g})")

    # every tie (removal order, equal costs) and every float sum (alpha) runs in the canonical order of
    # the quantized points, so the levels are a function of the point set, not of the input's row order;
    # the levels are mapped back to the input's rows at the end
    order = lexicographic_order(q)
    qc = q[order]
    ids = np.arange(len(q), dtype=np.int64)
    cur = _LevelMesh(qc, ids, alpha_opt, grid, amin, amax, 0, step_tables=levels > 1)
    if len(cur.kept) == 0:
        raise InputError(_nothing_kept_message(alpha, cur, scale))

    out_levels = []
    stopped = None
    dmax_sched = None
    step_info = {}
    for k in range(levels):
        n = len(cur.ids)
        is_b, isolated = boundary_vertices(cur.pts, cur.kept, n, neighbors=cur.nb)
        ncomp, _ = face_components(cur.kept, neighbors=cur.nb)
        info = {"alpha": cur.alpha, "components": int(ncomp), "isolated_nodes": int(isolated.sum()),
                "delaunay_tetrahedra": int(cur.n_full)}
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
            dmax_sched = _dmax_schedule(dmax, dmax_growth, levels, blen * scale)
        dmax_k = dmax_sched[k]
        if independent_in == "delaunay":
            indptr, indices = cur.indptr, cur.indices
        else:
            indptr, indices = _csr(edges, n)
        marked = np.zeros(n, bool)
        dist = boundary_distances(cur.pts, cur.kept, n, neighbors=cur.nb) * scale
        cand = np.flatnonzero(is_b & ~isolated & (dist < dmax_k))
        cand = cand[np.lexsort((cur.ids[cand], dist[cand]))]
        rem_b = _greedy_independent(cand, indptr, indices, marked)
        ip = importance(cur.pts, cur.kept, n, edges=edges)
        inner = np.flatnonzero(~is_b & ~marked)
        inner = inner[np.lexsort((cur.ids[inner], ip[inner]))]
        rem_i = _greedy_independent(inner, indptr, indices, marked)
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
        try:
            tets_next = _remove_locally(cur, removed, left) if independent_in == "delaunay" else None
            nxt = _LevelMesh(cur.pts[left], cur.ids[left], alpha_opt, grid, amin, amax, k + 1, tets_next,
                             step_tables=k + 2 < levels)
        except DegenerateInputError as exc:
            stopped = f"level {k + 1}: {exc}"
            break
        if len(nxt.kept) == 0:
            stopped = f"level {k + 1}: the alpha keeps no tetrahedron"
            break
        # level_simplices works on global points; keep the pts of a level = q[ids]
        step_info = {"removed_boundary": int(len(rem_b)), "removed_interior": int(len(rem_i)),
                     "dmax": float(dmax_k)}
        cur = nxt

    params = {"bits": bits, "levels": levels, "alpha": alpha if isinstance(alpha, str) else float(alpha),
              "alpha_min": alpha_min, "alpha_max": alpha_max, "regions": int(regions),
              "dmax": dmax if dmax is None or np.ndim(dmax) == 0 else [float(v) for v in dmax],
              "dmax_growth": float(dmax_growth), "duplicates": duplicates, "independent_in": independent_in}
    meta = {"source": source, "input_points": int(len(pts_world)), "nodes": int(len(q)),
            "merged_duplicates": int(len(pts_world) - len(q)), "duplicate_pairs": pairs, "stopped": stopped,
            "dmax_schedule": [float(v) for v in (dmax_sched or [])]}
    return Hierarchy("3d", q, tuple(_to_input_rows(lv, order) for lv in out_levels), frame, params, meta)


def _to_input_rows(lv: Level, order: np.ndarray) -> Level:
    """A level built on canonical ids (ranks in :func:`hdmesh.kernel.canonical.lexicographic_order`) with the
    input's row ids."""
    rows = order[lv.node_ids]
    by_row = np.argsort(rows, kind="stable")
    return Level(lv.level, rows[by_row], _canonical(order[lv.simplices]), lv.is_boundary[by_row], lv.loops, lv.info)


def _nothing_kept_message(alpha, cur, scale):
    from hdmesh.quality import circumradius

    tets = _delaunay3d(cur.pts)
    rmin = float(circumradius(cur.pts, tets).min()) * scale
    return (f"alpha={alpha!r} keeps no tetrahedron (the smallest circumradius is {rmin:.6g} world units); "
            f"use a larger --alpha, or --alpha global / local")


def alpha_variants(hierarchy: Hierarchy, *, regions: int = 2, alpha_min=None, alpha_max=None) -> dict:
    """Level 0 of ``hierarchy`` under global and under local alpha (Fig. 3 and the component counts).

    Returns ``{"global": {...}, "local": {...}}``, each with ``simplices``
    (global ids), ``tetrahedra``, ``components``, ``boundary_nodes`` and
    ``alpha`` (world units: a value, or the non-empty regions' values).
    """
    from hdmesh.tetra3d.alpha import alpha_values_world

    scale = hierarchy.frame.scale
    q = hierarchy.points
    ids = hierarchy.levels[0].node_ids
    ids = ids[lexicographic_order(q[ids])]  # canonical order: the same sums whatever the rows' order
    grid = region_grid(q[ids], int(regions))
    to_int = (lambda v: None if v is None else float(v) / scale)
    out = {}
    pts = q[ids]
    tets, nb = _delaunay3d_with_neighbors(pts)
    for name in ("global", "local"):
        lm = _LevelMesh(pts, ids, name, grid, to_int(alpha_min), to_int(alpha_max), 0, tets, nb, step_tables=False)
        is_b, _ = boundary_vertices(lm.pts, lm.kept, len(ids), neighbors=lm.nb)
        out[name] = {"simplices": _canonical(ids[lm.kept]), "tetrahedra": int(len(lm.kept)),
                     "components": int(face_components(lm.kept, neighbors=lm.nb)[0]),
                     "boundary_nodes": int(is_b.sum()), "alpha": alpha_values_world(lm.alpha, scale)}
    return out
