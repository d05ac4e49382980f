"""Validation of the points :func:`hdmesh.mesh3d` meshes: shape, finite values, duplicates after
quantization, and 3-D extent (exactly, and beyond quantization rounding)."""

from __future__ import annotations

import numpy as np

from hdmesh.errors import DegenerateInputError, DuplicatePointsError, InvalidShapeError, NonFiniteError

__all__ = ["_validate_points", "_dedup", "_check_not_coplanar", "_check_not_flat_within_step"]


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
