"""Map float points into the integer frame of the exact kernel, and back.

``quantize(points, bits)`` picks one origin (the per-axis minimum) and one
scale for *all* axes (so shapes are preserved: a circle stays a circle) such
that the largest extent spans ``2**bits - 1`` grid steps:

    q = rint((points - origin) / scale)            (float64, round half to even)
    world = origin + scale * q                     (Quantized.to_world)

Every coordinate of ``q`` lies in ``[0, 2**bits - 1]``, and each coordinate of
``to_world(q)`` is within ``scale / 2`` of the input (plus float64 rounding,
a few ulps).  Choose ``bits <= hdmesh.kernel.predicates2d.MAX_EXTENT_BITS`` (26) for
:func:`hdmesh.delaunay2d` and ``bits <= hdmesh.kernel.predicates3d.MAX_EXTENT_BITS``
for :func:`hdmesh.delaunay3d`.

Distinct input points closer than a grid step may land on the same integer
point.  :attr:`Quantized.n_merged` says how many rows did; the kernels reject
duplicates, so when it is non-zero de-duplicate with :meth:`Quantized.unique`
(the id map from input rows to distinct grid points).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hdmesh._arrays import readonly
from hdmesh.errors import CoordinateRangeError, InvalidShapeError, NonFiniteError, OptionError

__all__ = ["quantize", "Quantized", "frame_problem"]

MAX_BITS = 62


@dataclass(frozen=True)
class Quantized:
    """Integer points in a local frame, with the map back to world coordinates.

    Attributes
    ----------
    points : ndarray of shape (n, d), int64 (read-only)
        The quantized points, each coordinate in ``[0, 2**bits - 1]``.
    origin : ndarray of shape (d,), float64 (read-only)
        World position of the integer point ``0``.
    scale : float
        World length of one integer step (the same on every axis).
    bits : int
        The grid has ``2**bits`` steps along the longest axis.
    n_merged : int
        Number of input rows that landed on a grid point already taken by an
        earlier row (0 when all quantized points are distinct).

    Examples
    --------
    >>> q = quantize([[0.0, 0.0], [2.0, 1.0]], bits=3)
    >>> q.points.tolist(), q.scale, q.to_world(q.points).tolist()
    ([[0, 0], [7, 4]], 0.2857142857142857, [[0.0, 0.0], [2.0, 1.1428571428571428]])
    """

    points: np.ndarray
    origin: np.ndarray
    scale: float
    bits: int
    n_merged: int

    def to_world(self, q=None) -> np.ndarray:
        """World coordinates ``origin + scale * q`` of integer points (default: :attr:`points`).

        Parameters
        ----------
        q : array_like of shape (m, d), optional

        Returns
        -------
        ndarray of shape (m, d), float64
        """
        q = self.points if q is None else np.asarray(q)
        if q.ndim != 2 or q.shape[1] != len(self.origin):
            raise InvalidShapeError(f"q must have shape (m, {len(self.origin)}), got shape {q.shape}")
        return self.origin + self.scale * q.astype(np.float64)

    def unique(self):
        """``(unique_points, inverse)``: the distinct grid points and the row -> point id map.

        ``unique_points[inverse]`` equals :attr:`points`; see
        :func:`hdmesh.kernel.validate.unique_points`.
        """
        from hdmesh.kernel.validate import unique_points

        return unique_points(self.points)


def quantize(points, bits: int, *, origin=None, scale=None) -> Quantized:
    """Quantize float points onto an integer grid with one scale for all axes.

    Parameters
    ----------
    points : array_like of shape (n, d)
        Finite real coordinates.
    bits : int
        ``1 <= bits <= 62``: the longest axis spans ``2**bits - 1`` steps
        (when ``scale`` is not given).
    origin : array_like of shape (d,), optional
        World position of the grid point 0.  Default: the per-axis minimum.
    scale : float, optional
        World size of one grid step.  Default: the largest extent (from
        ``origin``) divided by ``2**bits - 1`` (1.0 when all points coincide).
        Give ``origin`` and ``scale`` to put several point sets in one frame;
        a point then outside ``[0, 2**bits - 1]`` raises
        :class:`~hdmesh.errors.CoordinateRangeError`.

    Returns
    -------
    Quantized

    Examples
    --------
    >>> q = quantize([[0.0, 0.0], [1.0, 0.5], [0.25, 1.0]], bits=2)
    >>> q.points.tolist(), q.scale
    ([[0, 0], [3, 2], [1, 3]], 0.3333333333333333)
    >>> q.to_world([[3, 2]]).tolist()
    [[1.0, 0.6666666666666666]]
    >>> quantize([[0.0, 0.0], [0.1, 0.0], [9.0, 0.0]], bits=3).n_merged
    1
    """
    if isinstance(bits, bool) or not isinstance(bits, (int, np.integer)):
        raise OptionError(f"bits must be an integer, got {bits!r}")
    bits = int(bits)
    if not 1 <= bits <= MAX_BITS:
        raise OptionError(f"bits must be between 1 and {MAX_BITS}, got {bits}")
    try:
        p = np.asarray(points)
    except (ValueError, TypeError) as exc:
        raise InvalidShapeError(f"points could not be read as an array: {exc}") from None
    if p.ndim != 2 or p.shape[0] < 1 or p.shape[1] < 1:
        raise InvalidShapeError(f"points must have shape (n, d) with n >= 1, got shape {p.shape}")
    if p.dtype.kind not in "iuf":
        raise InvalidShapeError(f"points must be a numeric (integer or float) array, got dtype {p.dtype}")
    p = p.astype(np.float64)
    finite = np.isfinite(p).all(axis=1)
    if not finite.all():
        i = int(np.argmin(finite))
        raise NonFiniteError(f"points row {i} is not finite: {p[i].tolist()}")
    d = p.shape[1]
    if origin is None:
        org = p.min(axis=0)
    else:
        org = np.asarray(origin, dtype=np.float64)
        if org.shape != (d,):
            raise InvalidShapeError(f"origin must have shape ({d},), got shape {org.shape}")
        if not np.isfinite(org).all():
            raise NonFiniteError(f"origin is not finite: {org.tolist()}")
    steps = 2**bits - 1
    if scale is None:
        with np.errstate(over="ignore", invalid="ignore"):
            ext = float(np.max(p.max(axis=0) - org))
        if not np.isfinite(ext):
            raise CoordinateRangeError(
                f"points span more than the float64 range (from {org.tolist()} to {p.max(axis=0).tolist()}); "
                f"their extent cannot be quantized"
            )
        s = ext / steps if ext > 0 else 1.0
    else:
        try:
            s = float(scale)
        except (TypeError, ValueError):
            raise OptionError(f"scale must be a positive number, got {scale!r}") from None
        if not (np.isfinite(s) and s > 0):
            raise OptionError(f"scale must be a positive finite number, got {scale!r}")
    with np.errstate(over="ignore", invalid="ignore"):
        q = np.rint((p - org) / s)
    # an overflowing division (a tiny scale, a far origin) gives inf: outside the grid, never a cast
    bad = (~np.isfinite(q) | (q < 0) | (q > steps)).any(axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        raise CoordinateRangeError(
            f"points row {i} = {p[i].tolist()} falls outside the {bits}-bit grid (0..{steps}) of "
            f"origin {org.tolist()} and scale {s!r}"
        )
    qi = q.astype(np.int64)
    n_unique = len(np.unique(qi, axis=0))
    return Quantized(
        points=readonly(qi),
        origin=readonly(org),
        scale=s,
        bits=bits,
        n_merged=int(len(qi) - n_unique),
    )


def frame_problem(origin, scale, lo=None, hi=None) -> str | None:
    """Why the frame ``world = origin + scale * q`` is unusable, or None where it is fine.

    Unusable: an origin or scale that is not a finite number, a scale that is not positive, or
    (given the integer box ``lo .. hi`` of the points, per axis) world coordinates that overflow
    float64 — a finite but huge origin or scale.  Decided in Python floats, which overflow to
    ``inf`` without a warning, before any array is computed.

    >>> frame_problem([0.0, 1.0], 0.5, [0, 0], [10, 10]) is None
    True
    >>> frame_problem([1e308, 0.0], 1e308, [0, 0], [4, 4])
    'frame origin [1e+308, 0.0] and scale 1e+308 give infinite world coordinates (axis 0, up to 4)'
    """
    try:
        org = [float(v) for v in origin]
        s = float(scale)
    except (TypeError, ValueError):
        return f"frame origin and scale must be numbers, got {origin!r} and {scale!r}"
    if not all(math.isfinite(v) for v in org):
        return f"frame origin must be finite numbers, got {org}"
    if not (math.isfinite(s) and s > 0):
        return f"frame scale must be a positive finite number, got {s}"
    if lo is not None and hi is not None:
        for axis, (o, a, b) in enumerate(zip(org, lo, hi)):
            m = max(abs(int(a)), abs(int(b)))
            if not math.isfinite(abs(o) + s * float(m)):
                return (f"frame origin {org} and scale {s} give infinite world coordinates "
                        f"(axis {axis}, up to {m})")
    return None
