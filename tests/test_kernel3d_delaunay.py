"""The 3D Delaunay kernel (hdmesh._delaunay3d.tetrahedralize) on exact invariants."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from hdmesh._delaunay3d import tetrahedralize, tetrahedralize_with_neighbors
from tests._kernel3d_checks import (
    canonical_sets,
    check_empty_sphere_bruteforce,
    check_triangulation,
)


def grid(k, l=None, m=None):
    l = l or k
    m = m or k
    return np.array(list(itertools.product(range(k), range(l), range(m))), np.int64)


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


def test_random_matches_scipy_in_general_position():
    from scipy.spatial import Delaunay

    rng = np.random.default_rng(0)
    P = np.unique(rng.integers(0, 2**16, (3000, 3)), axis=0)
    T, N = tetrahedralize_with_neighbors(P)
    check_triangulation(P, T, N)
    assert canonical_sets(T) == canonical_sets(Delaunay(P.astype(float)).simplices)
