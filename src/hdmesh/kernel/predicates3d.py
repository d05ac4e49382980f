"""Exact 3D predicates on integer points, with a canonical symbolic tie-break.

The only place where robustness of the 3D kernel lives.  Every function takes
``P : ndarray of shape (n, 3), int64`` and row indices into it, and returns
the *exact* sign of a determinant (or an exact int64 value for
:func:`orient3d`).  All are ``numba.njit(cache=True)`` and may be called from
Python or from other jitted code.

Range
-----
Exact for every input whose coordinate *differences* are below
``2**MAX_EXTENT_BITS`` in absolute value (``MAX_EXTENT_BITS = 20``): the
callers translate each axis so that its minimum is 0 and check that every
coordinate is ``< 2**MAX_EXTENT_BITS``.  Why exact (D = 2**20, |difference| < D):

* :func:`orient3d`: each 2x2 minor is below 2 D**2 = 2**41, each product with
  a third difference below 2**61, the sum of three below 3 * 2**61 < 2**63:
  plain int64 arithmetic never overflows.
* :func:`insphere` (Shewchuk's expansion, 4x4 after translating by ``e``):
  evaluated first in float64.  Differences, squared lengths (< 3 * 2**40)
  and 2x2 minors (< 2**41) are exact in float64; the rounding of the rest is
  bounded by gamma_6 * permanent ~ 6 u * permanent (u = 2**-53); we use
  Shewchuk's more cautious ``16 u * permanent``.  If ``|det| > err`` the
  float sign is the exact sign.  Otherwise ``|det_exact| <= 2 err
  = 2**-48 * permanent <= 2**-48 * 72 D**5 = 72 * 2**52 < 2**58.2``, so the
  same polynomial evaluated in wrapping 64-bit integer arithmetic (exact
  modulo 2**64; we use uint64 so that no signed-overflow assumption is made
  by the compiler) gives the exact determinant.
* :func:`incircle_coplanar` (four coplanar points; the 2D in-circle test in
  their plane, see its docstring): magnitude below 18 D**4, float filter
  ``8 u * permanent`` (the rounding is at most gamma_3), fallback bound
  ``2**-49 * 18 * 2**80 < 2**36``: the same two-stage scheme.

With 21 bits orient3d would need 3 * 2**64: 20 is the largest B for which
all three predicates are exact as written.

Symbolic perturbation (canonical ties)
--------------------------------------
Each point's lift ``|p|**2`` is raised by ``eps**k(p)`` with eps -> 0+, where
``k`` decreases with the *lexicographic* order of ``(x, y, z)``: the
lexicographically largest point is raised most (Devillers and Teillaud,
"Perturbations for Delaunay and weighted Delaunay 3D triangulations", CGAL's
``side_of_oriented_sphere`` with perturbation; Edelsbrunner and Muecke's
Simulation of Simplicity).  The lifted 5x5 determinant is linear in the lift
column, so its perturbed value is ``D0 + sum_q eps**k(q) * C_q`` with ``C_q``
the cofactor of q's lift, which is +-orient3d of the four other points.
When ``D0 == 0`` the sign is that of the cofactor of the largest point whose
cofactor is nonzero: for the query point ``e`` itself (its cofactor is
orient3d(a, b, c, d) != 0) the answer is "outside"; for a tetrahedron vertex
``q`` it is the sign of orient3d of the tetrahedron with ``q`` replaced by
``e`` ("inside" when positive).  The in-plane test uses the same lift
perturbation, so both agree on every configuration.  Because the order is one
on the points themselves, every decision is a function of the point set:
invariant under input permutation and integer translation.
``tests/test_kernel3d_predicates.py`` checks both rules against an explicit
rational perturbation (:mod:`fractions`).

Sign conventions
----------------
``orient3d(P, a, b, c, d) = det[b - a, c - a, d - a]`` (positive: ``d`` on
the side of plane ``abc`` that makes ``abcd`` positively oriented).
``insphere(P, a, b, c, d, e) > 0``: ``e`` strictly inside the circumsphere
of the positively oriented ``abcd``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = [
    "MAX_EXTENT_BITS",
    "orient3d",
    "orient3d_sign",
    "insphere",
    "insphere_sos",
    "incircle_coplanar",
    "incircle_coplanar_sos",
    "lex_less",
]

MAX_EXTENT_BITS = 20
"""Largest B such that all coordinate extents < 2**B are handled exactly."""

_U = 2.0**-53
_ISP_ERR = 16.0 * _U
_ICC_ERR = 8.0 * _U


@njit(cache=True, inline="always")
def _normal(P, a, b, c):
    """Exact ``(b - a) x (c - a)`` of points of ``P`` (int64; extents < 2**20 keep it below 2**41)."""
    ux = P[b, 0] - P[a, 0]
    uy = P[b, 1] - P[a, 1]
    uz = P[b, 2] - P[a, 2]
    vx = P[c, 0] - P[a, 0]
    vy = P[c, 1] - P[a, 1]
    vz = P[c, 2] - P[a, 2]
    return uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx


@njit(cache=True, inline="always")
def collinear(P, a, b, c):
    """Exact: whether points ``a``, ``b``, ``c`` of ``P`` lie on one line (``(b - a) x (c - a) == 0``)."""
    nx, ny, nz = _normal(P, a, b, c)
    return nx == 0 and ny == 0 and nz == 0


@njit(cache=True)
def orient3d(P, a, b, c, d):
    """Exact ``det[b - a, c - a, d - a]`` as int64 (extents < 2**20)."""
    bx = P[b, 0] - P[a, 0]
    by = P[b, 1] - P[a, 1]
    bz = P[b, 2] - P[a, 2]
    cx = P[c, 0] - P[a, 0]
    cy = P[c, 1] - P[a, 1]
    cz = P[c, 2] - P[a, 2]
    dx = P[d, 0] - P[a, 0]
    dy = P[d, 1] - P[a, 1]
    dz = P[d, 2] - P[a, 2]
    return bx * (cy * dz - cz * dy) - by * (cx * dz - cz * dx) + bz * (cx * dy - cy * dx)


@njit(cache=True)
def orient3d_sign(P, a, b, c, d):
    """Sign (-1, 0, 1) of :func:`orient3d`."""
    o = orient3d(P, a, b, c, d)
    if o > 0:
        return 1
    if o < 0:
        return -1
    return 0


@njit(cache=True)
def lex_less(P, i, j):
    """True when point ``i`` precedes point ``j`` in lexicographic (x, y, z) order."""
    for k in range(3):
        if P[i, k] != P[j, k]:
            return P[i, k] < P[j, k]
    return False


@njit(cache=True, inline="always")
def _lifted_det(aex, aey, aez, bex, bey, bez, cex, cey, cez, dex, dey, dez):
    """The in-sphere determinant of the four points relative to ``e`` and their lifts, in the
    arithmetic of the arguments (uint64: exact modulo 2**64; float64: the filter's value), one
    expression order for both paths."""
    ab = aex * bey - bex * aey
    bc = bex * cey - cex * bey
    cd = cex * dey - dex * cey
    da = dex * aey - aex * dey
    ac = aex * cey - cex * aey
    bd = bex * dey - dex * bey
    abc = aez * bc - bez * ac + cez * ab
    bcd = bez * cd - cez * bd + dez * bc
    cda = cez * da + dez * ac + aez * cd
    dab = dez * ab + aez * bd + bez * da
    alift = aex * aex + aey * aey + aez * aez
    blift = bex * bex + bey * bey + bez * bez
    clift = cex * cex + cey * cey + cez * cez
    dlift = dex * dex + dey * dey + dez * dez
    det = (dlift * abc - clift * dab) + (blift * cda - alift * bcd)
    return det, alift, blift, clift, dlift


@njit(cache=True)
def _insphere_wrapped(P, a, b, c, d, e):
    # the same polynomial as the float path, in uint64 (exact modulo 2**64)
    aex = np.uint64(P[a, 0] - P[e, 0])
    aey = np.uint64(P[a, 1] - P[e, 1])
    aez = np.uint64(P[a, 2] - P[e, 2])
    bex = np.uint64(P[b, 0] - P[e, 0])
    bey = np.uint64(P[b, 1] - P[e, 1])
    bez = np.uint64(P[b, 2] - P[e, 2])
    cex = np.uint64(P[c, 0] - P[e, 0])
    cey = np.uint64(P[c, 1] - P[e, 1])
    cez = np.uint64(P[c, 2] - P[e, 2])
    dex = np.uint64(P[d, 0] - P[e, 0])
    dey = np.uint64(P[d, 1] - P[e, 1])
    dez = np.uint64(P[d, 2] - P[e, 2])
    det = _lifted_det(aex, aey, aez, bex, bey, bez, cex, cey, cez, dex, dey, dez)[0]
    return np.int64(det)


@njit(cache=True)
def insphere(P, a, b, c, d, e):
    """Exact sign of the in-sphere test, no perturbation.

    +1: ``e`` strictly inside the circumsphere of the positively oriented
    tetrahedron ``abcd``; -1 strictly outside; 0 cospherical.
    """
    aex = float(P[a, 0] - P[e, 0])
    aey = float(P[a, 1] - P[e, 1])
    aez = float(P[a, 2] - P[e, 2])
    bex = float(P[b, 0] - P[e, 0])
    bey = float(P[b, 1] - P[e, 1])
    bez = float(P[b, 2] - P[e, 2])
    cex = float(P[c, 0] - P[e, 0])
    cey = float(P[c, 1] - P[e, 1])
    cez = float(P[c, 2] - P[e, 2])
    dex = float(P[d, 0] - P[e, 0])
    dey = float(P[d, 1] - P[e, 1])
    dez = float(P[d, 2] - P[e, 2])
    # Shewchuk's sign: positive = inside for his (opposite) orientation
    det, alift, blift, clift, dlift = _lifted_det(aex, aey, aez, bex, bey, bez, cex, cey, cez, dex, dey, dez)

    abp = abs(aex * bey) + abs(bex * aey)
    bcp = abs(bex * cey) + abs(cex * bey)
    cdp = abs(cex * dey) + abs(dex * cey)
    dap = abs(dex * aey) + abs(aex * dey)
    acp = abs(aex * cey) + abs(cex * aey)
    bdp = abs(bex * dey) + abs(dex * bey)
    aezp = abs(aez)
    bezp = abs(bez)
    cezp = abs(cez)
    dezp = abs(dez)
    perm = (
        (cdp * bezp + bdp * cezp + bcp * dezp) * alift
        + (dap * cezp + acp * dezp + cdp * aezp) * blift
        + (abp * dezp + bdp * aezp + dap * bezp) * clift
        + (bcp * aezp + acp * bezp + abp * cezp) * dlift
    )
    err = _ISP_ERR * perm
    if det > err:
        return -1
    if -det > err:
        return 1
    exact = _insphere_wrapped(P, a, b, c, d, e)
    if exact > 0:
        return -1
    if exact < 0:
        return 1
    return 0


@njit(cache=True)
def insphere_sos(P, a, b, c, d, e):
    """In-sphere sign with the canonical symbolic perturbation: never 0.

    ``abcd`` must be positively oriented (``orient3d > 0``); +1 means ``e``
    inside.  Ties are decided by the lexicographically largest of the five
    points whose lift cofactor is nonzero (see the module docstring).
    """
    s = insphere(P, a, b, c, d, e)
    if s != 0:
        return s
    # walk the five points from the lexicographically largest down
    used = 0
    for _ in range(5):
        best = -1
        bslot = -1
        for slot in range(5):
            if used & (1 << slot):
                continue
            q = a if slot == 0 else b if slot == 1 else c if slot == 2 else d if slot == 3 else e
            if best < 0 or lex_less(P, best, q):
                best = q
                bslot = slot
        used |= 1 << bslot
        if bslot == 4:
            return -1  # e raised most: outside (orient3d(a, b, c, d) > 0)
        if bslot == 0:
            o = orient3d(P, e, b, c, d)
        elif bslot == 1:
            o = orient3d(P, a, e, c, d)
        elif bslot == 2:
            o = orient3d(P, a, b, e, d)
        else:
            o = orient3d(P, a, b, c, e)
        if o > 0:
            return 1
        if o < 0:
            return -1
    return -1  # unreachable: slot 4 returns


@njit(cache=True)
def _normal_axis(P, a, b, c):
    # axis k with (b - a) x (c - a) having a nonzero k component; returns (k, n_k)
    nx, ny, nz = _normal(P, a, b, c)
    if nz != 0:
        return 2, nz
    if nx != 0:
        return 0, nx
    return 1, ny


@njit(cache=True)
def _orient2d_axis(P, k, a, b, c):
    # orient2d of the projection along axis k onto the cyclic pair (k+1, k+2)
    i = (k + 1) % 3
    j = (k + 2) % 3
    return (P[b, i] - P[a, i]) * (P[c, j] - P[a, j]) - (P[b, j] - P[a, j]) * (P[c, i] - P[a, i])


@njit(cache=True)
def _incircle_proj_wrapped(P, i, j, a, b, c, p):
    ux = np.uint64(P[b, 0] - P[a, 0])
    uy = np.uint64(P[b, 1] - P[a, 1])
    uz = np.uint64(P[b, 2] - P[a, 2])
    vx = np.uint64(P[c, 0] - P[a, 0])
    vy = np.uint64(P[c, 1] - P[a, 1])
    vz = np.uint64(P[c, 2] - P[a, 2])
    wx = np.uint64(P[p, 0] - P[a, 0])
    wy = np.uint64(P[p, 1] - P[a, 1])
    wz = np.uint64(P[p, 2] - P[a, 2])
    lu = ux * ux + uy * uy + uz * uz
    lv = vx * vx + vy * vy + vz * vz
    lw = wx * wx + wy * wy + wz * wz
    ui = np.uint64(P[b, i] - P[a, i])
    uj = np.uint64(P[b, j] - P[a, j])
    vi = np.uint64(P[c, i] - P[a, i])
    vj = np.uint64(P[c, j] - P[a, j])
    wi = np.uint64(P[p, i] - P[a, i])
    wj = np.uint64(P[p, j] - P[a, j])
    g = lu * (vi * wj - wi * vj) - lv * (ui * wj - wi * uj) + lw * (ui * vj - vi * uj)
    return np.int64(g)


@njit(cache=True)
def incircle_coplanar(P, a, b, c, p):
    """Exact in-circle sign for four coplanar points, no perturbation.

    +1: ``p`` strictly inside the circumcircle of triangle ``abc`` in their
    common plane (any orientation of ``abc``); -1 outside; 0 cocircular.
    ``abc`` must not be collinear and ``p`` must lie in its plane.

    Why this is the in-plane test: with ``u, v, w = b - a, c - a, p - a`` and
    ``k`` an axis on which the normal ``n = u x v`` is nonzero, ``(i, j)`` the
    cyclic pair after ``k``, the 4x4 determinant with rows ``(u, |u|^2),
    (v, |v|^2), (w, |w|^2), (e_k, 0)`` is rotation invariant; in a frame
    aligned with the plane it equals ``-(n_k / |n|)`` times the in-plane 2D
    in-circle determinant, and expanding it along its last row it is
    ``-G`` with ``G = det[(u_i, u_j, |u|^2), (v_i, v_j, |v|^2), (w_i, w_j,
    |w|^2)]`` (full 3D squared lengths).  For a triangle counter-clockwise
    about ``n`` this relative-to-``a`` determinant is negative inside
    (e.g. a, b, c, p = 0, 2x, 2y, x + y gives G = -8, n_z = 4), so inside
    iff ``G * n_k < 0``.
    """
    k, nk = _normal_axis(P, a, b, c)
    i = (k + 1) % 3
    j = (k + 2) % 3
    ux = float(P[b, 0] - P[a, 0])
    uy = float(P[b, 1] - P[a, 1])
    uz = float(P[b, 2] - P[a, 2])
    vx = float(P[c, 0] - P[a, 0])
    vy = float(P[c, 1] - P[a, 1])
    vz = float(P[c, 2] - P[a, 2])
    wx = float(P[p, 0] - P[a, 0])
    wy = float(P[p, 1] - P[a, 1])
    wz = float(P[p, 2] - P[a, 2])
    lu = ux * ux + uy * uy + uz * uz
    lv = vx * vx + vy * vy + vz * vz
    lw = wx * wx + wy * wy + wz * wz
    ui = float(P[b, i] - P[a, i])
    uj = float(P[b, j] - P[a, j])
    vi = float(P[c, i] - P[a, i])
    vj = float(P[c, j] - P[a, j])
    wi = float(P[p, i] - P[a, i])
    wj = float(P[p, j] - P[a, j])
    m1 = vi * wj - wi * vj
    m2 = ui * wj - wi * uj
    m3 = ui * vj - vi * uj
    g = lu * m1 - lv * m2 + lw * m3
    perm = (
        lu * (abs(vi * wj) + abs(wi * vj))
        + lv * (abs(ui * wj) + abs(wi * uj))
        + lw * (abs(ui * vj) + abs(vi * uj))
    )
    err = _ICC_ERR * perm
    if g > err:
        sg = 1
    elif -g > err:
        sg = -1
    else:
        ge = _incircle_proj_wrapped(P, i, j, a, b, c, p)
        sg = 1 if ge > 0 else (-1 if ge < 0 else 0)
    if sg == 0:
        return 0
    return -sg if nk > 0 else sg


@njit(cache=True)
def incircle_coplanar_sos(P, a, b, c, p):
    """:func:`incircle_coplanar` with the canonical lift perturbation: never 0.

    Same rule as :func:`insphere_sos`, in the plane: going down the
    lexicographic order of the four points, the query point itself means
    "outside"; a triangle vertex ``q`` whose replacement by ``p`` gives a
    non-degenerate triangle decides "inside" iff that triangle has the
    orientation of ``abc``.
    """
    s = incircle_coplanar(P, a, b, c, p)
    if s != 0:
        return s
    k, nk = _normal_axis(P, a, b, c)
    used = 0
    for _ in range(4):
        best = -1
        bslot = -1
        for slot in range(4):
            if used & (1 << slot):
                continue
            q = a if slot == 0 else b if slot == 1 else c if slot == 2 else p
            if best < 0 or lex_less(P, best, q):
                best = q
                bslot = slot
        used |= 1 << bslot
        if bslot == 3:
            return -1
        if bslot == 0:
            o = _orient2d_axis(P, k, p, b, c)
        elif bslot == 1:
            o = _orient2d_axis(P, k, a, p, c)
        else:
            o = _orient2d_axis(P, k, a, b, p)
        if o != 0:
            return 1 if (o > 0) == (nk > 0) else -1
    return -1
