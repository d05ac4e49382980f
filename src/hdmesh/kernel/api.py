"""Canonical exact Delaunay triangulations on integer coordinates.

Public functions
----------------
:func:`delaunay2d` (points) -> simplices (m, 3)
:func:`constrained_delaunay2d` (points, segments, *, holes, regions, convex_hull, rule) -> simplices (m, 3)
:func:`delaunay3d` (points) -> simplices (m, 4)
:func:`unique_points` (points) -> (unique, inverse)
:func:`remove_vertices` (points, simplices, removed) -> simplices (local removal)

Data contract
-------------
``points`` : array_like of shape (n, d)
    Integer coordinates (any integer dtype, or floats holding integers).
    Every row is used: the result has each point as a vertex (2D and 3D
    Delaunay; the constrained variant keeps only the domain's triangles).
``simplices`` : ndarray of shape (m, d + 1), int64
    Rows of ``points``: ``points[simplices[i, j]]``.  Triangles are
    counter-clockwise (``det[b - a, c - a] > 0``), tetrahedra positively
    oriented (``det[b - a, c - a, d - a] > 0``); never flat.  Row order is
    deterministic but unspecified; use :func:`hdmesh.mesh.canonical_simplices`
    to compare meshes.

Canonical result
----------------
The triangulation is a function of the point *set*: the same simplices (as
sets of points) for any order of the rows and after any integer translation,
on any machine.  Every decision is an exact integer predicate
(:mod:`hdmesh.kernel.predicates2d`); ties (cocircular points, cospherical points) are
broken by a symbolic perturbation ordered by the lexicographic order of the
points themselves.

Validation (shared by 2D and 3D) happens here, once: bad input raises a
subclass of :class:`hdmesh.HdmeshError` whose message names the argument, the
row and what is wrong.  The points are then translated by their per-axis
minimum (exact integer subtraction), so the kernels see coordinates in
``[0, 2**MAX_EXTENT_BITS)`` and are translation-invariant by construction.
"""

from __future__ import annotations

import numpy as np

from hdmesh.errors import (
    DegenerateInputError,
    HdmeshError,
    InputError,
    OptionError,
    SegmentError,
)
from hdmesh.kernel import predicates2d as predicates
from hdmesh.kernel.validate import (
    _as_segments,
    _check_not_collinear,
    _check_not_coplanar,
    _checked_simplices,
    _prepare,
    _raise_kernel,
    _removed_mask,
)

__all__ = ["delaunay2d", "constrained_delaunay2d", "delaunay3d", "remove_vertices",
           "remove_vertices3d"]


def delaunay2d(points) -> np.ndarray:
    """Exact, canonical Delaunay triangulation of integer points in the plane.

    Parameters
    ----------
    points : array_like of shape (n, 2)
        Integer coordinates (integer dtype, or floats holding integers), no
        duplicates, not all collinear, each coordinate's extent below
        ``2**26`` (:data:`hdmesh.kernel.predicates2d.MAX_EXTENT_BITS`).  Use
        :func:`hdmesh.quantize` for float data and :func:`unique_points` to
        de-duplicate.

    Returns
    -------
    simplices : ndarray of shape (m, 3), int64
        Counter-clockwise triangles as rows of ``points``, covering the convex
        hull; every point is a vertex, no triangle is flat.  Cocircular ties
        are broken by a symbolic perturbation ordered lexicographically by
        ``(x, y)``, so the triangle set depends only on the point set (and not
        on row order or an integer translation).

    Raises
    ------
    InvalidShapeError, NonFiniteError, NonIntegerError, DuplicatePointsError,
    DegenerateInputError, CoordinateRangeError
        On bad input, with a message naming the row.

    Examples
    --------
    The four corners of a square are cocircular; the tie-break picks the
    same diagonal whatever the order of the rows:

    >>> from hdmesh.kernel.canonical import canonical_simplices
    >>> sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]])
    >>> canonical_simplices(delaunay2d(sq))
    array([[0, 1, 3],
           [1, 2, 3]])
    >>> perm = [2, 0, 3, 1]
    >>> sorted(sorted(sq[perm][t].tolist()) for t in delaunay2d(sq[perm]))
    [[[0, 0], [0, 1], [1, 0]], [[0, 1], [1, 0], [1, 1]]]
    """
    from hdmesh.kernel import triangulate2d as k2

    # duplicates are found by the kernel at no cost (a point landing on a vertex)
    local = _prepare(points, 2, predicates.MAX_EXTENT_BITS, duplicates=False)
    _check_not_collinear(local)
    status, tv, tn, ntri, i0, i1 = k2.delaunay_local(local)
    if status != k2.OK:
        _raise_kernel(status, i0, i1, local)
    return k2.real_triangles(tv, ntri)


