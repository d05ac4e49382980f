"""Every bad input of the kernel facade gets its typed error and a message naming what is wrong."""

from __future__ import annotations

import numpy as np
import pytest

from hdmesh.kernel import predicates2d as predicates
from hdmesh.kernel.api import constrained_delaunay2d, delaunay2d, delaunay3d
from hdmesh.kernel.validate import unique_points
from hdmesh.errors import (
    CoordinateRangeError,
    DegenerateInputError,
    DuplicatePointsError,
    HdmeshError,
    InvalidShapeError,
    NonFiniteError,
    NonIntegerError,
)

SQ = [[0, 0], [4, 0], [4, 4], [0, 4]]
LOOP = [[0, 1], [1, 2], [2, 3], [3, 0]]


@pytest.fixture(params=["delaunay2d", "constrained"])
def build(request):
    if request.param == "delaunay2d":
        return delaunay2d
    return lambda p: constrained_delaunay2d(p, LOOP if len(np.asarray(p)) >= 4 else [[0, 1], [1, 2], [2, 0]])


@pytest.mark.parametrize(
    "points, error, match",
    [
        ([[0, 0], [1, 0], [np.nan, 1], [0, 1]], NonFiniteError, r"points row 2 is not finite"),
        ([[0, 0], [1, 0], [1, 1], [0, np.inf]], NonFiniteError, r"points row 3 is not finite"),
        ([[0, 0], [1, 0], [1, 1.5], [0, 1]], NonIntegerError, r"points row 2 has non-integer.*hdmesh.quantize"),
        ([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 1]], InvalidShapeError, r"shape \(n, 2\).*\(4, 3\)"),
        ([0, 1, 2, 3], InvalidShapeError, r"shape \(n, 2\)"),
        (np.array([["a", "b"]] * 4), InvalidShapeError, r"dtype"),
        (np.ones((4, 2), bool), InvalidShapeError, r"dtype bool"),
        (np.ones((4, 2), complex), InvalidShapeError, r"dtype complex"),
        ([[0, 0], [1, 0], [0, 0], [0, 1]], DuplicatePointsError, r"rows 0=2.*unique_points"),
        ([[5, 5], [5, 5], [5, 5]], DuplicatePointsError, r"rows 0=1, 0=2"),
        ([[0, 0], [1, 0], [2, 0], [1, 0], [1, 1]], DuplicatePointsError, r"rows 1=3"),
        ([[0, 0], [1, 1]], DegenerateInputError, r"at least 3 points, got 2"),
        ([[0, 0], [1, 1], [2, 2], [5, 5]], DegenerateInputError, r"collinear"),
        ([[0, 0], [2**26, 0], [0, 1], [1, 1]], CoordinateRangeError, r"coordinate 0 spans 67108864.*hdmesh.quantize"),
        ([[0, 0], [0, 2**26], [1, 0], [1, 1]], CoordinateRangeError, r"coordinate 1 spans"),
        ([[-(2**62), 0], [2**62, 0], [0, 1], [1, 1]], CoordinateRangeError, r"spans"),
        (np.array([[0, 0], [2**64 - 1, 0], [0, 1], [1, 1]], dtype=np.uint64), CoordinateRangeError, r"row 1.*int64"),
        ([[0.0, 0.0], [1e19, 0.0], [0.0, 1.0], [1.0, 1.0]], CoordinateRangeError, r"row 1.*int64"),
    ],
)
def test_bad_points(build, points, error, match):
    with pytest.raises(error, match=match) as info:
        build(points)
    assert isinstance(info.value, HdmeshError) and isinstance(info.value, ValueError)
    assert "\n" not in str(info.value)


def test_duplicate_pairs_reported_and_unique_points():
    pts = np.array([[3, 3], [0, 0], [1, 0], [3, 3], [0, 1], [0, 0], [3, 3]])
    with pytest.raises(DuplicatePointsError) as info:
        delaunay2d(pts)
    assert info.value.pairs == [(0, 3), (0, 6), (1, 5)]
    u, inv = unique_points(pts)
    assert u.tolist() == [[3, 3], [0, 0], [1, 0], [0, 1]]
    assert (u[inv] == pts).all()
    tri = delaunay2d(u)
    assert len(tri) == 2


def test_range_limit_both_sides():
    lim = 2**predicates.MAX_EXTENT_BITS
    ok = np.array([[0, 0], [lim - 1, 0], [0, lim - 1], [lim - 1, lim - 1], [lim // 3, lim // 7]])
    assert len(delaunay2d(ok + 2**50)) == 4
    bad = ok.copy()
    bad[1, 0] = lim
    with pytest.raises(CoordinateRangeError):
        delaunay2d(bad)


def test_delaunay3d_validation_shared():
    with pytest.raises(InvalidShapeError, match=r"\(n, 3\)"):
        delaunay3d([[0, 0], [1, 0], [0, 1], [1, 1]])
    with pytest.raises(DegenerateInputError, match="coplanar"):
        delaunay3d([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [5, 7, 0]])
    with pytest.raises(DegenerateInputError, match="at least 4"):
        delaunay3d([[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    with pytest.raises(DuplicatePointsError):
        delaunay3d([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 0, 0]])
    with pytest.raises(NonFiniteError, match="row 1"):
        delaunay3d([[0, 0, 0], [np.nan, 0, 0], [0, 1, 0], [0, 0, 1]])
    with pytest.raises(CoordinateRangeError, match="quantize"):
        delaunay3d([[0, 0, 0], [2**40, 0, 0], [0, 1, 0], [0, 0, 1]])
