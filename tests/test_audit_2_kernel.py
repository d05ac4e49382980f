"""Audit of issue 2 (kernel bad input): cases the kernel tests did not cover.

* quantize: an extent beyond float64 (it used to return garbage silently: scale=inf, a point at
  int64 min) and a scale so small that the division overflows (it used to warn before failing);
* narrow dtypes (float16, int8 at its limits): no RuntimeWarning, the same simplices as int64;
* segments: two loops that genuinely cross (not just a point of degree 3), a pinch vertex shared
  by two loops, a loop whose points are collinear.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import hdmesh
from hdmesh.errors import CoordinateRangeError, DegenerateInputError, HdmeshError, SegmentError
from hdmesh.mesh import canonical_simplices


def test_quantize_extent_beyond_float64_is_an_error():
    with pytest.raises(CoordinateRangeError, match="float64 range"):
        hdmesh.quantize(np.array([[-1e308, 0.0], [1e308, 1.0]]), 16)


def test_quantize_overflowing_scale_is_an_error_without_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(CoordinateRangeError, match=r"row 1 .*outside the 16-bit grid"):
            hdmesh.quantize(np.array([[0.0, 0.0], [1.0, 1.0]]), 16, scale=1e-320)
        with pytest.raises(CoordinateRangeError, match="float64 range|outside the 16-bit grid"):
            hdmesh.quantize(np.array([[1e308, 0.0], [1e308, 1.0]]), 16, origin=[-1e308, 0.0])


def test_quantize_huge_but_finite_extent_still_works():
    q = hdmesh.quantize(np.array([[0.0, 0.0], [1e300, 1.0]]), 16)
    assert q.points.tolist() == [[0, 0], [65535, 0]] and np.isfinite(q.scale)


@pytest.mark.parametrize("dtype", [np.float16, np.float32, np.int8, np.int16, np.uint8])
def test_narrow_dtypes_no_warning_same_result(dtype):
    info = np.iinfo(dtype) if np.dtype(dtype).kind in "iu" else None
    lo, hi = (int(info.min), int(info.max)) if info is not None else (-128, 127)
    pts = np.array([[lo, lo], [hi, lo], [hi, hi], [lo, hi], [lo + 1, lo + 2], [hi - 3, lo + 5]], np.int64)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = hdmesh.delaunay2d(pts.astype(dtype))
    assert np.array_equal(canonical_simplices(got), canonical_simplices(hdmesh.delaunay2d(pts)))


def test_int8_extremes_3d_same_result():
    pts = np.array([[-128, -128, -128], [127, -128, -128], [-128, 127, -128], [-128, -128, 127], [127, 127, 127],
                    [0, 3, -5]])
    got = hdmesh.delaunay3d(pts.astype(np.int8))
    assert np.array_equal(canonical_simplices(got), canonical_simplices(hdmesh.delaunay3d(pts)))


SQ = [[0, 0], [4, 0], [4, 4], [0, 4]]


def test_two_loops_that_cross():
    pts = np.array(SQ + [[2, 2], [6, 2], [6, 6], [2, 6]])
    segs = np.array([[0, 1], [1, 2], [2, 3], [3, 0], [4, 5], [5, 6], [6, 7], [7, 4]])
    with pytest.raises(SegmentError, match=r"segments row \d+ = \[\d+, \d+\] crosses segments row"):
        hdmesh.constrained_delaunay2d(pts, segs)


def test_self_crossing_loop():
    pts = np.array([[0, 0], [4, 0], [0, 4], [4, 4]])  # 0-1-2-3 is a figure eight (bow tie)
    segs = np.array([[0, 1], [1, 2], [2, 3], [3, 0]])
    with pytest.raises(SegmentError, match="crosses"):
        hdmesh.constrained_delaunay2d(pts, segs)


def test_pinch_vertex_shared_by_two_loops_is_named():
    pts = np.array([[0, 0], [2, 0], [1, 1], [2, 2], [0, 2]])
    segs = np.array([[0, 1], [1, 2], [2, 0], [2, 3], [3, 4], [4, 2]])
    with pytest.raises(SegmentError, match="point 2 is an end of 4 segment"):
        hdmesh.constrained_delaunay2d(pts, segs)


def test_collinear_loop_is_degenerate():
    with pytest.raises(DegenerateInputError, match="collinear"):
        hdmesh.constrained_delaunay2d(np.array([[0, 0], [1, 0], [2, 0]]), np.array([[0, 1], [1, 2], [2, 0]]))


@pytest.mark.parametrize("segments", [np.array([[0, 1], [1, 2], [2, 3], [3, 2**64 - 1]], np.uint64),
                                      np.array([[0, 1], [1, 0]], bool),
                                      np.array([[0, 1], [1, 2], [2, 3], [3, np.nan]])])
def test_odd_segment_arrays_are_typed_errors(segments):
    with pytest.raises(SegmentError, match="segments"):
        hdmesh.constrained_delaunay2d(np.array(SQ), segments)


def test_float_segments_holding_integers_are_accepted():
    t = hdmesh.constrained_delaunay2d(np.array(SQ), np.array([[0, 1], [1, 2], [2, 3], [3, 0]], float))
    assert len(t) == 2


@pytest.mark.parametrize("build,pts", [(hdmesh.delaunay2d, [[0, 0], [2.0**63, 0], [0, 1]]),
                                       (hdmesh.delaunay3d, [[0, 0, 0], [1e30, 0, 0], [0, 1, 0], [0, 0, 1]])])
def test_float_beyond_int64_names_the_row(build, pts):
    with pytest.raises(CoordinateRangeError, match="row 1 is beyond the int64 range"):
        build(np.array(pts))


def test_all_errors_are_hdmesh_errors():
    for cls in (CoordinateRangeError, DegenerateInputError, SegmentError):
        assert issubclass(cls, HdmeshError)
