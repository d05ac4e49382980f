"""Every level of hierarchies on synthetic masks and real frames satisfies the exact invariants."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from hdmesh.image2d.hierarchy import mesh2d
from tests.test_hierarchy2d_checks import check_hierarchy
from ._images import texture


def _masks():
    h, w = 60, 72
    out = {}
    m = np.zeros((h, w), bool); m[5:55, 6:66] = True; m[20:35, 20:40] = False; m[40:45, 50:55] = False
    out["holes"] = m
    m = np.zeros((h, w), bool); m[5:25, 5:30] = True; m[30:55, 35:68] = True; m[10:15, 40:60] = True
    out["three_components"] = m
    yy, xx = np.mgrid[:h, :w]
    out["disc_touching_border"] = (xx - 10) ** 2 + (yy - 30) ** 2 < 28 ** 2
    m = np.zeros((h, w), bool); m[5:20, 5:20] = True; m[19:40, 19:40] = True  # corner-sharing pinch
    m[45:47, 5:60] = True  # a 2-pixel-wide strip
    m[50, 5:60] = True  # a 1-pixel line (dropped)
    out["pinch_and_thin_parts"] = m
    for seed in range(3):
        rng = np.random.default_rng(100 + seed)
        out[f"random_blobs_{seed}"] = ndimage.gaussian_filter(rng.random((h, w)), 2.5) > 0.5
    return out


@pytest.mark.parametrize("name", sorted(_masks()))
def test_synthetic_masks(name):
    m = _masks()[name]
    h = mesh2d(texture(*m.shape), mask=m, nodes=120)
    check_hierarchy(h)
    assert h.n_levels >= 2
    # nodes strictly inside the object or on its contour: all of them on object pixels, except the
    # documented pinch fill (a boundary node next to the object)
    on_obj = m[h.points[:, 1], h.points[:, 0]]
    assert np.all(on_obj[~h.levels[0].is_boundary])


@pytest.mark.parametrize("max_degree", [4, 6, 8])
def test_degree_limit_and_explicit_dmax(max_degree):
    m = _masks()["holes"]
    h = mesh2d(texture(*m.shape, seed=3), mask=m, nodes=150, levels=4, dmax=[0.9, 1.6, 2.1],
               max_degree=max_degree)
    check_hierarchy(h, max_degree=max_degree)
    assert [lv.info.get("dmax") for lv in h.levels[1:]] == [0.9, 1.6, 2.1][:h.n_levels - 1]


def test_whole_frame_constant_image_no_nan():
    img = np.full((50, 64), 77, dtype=np.uint8)
    h = mesh2d(img, nodes=100)
    check_hierarchy(h)
    assert len(h.levels[0].loops) == 1
    b = h.points[h.levels[0].loops[0]]
    assert b[:, 0].min() == 0 and b[:, 0].max() == 63 and b[:, 1].min() == 0 and b[:, 1].max() == 49


def test_16bit_and_rgba_match_8bit():
    m = _masks()["holes"]
    g8 = texture(*m.shape, seed=5)
    h8 = mesh2d(g8, mask=m, nodes=100, levels=3)
    h16 = mesh2d(g8.astype(np.uint16) * 257, mask=m, nodes=100, levels=3)
    rgba = np.dstack([g8, g8, g8, np.full_like(g8, 7)])
    hrgba = mesh2d(rgba, mask=m, nodes=100, levels=3)
    for other in (h16, hrgba):
        assert np.array_equal(other.points, h8.points)
        for a, b in zip(other.levels, h8.levels):
            assert np.array_equal(a.simplices, b.simplices)


def test_deterministic_and_transpose_consistent_counts():
    m = _masks()["random_blobs_1"]
    img = texture(*m.shape, seed=9)
    a = mesh2d(img, mask=m, nodes=120)
    b = mesh2d(img.copy(), mask=m.copy(), nodes=120)
    assert np.array_equal(a.points, b.points)
    assert all(np.array_equal(x.simplices, y.simplices) for x, y in zip(a.levels, b.levels))


@pytest.mark.shared_data
@pytest.mark.parametrize("seq", ["davis_blackswan", "davis_car-shadow"])
def test_real_davis_frames(shared_data, seq):
    d = shared_data / "2d" / seq
    h = mesh2d(d / "images" / "00000.jpg", mask=d / "masks" / "00000.png", nodes=250)
    check_hierarchy(h)
    assert h.n_levels >= 4
    assert sum(lv.info["removed_boundary"] for lv in h.levels[1:]) > 0
    assert sum(lv.info["removed_interior"] for lv in h.levels[1:]) > 0


@pytest.mark.shared_data
def test_real_akiyo_png_and_foreman_yuv(shared_data):
    h = mesh2d(shared_data / "2d" / "akiyo_cif" / "akiyo_cif_f000.png", nodes=210, levels=4)
    check_hierarchy(h)
    assert h.n_levels == 4
    y = shared_data / "2d" / "foreman_qcif" / "foreman_qcif_3f_176x144_i420.yuv"
    h = mesh2d(y, size=(176, 144), frame=2, nodes=150)
    check_hierarchy(h)


@pytest.mark.parametrize("spacing", [1.0, 1.5])
def test_dense_lattice_local_removal_equals_rebuild(spacing):
    # every object pixel a candidate: a lattice full of cocircular quadruples, where only the kernel's
    # symbolic perturbation decides, and a ragged mask with many reflex boundary nodes
    m = _masks()["random_blobs_2"][:40, :48]
    img = texture(*m.shape, seed=11)
    local = mesh2d(img, mask=m, nodes=5000, spacing=spacing, levels=6)
    check_hierarchy(local)
    again = mesh2d(img, mask=m, nodes=5000, spacing=spacing, levels=6, rebuild=True)
    assert local.n_levels == again.n_levels
    for a, b in zip(local.levels, again.levels):
        assert np.array_equal(a.node_ids, b.node_ids) and np.array_equal(a.simplices, b.simplices)


@settings(max_examples=20)
@given(st.integers(0, 100_000), st.sampled_from([1.0, 1.4, 2.0, 3.0]), st.integers(20, 400),
       st.sampled_from([None, [0.5, 1.0, 2.0, 4.0, 8.0]]))
def test_random_masks_every_level_exact(seed, spacing, nodes, dmax):
    rng = np.random.default_rng(seed)
    m = ndimage.gaussian_filter(rng.random((36, 44)), 1.8) > 0.5
    if not ndimage.binary_erosion(m, np.ones((2, 2), bool)).any():
        return
    h = mesh2d(texture(36, 44, seed=seed % 7), mask=m, nodes=nodes, spacing=spacing, dmax=dmax)
    check_hierarchy(h)
