"""Exactness and sign conventions of hdmesh.kernel.predicates3d.

* orient3d / insphere / incircle_coplanar against exact rational references;
* the float filter's fallback (wrapping uint64 evaluation) forced with
  cospherical and near-cospherical points at the range limit (~2**19);
* the symbolic perturbation against an *explicit* rational perturbation of
  the lifts (|p|^2 + eps**k, k decreasing with the lexicographic order).
"""

from __future__ import annotations

import itertools
import math
import random
from fractions import Fraction

import numpy as np
import pytest

from hdmesh.kernel import predicates3d as pr
from hdmesh.kernel.predicates3d import (
    MAX_EXTENT_BITS,
    incircle_coplanar,
    incircle_coplanar_sos,
    insphere,
    insphere_sos,
    orient3d,
)


def det(M):
    if len(M) == 1:
        return M[0][0]
    return sum((-1) ** j * M[0][j] * det([r[:j] + r[j + 1 :] for r in M[1:]]) for j in range(len(M)) if M[0][j])


def lift(p):
    return sum(int(x) ** 2 for x in p)


def insphere_ref(P, ids, delta=None):
    """Sign of the lifted 5x5 determinant; +1 = inside (negative det)."""
    delta = delta or {}
    rows = [[*map(int, P[i]), lift(P[i]) + delta.get(i, 0), 1] for i in ids]
    D = det(rows)
    return (D < 0) - (D > 0)


EPS = Fraction(1, 10**12)


def perturbation(P, ids):
    """Explicit lift perturbation: the lexicographically largest point raised most."""
    order = sorted(ids, key=lambda i: tuple(int(x) for x in P[i]))
    return {i: EPS ** (len(ids) - r) for r, i in enumerate(order)}


def positive(P, a, b, c, d):
    o = orient3d(P, a, b, c, d)
    return (a, b) if o > 0 else (b, a), o


def test_max_extent_bits_value():
    assert MAX_EXTENT_BITS == 20


def test_orient3d_exact_at_range_limit():
    rng = random.Random(1)
    top = 2**MAX_EXTENT_BITS - 1
    for _ in range(400):
        P = np.array([[rng.choice((0, top, rng.randrange(top + 1))) for _ in range(3)] for _ in range(4)], np.int64)
        ref = det([[int(P[i, k] - P[0, k]) for k in range(3)] for i in (1, 2, 3)])
        assert orient3d(P, 0, 1, 2, 3) == ref
    # the largest possible magnitude
    P = np.array([[0, 0, 0], [top, 0, 0], [0, top, 0], [0, 0, top]], np.int64)
    assert orient3d(P, 0, 1, 2, 3) == top**3


@pytest.mark.parametrize("bits", [4, 12, 20])
def test_insphere_matches_rational_reference(bits):
    rng = random.Random(bits)
    for _ in range(300):
        P = np.array([[rng.randrange(2**bits) for _ in range(3)] for _ in range(5)], np.int64)
        (a, b), o = positive(P, 0, 1, 2, 3)
        if o == 0:
            continue
        assert insphere(P, a, b, 2, 3, 4) == insphere_ref(P, (a, b, 2, 3, 4))


def _sphere_points(rng, lo, hi, k):
    """k distinct integer vectors of one squared length N**2, lo < N < hi
    (Euler's four-square parametrisation)."""
    while True:
        q = [rng.randrange(-800, 800) for _ in range(4)]
        N = sum(x * x for x in q)
        if lo < N < hi:
            break
    out = set()
    root = int(N**0.5) + 1
    while len(out) < k:
        a, b, c = (rng.randrange(-root, root + 1) for _ in range(3))
        rem = N - a * a - b * b - c * c
        if rem < 0:
            continue
        d = int(rem**0.5)
        for dd in (d - 1, d, d + 1):
            if dd >= 0 and dd * dd == rem:
                out.add((a * a + b * b - c * c - dd * dd, 2 * (a * dd + b * c), 2 * (b * dd - a * c)))
    return sorted(out)


