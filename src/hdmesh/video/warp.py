"""Motion-compensated prediction through a tracked mesh, and its PSNR.

:func:`warp_mesh` predicts frame t from a reference frame (frame t-1) through
the piecewise-affine map of a triangle mesh whose nodes sit at ``src`` in the
reference and at ``dst`` in frame t: each pixel centre of frame t inside a
triangle (positions ``dst``) is mapped by that triangle's affine map to the
reference (backward warping) and the reference is sampled bilinearly there.
:func:`warp_affine` does the same with one affine map for the whole object
(the *global affine* baseline), :func:`fit_affine` fits it by least squares on
node motions, and :func:`psnr` measures luma PSNR inside a mask.

Arrays: ``src``, ``dst`` : ndarray of shape (N, 2), float64, ``(x, y)``;
``simplices`` : ndarray of shape (m, 3), int64, rows into ``src``/``dst``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hdmesh.geometry.raster2d import barycentric_fill, tri_box, tri_weights

__all__ = ["warp_mesh", "warp_affine", "fit_affine", "psnr", "coverage", "PSNR_CAP"]

#: PSNR of an exact prediction (MSE 0) is reported as this many dB (JSON has no infinity).
PSNR_CAP = 100.0


@njit(cache=True, inline="always")
def _bilin(img, x, y):
    h, w = img.shape
    x = min(max(x, 0.0), w - 1.0)
    y = min(max(y, 0.0), h - 1.0)
    x0 = int(np.floor(x))
    y0 = int(np.floor(y))
    x1 = min(x0 + 1, w - 1)
    y1 = min(y0 + 1, h - 1)
    fx = x - x0
    fy = y - y0
    return ((img[y0, x0] * (1.0 - fx) + img[y0, x1] * fx) * (1.0 - fy)
            + (img[y1, x0] * (1.0 - fx) + img[y1, x1] * fx) * fy)


@njit(cache=True)
def _extend(ref, src, dst, tris, tri_of, ys, xs, out):
    for i in range(ys.shape[0]):
        y = ys[i]
        x = xs[i]
        t = tri_of[i]
        a, b, c = tris[t, 0], tris[t, 1], tris[t, 2]
        ax, ay = dst[a, 0], dst[a, 1]
        bx, by = dst[b, 0], dst[b, 1]
        cx, cy = dst[c, 0], dst[c, 1]
        det = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
        if det == 0.0:
            continue
        la = ((bx - x) * (cy - y) - (by - y) * (cx - x)) / det
        lb = ((cx - x) * (ay - y) - (cy - y) * (ax - x)) / det
        lc = 1.0 - la - lb
        sx = la * src[a, 0] + lb * src[b, 0] + lc * src[c, 0]
        sy = la * src[a, 1] + lb * src[b, 1] + lc * src[c, 1]
        out[y, x] = _bilin(ref, sx, sy)


@njit(cache=True)
def _warp_tris(ref, src, dst, tris, out, covered, owner):
    # barycentric_fill's loop with the source position sampled at once: the same arithmetic, without
    # the (H, W, 2) coordinate image it used to fill and read back (a third of a warp's time at QCIF)
    h, w = out.shape
    for t in range(tris.shape[0]):
        a, b, c = tris[t, 0], tris[t, 1], tris[t, 2]
        det, x_lo, x_hi, y_lo, y_hi = tri_box(dst, a, b, c, h, w)
        if det == 0.0:
            continue
        for y in range(y_lo, y_hi + 1):
            for x in range(x_lo, x_hi + 1):
                if covered[y, x]:
                    continue
                inside, wa, wb, wc = tri_weights(dst, a, b, c, det, x, y)
                if not inside:
                    continue
                s = wa + wb + wc
                la, lb, lc = wa / s, wb / s, wc / s
                sx = la * src[a, 0] + lb * src[b, 0] + lc * src[c, 0]
                sy = la * src[a, 1] + lb * src[b, 1] + lc * src[c, 1]
                out[y, x] = _bilin(ref, sx, sy)
                covered[y, x] = True
                owner[y, x] = t


@njit(cache=True)
def _nearest_covered_kernel(covered, ys, xs, out_y, out_x):
    h, w = covered.shape
    # per column j and row y: the nearest covered row at or above y (-1: none) and at or below y (h: none)
    above = np.empty((h, w), dtype=np.int64)
    below = np.empty((h, w), dtype=np.int64)
    for j in range(w):
        last = -1
        for y in range(h):
            if covered[y, j]:
                last = y
            above[y, j] = last
        last = h
        for y in range(h - 1, -1, -1):
            if covered[y, j]:
                last = y
            below[y, j] = last
    for i in range(ys.shape[0]):
        y, x = ys[i], xs[i]
        best = -1
        by = bx = -1
        for j in range(w):
            a, b = above[y, j], below[y, j]
            if a < 0 and b >= h:
                continue
            # the column's candidate: its nearest covered row, the upper one on a tie
            r = a if (b >= h or (a >= 0 and y - a <= b - y)) else b
            d = (x - j) * (x - j) + (y - r) * (y - r)
            if best < 0 or d < best:  # strictly: a tie keeps the leftmost column
                best, by, bx = d, r, j
        out_y[i] = by
        out_x[i] = bx


def _nearest_covered(covered, ys, xs):
    """Row and column of the covered pixel nearest to each pixel ``(ys, xs)`` (uncovered ones), exactly as
    ``scipy.ndimage.distance_transform_edt(~covered, return_indices=True)`` picks it, ties included.

    That transform is separable: per column, the covered pixel nearest in the column (of two at the same
    distance, the upper one), then of the columns' candidates the nearest (of equal ones, the leftmost
    column).  The same rule here, in integers, for the asked pixels only: the pixels to extend are a
    thin band of ~100 pixels, where the whole-frame transform cost 1-2 ms per level of a QCIF frame
    (a tenth of the whole command, issue 16).  Tested equal to the transform on random patterns full of
    ties (tests/test_video_warp.py) and, through the warp, against the first version's bytes.
    """
    ys = np.ascontiguousarray(ys, dtype=np.int64)
    xs = np.ascontiguousarray(xs, dtype=np.int64)
    out_y = np.empty(len(ys), dtype=np.int64)
    out_x = np.empty(len(ys), dtype=np.int64)
    _nearest_covered_kernel(np.ascontiguousarray(covered, dtype=np.bool_), ys, xs, out_y, out_x)
    return out_y, out_x


def warp_mesh(ref, src, dst, simplices, *, fill=None, extend=None):
    """Predict a frame from ``ref`` through the piecewise-affine map of a mesh.

    Parameters
    ----------
    ref : ndarray of shape (H, W)
        The reference frame (luma).
    src, dst : ndarray of shape (N, 2)
        Node positions ``(x, y)`` in the reference and in the predicted frame.
    simplices : ndarray of shape (m, 3), int
        Triangles as rows into ``src`` / ``dst``.
    fill : ndarray of shape (H, W), optional
        Values for pixels no triangle covers (default: ``ref`` itself, i.e.
        zero motion outside the mesh).
    extend : ndarray of shape (H, W), bool, optional
        Pixels outside the mesh to predict anyway, by the affine map of the
        triangle that covers the nearest covered pixel (the piecewise-affine
        map extended beyond the mesh; used where the object mask of frame t
        reaches past the tracked mesh).

    Returns
    -------
    pred : ndarray of shape (H, W), float64
    covered : ndarray of shape (H, W), bool
        The pixels some triangle predicted.

    Examples
    --------
    >>> ref = np.arange(100.0).reshape(10, 10)
    >>> src = np.array([[0.0, 0.0], [9.0, 0.0], [0.0, 9.0], [9.0, 9.0]])
    >>> tris = np.array([[0, 2, 1], [1, 2, 3]])
    >>> pred, cov = warp_mesh(ref, src, src + [1.0, 0.0], tris)   # move right by one pixel
    >>> float(pred[5, 5]), float(ref[5, 4]), bool(cov[5, 0])
    (54.0, 54.0, False)
    """
    ref = np.ascontiguousarray(ref, dtype=np.float64)
    out = np.array(ref if fill is None else fill, dtype=np.float64, copy=True)
    covered = np.zeros(ref.shape, dtype=np.bool_)
    owner = np.full(ref.shape, -1, dtype=np.int64)
    tris = np.ascontiguousarray(simplices, dtype=np.int64).reshape(-1, 3)
    src = np.ascontiguousarray(src, dtype=np.float64)
    dst = np.ascontiguousarray(dst, dtype=np.float64)
    if len(tris):
        _warp_tris(ref, src, dst, tris, out, covered, owner)
        if extend is not None and covered.any():
            todo = np.asarray(extend, dtype=bool) & ~covered
            if todo.any():
                ys, xs = np.nonzero(todo)
                iy, ix = _nearest_covered(covered, ys, xs)
                _extend(ref, src, dst, tris, owner[iy, ix], ys.astype(np.int64), xs.astype(np.int64), out)
    return out, covered


def coverage(points, simplices, shape):
    """Boolean image (H, W) of the pixel centres covered by a triangle mesh at ``points``.

    >>> int(coverage(np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 3.0]]), np.array([[0, 2, 1]]), (4, 4)).sum())
    10
    """
    covered = np.zeros(shape, dtype=np.bool_)
    tris = np.ascontiguousarray(simplices, dtype=np.int64).reshape(-1, 3)
    if len(tris):
        p = np.ascontiguousarray(points, dtype=np.float64)
        barycentric_fill(p, tris, np.zeros((len(p), 0)), np.zeros(tuple(shape) + (0,)), covered,
                         np.zeros(shape, dtype=np.int64))
    return covered


def fit_affine(src, dst):
    """Least-squares affine map (2, 3) taking ``dst`` to ``src`` (the backward map).

    With fewer than 3 points, or collinear ones, the best translation is used.
    """
    src = np.asarray(src, dtype=np.float64).reshape(-1, 2)
    dst = np.asarray(dst, dtype=np.float64).reshape(-1, 2)
    if len(src) == 0:
        return np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    design = np.column_stack([dst, np.ones(len(dst))])
    if len(src) >= 3 and np.linalg.matrix_rank(design) == 3:
        sol, *_ = np.linalg.lstsq(design, src, rcond=None)
        return sol.T
    shift = (src - dst).mean(axis=0)
    return np.array([[1.0, 0.0, shift[0]], [0.0, 1.0, shift[1]]])


def warp_affine(ref, affine):
    """Predict a frame from ``ref`` by one backward affine map (2, 3): pixel p <- ref(affine @ (p, 1))."""
    from scipy import ndimage

    ref = np.asarray(ref, dtype=np.float64)
    a = np.asarray(affine, dtype=np.float64)
    # ndimage works in (row, col)
    m_rc = a[:, :2][::-1, ::-1]
    off_rc = a[:, 2][::-1]
    return ndimage.affine_transform(ref, m_rc, offset=off_rc, order=1, mode="nearest")


def psnr(pred, real, mask=None) -> float:
    """Luma PSNR (peak 255) of ``pred`` against ``real`` over ``mask`` (all pixels if None).

    An exact prediction gives :data:`PSNR_CAP`; an empty mask gives NaN.

    >>> psnr(np.zeros((2, 2)), np.full((2, 2), 255.0))
    0.0
    """
    diff = np.asarray(pred, dtype=np.float64) - np.asarray(real, dtype=np.float64)
    if mask is not None:
        diff = diff[np.asarray(mask, dtype=bool)]
    if diff.size == 0:
        return float("nan")
    mse = float(np.mean(diff * diff))
    if mse == 0.0:
        return PSNR_CAP
    return float(min(PSNR_CAP, 10.0 * np.log10(255.0 * 255.0 / mse)))