RULES = ("even-odd", "pslg")


def constrained_delaunay2d(points, segments, *, holes=None, regions=None, convex_hull: bool = False, rule=None):
    """Constrained Delaunay triangulation of closed loops (even-odd) or of a general PSLG (Triangle's rule).

    Parameters
    ----------
    points : array_like of shape (n, 2)
        As for :func:`delaunay2d`.  Points off the segments are kept as interior
        (or exterior) nodes.
    segments : array_like of shape (k, 2), int
        Pairs of rows of ``points``.  Segments may not cross, repeat (in either
        direction) or pass through another point (refused, not split).  Under
        the even-odd rule they form closed loops (every end point is an end of
        exactly two); under ``rule="pslg"`` they are any planar straight-line
        graph: dangling segments, end points of any degree, regions sharing a
        boundary, or none at all.
    holes : array_like of shape (h, 2), float, optional
        Hole seeds ``(x, y)`` in the coordinates of ``points`` (any floats,
        located exactly): the part of the domain around each seed, up to the
        segments, is removed.  Implies ``rule="pslg"``.
    regions : array_like of shape (r, 3), float, optional
        Rows ``(x, y, attribute)`` as in Triangle's ``-A``: the part around each
        point, up to the segments, gets ``attribute``; the rest gets 0.0.
        Implies ``rule="pslg"`` and changes the return value (below).
    convex_hull : bool, default False
        Keep every triangle of the convex hull except those of hole seeds
        (Triangle's ``-c``); by default concavities are eaten from the hull
        inward.  Implies ``rule="pslg"``.
    rule : {None, "even-odd", "pslg"}
        How the domain is chosen from the constrained triangulation of the
        convex hull.  ``"even-odd"``: a triangle is inside when a path from it
        to infinity crosses an odd number of segments (nested loops alternate
        domain and hole).  ``"pslg"``: Triangle's ``-p`` rule, triangles are
        removed from the convex hull inward through hull edges that are not
        segments and from each hole seed outward, never crossing a segment;
        everything else is kept.  ``None`` (default): ``"pslg"`` when
        ``holes``, ``regions`` or ``convex_hull`` is given, else
        ``"even-odd"``, so closed-loop callers get exactly what they always
        got, and open segments without seeds ask for ``rule="pslg"``.

    Returns
    -------
    simplices : ndarray of shape (m, 3), int64
        Counter-clockwise triangles of the domain (possibly none under
        ``"pslg"``).  Every segment with a kept triangle on one side is an edge
        of the result.  The triangulation is the constrained Delaunay
        triangulation of (point set, segment set) with the same canonical
        tie-break as :func:`delaunay2d`, and the domain depends on the input
        sets only (not on row order).
    attributes : ndarray of shape (m,), float64
        Only when ``regions`` is given (as ``np.unique`` returns extra arrays
        only when asked): the region attribute of each triangle.

    Raises
    ------
    SegmentError
        Bad, crossing, repeated segments, or a point in a segment's interior,
        naming the rows; under ``"even-odd"`` also segments that are not closed loops.
    InputError
        A hole seed or region point outside (or on the boundary of) the convex
        hull, exactly on a point or on a segment; a region point in a removed
        part; two region points of one region with different attributes.
    OptionError
        An unknown ``rule``, or ``holes`` / ``regions`` / ``convex_hull`` with ``rule="even-odd"``.
    InvalidShapeError, NonFiniteError, NonIntegerError, DuplicatePointsError,
    DegenerateInputError, CoordinateRangeError
        Bad points, seeds of the wrong shape or not finite, as for :func:`delaunay2d`.

    Examples
    --------
    A square with a square hole: the hole's two triangles are left out.

    >>> from hdmesh.kernel.canonical import canonical_simplices
    >>> pts = [[0, 0], [4, 0], [4, 4], [0, 4], [1, 1], [3, 1], [3, 3], [1, 3]]
    >>> loops = [[0, 1], [1, 2], [2, 3], [3, 0], [4, 5], [5, 6], [6, 7], [7, 4]]
    >>> tri = constrained_delaunay2d(pts, loops)
    >>> len(tri)
    8
    >>> [4, 5, 6] in canonical_simplices(tri).tolist()
    False

    The same outline with a dangling segment 4-5 inside (a PSLG), and as two
    regions: the inner square kept and given attribute 2.

    >>> len(constrained_delaunay2d(pts, loops[:5], rule="pslg"))
    10
    >>> tri, attr = constrained_delaunay2d(pts, loops, regions=[[2, 1.5, 2.0], [0.5, 2, 1.0]])
    >>> len(tri), sorted(attr.tolist()).count(2.0)
    (10, 2)
    """
    from hdmesh.kernel import cdt as _cdt
    from hdmesh.kernel import triangulate2d as k2

    if rule is not None and rule not in RULES:
        raise OptionError(f"rule must be one of {', '.join(map(repr, RULES))} or None, got {rule!r}")
    seeded = holes is not None or regions is not None or bool(convex_hull)
    if rule is None:
        rule = "pslg" if seeded else "even-odd"
    elif rule == "even-odd" and seeded:
        raise OptionError("holes, regions and convex_hull belong to rule='pslg' (Triangle's rule); the even-odd "
                          "rule takes its holes from the nesting of the loops")
    # duplicates are found by the kernel at no cost (a point landing on a vertex)
    local, origin = _prepare(points, 2, predicates.MAX_EXTENT_BITS, duplicates=False, origin=True)
    _check_not_collinear(local)
    segs = _as_segments(segments, len(local), closed=rule == "even-odd", pslg_hint=True)
    if rule == "pslg":
        from hdmesh.kernel.pslg import as_seeds

        hole_rows = as_seeds([] if holes is None else holes, "holes", 2)
        region_rows = as_seeds([] if regions is None else regions, "regions", 3)
    status, tv, tn, ntri, i0, i1 = k2.delaunay_local(local)
    if status != k2.OK:
        _raise_kernel(status, i0, i1, local)
    xs = np.ascontiguousarray(local[:, 0])
    ys = np.ascontiguousarray(local[:, 1])
    status, tc, si, a, b = _cdt.insert_segments(xs, ys, tv, tn, ntri, segs)
    if status == _cdt.ERR_CROSS:
        lookup = {(min(p, q), max(p, q)): r for r, (p, q) in enumerate(segs.tolist())}
        other = lookup.get((min(a, b), max(a, b)), -1)
        raise SegmentError(
            f"segments row {si} = {segs[si].tolist()} crosses segments row {other} = {segs[other].tolist()}"
            if other >= 0
            else f"segments row {si} = {segs[si].tolist()} crosses another segment"
        )
    if status == _cdt.ERR_ON_SEGMENT:
        raise SegmentError(
            f"point {a} lies in the interior of segments row {si} = {segs[si].tolist()}; split the "
            f"segment at that point"
        )
    if status != _cdt.OK:
        raise HdmeshError(f"internal error in the constrained Delaunay kernel (status {status}); please report it")
    if rule == "even-odd":
        return _cdt.inside_triangles(tv, tn, tc, ntri)
    from hdmesh.kernel.pslg import pslg_domain

    tri, attr = pslg_domain(local, origin, tv, tn, tc, ntri, hole_rows, region_rows, bool(convex_hull))
    return (tri, attr) if regions is not None else tri


