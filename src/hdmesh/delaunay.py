"""Canonical exact Delaunay triangulations on integer coordinates.

Public functions
----------------
:func:`delaunay2d` (points) -> simplices (m, 3)
:func:`constrained_delaunay2d` (points, segments) -> simplices (m, 3)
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
(:mod:`hdmesh.predicates`); ties (cocircular points, cospherical points) are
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

from hdmesh import predicates
from hdmesh.errors import (
    CoordinateRangeError,
    DegenerateInputError,
    DuplicatePointsError,
    HdmeshError,
    InputError,
    InvalidShapeError,
    NonFiniteError,
    NonIntegerError,
    SegmentError,
)

__all__ = ["delaunay2d", "constrained_delaunay2d", "delaunay3d", "unique_points", "remove_vertices",
           "remove_vertices3d"]

_INT64_MAX = 2**63 - 1


def _fmt_row(row) -> str:
    vals = [int(v) if float(v).is_integer() else float(v) for v in np.asarray(row).tolist()]
    return "(" + ", ".join(repr(v) for v in vals) + ")"


def _as_integer_points(points, dim: int | None, name: str = "points") -> np.ndarray:
    """Check shape, dtype, finiteness and integrality; return an int64 copy."""
    try:
        a = np.asarray(points)
    except (ValueError, TypeError) as exc:
        raise InvalidShapeError(f"{name} could not be read as an array: {exc}") from None
    if a.ndim != 2 or (dim is not None and a.shape[1] != dim) or a.shape[1] < 1:
        want = f"(n, {dim})" if dim is not None else "(n, d)"
        raise InvalidShapeError(f"{name} must have shape {want}, got shape {a.shape}")
    kind = a.dtype.kind
    if kind not in "iuf":
        raise InvalidShapeError(
            f"{name} must be an integer or float array, got dtype {a.dtype}"
            + (" (values beyond int64?)" if kind == "O" else "")
        )
    if kind == "f":
        finite = np.isfinite(a).all(axis=1)
        if not finite.all():
            i = int(np.argmin(finite))
            raise NonFiniteError(f"{name} row {i} is not finite: {_fmt_row(a[i])}")
        integral = (a == np.floor(a)).all(axis=1)
        if not integral.all():
            i = int(np.argmin(integral))
            raise NonIntegerError(
                f"{name} row {i} has non-integer coordinates {_fmt_row(a[i])}; the kernel needs "
                f"integers: map float points with hdmesh.quantize(points, bits)"
            )
        # compared in float64: 2**63 overflows a narrow float dtype (float16) with a RuntimeWarning
        big = (np.abs(a.astype(np.float64)) >= 2.0**63).any(axis=1)
        if big.any():
            i = int(np.argmax(big))
            raise CoordinateRangeError(f"{name} row {i} is beyond the int64 range: {_fmt_row(a[i])}")
        return a.astype(np.int64)
    if kind == "u" and a.dtype.itemsize >= 8:
        big = (a > _INT64_MAX).any(axis=1)
        if big.any():
            i = int(np.argmax(big))
            raise CoordinateRangeError(f"{name} row {i} is beyond the int64 range: {_fmt_row(a[i])}")
    return a.astype(np.int64)


def _local_frame(a: np.ndarray, bits: int, name: str = "points"):
    """Translate by the per-axis minimum; check each extent is below ``2**bits``."""
    lo = a.min(axis=0)
    hi = a.max(axis=0)
    for k in range(a.shape[1]):
        ext = int(hi[k]) - int(lo[k])
        if ext >= 2**bits:
            raise CoordinateRangeError(
                f"{name} coordinate {k} spans {ext} (from {int(lo[k])} to {int(hi[k])}), beyond the "
                f"exact range of the kernel (extent < 2**{bits}); map the points into range with "
                f"hdmesh.quantize(points, bits={bits})"
            )
    # exact: the result is below 2**bits, so the int64 subtraction cannot overflow
    return a - lo, lo


def _sort_keys(local: np.ndarray, bits: int) -> np.ndarray:
    """One int64 key per row, equal exactly for equal rows (lexicographic order)."""
    d = local.shape[1]
    if d * bits <= 63:
        key = np.zeros(len(local), dtype=np.int64)
        for k in range(d):
            key = (key << bits) | local[:, k]
        return key
    return np.unique(local, axis=0, return_inverse=True)[1].ravel().astype(np.int64)


def _check_duplicates(local: np.ndarray, bits: int, name: str = "points") -> None:
    key = _sort_keys(local, bits)
    order = np.argsort(key, kind="stable")
    sk = key[order]
    same = sk[1:] == sk[:-1]
    if not same.any():
        return
    # group start (first row of each run of equal keys) for every duplicate
    starts = np.flatnonzero(np.concatenate(([True], ~same)))
    group = np.cumsum(np.concatenate(([True], ~same))) - 1
    first = order[starts[group]]
    dup = np.flatnonzero(np.concatenate(([False], same)))
    pairs = np.stack([first[dup], order[dup]], axis=1)
    pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]
    shown = ", ".join(f"{i}={j}" for i, j in pairs[:5].tolist())
    more = f" and {len(pairs) - 5} more" if len(pairs) > 5 else ""
    i, j = pairs[0].tolist()
    raise DuplicatePointsError(
        f"{name} has {len(pairs)} duplicate row(s) (rows {shown}{more}; e.g. rows {i} and {j} are "
        f"both the point at local offset {_fmt_row(local[i])}); de-duplicate with "
        f"hdmesh.delaunay.unique_points(points)",
        pairs=[tuple(p) for p in pairs.tolist()],
    )


def _prepare(points, dim: int, bits: int, name: str = "points", *, duplicates: bool = True) -> np.ndarray:
    a = _as_integer_points(points, dim, name)
    n = len(a)
    if n < dim + 1:
        raise DegenerateInputError(f"{name}: a {dim}D triangulation needs at least {dim + 1} points, got {n}")
    if n >= 2**30:
        raise InvalidShapeError(f"{name}: at most 2**30 - 1 points are supported, got {n}")
    local, _ = _local_frame(a, bits, name)
    local = np.ascontiguousarray(local)
    if duplicates:
        _check_duplicates(local, bits, name)
    return local


def _check_not_collinear(local: np.ndarray, name: str = "points") -> None:
    d = local - local[0]
    nz = np.flatnonzero((d != 0).any(axis=1))
    if len(nz) == 0:
        _check_duplicates(local, predicates.MAX_EXTENT_BITS, name)  # all rows are one point: raises
    k = int(nz[0])
    cross = d[:, 0] * d[k, 1] - d[:, 1] * d[k, 0]  # exact: |d| < 2**26
    if not cross.any():
        raise DegenerateInputError(
            f"{name}: all {len(local)} points are collinear; a 2D triangulation needs three points "
            f"that are not on one line"
        )


def _check_not_coplanar(local: np.ndarray, name: str = "points") -> None:
    d = local - local[0]
    k = int(np.flatnonzero((d != 0).any(axis=1))[0])
    c = np.stack(
        [
            d[:, 1] * d[k, 2] - d[:, 2] * d[k, 1],
            d[:, 2] * d[k, 0] - d[:, 0] * d[k, 2],
            d[:, 0] * d[k, 1] - d[:, 1] * d[k, 0],
        ],
        axis=1,
    )
    nz = np.flatnonzero((c != 0).any(axis=1))
    if len(nz) == 0:
        raise DegenerateInputError(f"{name}: all {len(local)} points are collinear; a 3D triangulation needs four points not in one plane")
    normal = c[nz[0]]
    if int(np.abs(d).max()) < 2**20:
        # |normal| < 2**41, each product < 2**61, the sum of three < 2**63: exact int64
        vol = d @ normal
    else:
        vol = d.astype(object) @ normal.astype(object)  # exact Python integers
    if not np.any(vol != 0):
        raise DegenerateInputError(
            f"{name}: all {len(local)} points are coplanar; a 3D triangulation needs four points "
            f"that are not in one plane"
        )


def unique_points(points):
    """Remove duplicate rows, keeping the first occurrence of each point.

    Parameters
    ----------
    points : array_like of shape (n, d)
        Any numeric array (duplicates are exact equality of rows).

    Returns
    -------
    unique : ndarray of shape (k, d)
        The distinct rows, in order of first occurrence (same dtype as input).
    inverse : ndarray of shape (n,), int64
        ``unique[inverse]`` equals ``points``: row ``i`` of the input is row
        ``inverse[i]`` of ``unique``.

    Examples
    --------
    >>> u, inv = unique_points([[0, 0], [1, 0], [0, 0], [0, 1]])
    >>> u.tolist(), inv.tolist()
    ([[0, 0], [1, 0], [0, 1]], [0, 1, 0, 2])
    """
    a = np.asarray(points)
    if a.ndim != 2:
        raise InvalidShapeError(f"points must have shape (n, d), got shape {a.shape}")
    if len(a) == 0:
        return a.copy(), np.zeros(0, dtype=np.int64)
    _, first, inv = np.unique(a, axis=0, return_index=True, return_inverse=True)
    inv = inv.ravel()
    # renumber the groups by first occurrence
    rank = np.empty(len(first), dtype=np.int64)
    order = np.argsort(first, kind="stable")
    rank[order] = np.arange(len(first))
    return a[np.sort(first)], rank[inv].astype(np.int64)


def _raise_kernel(status: int, i0: int, i1: int, local: np.ndarray) -> None:
    from hdmesh import _delaunay2d as k2

    if status == k2.ERR_DUPLICATE:
        # the kernel stops at the first duplicate it meets; report them all
        _check_duplicates(local, predicates.MAX_EXTENT_BITS)
        raise DuplicatePointsError(f"points rows {i0} and {i1} are the same point", pairs=[(i0, i1)])
    if status == k2.ERR_COLLINEAR:
        raise DegenerateInputError("points: all points are collinear")
    raise HdmeshError(f"internal error in the 2D Delaunay kernel (status {status}, {i0}, {i1}); please report it")


def delaunay2d(points) -> np.ndarray:
    """Exact, canonical Delaunay triangulation of integer points in the plane.

    Parameters
    ----------
    points : array_like of shape (n, 2)
        Integer coordinates (integer dtype, or floats holding integers), no
        duplicates, not all collinear, each coordinate's extent below
        ``2**26`` (:data:`hdmesh.predicates.MAX_EXTENT_BITS`).  Use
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

    >>> from hdmesh.mesh import canonical_simplices
    >>> sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]])
    >>> canonical_simplices(delaunay2d(sq))
    array([[0, 1, 3],
           [1, 2, 3]])
    >>> perm = [2, 0, 3, 1]
    >>> sorted(sorted(sq[perm][t].tolist()) for t in delaunay2d(sq[perm]))
    [[[0, 0], [0, 1], [1, 0]], [[0, 1], [1, 0], [1, 1]]]
    """
    from hdmesh import _delaunay2d as k2

    # duplicates are found by the kernel at no cost (a point landing on a vertex)
    local = _prepare(points, 2, predicates.MAX_EXTENT_BITS, duplicates=False)
    _check_not_collinear(local)
    status, tv, tn, ntri, i0, i1 = k2.delaunay_local(local)
    if status != k2.OK:
        _raise_kernel(status, i0, i1, local)
    return k2.real_triangles(tv, ntri)


def _as_segments(segments, n: int) -> np.ndarray:
    try:
        s = np.asarray(segments)
    except (ValueError, TypeError) as exc:
        raise SegmentError(f"segments could not be read as an array: {exc}") from None
    if s.size == 0:
        raise SegmentError("segments is empty: give the closed loops (outer boundary, holes) that bound the domain")
    if s.ndim != 2 or s.shape[1] != 2:
        raise SegmentError(f"segments must have shape (k, 2) (pairs of point indices), got shape {s.shape}")
    if len(s) == 0:
        raise SegmentError("segments is empty: give the closed loops (outer boundary, holes) that bound the domain")
    if s.dtype.kind not in "iu":
        if s.dtype.kind == "f" and np.isfinite(s).all() and (s == np.floor(s)).all():
            s = s.astype(np.int64)
        else:
            raise SegmentError(f"segments must hold integer point indices, got dtype {s.dtype}")
    bad = ((s < 0) | (s >= n)).any(axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        raise SegmentError(f"segments row {i} = {s[i].tolist()} has an index outside 0..{n - 1} (points has {n} rows)")
    s = s.astype(np.int64)
    zero = s[:, 0] == s[:, 1]
    if zero.any():
        i = int(np.argmax(zero))
        raise SegmentError(f"segments row {i} = {s[i].tolist()} has zero length (both ends are point {s[i, 0]})")
    key = np.minimum(s[:, 0], s[:, 1]) * n + np.maximum(s[:, 0], s[:, 1])
    order = np.argsort(key, kind="stable")
    same = np.flatnonzero(key[order][1:] == key[order][:-1])
    if len(same):
        i, j = sorted((int(order[same[0]]), int(order[same[0] + 1])))
        raise SegmentError(f"segments rows {i} and {j} repeat the segment {s[i].tolist()} (in either direction)")
    deg = np.bincount(s.ravel(), minlength=n)
    bad = np.flatnonzero((deg != 0) & (deg != 2))
    if len(bad):
        v = int(bad[0])
        raise SegmentError(
            f"segments do not form closed loops: point {v} is an end of {int(deg[v])} segment(s), "
            f"every point on a loop must be an end of exactly 2"
        )
    return s


def constrained_delaunay2d(points, segments) -> np.ndarray:
    """Constrained Delaunay triangulation of a domain bounded by closed loops.

    Parameters
    ----------
    points : array_like of shape (n, 2)
        As for :func:`delaunay2d`.  Points off the loops are kept as interior
        (or exterior) nodes.
    segments : array_like of shape (k, 2), int
        Pairs of rows of ``points``; together they form one or more closed
        loops (outer boundaries, holes, several components): every point that
        is an end of a segment is an end of exactly two.  Segments may not
        cross, repeat (in either direction) or pass through another point.

    Returns
    -------
    simplices : ndarray of shape (m, 3), int64
        Counter-clockwise triangles inside the domain by the even-odd rule
        (a triangle is inside when a path from it to infinity crosses an odd
        number of segments).  Every segment is an edge of the result.  The
        triangulation is the constrained Delaunay triangulation of (point
        set, segment set) with the same canonical tie-break as
        :func:`delaunay2d`.

    Raises
    ------
    SegmentError
        Bad, crossing, repeated or open segments, or a point in a segment's
        interior, naming the rows.
    InvalidShapeError, NonFiniteError, NonIntegerError, DuplicatePointsError,
    DegenerateInputError, CoordinateRangeError
        Bad points, as for :func:`delaunay2d`.

    Examples
    --------
    A square with a square hole: the hole's two triangles are left out.

    >>> from hdmesh.mesh import canonical_simplices
    >>> pts = [[0, 0], [4, 0], [4, 4], [0, 4], [1, 1], [3, 1], [3, 3], [1, 3]]
    >>> loops = [[0, 1], [1, 2], [2, 3], [3, 0], [4, 5], [5, 6], [6, 7], [7, 4]]
    >>> tri = constrained_delaunay2d(pts, loops)
    >>> len(tri)
    8
    >>> [4, 5, 6] in canonical_simplices(tri).tolist()
    False
    """
    from hdmesh import _cdt
    from hdmesh import _delaunay2d as k2

    # duplicates are found by the kernel at no cost (a point landing on a vertex)
    local = _prepare(points, 2, predicates.MAX_EXTENT_BITS, duplicates=False)
    _check_not_collinear(local)
    segs = _as_segments(segments, len(local))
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
    return _cdt.inside_triangles(tv, tn, tc, ntri)


def delaunay3d(points) -> np.ndarray:
    """Exact, canonical Delaunay tetrahedralization of integer points in space.

    Parameters
    ----------
    points : array_like of shape (n, 3)
        Integer coordinates, no duplicates, not all coplanar, each
        coordinate's extent below ``2**hdmesh.predicates3d.MAX_EXTENT_BITS``.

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
    from hdmesh import predicates3d
    from hdmesh._delaunay3d import tetrahedralize

    local = _prepare(points, 3, predicates3d.MAX_EXTENT_BITS)
    _check_not_coplanar(local)
    return np.asarray(tetrahedralize(local), dtype=np.int64)


