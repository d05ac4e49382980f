"""Input validation of the kernel's public functions, done once at the boundary.

Bad input raises a subclass of :class:`hdmesh.HdmeshError` whose message names the argument, the row
and what is wrong (shape, dtype, finiteness, integrality, range, duplicates, degeneracy).  Valid
points are translated by their per-axis minimum (exact integer subtraction), so the kernels see
coordinates in ``[0, 2**MAX_EXTENT_BITS)`` and are translation-invariant by construction.
"""

from __future__ import annotations

import numpy as np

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
from hdmesh.kernel import predicates2d as predicates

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
        f"hdmesh.kernel.api.unique_points(points)",
        pairs=[tuple(p) for p in pairs.tolist()],
    )


def _prepare(points, dim: int, bits: int, name: str = "points", *, duplicates: bool = True, origin: bool = False):
    """Validated points in the local frame; with ``origin=True`` also the integer translation ``lo``
    (local = points - lo), which the seeds of a PSLG need to be located exactly."""
    a = _as_integer_points(points, dim, name)
    n = len(a)
    if n < dim + 1:
        raise DegenerateInputError(f"{name}: a {dim}D triangulation needs at least {dim + 1} points, got {n}")
    if n >= 2**30:
        raise InvalidShapeError(f"{name}: at most 2**30 - 1 points are supported, got {n}")
    local, lo = _local_frame(a, bits, name)
    local = np.ascontiguousarray(local)
    if duplicates:
        _check_duplicates(local, bits, name)
    return (local, lo) if origin else local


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
    from hdmesh.kernel import triangulate2d as k2

    if status == k2.ERR_DUPLICATE:
        # the kernel stops at the first duplicate it meets; report them all
        _check_duplicates(local, predicates.MAX_EXTENT_BITS)
        raise DuplicatePointsError(f"points rows {i0} and {i1} are the same point", pairs=[(i0, i1)])
    if status == k2.ERR_COLLINEAR:
        raise DegenerateInputError("points: all points are collinear")
    raise HdmeshError(f"internal error in the 2D Delaunay kernel (status {status}, {i0}, {i1}); please report it")


def _as_segments(segments, n: int, *, closed: bool = True, pslg_hint: bool = False) -> np.ndarray:
    """``segments`` as (k, 2) int64, checked; ``closed`` (the even-odd rule) also requires every end
    point to be an end of exactly two segments and at least one segment, a general PSLG neither.
    ``pslg_hint``: the open-loop message points to ``rule='pslg'`` (where the caller has that keyword)."""
    try:
        s = np.asarray(segments)
    except (ValueError, TypeError) as exc:
        raise SegmentError(f"segments could not be read as an array: {exc}") from None
    if s.size == 0:
        if not closed:
            return np.zeros((0, 2), np.int64)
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
    if not closed:
        return s
    deg = np.bincount(s.ravel(), minlength=n)
    bad = np.flatnonzero((deg != 0) & (deg != 2))
    if len(bad):
        v = int(bad[0])
        raise SegmentError(
            f"segments do not form closed loops: point {v} is an end of {int(deg[v])} segment(s), "
            f"every point on a loop must be an end of exactly 2"
            + (" (for a general PSLG pass rule='pslg')" if pslg_hint else "")
        )
    return s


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
