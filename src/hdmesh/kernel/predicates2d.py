"""Exact 2D predicates with a canonical symbolic tie-break.

This module is the only place where robustness lives for the 2D kernel: every
topological decision of :mod:`hdmesh.kernel.triangulate2d` and :mod:`hdmesh.kernel.cdt` is a
sign returned by a function here.

Valid range
-----------
Coordinates are ``int64`` in a *local frame*: the caller (the public facade
:mod:`hdmesh.kernel.api`) translates the points so that each coordinate's minimum
is 0, and requires each coordinate's extent (``max - min``) to be below
``2 ** MAX_EXTENT_BITS`` with ``MAX_EXTENT_BITS = 26``.  Every coordinate
difference ``d`` then satisfies ``|d| <= 2**26 - 1``.

Why ``orient2d`` is exact
-------------------------
``orient2d = (bx - ax)(cy - ay) - (by - ay)(cx - ax)``: each product is below
``2**52`` and their difference below ``2**53``, so plain ``int64`` arithmetic
never overflows and returns the exact determinant.

Why ``incircle`` is exact
-------------------------
With ``pd = p - d`` (exact), the lifts ``|pd|**2 < 2**53`` and the three
cross products ``bc = bdx*cdy - bdy*cdx`` (etc.) ``< 2**53`` are exact in
``int64`` *and* exactly representable in ``float64``.  The determinant
``det = alift*bc + blift*ca + clift*ab`` is evaluated in two ways:

1. In ``float64``: three products and two sums, each rounded with relative
   error at most ``2**-53``, so ``|fdet - det| <= 3.01 * 2**-53 * P`` with the
   permanent ``P = |alift*bc| + |blift*ca| + |clift*ab|``.  We use the safe bound
   ``err = 2**-50 * P`` (8/3 times larger); if ``|fdet| > err`` the sign of
   ``fdet`` is the sign of ``det``.
2. Otherwise ``|det| <= |fdet| + err <= 2 * err <= 2 * 2**-50 * 3 * 2**106
   < 2**59``.  The same polynomial evaluated in *wrapping* ``int64`` arithmetic
   is exact modulo ``2**64``; since the true value lies in ``(-2**63, 2**63)``
   the wrapped result *is* the true value.  The wrapped evaluation is done in
   ``uint64``: numba lowers signed ``int64`` ``*``/``+`` to LLVM ``mul nsw`` /
   ``add nsw`` (overflow is undefined behaviour there, checked with
   ``inspect_llvm``), but unsigned ones to plain ``mul``/``add``, which wrap.
   The test suite forces this path with cocircular and nearly cocircular
   points near ``2**26`` and compares with Python integers.

So both predicates return the exact sign with no big integers and at the cost
of a few floating-point operations in the common case.

Symbolic perturbation (canonical ties)
--------------------------------------
``incircle(a, b, c, d)`` is the 4x4 determinant with rows ``(px, py, |p|**2,
1)`` for ``p = a, b, c, d``; it is positive when ``d`` lies inside the circle
through the counter-clockwise triangle ``a, b, c``.  Where it is exactly zero we
*simulate simplicity* on the lifting map (Edelsbrunner and Muecke 1990; the
"lift-only" scheme of Devillers and Teillaud): each point's lift is raised by
``eps ** (rank(p) + 1)`` where ``rank`` is the position of ``p`` in the
lexicographic order of ``(x, y)`` (rank 0 = lexicographically smallest =
largest perturbation).  The determinant is linear in the lift column, so the
perturbed value is ``det + sum_p eps**(rank(p)+1) * C_p`` with the cofactors

    C_a = +orient2d(b, c, d),   C_b = -orient2d(a, c, d),
    C_c = +orient2d(a, b, d),   C_d = -orient2d(a, b, c),

and its sign, for ``eps -> 0``, is the sign of ``C_p`` for the
lexicographically smallest ``p`` whose cofactor is non-zero.  Since
``orient2d(a, b, c) != 0`` whenever the predicate is asked about a real
triangle, some cofactor is non-zero and the answer is never 0.

The answer depends only on the four points (not on indices or input order),
and it is invariant under integer translations: a translation changes each
lift by a combination of the ``x``, ``y`` and ``1`` columns, which leaves every
determinant unchanged, and it keeps the lexicographic order.  The perturbed
point set is in general position, so its Delaunay triangulation is unique:
that is what makes the kernel canonical.  Only lifts move, so ``x, y`` and all
orientations are untouched: no triangle is ever flat, and collinear points on
the hull stay hull vertices.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = [
    "MAX_EXTENT_BITS",
    "orient2d",
    "incircle_exact",
    "incircle",
    "lex_less",
]

#: Each coordinate's extent (max - min) must be below ``2 ** MAX_EXTENT_BITS``.
MAX_EXTENT_BITS = 26

_ERR = 2.0**-50


@njit(cache=True)
def orient2d(ax, ay, bx, by, cx, cy):
    """Twice the signed area of ``a, b, c`` (exact ``int64``; > 0 when CCW)."""
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


@njit(cache=True)
def incircle_exact(ax, ay, bx, by, cx, cy, dx, dy):
    """Exact sign (-1, 0, 1) of the unperturbed incircle determinant.

    Positive when ``d`` is strictly inside the circle through the CCW
    triangle ``a, b, c``.
    """
    adx = ax - dx
    ady = ay - dy
    bdx = bx - dx
    bdy = by - dy
    cdx = cx - dx
    cdy = cy - dy
    alift = adx * adx + ady * ady
    blift = bdx * bdx + bdy * bdy
    clift = cdx * cdx + cdy * cdy
    bc = bdx * cdy - bdy * cdx
    ca = cdx * ady - cdy * adx
    ab = adx * bdy - ady * bdx
    t1 = np.float64(alift) * np.float64(bc)
    t2 = np.float64(blift) * np.float64(ca)
    t3 = np.float64(clift) * np.float64(ab)
    fdet = t1 + t2 + t3
    err = (abs(t1) + abs(t2) + abs(t3)) * _ERR
    if fdet > err:
        return 1
    if fdet < -err:
        return -1
    # |det| < 2**59: the evaluation modulo 2**64 is the exact value.  It is
    # done in uint64, which numba lowers to plain (wrapping) LLVM mul/add;
    # int64 arithmetic carries the `nsw` flag, whose overflow is undefined.
    u = (
        np.uint64(alift) * np.uint64(bc)
        + np.uint64(blift) * np.uint64(ca)
        + np.uint64(clift) * np.uint64(ab)
    )
    det = np.int64(u)
    if det > 0:
        return 1
    if det < 0:
        return -1
    return 0


@njit(cache=True)
def lex_less(px, py, qx, qy):
    """True when ``(px, py)`` comes before ``(qx, qy)`` lexicographically."""
    return px < qx or (px == qx and py < qy)


@njit(cache=True)
def incircle(ax, ay, bx, by, cx, cy, dx, dy):
    """Perturbed incircle sign: never 0 when ``a, b, c`` is not flat.

    ``+1``: ``d`` is in conflict with (inside the circle of) the CCW triangle
    ``a, b, c`` in the symbolically perturbed configuration; ``-1``: outside.
    Ties are broken by the lexicographically smallest point whose lift
    cofactor is non-zero (see the module docstring).
    """
    s = incircle_exact(ax, ay, bx, by, cx, cy, dx, dy)
    if s != 0:
        return s
    ca = orient2d(bx, by, cx, cy, dx, dy)
    cb = -orient2d(ax, ay, cx, cy, dx, dy)
    cc = orient2d(ax, ay, bx, by, dx, dy)
    cd = -orient2d(ax, ay, bx, by, cx, cy)
    found = False
    bx_ = np.int64(0)
    by_ = np.int64(0)
    best = np.int64(0)
    if ca != 0:
        found = True
        bx_, by_, best = ax, ay, ca
    if cb != 0 and (not found or lex_less(bx, by, bx_, by_)):
        found = True
        bx_, by_, best = bx, by, cb
    if cc != 0 and (not found or lex_less(cx, cy, bx_, by_)):
        found = True
        bx_, by_, best = cx, cy, cc
    if cd != 0 and (not found or lex_less(dx, dy, bx_, by_)):
        found = True
        bx_, by_, best = dx, dy, cd
    if best > 0:
        return 1
    if best < 0:
        return -1
    return 0
