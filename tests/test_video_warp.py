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
