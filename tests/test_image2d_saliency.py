"""SUSAN and gradient: hand-computed cases, constant images, non-maximum suppression."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hdmesh.errors import OptionError
from hdmesh.image2d.saliency import (N_MAX, SUSAN_OFFSETS, gradient, node_cost, susan_corners, susan_response,
                                     susan_usan)


def test_mask_is_the_37_pixel_disc():
    assert N_MAX == 37
    rows = {}
    for dy, dx in SUSAN_OFFSETS.tolist():
        rows.setdefault(dy, []).append(dx)
    assert [len(rows[d]) for d in sorted(rows)] == [3, 5, 7, 7, 7, 5, 3]
    assert all(dx * dx + dy * dy <= 3.5 ** 2 for dy, dx in SUSAN_OFFSETS.tolist())


def test_hand_computed_quadrant_corner():
    # bright quadrant rows >= 4, cols >= 4; contrast 200 >> t, so c is 1 (same) or 0 (other) up to e^-15625
    img = np.zeros((11, 11)); img[4:, 4:] = 200.0
    n = susan_usan(img, t=20)
    # nucleus at the corner (4, 4): mask pixels with dy >= 0 and dx >= 0 -> 4 + 4 + 3 + 2 = 13
    assert n[4, 4] == pytest.approx(13.0)
    # nucleus (4, 5) on the top edge: offsets dy >= 0 and dx >= -1:
    # dy=0: dx -1..3 (5), dy=1: -1..3 (5), dy=2: -1..2 (4), dy=3: -1..1 (3) -> 17
    assert n[4, 5] == pytest.approx(17.0)
    # nucleus just outside the corner (3, 3): only the quadrant pixels are dissimilar:
    # dissimilar offsets dy >= 1, dx >= 1: dy=1: 1..3 (3), dy=2: 1..2 (2), dy=3: 1 (1) -> 6; n = 37 - 6
    assert n[3, 3] == pytest.approx(31.0)
    r = susan_response(img, t=20, geometric=0.5)
    assert r[4, 4] == pytest.approx(18.5 - 13.0)
    assert r[4, 5] == pytest.approx(18.5 - 17.0)
    assert r[3, 3] == 0.0 and r[0, 0] == 0.0
    np.testing.assert_array_equal(susan_corners(r), [[4, 4]])


def test_hand_computed_soft_difference():
    # one pixel differing by exactly t: c = exp(-1) for it, 1 for the 36 others
    img = np.full((9, 9), 100.0)
    img[4, 6] = 120.0  # offset (0, +2) from the centre (4, 4)
    n = susan_usan(img, t=20.0)
    assert n[4, 4] == pytest.approx(36 + math.exp(-1), rel=1e-15)
    # float path (non-integer intensities) gives the same value
    n2 = susan_usan(img + 0.5, t=20.0)
    assert n2[4, 4] == pytest.approx(36 + math.exp(-1), rel=1e-12)


def test_constant_image_has_no_response_and_no_nan():
    img = np.full((20, 30), 123.0)
    r = susan_response(img)
    assert np.all(r == 0) and not np.isnan(r).any()
    c = node_cost(img)
    assert np.all(c == 0)
    assert len(susan_corners(r)) == 0


def test_gradient_scale_and_cost():
    img = np.tile(np.arange(6, dtype=np.float64) * 51.0, (4, 1))  # 0..255 ramp along x
    gx, gy = gradient(img)
    np.testing.assert_allclose(gx, 0.2)
    np.testing.assert_allclose(gy, 0.0)
    np.testing.assert_allclose(node_cost(img), 0.04 + susan_response(img) / 18.5)


def test_nms_plateau_and_order():
    r = np.zeros((10, 10))
    r[2, 2] = r[2, 3] = 5.0  # plateau: first in raster order wins
    r[7, 7] = 9.0
    np.testing.assert_array_equal(susan_corners(r, min_distance=2), [[7, 7], [2, 2]])


def test_bad_thresholds():
    with pytest.raises(OptionError):
        susan_usan(np.zeros((5, 5)), t=0)
    with pytest.raises(OptionError):
        susan_response(np.zeros((5, 5)), geometric=1.5)


def test_window_extreme_matches_scipy():
    from scipy import ndimage

    from hdmesh.image2d.saliency import _window_extreme

    rng = np.random.default_rng(4)
    a = rng.integers(0, 5, (13, 17)).astype(np.float64)
    for d in (1, 2, 3):
        np.testing.assert_array_equal(_window_extreme(a, d, 0.0, np.max),
                                      ndimage.maximum_filter(a, size=2 * d + 1, mode="constant", cval=0.0))
        np.testing.assert_array_equal(_window_extreme(a, d, 99.0, np.min),
                                      ndimage.minimum_filter(a, size=2 * d + 1, mode="constant", cval=99.0))
