"""Exactness of the 2D predicates and the sign conventions of the symbolic perturbation."""

from __future__ import annotations

import itertools
import random

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from hdmesh.kernel import predicates2d as pr

from . import _kernel2d_oracle as orc
from ._kernel2d_checks import lattice_circle

I = np.int64
M = 2**pr.MAX_EXTENT_BITS - 1


def _call(f, *pts):
    return f(*[I(v) for p in pts for v in p])


def _sign(v):
    return (v > 0) - (v < 0)


def test_orient2d_exact_at_the_range_limit():
    rng = random.Random(3)
    for _ in range(2000):
        pts = [(rng.choice([0, M, rng.randint(0, M)]), rng.choice([0, M, rng.randint(0, M)])) for _ in range(3)]
        assert _call(pr.orient2d, *pts) == orc.orient(*pts)


def test_incircle_exact_on_wrapping_path():
    """Cocircular and nearly cocircular quadruples whose terms reach ~2**104 (the int64 path wraps)."""
    rng = random.Random(5)
    base = (M // 2, M // 2)
    # a circle of radius 5525 has 900 lattice points; blow it up to reach 2**25
    circ = _lattice_points(5525)
    s = 6000  # 5525 * 6000 < 2**25
    pts = [(base[0] + s * x, base[1] + s * y) for x, y in circ]
    n_zero = n_int_path = 0
    for _ in range(3000):
        q = rng.sample(pts, 4)
        if rng.random() < 0.3:  # nudge one point by one unit: tiny non-zero determinant
            j = rng.randrange(4)
            q[j] = (q[j][0] + rng.choice([-1, 1]), q[j][1])
        det = orc.incircle_det(*q)
        n_zero += det == 0
        terms = sum(abs(v) for v in _terms(*q))
        n_int_path += abs(det) * 2**50 <= terms * 1.01
        assert _call(pr.incircle_exact, *q) == _sign(det), q
    # corners of the full range: the largest possible terms
    for q in itertools.permutations([(0, 0), (M, 0), (M, M), (0, M)]):
        assert _call(pr.incircle_exact, *q) == 0
    for q in itertools.product([(0, 0), (M, 0), (M, M), (0, M), (1, M), (M, 1)], repeat=4):
        if len(set(q)) == 4:
            assert _call(pr.incircle_exact, *q) == _sign(orc.incircle_det(*q))
    assert n_zero > 100 and n_int_path > 100


def _terms(a, b, c, d):
    ad = [a[0] - d[0], a[1] - d[1]]
    bd = [b[0] - d[0], b[1] - d[1]]
    cd = [c[0] - d[0], c[1] - d[1]]
    al, bl, cl = (v[0] ** 2 + v[1] ** 2 for v in (ad, bd, cd))
    return (
        al * (bd[0] * cd[1] - bd[1] * cd[0]),
        bl * (cd[0] * ad[1] - cd[1] * ad[0]),
        cl * (ad[0] * bd[1] - ad[1] * bd[0]),
    )


@given(
    st.lists(
        st.tuples(st.integers(0, M), st.integers(0, M)),
        min_size=4,
        max_size=4,
        unique=True,
    )
)
def test_incircle_exact_random_full_range(q):
    assert _call(pr.incircle_exact, *q) == _sign(orc.incircle_det(*q))


def test_sos_matches_explicit_rational_perturbation():
    """The cofactor rule equals the sign of the determinant with lifts raised by eps**(rank+1) (Fractions)."""
    sets = [
        [(0, 0), (1, 0), (1, 1), (0, 1)],
        [(0, 0), (2, 0), (2, 2), (0, 2), (1, 1 + 0)],
        _lattice_points(25)[:12],
        [(x, y) for x in range(3) for y in range(3)],
        [(5 + x, 7 + y) for x, y in _lattice_points(65)][:16],
    ]
    checked = 0
    for pts in sets:
        for a, b, c, d in itertools.permutations(pts, 4):
            if orc.orient(a, b, c) <= 0:
                continue
            exact = orc.incircle_det(a, b, c, d)
            if exact != 0 and checked > 400:
                continue
            ref = orc.perturbed_incircle_fraction(a, b, c, d)
            assert ref != 0
            assert _call(pr.incircle, *(a, b, c, d)) == ref, (a, b, c, d)
            assert orc.sos_incircle(a, b, c, d) == ref
            checked += 1
            if checked > 1500:
                break
    assert checked > 500


def test_sos_translation_invariant_and_never_zero():
    pts = _lattice_points(65)
    rng = random.Random(7)
    for _ in range(500):
        a, b, c, d = rng.sample(pts, 4)
        if orc.orient(a, b, c) == 0:
            continue
        if orc.orient(a, b, c) < 0:
            a, b = b, a
        s = _call(pr.incircle, a, b, c, d)
        assert s in (-1, 1)
        t = (rng.randint(0, 10**6), rng.randint(0, 10**6))
        sh = [(p[0] + 100 + t[0], p[1] + 100 + t[1]) for p in (a, b, c, d)]
        assert _call(pr.incircle, *sh) == s


@pytest.mark.parametrize("bits", [pr.MAX_EXTENT_BITS])
def test_valid_range_constant(bits):
    # the proof in the module docstring: 2 * err < 2**63 and float-exact products need <= 26 bits
    D = 2**bits - 1
    lift = 2 * D * D
    cross = 2 * D * D
    assert lift < 2**53 and cross < 2**53
    assert 2 * (3 * lift * cross) * 2.0**-50 < 2**63


def test_oracle_incircle_is_the_lifted_4x4_determinant():
    rng = random.Random(11)
    for _ in range(300):
        q = [(rng.randint(-50, 50), rng.randint(-50, 50)) for _ in range(4)]
        rows = [[x, y, x * x + y * y, 1] for x, y in q]
        assert orc.incircle_det(*q) == orc._det(rows)
    # sign convention: d inside the circle of a CCW triangle is positive
    assert orc.incircle_det((0, 0), (4, 0), (0, 4), (1, 1)) > 0


def _lattice_points(R):
    return [tuple(p) for p in lattice_circle(R).tolist()]
