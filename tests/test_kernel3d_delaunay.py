"""The 3D Delaunay kernel on exact invariants.

``hdmesh.kernel.tetrahedralize.tetrahedralize`` directly, and the public facade
``hdmesh.delaunay3d`` (which validates and translates): empty sphere (brute
force on small sets, local test on every interior facet on large ones, both
exact and through the perturbed predicate), hull coverage (6 x volumes sum
exactly to the hull's, from qhull's facets), no flat tetrahedron, every point
used, Euler characteristic, consistent neighbours, and the same simplices
(as sets of point quadruples) under permutations and integer translations.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

import hdmesh
from hdmesh.kernel.tetrahedralize import tetrahedralize, tetrahedralize_with_neighbors
from hdmesh.mesh import canonical_simplices
from hdmesh.kernel.predicates3d import MAX_EXTENT_BITS
from tests._kernel3d_checks import (
    canonical_sets,
    check_empty_sphere_bruteforce,
    check_triangulation,
)

TOP = 2**MAX_EXTENT_BITS - 1


def grid(k, l=None, m=None):
    return np.array(list(itertools.product(range(k), range(l or k), range(m or k))), np.int64)


def sphere_lattice(r2, centre):
    """All lattice points at squared distance r2 from centre."""
    r = math.isqrt(r2)
    pts = [
        (x, y, z)
        for x in range(-r, r + 1)
        for y in range(-r, r + 1)
        for z in [math.isqrt(max(0, r2 - x * x - y * y))]
        if x * x + y * y + z * z == r2
        for z in ({z, -z})
    ]
    return np.array(sorted(set(pts)), np.int64) + np.asarray(centre, np.int64)


def big_sphere(seed=7, k=40):
    """k cospherical lattice points on a sphere of radius ~2**18.5 at 2**19 (predicate fallback path)."""
    import random

    rng = random.Random(seed)
    while True:
        q = [rng.randrange(-800, 800) for _ in range(4)]
        N = sum(x * x for x in q)
        if 2**18 < N < 2**19:
            break
    root = math.isqrt(N) + 1
    out = set()
    while len(out) < k:
        a, b, c = (rng.randrange(-root, root + 1) for _ in range(3))
        rem = N - a * a - b * b - c * c
        if rem >= 0 and math.isqrt(rem) ** 2 == rem:
            d = math.isqrt(rem)
            out.add((a * a + b * b - c * c - d * d, 2 * (a * d + b * c), 2 * (b * d - a * c)))
    return np.array(sorted(out), np.int64) + 2**19


def _pathological():
    rng = np.random.default_rng(42)
    g8 = grid(8, 8, 1)
    two = np.concatenate([grid(6, 6, 1), grid(5, 5, 1) * [1, 1, 0] + [0, 0, 3]])
    corners = grid(2) * TOP
    interior = rng.integers(1, TOP, (60, 3))
    slab = np.unique(np.column_stack([rng.integers(0, 40, (300, 2)), rng.integers(0, 2, 300)]), axis=0)
    ang = [(x, y) for x in range(-5, 6) for y in range(-5, 6) if x * x + y * y == 25]
    cyl = np.array([(x + 5, y + 5, z) for x, y in ang for z in range(4)], np.int64)
    line = np.array([(i, 0, 0) for i in range(30)] + [(0, 1, 0), (0, 0, 1), (29, 5, 7)], np.int64)
    return {
        "cube_grid_6": grid(6),
        "grid_7x3x2": grid(7, 3, 2),
        "cospherical_lattice_r2_50": sphere_lattice(50, (8, 8, 8)),
        "sphere_plus_centre": np.concatenate([sphere_lattice(27, (6, 6, 6)), [[6, 6, 6]]]),
        "coplanar_plus_one": np.concatenate([g8, [[3, 4, 5]]]),
        "two_parallel_planes": two,
        "collinear_plus_three": line,
        "thin_slab": slab,
        "cocircular_cylinder": cyl,
        "range_limit_corners": np.unique(np.concatenate([corners, interior, [[TOP // 2] * 3]]), axis=0),
        "range_limit_cospherical": big_sphere(),
        "range_limit_grid": grid(4) * (TOP // 3),
    }


PATHOLOGICAL = _pathological()


def test_cube_has_six_tets():
    cube = grid(2)
    T, N = tetrahedralize_with_neighbors(cube)
    assert len(T) == 6
    check_triangulation(cube, T, N)
    check_empty_sphere_bruteforce(cube, T)


@pytest.mark.parametrize("k", [3, 4, 5])
def test_small_grids_bruteforce(k):
    P = grid(k)
    T, N = tetrahedralize_with_neighbors(P)
    assert len(T) == 6 * (k - 1) ** 3  # unit cubes, each split into six
    check_triangulation(P, T, N)
    check_empty_sphere_bruteforce(P, T)


@pytest.mark.parametrize("name", sorted(PATHOLOGICAL))
def test_pathological(name):
    P = PATHOLOGICAL[name]
    assert P.min() >= 0 and P.max() <= TOP and len(np.unique(P, axis=0)) == len(P)
    T, N = tetrahedralize_with_neighbors(P)
    check_triangulation(P, T, N)
    if len(P) <= 130:
        check_empty_sphere_bruteforce(P, T)
    ref = canonical_sets(T)
    rng = np.random.default_rng(len(P))
    for _ in range(5):
        perm = rng.permutation(len(P))
        assert canonical_sets(perm[tetrahedralize(P[perm])]) == ref
    # integer translations, within the range and through the facade far outside it
    ext = P.max(axis=0)
    for _ in range(2):
        shift = rng.integers(0, TOP - ext + 1)
        assert canonical_sets(tetrahedralize(P + shift)) == ref
    for shift in ([2**40, -(2**41), 7], [-3, -(2**50), 2**33]):
        assert canonical_sets(hdmesh.delaunay3d(P + np.array(shift, np.int64))) == ref


@pytest.mark.parametrize("k", [3, 4, 6, 10])
def test_grid_permutation_and_translation_invariance(k):
    P = grid(k)
    T = tetrahedralize(P)
    assert len(T) == 6 * (k - 1) ** 3
    check_triangulation(P, T, tetrahedralize_with_neighbors(P)[1])
    ref = canonical_simplices(T)
    rng = np.random.default_rng(k)
    for _ in range(20):
        perm = rng.permutation(len(P))
        inv = np.argsort(perm)
        assert np.array_equal(canonical_simplices(perm[tetrahedralize(P[perm])]), ref)
        # the facade too, on the permuted points
        assert np.array_equal(canonical_simplices(perm[hdmesh.delaunay3d(P[perm])]), ref)
        assert len(inv) == len(P)
    for _ in range(5):
        shift = rng.integers(-(2**45), 2**45, 3)
        assert np.array_equal(canonical_simplices(hdmesh.delaunay3d(P + shift)), ref)
        small = rng.integers(0, TOP - k, 3)
        assert np.array_equal(tetrahedralize(P + small), ref)


def test_output_is_canonical_and_deterministic():
    P = grid(5)
    T = tetrahedralize(P)
    assert np.array_equal(T, canonical_simplices(T))
    assert np.array_equal(T, tetrahedralize(P.copy()))


def test_points_on_a_sphere():
    P = sphere_lattice(81, (10, 10, 10))  # every point on one sphere
    T, N = tetrahedralize_with_neighbors(P)
    check_triangulation(P, T, N)
    check_empty_sphere_bruteforce(P, T)
    ref = canonical_sets(T)
    rng = np.random.default_rng(1)
    for _ in range(20):
        perm = rng.permutation(len(P))
        assert canonical_sets(perm[tetrahedralize(P[perm])]) == ref
    for _ in range(5):
        assert canonical_sets(hdmesh.delaunay3d(P + rng.integers(-(2**40), 2**40, 3))) == ref


@pytest.mark.parametrize("n,span", [(150, 6), (400, 12), (3000, 2**16)])
def test_random_sets(n, span):
    rng = np.random.default_rng(n)
    P = np.unique(rng.integers(0, span, (n, 3)), axis=0)
    T, N = tetrahedralize_with_neighbors(P)
    check_triangulation(P, T, N)
    if len(P) <= 160:
        check_empty_sphere_bruteforce(P, T)
    ref = canonical_sets(T)
    for _ in range(20 if n < 1000 else 3):
        perm = rng.permutation(len(P))
        assert canonical_sets(perm[tetrahedralize(P[perm])]) == ref
    for _ in range(5):
        assert canonical_sets(hdmesh.delaunay3d(P + rng.integers(-(2**40), 2**40, 3))) == ref


def test_random_matches_scipy_in_general_position():
    from scipy.spatial import Delaunay

    rng = np.random.default_rng(0)
    P = np.unique(rng.integers(0, 2**16, (3000, 3)), axis=0)
    T = tetrahedralize(P)
    assert canonical_sets(T) == canonical_sets(Delaunay(P.astype(float)).simplices)


def test_large_random_local_checks():
    rng = np.random.default_rng(5)
    P = np.unique(rng.integers(0, 2**MAX_EXTENT_BITS, (6000, 3)), axis=0)
    T, N = tetrahedralize_with_neighbors(P)
    check_triangulation(P, T, N)
