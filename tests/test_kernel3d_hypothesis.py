"""Hypothesis property tests of the 3D kernel (deterministic profile from conftest).

Small integer boxes make degenerate inputs (coplanar, cospherical,
collinear subsets) the common case; a wide box exercises the range limit.
"""

from __future__ import annotations

import numpy as np
from hypothesis import assume, given
from hypothesis import strategies as st

import hdmesh
from hdmesh.kernel.tetrahedralize import tetrahedralize, tetrahedralize_with_neighbors
from hdmesh.kernel.predicates3d import MAX_EXTENT_BITS, insphere_sos, orient3d
from tests._kernel3d_checks import canonical_sets, check_empty_sphere_bruteforce, check_triangulation


def _not_coplanar(P):
    if len(P) < 4:
        return False
    d = P[1:] - P[0]
    return np.linalg.matrix_rank(d.astype(np.float64)) == 3


def point_sets(hi, max_size):
    return (
        st.lists(st.tuples(*[st.integers(0, hi)] * 3), min_size=4, max_size=max_size, unique=True)
        .map(lambda pts: np.array(pts, np.int64))
        .filter(_not_coplanar)
    )


@given(point_sets(4, 40), st.randoms(use_true_random=False))
def test_small_box_invariants(P, rnd):
    T, N = tetrahedralize_with_neighbors(P)
    check_triangulation(P, T, N)
    check_empty_sphere_bruteforce(P, T)
    perm = np.array(rnd.sample(range(len(P)), len(P)))
    assert canonical_sets(perm[tetrahedralize(P[perm])]) == canonical_sets(T)


@given(point_sets(2**MAX_EXTENT_BITS - 1, 25), st.tuples(*[st.integers(-(2**40), 2**40)] * 3))
def test_wide_box_invariants_and_translation(P, shift):
    T, N = tetrahedralize_with_neighbors(P)
    check_triangulation(P, T, N)
    check_empty_sphere_bruteforce(P, T)
    assert canonical_sets(hdmesh.delaunay3d(P + np.array(shift, np.int64))) == canonical_sets(T)


@given(
    st.lists(st.tuples(st.integers(0, 6), st.integers(0, 6)), min_size=3, max_size=30, unique=True),
    st.tuples(st.integers(0, 6), st.integers(0, 6), st.integers(1, 5)),
)
def test_planar_grid_plus_apex(plane, apex):
    """Coplanar points plus one: every planar point stays a vertex, no flat tet."""
    P = np.array([(x, y, 0) for x, y in plane] + [apex], np.int64)
    assume(_not_coplanar(P))
    T, N = tetrahedralize_with_neighbors(P)
    check_triangulation(P, T, N)
    check_empty_sphere_bruteforce(P, T)


@given(point_sets(3, 12))
def test_sos_is_antisymmetric_in_orientation(P):
    """Swapping two tet vertices flips orient3d; insphere_sos on the
    positively oriented ordering is independent of which even ordering is used."""
    a, b, c, d = 0, 1, 2, 3
    o = orient3d(P, a, b, c, d)
    assume(o != 0)
    if o < 0:
        a, b = b, a
    for e in range(4, len(P)):
        s = insphere_sos(P, a, b, c, d, e)
        assert s in (-1, 1)
        assert insphere_sos(P, b, a, d, c, e) == s
        assert insphere_sos(P, c, d, a, b, e) == s
