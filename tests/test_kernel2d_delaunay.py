"""2D Delaunay: exact empty-circle property, canonical output, pathological inputs."""

from __future__ import annotations


import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import hdmesh
from hdmesh.kernel.api import delaunay2d
from hdmesh.mesh import canonical_simplices

from ._kernel2d_checks import lattice_circle
from . import _kernel2d_oracle as orc
from ._kernel2d_checks import check_triangulation


def grid(nx, ny, step=1, origin=(0, 0)):
    return np.array([[origin[0] + step * x, origin[1] + step * y] for x in range(nx) for y in range(ny)], dtype=np.int64)


def random_unique(n, hi, seed):
    rng = np.random.default_rng(seed)
    p = rng.integers(0, hi, size=(n * 2, 2))
    _, idx = np.unique(p, axis=0, return_index=True)
    return p[np.sort(idx)][:n]


PATHOLOGICAL = {
    "three_points": np.array([[0, 0], [5, 0], [0, 3]]),
    "square": np.array([[0, 0], [1, 0], [1, 1], [0, 1]]),
    "grid_7x5": grid(7, 5),
    "circle_900": lattice_circle(5525),  # 900 cocircular lattice points
    "circle_plus_centre": np.vstack([lattice_circle(325), [[0, 0]]]),
    "collinear_plus_one": np.vstack([np.stack([np.arange(50), np.zeros(50, int)], 1), [[20, 1]]]),
    "collinear_plus_two_sides": np.vstack([np.stack([np.arange(30), np.arange(30)], 1), [[3, 10], [20, 2]]]),
    "huge_coordinates": grid(6, 6, step=1000, origin=(2**62, -(2**62))),
    "near_range_limit": np.array([[0, 0], [2**26 - 1, 0], [2**26 - 1, 2**26 - 1], [0, 2**26 - 1], [2**25, 2**25], [1, 2**26 - 2]]),
    "hull_collinear_sides": np.vstack([grid(10, 10)[[i for i in range(100) if i % 10 in (0, 9) or i // 10 in (0, 9)]], [[4, 5]]]),
    "two_clusters": np.vstack([grid(4, 4), grid(4, 4, origin=(10**6, 10**6 + 3))]),
    "thin_sliver": np.array([[0, 0], [10**7, 1], [2 * 10**7, 3], [3 * 10**7, 6], [5, 2]]),
}


@pytest.mark.parametrize("name", sorted(PATHOLOGICAL))
def test_pathological(name):
    pts = PATHOLOGICAL[name]
    tri = delaunay2d(pts)
    check_triangulation(pts, tri, brute=len(pts) <= 120)
    # canonical under a permutation and a translation
    rng = np.random.default_rng(1)
    perm = rng.permutation(len(pts))
    shift = np.array([-(2**40) + 7, 3], dtype=np.int64) if name != "huge_coordinates" else np.array([-5, 11])
    tri2 = delaunay2d(pts[perm] + shift)
    assert orc.triangle_set(pts, perm[tri2]) == orc.triangle_set(pts, tri)


def test_square_diagonal_is_the_tie_break():
    # corners (0,0) < (0,1) < (1,0) < (1,1): the smallest point (0,0) has the largest lift perturbation,
    # so (0,0) is "outside" the circle of the other three and the diagonal (0,1)-(1,0) is chosen
    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]])
    assert canonical_simplices(delaunay2d(sq)).tolist() == [[0, 1, 3], [1, 2, 3]]


@pytest.mark.parametrize("n", [3, 4, 5, 8, 13, 30, 60])
@pytest.mark.parametrize("hi", [4, 12, 1000])
def test_brute_force_small_random(n, hi):
    for seed in range(3):
        pts = random_unique(n, hi, seed + 100 * n)
        d = pts - pts[0]
        if len(pts) < 3 or not np.any(d[:, 0] * d[1, 1] - d[:, 1] * d[1, 0]):
            continue
        check_triangulation(pts, delaunay2d(pts), brute=True)


def test_brute_force_small_grids():
    for nx in range(2, 9):
        for ny in range(2, 6):
            pts = grid(nx, ny)
            check_triangulation(pts, delaunay2d(pts), brute=True)


def test_grid_100x100_permutations_and_translations():
    pts = grid(100, 100)
    tri = delaunay2d(pts)
    check_triangulation(pts, tri)
    ref = orc.triangle_set(pts, tri)
    rng = np.random.default_rng(2)
    for k in range(20):
        perm = rng.permutation(len(pts))
        assert orc.triangle_set(pts[perm], delaunay2d(pts[perm])) == ref, k
    for shift in ([2**40, -(2**40)], [-3, 7], [12345, 99], [2**62, 2**61], [-(2**62), 1]):
        shift = np.array(shift, dtype=np.int64)
        q = pts + shift
        assert orc.triangle_set(q - shift, delaunay2d(q)) == ref, shift


@pytest.mark.parametrize(
    "pts",
    [lattice_circle(5525), random_unique(3000, 200, 1), grid(30, 20, step=3), random_unique(2000, 10**7, 9)],
    ids=["circle_900", "random_dense", "grid_30x20", "random_sparse"],
)
def test_canonical_20_permutations_5_translations(pts):
    ref = orc.triangle_set(pts, delaunay2d(pts))
    rng = np.random.default_rng(3)
    for _ in range(20):
        perm = rng.permutation(len(pts))
        assert orc.triangle_set(pts[perm], delaunay2d(pts[perm])) == ref
    for shift in ([2**40, 2**40 + 1], [-1, 0], [7, -(2**50)], [2**62, 0], [-(2**33), 5]):
        shift = np.array(shift, dtype=np.int64)
        assert orc.triangle_set(pts + shift - shift, delaunay2d(pts + shift)) == ref


def test_large_random_local_delaunay_and_coverage():
    pts = random_unique(20000, 2**26, 4)
    check_triangulation(pts, delaunay2d(pts))
    pts = random_unique(20000, 300, 5)  # dense: many cocircular quadruples
    check_triangulation(pts, delaunay2d(pts))


def test_input_dtypes_and_public_name():
    pts = grid(5, 4)
    ref = orc.triangle_set(pts, delaunay2d(pts))
    for dt in (np.int8, np.int16, np.int32, np.uint8, np.uint64, np.float32, np.float64):
        out = hdmesh.delaunay2d(pts.astype(dt))
        assert out.dtype == np.int64 and out.shape[1] == 3
        assert orc.triangle_set(pts, out) == ref
    assert orc.triangle_set(pts, delaunay2d(pts.tolist())) == ref


def test_deterministic_bytes():
    pts = random_unique(5000, 1000, 8)
    assert delaunay2d(pts).tobytes() == delaunay2d(pts.copy()).tobytes()


@given(
    st.lists(st.tuples(st.integers(0, 6), st.integers(0, 6)), min_size=3, max_size=30, unique=True),
    st.integers(0, 2**32),
    st.tuples(st.integers(-(2**45), 2**45), st.integers(-(2**45), 2**45)),
)
def test_property_small_degenerate_sets(pts, seed, shift):
    pts = np.array(pts, dtype=np.int64)
    if np.all((pts[:, 0] - pts[0, 0]) * (pts[1, 1] - pts[0, 1]) == (pts[:, 1] - pts[0, 1]) * (pts[1, 0] - pts[0, 0])):
        return  # all collinear: covered by the validation tests
    tri = delaunay2d(pts)
    check_triangulation(pts, tri, brute=True)
    perm = np.random.default_rng(seed).permutation(len(pts))
    q = pts[perm] + np.array(shift)
    assert orc.triangle_set(q - np.array(shift), delaunay2d(q)) == orc.triangle_set(pts, tri)


@given(st.lists(st.tuples(st.integers(0, 2**26 - 1), st.integers(0, 2**26 - 1)), min_size=3, max_size=60, unique=True))
def test_property_full_range(pts):
    pts = np.array(pts, dtype=np.int64)
    d = pts - pts[0]
    if not np.any(d[:, 0] * d[1, 1] - d[:, 1] * d[1, 0]):
        return
    check_triangulation(pts, delaunay2d(pts), brute=True)
