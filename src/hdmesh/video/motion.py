"""Motion estimation at mesh nodes.

Three estimators, one contract: ``estimate(prev, cur, points, init)`` returns
the displacement ``flow`` (ndarray of shape (n, 2), float64, ``(dx, dy)`` in
pixels: the node at ``points[i]`` in ``prev`` is at ``points[i] + flow[i]`` in
``cur``) and ``ok`` (ndarray of shape (n,), bool: the estimate is trusted).

* :func:`lucas_kanade` -- pyramidal Lucas-Kanade (Bouguet's formulation),
  evaluated at the nodes only, numba-compiled; the one :func:`hdmesh.track`
  uses.
* :func:`dense_flow_at` -- scikit-image's dense ``optical_flow_ilk`` or
  ``optical_flow_tvl1``, sampled bilinearly at the nodes.
* :func:`block_match` -- full-search block matching around the nodes (SAD,
  integer search, parabolic sub-pixel fit).

Why Lucas-Kanade: measured by ``bench/bench_video.py`` (known affine motion of
a real CIF frame, 200 nodes; numbers in docs/video.md) it is as accurate as
the dense iterative LK and better than block matching, while it costs only the
windows around the nodes, so it is one to two orders of magnitude faster than
any dense flow on a CIF frame -- the only one of the three that leaves room
for 25 frames per second.  It also takes an initial guess, which is how the
coarser mesh's motion predicts the finer nodes (coarse-to-fine tracking).

Images are 2D float arrays (luma, 0..255); ``points`` are ``(x, y)`` =
(column, row).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hdmesh.video.warp import _bilin

__all__ = ["Pyramid", "Support", "lucas_kanade", "window_ssd", "dense_flow_at", "block_match", "ESTIMATORS"]

ESTIMATORS = ("lk", "ilk", "tvl1", "block")


class Pyramid:
    """A Gaussian image pyramid with its gradients, built once per frame.

    ``images[l]`` is the frame at scale ``2**-l`` (float32), ``gx[l]``,
    ``gy[l]`` its central-difference gradients.
    """

    def __init__(self, image, *, levels: int = 3):
        from scipy import ndimage

        img = np.ascontiguousarray(image, dtype=np.float32)
        self.images = [img]
        for _ in range(1, levels):
            prev = self.images[-1]
            if min(prev.shape) < 16:
                break
            blurred = ndimage.gaussian_filter(prev, 1.0, mode="nearest", truncate=2.0)
            self.images.append(np.ascontiguousarray(blurred[::2, ::2]))
        self.gx, self.gy = [], []
        for im in self.images:
            gx = np.zeros_like(im)
            gy = np.zeros_like(im)
            gx[:, 1:-1] = 0.5 * (im[:, 2:] - im[:, :-2])
            gy[1:-1, :] = 0.5 * (im[2:, :] - im[:-2, :])
            self.gx.append(gx)
            self.gy.append(gy)

    @property
    def levels(self) -> int:
        return len(self.images)

    def typed(self):
        """numba typed lists ``(images, gx, gy)``, built once."""
        if getattr(self, "_typed", None) is None:
            from numba.typed import List

            self._typed = tuple(List(a) for a in (self.images, self.gx, self.gy))
        return self._typed


class Support:
    """A support mask (the object) subsampled for each pyramid level, built once per frame."""

    def __init__(self, mask, pyramid: Pyramid):
        from numba.typed import List

        m = np.asarray(mask, dtype=np.uint8)
        self.levels = List()
        for lev, im in enumerate(pyramid.images):
            step = 2 ** lev
            self.levels.append(np.ascontiguousarray(m[::step, ::step][: im.shape[0], : im.shape[1]]))


@njit(cache=True)
def _window(img, px, py, radius, out):
    """Bilinear samples of ``img`` on the (2r+1)^2 grid centred at (px, py), row-major into ``out``.

    Every sample shares the fractional offset, so the four weights are computed
    once; windows reaching past the border fall back to clamped sampling.
    """
    h, w = img.shape
    n = 2 * radius + 1
    fx0 = np.floor(px)
    fy0 = np.floor(py)
    fx = px - fx0
    fy = py - fy0
    xb = int(fx0) - radius
    yb = int(fy0) - radius
    if xb >= 0 and yb >= 0 and xb + n < w and yb + n < h:
        w00 = (1.0 - fx) * (1.0 - fy)
        w01 = fx * (1.0 - fy)
        w10 = (1.0 - fx) * fy
        w11 = fx * fy
        k = 0
        for j in range(n):
            r0 = yb + j
            for i in range(n):
                c0 = xb + i
                out[k] = (w00 * img[r0, c0] + w01 * img[r0, c0 + 1]
                          + w10 * img[r0 + 1, c0] + w11 * img[r0 + 1, c0 + 1])
                k += 1
    else:
        k = 0
        for j in range(-radius, radius + 1):
            for i in range(-radius, radius + 1):
                out[k] = _bilin(img, px + i, py + j)
                k += 1


@njit(cache=True)
def _lk_level(I, Ix, Iy, J, S, px, py, gx, gy, radius, iterations, min_eig):
    """One pyramid level of Bouguet's iterative LK for one point; returns (vx, vy, ok).

    Only window pixels where the support ``S`` is nonzero count (nearest pixel).
    """
    n = 2 * radius + 1
    h, w = S.shape
    tmpl = np.empty(n * n)
    wx = np.empty(n * n)
    wy = np.empty(n * n)
    cur = np.empty(n * n)
    m = np.empty(n * n)
    _window(I, px, py, radius, tmpl)
    _window(Ix, px, py, radius, wx)
    _window(Iy, px, py, radius, wy)
    gxx = 0.0
    gxy = 0.0
    gyy = 0.0
    npix = 0
    k = 0
    for j in range(-radius, radius + 1):
        sy = min(max(int(np.rint(py + j)), 0), h - 1)
        for i in range(-radius, radius + 1):
            sx = min(max(int(np.rint(px + i)), 0), w - 1)
            if S[sy, sx] != 0:
                m[k] = 1.0
                a = wx[k]
                b = wy[k]
                gxx += a * a
                gxy += a * b
                gyy += b * b
                npix += 1
            else:
                m[k] = 0.0
            k += 1
    if npix < n:  # less than one window row of support: nothing to track
        return 0.0, 0.0, False
    tr = gxx + gyy
    det = gxx * gyy - gxy * gxy
    disc = np.sqrt(max(tr * tr / 4.0 - det, 0.0))
    lam = (tr / 2.0 - disc) / npix
    if lam < min_eig or det <= 0.0:
        return 0.0, 0.0, False
    vx = 0.0
    vy = 0.0
    for _ in range(iterations):
        _window(J, px + gx + vx, py + gy + vy, radius, cur)
        bx = 0.0
        by = 0.0
        for k in range(n * n):
            diff = m[k] * (tmpl[k] - cur[k])
            bx += diff * wx[k]
            by += diff * wy[k]
        ex = (gyy * bx - gxy * by) / det
        ey = (gxx * by - gxy * bx) / det
        vx += ex
        vy += ey
        if ex * ex + ey * ey < 1e-4:
            break
    return vx, vy, True


@njit(cache=True)
def _lk_points(imgs_i, gxs, gys, imgs_j, sups, pts, init, radius, iterations, min_eig, out, ok):
    # single-threaded on purpose: the tracker calls this once per level with few nodes, where thread
    # start-up costs more than it saves (measured: 200 nodes went from ~140 to ~25 frames/s with prange)
    nlev = len(imgs_i)
    for p in range(pts.shape[0]):
        scale = 2.0 ** (nlev - 1)
        gx = init[p, 0] / scale
        gy = init[p, 1] / scale
        good = True
        for lev in range(nlev - 1, -1, -1):
            s = 2.0 ** lev
            vx, vy, fine = _lk_level(imgs_i[lev], gxs[lev], gys[lev], imgs_j[lev], sups[lev], pts[p, 0] / s,
                                     pts[p, 1] / s, gx, gy, radius, iterations, min_eig)
            if not fine:
                vx = 0.0
                vy = 0.0
                if lev == 0:
                    good = False
            if lev > 0:
                gx = 2.0 * (gx + vx)
                gy = 2.0 * (gy + vy)
            else:
                gx = gx + vx
                gy = gy + vy
        out[p, 0] = gx
        out[p, 1] = gy
        ok[p] = good


@njit(cache=True)
def _window_ssd(I, J, S, pts, flows, radius, out):
    n = 2 * radius + 1
    h, w = S.shape
    tmpl = np.empty(n * n)
    cur = np.empty(n * n)
    m = np.empty(n * n)
    for p in range(pts.shape[0]):
        px = pts[p, 0]
        py = pts[p, 1]
        _window(I, px, py, radius, tmpl)
        k = 0
        for j in range(-radius, radius + 1):
            sy = min(max(int(np.rint(py + j)), 0), h - 1)
            for i in range(-radius, radius + 1):
                sx = min(max(int(np.rint(px + i)), 0), w - 1)
                m[k] = 1.0 if S[sy, sx] != 0 else 0.0
                k += 1
        for c in range(flows.shape[1]):
            _window(J, px + flows[p, c, 0], py + flows[p, c, 1], radius, cur)
            acc = 0.0
            for k in range(n * n):
                d = tmpl[k] - cur[k]
                acc += m[k] * d * d
            out[p, c] = acc


def window_ssd(prev, cur, points, flows, *, radius: int = 7, support=None):
    """Sum of squared differences (n, c) between the window of each node in ``prev`` and, for each of
    the ``c`` candidate displacements ``flows`` (n, c, 2), the displaced window in ``cur`` (support-masked).
    """
    pi = prev if isinstance(prev, Pyramid) else Pyramid(prev, levels=1)
    pj = cur if isinstance(cur, Pyramid) else Pyramid(cur, levels=1)
    pts = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2)
    fl = np.ascontiguousarray(flows, dtype=np.float64).reshape(len(pts), -1, 2)
    if support is None:
        sup = np.ones(pi.images[0].shape, dtype=np.uint8)
    elif isinstance(support, Support):
        sup = support.levels[0]
    else:
        sup = np.ascontiguousarray(support, dtype=np.uint8)
    out = np.zeros((len(pts), fl.shape[1]))
    if len(pts):
        _window_ssd(pi.images[0], pj.images[0], sup, pts, fl, int(radius), out)
    return out


def lucas_kanade(prev, cur, points, init=None, *, radius: int = 7, iterations: int = 10,
                 min_eig: float = 0.05, levels: int | None = None, support=None):
    """Pyramidal Lucas-Kanade displacement of ``points`` from ``prev`` to ``cur``.

    Parameters
    ----------
    prev, cur : :class:`Pyramid` or ndarray of shape (H, W)
        The two frames (a pyramid is built when an array is given).
    points : ndarray of shape (n, 2), float
        Node positions ``(x, y)`` in ``prev``.
    init : ndarray of shape (n, 2), optional
        Initial guess of the displacement (e.g. predicted from a coarser mesh).
    radius : int
        Half-size of the square window (15 x 15 for 7).
    min_eig : float
        Smallest eigenvalue of the window's structure tensor per pixel (luma
        units squared) below which the finest level's estimate is untrusted.
    levels : int, optional
        Use only the finest ``levels`` pyramid levels (all by default): with
        a good initial guess the coarse levels are not needed.
    support : ndarray of shape (H, W), bool, or :class:`Support`, optional
        Only window pixels inside the support (in ``prev``) count: the object
        as tracked so far, so that a node on the contour is not dragged by
        the background half of its window.  Default: every pixel.

    Returns
    -------
    flow : ndarray of shape (n, 2), float64
    ok : ndarray of shape (n,), bool

    Examples
    --------
    >>> yy, xx = np.mgrid[0:64, 0:64]
    >>> a = 128 + 60 * np.sin(xx / 5.0) * np.cos(yy / 7.0)
    >>> b = 128 + 60 * np.sin((xx - 1.5) / 5.0) * np.cos((yy + 0.5) / 7.0)
    >>> flow, ok = lucas_kanade(a, b, np.array([[32.0, 32.0]]))
    >>> bool(ok[0]), np.round(flow[0], 1).tolist()
    (True, [1.5, -0.5])
    """
    pi = prev if isinstance(prev, Pyramid) else Pyramid(prev)
    pj = cur if isinstance(cur, Pyramid) else Pyramid(cur, levels=pi.levels)
    nlev = min(pi.levels, pj.levels)
    if levels is not None:
        nlev = max(1, min(nlev, int(levels)))
    pts = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2)
    guess = np.zeros_like(pts) if init is None else np.ascontiguousarray(init, dtype=np.float64).reshape(-1, 2)
    out = np.zeros_like(pts)
    ok = np.zeros(len(pts), dtype=np.bool_)
    if len(pts):
        from numba.typed import List

        ti, tx, ty = pi.typed()
        tj = pj.typed()[0]
        if support is None:
            support = Support(np.ones(pi.images[0].shape, dtype=np.uint8), pi)
        elif not isinstance(support, Support):
            support = Support(support, pi)
        if nlev != len(ti) or nlev != len(tj):
            ti, tx, ty, tj = (List(list(a)[:nlev]) for a in (ti, tx, ty, tj))
        _lk_points(ti, tx, ty, tj, support.levels, pts, guess, int(radius), int(iterations), float(min_eig),
                   out, ok)
    return out, ok


def _sample(field, pts):
    from scipy import ndimage

    return ndimage.map_coordinates(field, [pts[:, 1], pts[:, 0]], order=1, mode="nearest")


def dense_flow_at(prev, cur, points, init=None, *, method: str = "ilk"):
    """Dense optical flow of scikit-image, sampled (bilinearly) at ``points``.

    ``method`` is ``"ilk"`` (:func:`skimage.registration.optical_flow_ilk`) or
    ``"tvl1"`` (:func:`skimage.registration.optical_flow_tvl1`).  ``init`` is
    ignored (these solvers start from zero); every estimate is marked ok.
    """
    from skimage import registration

    a = np.asarray(prev.images[0] if isinstance(prev, Pyramid) else prev, dtype=np.float32)
    b = np.asarray(cur.images[0] if isinstance(cur, Pyramid) else cur, dtype=np.float32)
    if method == "ilk":
        vr, vc = registration.optical_flow_ilk(a, b, radius=7)
    elif method == "tvl1":
        vr, vc = registration.optical_flow_tvl1(a, b)
    else:
        raise ValueError(f"method must be 'ilk' or 'tvl1', got {method!r}")
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    flow = np.column_stack([_sample(vc, pts), _sample(vr, pts)]).astype(np.float64)
    return flow, np.ones(len(pts), dtype=bool)


@njit(cache=True)
def _block_match(I, J, pts, init, half, search, out):
    h, w = I.shape
    for p in range(pts.shape[0]):
        cx = int(np.rint(pts[p, 0]))
        cy = int(np.rint(pts[p, 1]))
        ox = int(np.rint(init[p, 0]))
        oy = int(np.rint(init[p, 1]))
        costs = np.full((2 * search + 1, 2 * search + 1), np.inf)
        best = np.inf
        bi = 0
        bj = 0
        for dj in range(-search, search + 1):
            for di in range(-search, search + 1):
                s = 0.0
                for j in range(-half, half + 1):
                    y0 = min(max(cy + j, 0), h - 1)
                    y1 = min(max(cy + j + oy + dj, 0), h - 1)
                    for i in range(-half, half + 1):
                        x0 = min(max(cx + i, 0), w - 1)
                        x1 = min(max(cx + i + ox + di, 0), w - 1)
                        s += abs(I[y0, x0] - J[y1, x1])
                costs[dj + search, di + search] = s
                if s < best:
                    best = s
                    bi = di
                    bj = dj
        fx = 0.0
        fy = 0.0
        a = bi + search
        b = bj + search
        if 0 < a < 2 * search:
            l, c, r = costs[b, a - 1], costs[b, a], costs[b, a + 1]
            den = l - 2.0 * c + r
            if den > 0:
                fx = 0.5 * (l - r) / den
        if 0 < b < 2 * search:
            l, c, r = costs[b - 1, a], costs[b, a], costs[b + 1, a]
            den = l - 2.0 * c + r
            if den > 0:
                fy = 0.5 * (l - r) / den
        out[p, 0] = cx - pts[p, 0] + ox + bi + fx
        out[p, 1] = cy - pts[p, 1] + oy + bj + fy


def block_match(prev, cur, points, init=None, *, block: int = 15, search: int = 8):
    """Full-search block matching (SAD) of a ``block`` x ``block`` window around each node.

    The search covers ``init`` +/- ``search`` pixels; a parabola through the
    costs around the minimum gives the sub-pixel part.  Every estimate is ok.
    """
    a = np.ascontiguousarray(prev.images[0] if isinstance(prev, Pyramid) else prev, dtype=np.float32)
    b = np.ascontiguousarray(cur.images[0] if isinstance(cur, Pyramid) else cur, dtype=np.float32)
    pts = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2)
    guess = np.zeros_like(pts) if init is None else np.ascontiguousarray(init, dtype=np.float64).reshape(-1, 2)
    out = np.zeros_like(pts)
    if len(pts):
        _block_match(a, b, pts, guess, int(block) // 2, int(search), out)
    return out, np.ones(len(pts), dtype=bool)


def estimate(prev, cur, points, init=None, *, method: str = "lk", refine: bool = False, support=None,
             radius: int = 7):
    """Dispatch to one of :data:`ESTIMATORS` (``"lk"``, ``"ilk"``, ``"tvl1"``, ``"block"``).

    ``refine``: ``init`` is a good prediction (from a coarser mesh), so LK
    uses only the two finest pyramid levels and block matching a +/- 3 pixel search.
    ``support``, ``radius`` (LK only): see :func:`lucas_kanade`.
    """
    if method == "lk":
        return lucas_kanade(prev, cur, points, init, levels=2 if refine else None, support=support,
                            radius=radius)
    if method in ("ilk", "tvl1"):
        return dense_flow_at(prev, cur, points, init, method=method)
    if method == "block":
        return block_match(prev, cur, points, init, search=3 if refine else 8)
    from hdmesh.errors import OptionError

    raise OptionError(f"estimator must be one of {', '.join(ESTIMATORS)}, got {method!r}")