def test_insphere_fallback_near_range_limit():
    """Cospherical / near-cospherical points on a sphere of radius ~2**18.5
    centred at 2**19: the float filter cannot decide, the wrapped integer path must."""
    rng = random.Random(7)
    vs = _sphere_points(rng, 2**18, 2**19, 40)
    C = 2**19
    n_zero = n_near = 0
    for t in range(600):
        sel = rng.sample(vs, 5)
        P = np.array([[C + x for x in v] for v in sel], np.int64)
        if t % 2:
            P[4, rng.randrange(3)] += rng.choice((-1, 1))
        assert P.min() >= 0 and P.max() < 2**MAX_EXTENT_BITS
        (a, b), o = positive(P, 0, 1, 2, 3)
        if o == 0:
            continue
        ref = insphere_ref(P, (a, b, 2, 3, 4))
        assert insphere(P, a, b, 2, 3, 4) == ref
        # where the exact value is below 2**63, the wrapped evaluation alone is exact
        rows = [[*map(int, P[i] - P[4]), lift(P[i] - P[4])] for i in (a, b, 2, 3)]
        exact = det(rows)
        if abs(exact) < 2**63:
            assert pr._insphere_wrapped(P, a, b, 2, 3, 4) == exact
        n_zero += ref == 0
        n_near += ref != 0
    assert n_zero > 100 and n_near > 100


def _float_stage_undecided(P, a, b, c, d, e):
    """Replay the float stage of insphere (same operations, IEEE doubles):
    True when its error bound leaves the sign to the integer fallback."""
    g = lambda i, k: float(P[i, k] - P[e, k])  # noqa: E731
    (aex, aey, aez), (bex, bey, bez), (cex, cey, cez), (dex, dey, dez) = (
        (g(i, 0), g(i, 1), g(i, 2)) for i in (a, b, c, d)
    )
    ab, bc, cd = aex * bey - bex * aey, bex * cey - cex * bey, cex * dey - dex * cey
    da, ac, bd = dex * aey - aex * dey, aex * cey - cex * aey, bex * dey - dex * bey
    abc = aez * bc - bez * ac + cez * ab
    bcd = bez * cd - cez * bd + dez * bc
    cda = cez * da + dez * ac + aez * cd
    dab = dez * ab + aez * bd + bez * da
    al, bl = aex * aex + aey * aey + aez * aez, bex * bex + bey * bey + bez * bez
    cl, dl = cex * cex + cey * cey + cez * cez, dex * dex + dey * dey + dez * dez
    det_ = (dl * abc - cl * dab) + (bl * cda - al * bcd)
    p = lambda x, y, z, w: abs(x * y) + abs(z * w)  # noqa: E731
    abp, bcp, cdp = p(aex, bey, bex, aey), p(bex, cey, cex, bey), p(cex, dey, dex, cey)
    dap, acp, bdp = p(dex, aey, aex, dey), p(aex, cey, cex, aey), p(bex, dey, dex, bey)
    perm = (
        (cdp * abs(bez) + bdp * abs(cez) + bcp * abs(dez)) * al
        + (dap * abs(cez) + acp * abs(dez) + cdp * abs(aez)) * bl
        + (abp * abs(dez) + bdp * abs(aez) + dap * abs(bez)) * cl
        + (bcp * abs(aez) + acp * abs(bez) + abp * abs(cez)) * dl
    )
    return abs(det_) <= 16 * 2.0**-53 * perm


def _lattice_circle(T, kmax=0):
    """Lattice points (x, y) with x^2 + y^2 = T - k, 0 <= k <= kmax, and their k."""
    xs = np.arange(-math.isqrt(T), math.isqrt(T) + 1, dtype=np.int64)
    r = T - xs * xs
    ys = np.floor(np.sqrt(r.astype(np.float64))).astype(np.int64)
    ys += (ys + 1) ** 2 <= r
    ys -= ys * ys > r
    k = r - ys * ys
    sel = k <= kmax
    pts = [(int(x), int(y), int(kk)) for x, y, kk in zip(xs[sel], ys[sel], k[sel])]
    return pts + [(x, -y, kk) for x, y, kk in pts if y]


