"""quantize: one uniform scale, exact range, round trip within half a step, merged points reported."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import hdmesh
from hdmesh.kernel import predicates2d as predicates
from hdmesh.errors import CoordinateRangeError, InvalidShapeError, NonFiniteError, OptionError
from hdmesh.kernel.quantization import Quantized, quantize


def test_range_uniform_scale_and_round_trip():
    rng = np.random.default_rng(0)
    p = rng.normal(size=(1000, 3)) * [10.0, 1.0, 0.1] + [5.0, -3.0, 1e6]
    q = quantize(p, 16)
    assert isinstance(q, Quantized)
    assert q.points.dtype == np.int64 and q.points.shape == p.shape
    assert q.points.min() == 0 and q.points.max() == 2**16 - 1
    # the longest axis spans the grid, the others are scaled by the same factor
    ext = q.points.max(axis=0)
    assert ext[0] == 2**16 - 1 and ext[1] < ext[0] // 3 and ext[2] < ext[0] // 30
    err = np.abs(q.to_world() - p)
    assert err.max() <= q.scale / 2 * (1 + 1e-9)
    assert not q.points.flags.writeable and not q.origin.flags.writeable


def test_shapes_preserved_by_one_scale():
    t = np.linspace(0, 2 * np.pi, 50, endpoint=False)
    circle = np.stack([np.cos(t) * 7 + 100, np.sin(t) * 7 - 4], axis=1)
    q = quantize(circle, 20)
    r = np.hypot(*(q.points - q.points.mean(axis=0)).T)
    assert r.max() - r.min() < 2  # still a circle to within rounding


def test_feeds_the_kernel():
    rng = np.random.default_rng(1)
    p = rng.random((500, 2))
    q = quantize(p, predicates.MAX_EXTENT_BITS)
    assert q.n_merged == 0
    tri = hdmesh.delaunay2d(q.points)
    assert tri.shape[1] == 3 and len(np.unique(tri)) == 500


def test_merged_points_and_unique():
    p = np.array([[0.0, 0.0], [0.01, 0.0], [1.0, 1.0], [1.0, 0.0], [0.99, 0.99]])
    q = quantize(p, 3)
    assert q.n_merged == 2  # 0.01 -> 0 and (0.99, 0.99) -> (7, 7) = (1.0, 1.0)
    u, inv = q.unique()
    assert len(u) == 3 and (u[inv] == q.points).all()
    assert inv[0] == inv[1]


def test_given_frame_and_out_of_range():
    a = quantize([[0.0, 0.0], [2.0, 2.0]], 4, origin=[0.0, 0.0], scale=0.25)
    assert a.points.tolist() == [[0, 0], [8, 8]]
    b = quantize([[1.0, 0.5]], 4, origin=a.origin, scale=a.scale)
    assert b.points.tolist() == [[4, 2]]
    with pytest.raises(CoordinateRangeError, match="row 1"):
        quantize([[0.0, 0.0], [-1.0, 0.0]], 4, origin=[0.0, 0.0], scale=0.25)
    with pytest.raises(CoordinateRangeError, match="row 0"):
        quantize([[10.0, 0.0]], 4, origin=[0.0, 0.0], scale=0.25)


def test_single_point_and_identical_points():
    q = quantize([[3.5, 3.5], [3.5, 3.5]], 8)
    assert q.points.tolist() == [[0, 0], [0, 0]] and q.scale == 1.0 and q.n_merged == 1


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        (dict(points=[[0.0, np.nan]], bits=8), NonFiniteError, "row 0"),
        (dict(points=[[0.0, 1.0], [np.inf, 0]], bits=8), NonFiniteError, "row 1"),
        (dict(points=[0.0, 1.0], bits=8), InvalidShapeError, r"shape \(n, d\)"),
        (dict(points=np.zeros((0, 2)), bits=8), InvalidShapeError, "n >= 1"),
        (dict(points=[["a", "b"]], bits=8), InvalidShapeError, "dtype"),
        (dict(points=[[0.0, 1.0]], bits=0), OptionError, "between 1 and 62"),
        (dict(points=[[0.0, 1.0]], bits=63), OptionError, "between 1 and 62"),
        (dict(points=[[0.0, 1.0]], bits=2.5), OptionError, "integer"),
        (dict(points=[[0.0, 1.0]], bits=True), OptionError, "integer"),
        (dict(points=[[0.0, 1.0]], bits=8, scale=0.0), OptionError, "positive"),
        (dict(points=[[0.0, 1.0]], bits=8, scale=-1), OptionError, "positive"),
        (dict(points=[[0.0, 1.0]], bits=8, origin=[0.0]), InvalidShapeError, r"origin must have shape \(2,\)"),
        (dict(points=[[0.0, 1.0]], bits=8, origin=[0.0, np.nan]), NonFiniteError, "origin"),
    ],
)
def test_bad_input(kwargs, error, match):
    with pytest.raises(error, match=match):
        quantize(**kwargs)


@given(
    st.lists(st.tuples(st.floats(-1e6, 1e6), st.floats(-1e6, 1e6)), min_size=1, max_size=40),
    st.integers(1, 30),
)
def test_property_in_range_and_close(pts, bits):
    p = np.array(pts)
    q = quantize(p, bits)
    assert q.points.min() >= 0 and q.points.max() <= 2**bits - 1
    assert np.abs(q.to_world() - p).max() <= q.scale / 2 + 1e-9 * max(1.0, np.abs(p).max())
    assert q.n_merged == len(p) - len(np.unique(q.points, axis=0))
