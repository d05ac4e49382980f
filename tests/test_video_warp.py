"""Warping and PSNR: exact on tiny known cases; the estimators on known motion."""

from __future__ import annotations

import numpy as np
import pytest

from hdmesh.video import motion
from hdmesh.video.warp import PSNR_CAP, coverage, fit_affine, psnr, warp_affine, warp_mesh
from tests._video_util import affine_frames, rotation_affines, textured

SQ = np.array([[0.0, 0.0], [31.0, 0.0], [0.0, 23.0], [31.0, 23.0]])
TRIS = np.array([[0, 2, 1], [1, 2, 3]])


def test_identity_warp_is_exact():
    ref = textured(32, 24)
    pred, cov = warp_mesh(ref, SQ, SQ, TRIS)
    assert cov.all()
    assert np.allclose(pred, ref)
    assert psnr(pred, ref) == PSNR_CAP


def test_integer_translation_warp():
    ref = textured(32, 24)
    pred, cov = warp_mesh(ref, SQ, SQ + [2.0, 1.0], TRIS)
    ys, xs = np.nonzero(cov)
    assert np.allclose(pred[ys, xs], ref[ys - 1, xs - 2])


def test_affine_fit_and_warp_agree_with_mesh_warp():
    rng = np.random.default_rng(0)
    a = np.array([[1.01, -0.02, 1.5], [0.015, 0.99, -0.75]])
    dst = rng.uniform(0, 30, size=(12, 2))
    src = dst @ a[:, :2].T + a[:, 2]
    assert np.allclose(fit_affine(src, dst), a)
    ref = textured(32, 24)
    corners = SQ @ a[:, :2].T + a[:, 2]
    pred_mesh, cov = warp_mesh(ref, corners, SQ, TRIS)
    pred_aff = warp_affine(ref, a)
    inner = cov.copy()
    inner[[0, -1], :] = False
    inner[:, [0, -1]] = False
    assert np.allclose(pred_mesh[inner], pred_aff[inner], atol=1e-6)


def test_extension_beyond_the_mesh_uses_the_nearest_triangle():
    ref = textured(32, 24)
    inner = SQ * 0.5 + 4.0
    want = np.ones((24, 32), dtype=bool)
    pred, cov = warp_mesh(ref, inner, inner + [1.0, 0.0], TRIS, extend=want)
    assert not cov.all()
    ys, xs = np.nonzero(~cov)
    ok = xs >= 1
    # the translation extended: outside pixels also come from one pixel to the left
    assert np.allclose(pred[ys[ok], xs[ok]], ref[ys[ok], xs[ok] - 1])


def test_coverage_and_psnr_basics():
    assert coverage(SQ, TRIS, (24, 32)).all()
    assert psnr(np.zeros(4), np.full(4, 255.0)) == 0.0
    assert np.isnan(psnr(np.zeros(4), np.zeros(4), np.zeros(4, bool)))
    assert psnr(np.zeros(4), np.full(4, 1.0)) == pytest.approx(10 * np.log10(255.0**2))


@pytest.mark.parametrize("method", ["lk", "block", "ilk"])
def test_estimators_on_known_affine_motion(method):
    w, h = 96, 80
    aff = rotation_affines(2, w, h, deg=1.0, shift=(2.5, -1.5))
    frames = affine_frames(textured(w, h, seed=2), aff)
    rng = np.random.default_rng(1)
    pts = rng.uniform(20, 60, size=(40, 2))
    truth = pts @ aff[1][:, :2].T + aff[1][:, 2] - pts
    flow, ok = motion.estimate(frames[0], frames[1], pts, method=method)
    err = np.linalg.norm(flow - truth, axis=1)
    limit = {"lk": 0.15, "ilk": 0.2, "block": 0.6}[method]
    assert np.median(err[ok]) < limit, np.median(err[ok])
    assert ok.mean() > 0.9


def _warp_reference(ref, src, dst, tris, extend):
    """The warp as first written (issue 16 keeps its results): barycentric_fill of the source positions
    into an (H, W, 2) image, bilinear samples there, and the extension by a whole-frame distance transform."""
    from scipy import ndimage

    from hdmesh.geometry.raster2d import barycentric_fill
    from hdmesh.video.warp import _bilin, _extend

    h, w = ref.shape
    out = ref.astype(np.float64).copy()
    covered = np.zeros((h, w), dtype=bool)
    owner = np.full((h, w), -1, dtype=np.int64)
    coords = np.zeros((h, w, 2))
    barycentric_fill(dst, tris, src, coords, covered, owner)
    ys, xs = np.nonzero(covered)
    out[ys, xs] = [_bilin.py_func(ref, coords[y, x, 0], coords[y, x, 1]) for y, x in zip(ys, xs)]
    todo = extend & ~covered
    if todo.any() and covered.any():
        _, (iy, ix) = ndimage.distance_transform_edt(~covered, return_indices=True)
        ys, xs = np.nonzero(todo)
        _extend(ref, src, dst, tris, owner[iy[ys, xs], ix[ys, xs]], ys.astype(np.int64), xs.astype(np.int64), out)
    return out, covered


@pytest.mark.parametrize("seed", range(6))
def test_warp_equals_the_reference_warp_exactly(seed):
    """The fused kernel and the nearest-pixel search give the first version's bytes."""
    from tests._video_util import kernel_hierarchy

    rng = np.random.default_rng(seed)
    w, h = 80, 64
    hier = kernel_hierarchy(w, h, step=12, margin=6 + seed, levels=3, seed=seed)
    ref = textured(w, h, seed=seed)
    src = hier.points.astype(np.float64)
    dst = src + rng.normal(0, 0.8, size=src.shape)
    yy, xx = np.mgrid[0:h, 0:w]
    region = ((xx - w / 2) ** 2 / (0.47 * w) ** 2 + (yy - h / 2) ** 2 / (0.47 * h) ** 2) < 1
    for lv in hier.levels:
        got, cov = warp_mesh(ref, src, dst, lv.simplices, extend=region)
        want, wcov = _warp_reference(ref, src, dst, np.ascontiguousarray(lv.simplices, dtype=np.int64), region)
        assert np.array_equal(cov, wcov)
        assert np.array_equal(got, want)
        assert (region & ~cov).any()  # the extension beyond the mesh is exercised


def test_nearest_covered_pixel_equals_the_whole_frame_transform():
    """Random patterns with many equidistant candidates: the same pick as the whole-frame transform."""
    from scipy import ndimage

    from hdmesh.video.warp import _nearest_covered

    rng = np.random.default_rng(3)
    checked = 0
    for trial in range(400):
        h, w = (int(v) for v in rng.integers(8, 70, 2))
        covered = rng.random((h, w)) < rng.choice([0.005, 0.05, 0.4])
        if trial % 2:  # a blob with a thin uncovered band around it, as the coarse levels leave
            yy, xx = np.mgrid[0:h, 0:w]
            covered = ((yy - h / 2) ** 2 / (0.35 * h) ** 2 + (xx - w / 2) ** 2 / (0.35 * w) ** 2) < 1
        if not covered.any() or covered.all():
            continue
        todo = ~covered & (rng.random((h, w)) < rng.choice([0.01, 0.2, 1.0]))
        if not todo.any():
            continue
        _, (iy, ix) = ndimage.distance_transform_edt(~covered, return_indices=True)
        ys, xs = np.nonzero(todo)
        gy, gx = _nearest_covered(covered, ys, xs)
        assert np.array_equal(gy, iy[ys, xs]) and np.array_equal(gx, ix[ys, xs])
        checked += len(ys)
    assert checked > 10000