def test_insphere_fallback_nonzero():
    """Nonzero determinants far below their permanent, at the range limit.

    a, b, c: neighbouring lattice points of one circle of a sphere of squared
    radius M ~ 2**35 centred at 2**19 (a tiny triangle), d on a parallel
    circle one or two units above, e at height 2**16 with power -k (k <= 40)
    with respect to that sphere: the determinant is orient(abcd) * k ~ 2**21
    against a permanent ~ 2**91, so the float stage cannot decide and the
    wrapped integer stage gives the exact, nonzero sign."""
    M = 5**4 * 13**2 * 17**2 * 29 * 37  # many representations as a sum of two squares
    C = 2**19
    c0 = sorted(((x, y) for x, y, _ in _lattice_circle(M)), key=lambda p: math.atan2(p[1], p[0]))
    z1 = next(z for z in range(1, 50) if _lattice_circle(M - z * z))
    c1 = [(x, y) for x, y, _ in _lattice_circle(M - z1 * z1)]
    z2 = 2**16
    ce = _lattice_circle(M - z2 * z2, kmax=40)
    rng = random.Random(1)
    undecided = 0
    for _ in range(300):
        i0 = rng.randrange(len(c0) - 3)
        a, b, c = c0[i0], c0[i0 + 1], c0[i0 + rng.choice((2, 3))]
        d = rng.choice(c1)
        ex, ey, _k = rng.choice(ce)
        pts = [(a[0], a[1], 0), (b[0], b[1], 0), (c[0], c[1], 0), (d[0], d[1], z1), (ex, ey, z2)]
        P = np.array(pts, np.int64) + C
        assert P.min() >= 0 and P.max() < 2**MAX_EXTENT_BITS
        (i, j), o = positive(P, 0, 1, 2, 3)
        ids = (i, j, 2, 3, 4)
        ref = insphere_ref(P, ids)
        assert insphere(P, *ids) == ref
        undecided += ref != 0 and _float_stage_undecided(P, *ids)
    assert undecided > 250


def test_uint64_wraps_in_numba():
    from numba import njit

    @njit
    def f(x, y):
        return np.int64(np.uint64(x) * np.uint64(y) - np.uint64(1))

    big = 2**40
    assert f(big, big) == ((big * big - 1 + 2**63) % 2**64) - 2**63


@pytest.mark.parametrize("name,args", [("_insphere_wrapped", (0, 1, 2, 3, 4)), ("_incircle_proj_wrapped", (0, 1, 0, 1, 2, 3))])
def test_wrapped_stage_has_no_overflow_assumptions(name, args):
    """The wrapped stage relies on arithmetic modulo 2**64: in its LLVM IR no
    multiplication or addition may carry nsw/nuw (signed int64 arithmetic in
    numba does carry nsw, which would make overflow undefined behaviour; that
    is why the stage is written in uint64).  Re-jitted without cache so that
    the IR can be inspected."""
    import re

    from numba import njit

    f = njit(getattr(pr, name).py_func)
    f(np.zeros((5, 3), np.int64), *args)
    ir = "".join(f.inspect_llvm().values())
    ops = re.findall(r"= (mul|add)((?: nuw)?(?: nsw)?) i64", ir)
    assert sum(1 for op, flags in ops if op == "mul") >= 20
    assert all(flags == "" for _, flags in ops), sorted(set(ops))


def _icc_geometric(P, a, b, c, p):
    A, B, C, Q = ([Fraction(int(x)) for x in P[i]] for i in (a, b, c, p))
    sub = lambda x, y: [xi - yi for xi, yi in zip(x, y)]  # noqa: E731
    dot = lambda x, y: sum(xi * yi for xi, yi in zip(x, y))  # noqa: E731

    def cross(x, y):
        return [x[1] * y[2] - x[2] * y[1], x[2] * y[0] - x[0] * y[2], x[0] * y[1] - x[1] * y[0]]

    u, v = sub(B, A), sub(C, A)
    n = cross(u, v)
    w = [dot(u, u) * s + dot(v, v) * t for s, t in zip(cross(v, n), cross(n, u))]
    cen = [ai + wi / (2 * dot(n, n)) for ai, wi in zip(A, w)]
    r2, d2 = dot(sub(A, cen), sub(A, cen)), dot(sub(Q, cen), sub(Q, cen))
    return (d2 < r2) - (d2 > r2)