def delaunay3d(points) -> np.ndarray:
    """Exact, canonical Delaunay tetrahedralization of integer points in space.

    Parameters
    ----------
    points : array_like of shape (n, 3)
        Integer coordinates, no duplicates, not all coplanar, each
        coordinate's extent below ``2**hdmesh.kernel.predicates3d.MAX_EXTENT_BITS``.

    Returns
    -------
    simplices : ndarray of shape (m, 4), int64
        Positively oriented tetrahedra (``det[b - a, c - a, d - a] > 0``) as
        rows of ``points``, covering the convex hull; cospherical ties broken
        by a symbolic perturbation ordered lexicographically by ``(x, y, z)``.

    Raises
    ------
    InvalidShapeError, NonFiniteError, NonIntegerError, DuplicatePointsError,
    DegenerateInputError, CoordinateRangeError
        On bad input, with a message naming the row.

    Examples
    --------
    The unit cube's eight corners are cospherical; the tetrahedra still
    fill it exactly (six times the volume is the sum of the determinants):

    >>> cube = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)])
    >>> tets = delaunay3d(cube)
    >>> e = [cube[tets[:, k]] - cube[tets[:, 0]] for k in (1, 2, 3)]
    >>> det = np.einsum("ij,ij->i", np.cross(e[0], e[1]), e[2])
    >>> bool((det > 0).all()), int(det.sum())
    (True, 6)
    """
    from hdmesh.kernel import predicates3d
    from hdmesh.kernel.tetrahedralize import tetrahedralize

    local = _prepare(points, 3, predicates3d.MAX_EXTENT_BITS)
    _check_not_coplanar(local)
    return np.asarray(tetrahedralize(local), dtype=np.int64)