def _checked_simplices(simplices, n: int, width: int, builder: str) -> np.ndarray:
    """``simplices`` as (m, width) int64 ids into ``n`` points, or a typed error."""
    s = np.asarray(simplices)
    if s.ndim != 2 or s.shape[1] != width or (len(s) and s.dtype.kind not in "iu"):
        raise InvalidShapeError(f"simplices must be an integer array of shape (m, {width}), got {s.dtype} {s.shape}")
    s = s.astype(np.int64)
    if len(s) == 0:
        raise InputError(f"simplices is empty: pass {builder}(points)")
    if s.min() < 0 or s.max() >= n:
        raise InputError(f"simplices refer to rows outside 0..{n - 1} of points")
    return s


def _removed_mask(removed, n: int) -> np.ndarray:
    """``removed`` (indices or a bool mask) as a fresh bool mask of shape (n,), validated."""
    r = np.asarray(removed)
    if r.dtype == bool:
        if r.shape != (n,):
            raise InvalidShapeError(f"removed as a mask must have shape ({n},), got {r.shape}")
        return r.copy()
    if r.size and r.dtype.kind not in "iu":
        raise InvalidShapeError(f"removed must hold integer point indices or be a bool mask, got dtype {r.dtype}")
    r = r.astype(np.int64).ravel()
    if r.size and (r.min() < 0 or r.max() >= n):
        raise InputError(f"removed holds an index outside 0..{n - 1}")
    mask = np.zeros(n, dtype=bool)
    mask[r] = True
    return mask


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
    >>> from hdmesh.mesh import canonical_simplices
    >>> pts = np.array([[0, 0], [4, 0], [4, 4], [0, 4], [1, 2]])
    >>> tri = delaunay2d(pts)
    >>> canonical_simplices(remove_vertices(pts, tri, [4]))
    array([[0, 1, 3],
           [1, 2, 3]])
    """
    from hdmesh import _remove2d

    local = _prepare(points, 2, predicates.MAX_EXTENT_BITS, duplicates=False)
    n = len(local)
    s = _checked_simplices(simplices, n, 3, "delaunay2d")
    mask = _removed_mask(removed, n)
    nkeep = n - int(np.count_nonzero(mask))
    if nkeep < 3:
        raise DegenerateInputError(f"removing {n - nkeep} of {n} points leaves fewer than 3")
    status, out, i0, i1 = _remove2d.remove_independent(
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


def remove_vertices3d(points, simplices, removed) -> np.ndarray:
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

    Returns
    -------
    simplices : ndarray of shape (m2, 4), int64
        Positively oriented tetrahedra of the remaining points, in canonical order.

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
    from hdmesh import _delaunay3d, predicates3d

    local = _prepare(points, 3, predicates3d.MAX_EXTENT_BITS, duplicates=False)
    n = len(local)
    s = _checked_simplices(simplices, n, 4, "delaunay3d")
    mask = _removed_mask(removed, n)
    if n - int(np.count_nonzero(mask)) < 4:
        raise DegenerateInputError(f"removing {int(np.count_nonzero(mask))} of {n} points leaves fewer than 4")
    _check_not_coplanar(local[~mask])
    try:
        return _delaunay3d.remove_vertices(local, s, mask)
    except ValueError as exc:  # the kernel's own checks (independence); its message names the problem
        raise InputError(str(exc)) from None
