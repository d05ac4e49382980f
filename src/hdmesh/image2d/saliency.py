"""Image saliency: gradient, the SUSAN corner response, the node cost of eq. (1).

SUSAN (Smith and Brady, "SUSAN - a new approach to low level image
processing", IJCV 23(1), 1997).  For every pixel (the *nucleus* m0) and every
pixel m of the 37-pixel circular mask around it (rows of 3, 5, 7, 7, 7, 5, 3
pixels, nucleus included)::

    c(m) = exp(-((I(m) - I(m0)) / t) ** 6)      t: brightness threshold
    n(m0) = sum of c over the mask               (the USAN area, 1 <= n <= 37)
    R(m0) = g - n(m0)  where n(m0) < g, else 0   g: geometric threshold

Smith and Brady use ``g = 3/4 n_max`` for edges and ``g = n_max / 2`` for
corners, with ``n_max = 37`` the mask size.  The paper's Gamma is "the response
of a corner detector", so the default is the corner threshold,
``geometric=0.5`` (g = 18.5).  Their extra corner tests (USAN centroid far from
the nucleus, contiguity) are not applied: Gamma is used as a saliency value,
and :func:`susan_corners` suppresses non-maxima.  Pixels outside the image
are the nearest border pixel (edge replication), so the frame border is not
a corner.  Intensities are on the 0..255 scale of :func:`hdmesh.image2d.to_luma`
and ``t`` defaults to 20, the value of Smith's reference implementation.

A constant image gives ``n = 37`` everywhere, so ``R = 0`` (never NaN).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hdmesh.errors import OptionError
from hdmesh.image2d.usan import usan_float, usan_lut

__all__ = ["SUSAN_OFFSETS", "SALIENCY_SCALES", "gradient", "gradient_energy", "susan_usan", "susan_response",
           "susan_corners", "node_cost"]


def _susan_offsets() -> np.ndarray:
    rows = []
    for dy, half in ((-3, 1), (-2, 2), (-1, 3), (0, 3), (1, 3), (2, 2), (3, 1)):
        for dx in range(-half, half + 1):
            rows.append((dy, dx))
    return np.array(rows, dtype=np.int64)


#: (37, 2) offsets (dy, dx) of the SUSAN circular mask, nucleus included.
SUSAN_OFFSETS = _susan_offsets()
N_MAX = len(SUSAN_OFFSETS)  # 37


def gradient(image) -> tuple[np.ndarray, np.ndarray]:
    """``(Ix, Iy)``: derivatives of ``image / 255`` along x (columns) and y (rows).

    Central differences inside, one-sided at the border (:func:`numpy.gradient`);
    intensities are scaled to [0, 1] so ``Ix**2 + Iy**2`` is at most 2.

    Examples
    --------
    >>> ix, iy = gradient(np.array([[0., 255., 255.], [0., 255., 255.]]))
    >>> ix
    array([[1. , 0.5, 0. ],
           [1. , 0.5, 0. ]])
    """
    a = np.asarray(image, dtype=np.float64) / 255.0
    gy, gx = np.gradient(a)
    return gx, gy


def gradient_energy(image) -> np.ndarray:
    """``Ix**2 + Iy**2`` of :func:`gradient`, float64 (H, W), bit for bit, in one compiled pass.

    The same float operations in the same order as ``gx * gx + gy * gy`` of :func:`numpy.gradient`
    (central differences halved inside, one-sided at the border) of ``image / 255``, without the two
    derivative images and the three temporaries (numba does not contract ``a*b + c*d`` into a fused
    multiply-add unless asked to; the tests compare with numpy).  Images under 2 pixels along an axis
    go through :func:`gradient` (numpy's error).

    >>> float(gradient_energy(np.array([[0., 255., 255.], [0., 255., 255.]]))[0, 1])
    0.25
    """
    a = np.asarray(image, dtype=np.float64) / 255.0
    if a.ndim != 2 or a.shape[0] < 2 or a.shape[1] < 2:
        gx, gy = gradient(image)
        return gx * gx + gy * gy
    out = np.empty(a.shape, dtype=np.float64)  # numpy's: huge pages for a big frame
    _gradient_energy(a, out)
    return out


@njit(cache=True)
def _gradient_energy(a, out):
    h, w = a.shape
    for y in range(h):
        for x in range(w):
            if x == 0:
                gx = a[y, 1] - a[y, 0]  # numpy divides by the spacing 1.0: exact, left out
            elif x == w - 1:
                gx = a[y, w - 1] - a[y, w - 2]
            else:
                gx = (a[y, x + 1] - a[y, x - 1]) / 2.0
            if y == 0:
                gy = a[1, x] - a[0, x]
            elif y == h - 1:
                gy = a[h - 1, x] - a[h - 2, x]
            else:
                gy = (a[y + 1, x] - a[y - 1, x]) / 2.0
            out[y, x] = gx * gx + gy * gy


def susan_usan(image, *, t: float = 20.0, where=None) -> np.ndarray:
    """USAN area ``n(m0)`` of every pixel, float64 (H, W), values in [1, 37].

    ``where`` (H, W) bool, optional: only pixels in the row span of ``where`` (from its first to
    its last True column, per row) are computed, the others read 37 (a flat neighbourhood, no
    response); :func:`hdmesh.mesh2d` asks for the object's pixels and their neighbours only, and
    each computed value is the same.
    """
    return _usan(image, t, where, float(N_MAX), 0.0)


def _usan(image, t, where, outside, g):
    """The USAN loops of :func:`susan_usan` (``g = 0``: areas, ``outside`` where not computed) or of
    :func:`susan_response` (``g > 0``: the response, finished row by row in the loop).  The pixels
    left out read as a flat neighbourhood: area ``N_MAX``, response 0."""
    if not t > 0:
        raise OptionError(f"SUSAN brightness threshold t must be > 0, got {t}")
    a = np.ascontiguousarray(image, dtype=np.float64)
    h, w = a.shape
    if where is None:
        lo, hi = np.zeros(h, dtype=np.int64), np.full(h, w, dtype=np.int64)
    else:
        wm = np.asarray(where, dtype=bool)
        anyr = wm.any(axis=1)
        lo = np.where(anyr, np.argmax(wm, axis=1), 0).astype(np.int64)
        hi = np.where(anyr, w - np.argmax(wm[:, ::-1], axis=1), 0).astype(np.int64)
    integral = bool(a.size) and bool(np.all(a == np.round(a))) and a.min() >= 0 and a.max() <= 65535
    if integral:
        # the same values as the formula, looked up: differences of integers
        span = int(a.max() - a.min())
        lut = np.exp(-((np.arange(-span, span + 1, dtype=np.float64) / t) ** 6))
        return usan_lut(np.pad(a.astype(np.int32), 3, mode="edge"), lut, span, SUSAN_OFFSETS, lo, hi, outside, g)
    return usan_float(np.pad(a, 3, mode="edge"), float(t), SUSAN_OFFSETS, lo, hi, outside, g)




def susan_response(image, *, t: float = 20.0, geometric: float = 0.5, where=None) -> np.ndarray:
    """SUSAN response ``R = max(g - n, 0)`` with ``g = geometric * 37``, float64 (H, W).

    ``where``: as in :func:`susan_usan` (the pixels left out get ``R = 0``).

    Examples
    --------
    >>> img = np.zeros((9, 9)); img[4:, 4:] = 200.0   # a bright quadrant, corner at (4, 4)
    >>> r = susan_response(img)
    >>> float(r[4, 4])    # USAN of the corner pixel: the 13 mask pixels in the quadrant
    5.5
    >>> float(r.max()) == float(r[4, 4]), float(r[0, 0])
    (True, 0.0)
    """
    if not 0 < geometric <= 1:
        raise OptionError(f"SUSAN geometric threshold fraction must be in (0, 1], got {geometric}")
    g = geometric * N_MAX
    # = np.where(n < g, g - n, 0.0) of susan_usan's areas n (0 where not computed), finished in the loop
    return _usan(image, t, where, 0.0, g)


def susan_corners(response, *, min_distance: int = 2) -> np.ndarray:
    """Non-maximum suppression of a SUSAN response: (k, 2) int64 ``(x, y)`` corners.

    A pixel is a corner when ``R > 0`` and ``R`` is the maximum of its
    ``(2 d + 1)^2`` window (``d = min_distance``); on a plateau of equal maxima
    the first pixel in raster order wins.  Rows are ordered by decreasing
    response, ties by raster index ``y * W + x``.

    Examples
    --------
    >>> img = np.zeros((20, 20)); img[5:15, 5:15] = 255.0
    >>> corners = susan_corners(susan_response(img))
    >>> sorted(map(tuple, corners.tolist()))[:1]
    [(5, 5)]
    """
    r = np.asarray(response, dtype=np.float64)
    d = int(min_distance)
    mx = _window_extreme(r, d, 0.0, np.max)
    cand = (r > 0) & (r == mx)
    ys, xs = np.nonzero(cand)
    if len(ys) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    # plateau: keep the first in raster order inside each window
    w = r.shape[1]
    raster = ys.astype(np.int64) * w + xs
    big = r.size + 1
    first = np.full(r.shape, big, dtype=np.int64)
    first[ys, xs] = raster
    mn = _window_extreme(first, d, big, np.min)
    keep = mn[ys, xs] == raster
    ys, xs, raster = ys[keep], xs[keep], raster[keep]
    order = np.lexsort((raster, -r[ys, xs]))
    return np.column_stack([xs[order], ys[order]]).astype(np.int64)


def _window_extreme(a, d, fill, reduce):
    """Max or min over the (2d+1)^2 window of every pixel, outside = ``fill`` (separable, numpy only)."""
    if d <= 0:
        return a.copy()
    op = np.maximum if reduce is np.max else np.minimum
    h, w = a.shape
    p = np.pad(a, ((d, d), (0, 0)), mode="constant", constant_values=fill)
    rows = p[0:h].copy()
    for k in range(1, 2 * d + 1):
        op(rows, p[k:k + h], out=rows)
    p = np.pad(rows, ((0, 0), (d, d)), mode="constant", constant_values=fill)
    out = p[:, 0:w].copy()
    for k in range(1, 2 * d + 1):
        op(out, p[:, k:k + w], out=out)
    return out


SALIENCY_SCALES = ("unit", "object")


def node_cost(image, *, t: float = 20.0, geometric: float = 0.5, scaling: str = "unit", mask=None) -> np.ndarray:
    """The saliency ``C = Ix^2 + Iy^2 + Gamma`` of eq. (1) at every pixel, float64 (H, W).

    ``Ix, Iy`` from :func:`gradient` (intensities in [0, 1]) and ``Gamma`` the SUSAN corner response.  The
    paper adds the two terms without saying their scales:

    * ``scaling="unit"``: ``Gamma = R / g`` (in [0, 1]) and the gradient term as it is (at most 2; about
      0.002 on natural images, so in practice the corner term decides and the gradient breaks ties);
    * ``scaling="object"``: each term divided by its largest value over the object's pixels (``mask``,
      default the whole image), so both span [0, 1] there and both matter.

    Examples
    --------
    >>> img = np.zeros((9, 9)); img[4:, 4:] = 255.0
    >>> c = node_cost(img, scaling="object")
    >>> bool(c.max() <= 2.0 and c[0, 0] == 0.0)
    True
    """
    gx, gy = gradient(image)
    return cost_from_terms(gx * gx + gy * gy, susan_response(image, t=t, geometric=geometric), geometric,
                           scaling=scaling, mask=mask)


def cost_from_terms(grad2, response, geometric: float, *, scaling: str = "unit", mask=None, at=None) -> np.ndarray:
    """:func:`node_cost` from its two terms already computed: ``grad2 = Ix^2 + Iy^2`` and the SUSAN
    ``response`` R (inputs are not changed).  ``at = (rows, cols)`` gives the cost at those pixels
    only (the same values as indexing the whole map; the 'object' scales still come from the whole
    object)."""
    if scaling not in SALIENCY_SCALES:
        raise OptionError(f"saliency scaling must be one of {', '.join(SALIENCY_SCALES)}, got {scaling!r}")
    grad2 = np.asarray(grad2)
    g = geometric * N_MAX
    if scaling == "unit":
        if at is not None:
            return grad2[at] + np.asarray(response)[at] / g
        return grad2 + response / g
    gamma = response / g
    obj = np.ones(grad2.shape, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
    terms = []
    for term in (grad2, gamma):
        top = float(term[obj].max()) if obj.any() else 0.0
        if at is not None:
            term = term[at]
        terms.append(term / top if top > 0 else term)
    return terms[0] + terms[1]