def remove_vertices(points, simplices, removed) -> np.ndarray:
    """Remove an independent set of vertices from a 2D Delaunay triangulation, locally.

    Each removed vertex's star is re-triangulated by the canonical Delaunay
    triangulation of its link vertices (same predicates, same tie-break), so
    the result equals ``delaunay2d`` of the remaining points, with ids into
    the same ``points`` (tested), at a fraction of a rebuild's cost.

    Parameters
    ----------
    points : array_like of shape (n, 2)
        As for :func:`delaunay2d`.
    simplices : array_like of shape (m, 3), int
        ``delaunay2d(points)`` or a previous result of this function (CCW
        triangles; the index range and the orientation of the removed
        vertices' triangles are checked, the rest is trusted).
    removed : array_like of int, or of bool with shape (n,)
        The vertices to remove (indices, or a mask).  No two of them may share
        an edge of ``simplices``.

    Returns
    -------
    simplices : ndarray of shape (m2, 3), int64
        The Delaunay triangulation of the remaining points (CCW, ids into
        ``points``; rows in an unspecified deterministic order).

    Raises
    ------
    InputError
        Two removed vertices are adjacent, an index is out of range, or a
        triangle is not counter-clockwise.
    DegenerateInputError
        Fewer than 3 points remain, or they are collinear.

    Examples
    --------
    >>> from hdmesh.kernel.canonical import canonical_simplices
    >>> pts = np.array([[0, 0], [4, 0], [4, 4], [0, 4], [1, 2]])
    >>> tri = delaunay2d(pts)
    >>> canonical_simplices(remove_vertices(pts, tri, [4]))
    array([[0, 1, 3],
           [1, 2, 3]])
    """
    from hdmesh.kernel import removal2d as _remove2d

    local = _prepare(points, 2, predicates.MAX_EXTENT_BITS, duplicates=False)
    n = len(local)
    s = _checked_simplices(simplices, n, 3, "delaunay2d")
    mask = _removed_mask(removed, n)
    nkeep = n - int(np.count_nonzero(mask))
    if nkeep < 3:
        raise DegenerateInputError(f"removing {n - nkeep} of {n} points leaves fewer than 3")
    status, out, i0, i1 = _remove2d.remove_from_delaunay(
        np.ascontiguousarray(local[:, 0]), np.ascontiguousarray(local[:, 1]), s, mask
    )
    if status == _remove2d.ERR_ADJACENT:
        raise InputError(f"removed vertices {min(i0, i1)} and {max(i0, i1)} share an edge: the removed set must be independent")
    if status == _remove2d.ERR_NOT_CCW:
        raise InputError(f"simplices row {i0} = {s[i0].tolist()} is not counter-clockwise: pass delaunay2d(points)")
    if status != _remove2d.OK:
        raise InputError(f"simplices are not a triangulation around vertex {i0} (status {status})")
    if len(out) == 0:
        _check_not_collinear(local[~mask])  # the remaining points are collinear: raises
    return out


