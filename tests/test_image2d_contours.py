"""Crack contours of masks: simple, disjoint, oriented, exact area; pinches, thin parts, holes."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from hdmesh.image2d.contours import block_squares, loop_signed_area2, mask_loops


def _check_loops(mask):
    loops = mask_loops(mask)
    e = block_squares(mask)
    allv = np.concatenate(loops) if loops else np.zeros((0, 2), np.int64)
    # no lattice point twice, in one loop or across loops: simple and never touching
    assert len(np.unique(allv, axis=0)) == len(allv)
    for lp in loops:
        steps = np.abs(np.roll(lp, -1, axis=0) - lp).sum(axis=1)
        assert np.all(steps == 1)  # unit steps along square sides
        assert tuple(lp[0][::-1]) == min(tuple(v[::-1]) for v in lp.tolist())  # starts at raster-first vertex
    # exact area: sum of signed areas (outer +, holes -) is the number of squares
    assert sum(loop_signed_area2(lp) for lp in loops) == 2 * int(e.sum())
    return loops


def test_rectangle_with_hole_orientation():
    m = np.zeros((12, 14), bool); m[1:11, 1:13] = True; m[5:7, 5:8] = False
    loops = _check_loops(m)
    areas = sorted(loop_signed_area2(lp) for lp in loops)
    assert len(loops) == 2 and areas[0] < 0 < areas[1]
    assert areas[1] == 2 * 9 * 11  # pixel centres 1..12 x 1..10 -> 11 x 9 squares


def test_thin_parts_dropped_and_single_pixel_empty():
    m = np.zeros((8, 8), bool); m[3, 1:7] = True
    assert mask_loops(m) == []
    m = np.zeros((8, 8), bool); m[4, 4] = True
    assert mask_loops(m) == []
    m = np.zeros((8, 8), bool); m[3:5, 3:5] = True
    (lp,) = _check_loops(m)
    assert lp.tolist() == [[3, 3], [4, 3], [4, 4], [3, 4]]


def test_pinch_is_filled_and_touching_border():
    m = np.zeros((10, 10), bool); m[0:4, 0:4] = True; m[3:7, 3:7] = True  # share pixel (3, 3) only
    e = block_squares(m)
    assert e[2, 3] or e[3, 2]
    loops = _check_loops(m)
    assert len(loops) == 1
    full = np.ones((5, 7), bool)
    (lp,) = _check_loops(full)
    assert lp[:, 0].min() == 0 and lp[:, 0].max() == 6 and lp[:, 1].max() == 4


def test_checkerboard_block_of_squares():
    # squares of E on a diagonal: every 2x2 of E is a pinch; filling keeps one simple loop
    m = np.zeros((9, 9), bool)
    for i in range(0, 7, 1):
        m[i:i + 2, i:i + 2] = True
    _check_loops(m)


@given(arrays(np.bool_, st.tuples(st.integers(2, 14), st.integers(2, 14))))
def test_random_masks(mask):
    _check_loops(mask)