def _random_coplanar(rng, span, bits=None):
    while True:
        e1 = np.array([rng.randrange(-5, 6) for _ in range(3)])
        e2 = np.array([rng.randrange(-5, 6) for _ in range(3)])
        if np.cross(e1, e2).any():
            break
    pts = np.array([rng.randrange(-span, span + 1) * e1 + rng.randrange(-span, span + 1) * e2 for _ in range(4)])
    pts -= pts.min(axis=0)
    return pts.astype(np.int64)


def test_incircle_coplanar_matches_circumcircle():
    rng = random.Random(3)
    checked = 0
    for _ in range(1500):
        P = _random_coplanar(rng, 9)
        if len(np.unique(P, axis=0)) < 4 or not np.cross(P[1] - P[0], P[2] - P[0]).any():
            continue
        ref = _icc_geometric(P, 0, 1, 2, 3)
        assert incircle_coplanar(P, 0, 1, 2, 3) == ref
        assert incircle_coplanar(P, 1, 0, 2, 3) == ref  # either orientation of abc
        checked += 1
    assert checked > 1000


def test_incircle_coplanar_fallback_large():
    """Cocircular points of a large circle in a tilted plane (fallback path)."""
    rng = random.Random(4)
    R2 = 5**14  # many lattice points on x^2 + y^2 = R2
    r = math.isqrt(R2)
    circ = [(x, y) for x in range(-r, r + 1) for y in [math.isqrt(R2 - x * x)] if x * x + y * y == R2]
    circ += [(x, -y) for x, y in circ if y]
    assert len(circ) >= 4
    done = 0
    for _ in range(200):
        sel = rng.sample(circ, 4)
        P = np.array([[x, y, x] for x, y in sel], np.int64)  # plane z = x (an affine image of the circle: an ellipse)
        P -= P.min(axis=0)
        if not np.cross(P[1] - P[0], P[2] - P[0]).any():
            continue
        assert incircle_coplanar(P, 0, 1, 2, 3) == _icc_geometric(P, 0, 1, 2, 3)
        # the same four in the plane z = 0: cocircular, exactly 0
        Q = np.array([[x, y, 0] for x, y in sel], np.int64)
        Q -= Q.min(axis=0)
        assert incircle_coplanar(Q, 0, 1, 2, 3) == 0
        done += 1
    assert done > 50


def _cospherical_sets():
    cube = [(x, y, z) for x in (0, 2) for y in (0, 2) for z in (0, 2)]
    s2 = [(1 + x, 1 + y, 1 + z) for x, y, z in itertools.product((-1, 0, 1), repeat=3) if x * x + y * y + z * z == 2]
    s9 = [(3 + x, 3 + y, 3 + z) for x, y, z in itertools.product(range(-3, 4), repeat=3) if x * x + y * y + z * z == 9]
    return {"cube": cube, "r2_sphere": s2, "r3_sphere": s9}


@pytest.mark.parametrize("name", ["cube", "r2_sphere", "r3_sphere"])
def test_insphere_sos_equals_explicit_perturbation(name):
    S = _cospherical_sets()[name]
    P = np.array(S, np.int64)
    rng = random.Random(name)
    n = 0
    for c in _shuffled_combinations(len(S), 5, rng, 400):
        (a, b), o = positive(P, *c[:4])
        if o == 0:
            continue
        ids = (a, b, c[2], c[3], c[4])
        assert insphere(P, *ids) == 0
        assert insphere_sos(P, *ids) == insphere_ref(P, ids, perturbation(P, ids))
        n += 1
    assert n > 30