def remove_vertices3d(points, simplices, removed, *, neighbors=None):
    """Remove an independent set of vertices from a 3D Delaunay tetrahedralization, locally.

    The 3D counterpart of :func:`remove_vertices`: each hole is refilled with
    the canonical Delaunay tetrahedra of its link, so the result equals
    ``delaunay3d`` of the remaining points (ids into the same ``points``;
    tested against rebuilds), for a fraction of a rebuild's cost.

    Parameters
    ----------
    points : array_like of shape (n, 3)
        As for :func:`delaunay3d`.
    simplices : array_like of shape (m, 4), int
        ``delaunay3d(points)`` or a previous result of this function.
    removed : array_like of int, or of bool with shape (n,)
        The vertices to remove; no two of them may share a tetrahedron (an edge).

    neighbors : array_like of shape (m, 4), int, optional
        The face neighbours of ``simplices`` (``neighbors[i, k]`` across the face opposite vertex k,
        -1 on the hull; what :func:`hdmesh.kernel.tetrahedralize.tetrahedralize_with_neighbors` or a
        previous call gives).  Then the result's neighbours are returned too, updated locally (no
        face matching over the whole mesh).

    Returns
    -------
    simplices : ndarray of shape (m2, 4), int64
        Positively oriented tetrahedra of the remaining points, in canonical order.
    neighbors : ndarray of shape (m2, 4), int64
        Only with ``neighbors``: the face neighbours of ``simplices``.

    Raises
    ------
    InputError
        Two removed vertices share a tetrahedron, or an index is out of range.
    DegenerateInputError
        Fewer than 4 points remain, or they are coplanar.

    Examples
    --------
    >>> cube = np.array([[x, y, z] for x in (0, 2) for y in (0, 2) for z in (0, 2)] + [[1, 1, 1]])
    >>> tets = delaunay3d(cube)
    >>> len(tets), len(remove_vertices3d(cube, tets, [8]))
    (12, 6)
    """
    from hdmesh.kernel import predicates3d
    from hdmesh.kernel.removal3d import remove_vertices

    local = _prepare(points, 3, predicates3d.MAX_EXTENT_BITS, duplicates=False)
    n = len(local)
    s = _checked_simplices(simplices, n, 4, "delaunay3d")
    mask = _removed_mask(removed, n)
    if n - int(np.count_nonzero(mask)) < 4:
        raise DegenerateInputError(f"removing {int(np.count_nonzero(mask))} of {n} points leaves fewer than 4")
    _check_not_coplanar(local[~mask])
    try:
        return remove_vertices(local, s, mask, neighbors)
    except ValueError as exc:  # the kernel's own checks (independence); its message names the problem
        raise InputError(str(exc)) from None