def test_insphere_sos_random_and_invariant():
    """Nonzero cases agree with the plain predicate; ties are invariant under
    relabelling (even permutations of the tet) and integer translation."""
    rng = random.Random(9)
    S = _cospherical_sets()["r3_sphere"]
    P = np.array(S, np.int64)
    for _ in range(300):
        ids = rng.sample(range(len(S)), 5)
        (a, b), o = positive(P, *ids[:4])
        if o == 0:
            continue
        c, d, e = ids[2], ids[3], ids[4]
        s = insphere_sos(P, a, b, c, d, e)
        assert insphere_sos(P, b, c, a, d, e) == s  # even permutation keeps the orientation
        assert insphere_sos(P, c, d, a, b, e) == s
        Q = P + np.array([rng.randrange(1000) for _ in range(3)], np.int64)
        assert insphere_sos(Q, a, b, c, d, e) == s
    for _ in range(300):
        P = np.array([[rng.randrange(50) for _ in range(3)] for _ in range(5)], np.int64)
        (a, b), o = positive(P, 0, 1, 2, 3)
        if o == 0:
            continue
        s0 = insphere(P, a, b, 2, 3, 4)
        if s0 != 0:
            assert insphere_sos(P, a, b, 2, 3, 4) == s0


def _icc_explicit(P, ids):
    k, nk = pr._normal_axis(P, ids[0], ids[1], ids[2])
    i, j = (k + 1) % 3, (k + 2) % 3
    delta = perturbation(P, ids)
    rows = [[int(P[q, i]), int(P[q, j]), lift(P[q]) + delta[q], 1] for q in ids]
    E = det(rows)
    # E = -G (see incircle_coplanar); inside iff G * n_k < 0 iff E * n_k > 0
    return 1 if E * nk > 0 else -1


@pytest.mark.parametrize(
    "plane",
    [
        lambda x, y: (x, y, 0),
        lambda x, y: (x, y, x + y),
        lambda x, y: (x, 0, y),
        lambda x, y: (0, x, y),
        lambda x, y: (x + y, x - y, 5 + x + y),
    ],
)
def test_incircle_coplanar_sos_equals_explicit_perturbation(plane):
    S = [plane(x, y) for x in range(-2, 3) for y in range(-2, 3)]
    P = np.array(S, np.int64)
    P -= P.min(axis=0)
    rng = random.Random(11)
    ties = 0
    for ids in _shuffled_combinations(len(S), 4, rng, 1500):
        a, b, c, p = ids
        if not np.cross(P[b] - P[a], P[c] - P[a]).any():
            continue
        s0 = incircle_coplanar(P, a, b, c, p)
        ties += s0 == 0
        assert incircle_coplanar_sos(P, a, b, c, p) == _icc_explicit(P, ids)
    assert ties > 20


def test_coplanar_rule_agrees_with_3d_rule():
    """For p in the plane of a face abc of a tetrahedron abcd, the in-sphere
    and in-circle answers coincide, ties included (what keeps hull faces of
    the triangulation consistent with its interior)."""
    rng = random.Random(12)
    S = [(x, y, 0) for x in range(5) for y in range(5)]
    n = 0
    for _ in range(1500):
        a, b, c, p = rng.sample(range(len(S)), 4)
        P = np.array(S + [(rng.randrange(5), rng.randrange(5), rng.choice((-3, -1, 1, 2)))], np.int64)
        P -= P.min(axis=0)
        d = len(S)
        (a2, b2), o = positive(P, a, b, c, d)
        if o == 0:
            continue
        assert insphere_sos(P, a2, b2, c, d, p) == incircle_coplanar_sos(P, a, b, c, p)
        n += 1
    assert n > 1000


def _shuffled_combinations(n, k, rng, limit):
    """Up to ``limit`` of the k-subsets of range(n), in a random order, each as a list in random order."""
    combos = list(itertools.combinations(range(n), k))
    rng.shuffle(combos)
    for combo in combos[:limit]:
        c = list(combo)
        rng.shuffle(c)
        yield c
