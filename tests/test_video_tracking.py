"""Tracking: no fold-over ever, fixed topology, known affine motion followed, prediction beats zero motion."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, strategies as st

from hdmesh.video import track
from hdmesh.video.tracking import (QUARTER, correct_fold_overs, new_nodes_per_level, orientations,
                                   predict_from_coarser)
from tests._video_util import affine_frames, kernel_hierarchy, rotation_affines, textured

W, H = 160, 128


@pytest.fixture(scope="module")
def affine_case():
    img = textured(W, H, seed=1)
    aff = rotation_affines(5, W, H)
    frames = affine_frames(img, aff)
    h = kernel_hierarchy(W, H, step=14, margin=20, levels=3)
    return frames, aff, h, track(frames, hierarchy=h)


def _all_ccw(tr):
    for t in range(tr.n_frames):
        for lv in tr.hierarchy.levels:
            if not np.all(orientations(tr.qpositions[t], lv.simplices) > 0):
                return False
    return True


def test_known_affine_motion_is_followed(affine_case):
    frames, aff, h, tr = affine_case
    p0 = h.points.astype(np.float64)
    for t in range(1, len(frames)):
        truth = p0 @ aff[t][:, :2].T + aff[t][:, 2]
        err = np.linalg.norm(tr.positions[t] - truth, axis=1)
        assert np.median(err) < 0.25, (t, np.median(err))
        assert np.percentile(err, 95) < 0.6, (t, np.percentile(err, 95))


def test_prediction_beats_zero_motion_clearly(affine_case):
    _, _, _, tr = affine_case
    assert tr.psnr.shape == (4, 3)
    assert np.all(tr.psnr[:, 0] > tr.psnr_zero_motion + 8.0), (tr.psnr[:, 0], tr.psnr_zero_motion)
    # coarser meshes are coarser approximations, still far above zero motion
    assert np.all(tr.psnr[:, -1] > tr.psnr_zero_motion + 5.0)


def test_no_fold_over_and_topology_kept(affine_case):
    _, _, h, tr = affine_case
    assert _all_ccw(tr)
    assert tr.hierarchy is h  # one topology for the whole sequence
    assert tr.qpositions.shape == (5, len(h.points), 2)
    assert np.array_equal(tr.qpositions[0], QUARTER * h.points)
    assert np.array_equal(tr.positions, tr.qpositions / 4.0)


def test_fold_overs_are_corrected_under_chaotic_motion():
    # independent noise frames: the estimator returns nonsense, which would fold many triangles
    rng = np.random.default_rng(5)
    frames = rng.uniform(0, 255, size=(4, 96, 112))
    h = kernel_hierarchy(112, 96, step=8, margin=6, levels=3, seed=2)
    tr = track(frames, hierarchy=h, code=False)
    assert tr.fold_overs.sum() > 0  # the correction was needed ...
    assert _all_ccw(tr)             # ... and left no folded triangle at any level in any frame


def test_new_nodes_partition_the_nodes():
    h = kernel_hierarchy(96, 80, step=10, levels=4)
    new = new_nodes_per_level(h)
    allids = np.sort(np.concatenate(new))
    assert np.array_equal(allids, h.levels[0].node_ids)
    assert np.array_equal(np.sort(new[-1]), h.levels[-1].node_ids)


def test_predict_from_coarser_is_exact_on_a_linear_field():
    h = kernel_hierarchy(96, 80, step=10, levels=2)
    q = QUARTER * h.points
    a = np.array([[2, 1], [-1, 3]])
    disp = q @ a.T  # a linear field: barycentric interpolation reproduces it exactly
    ids = new_nodes_per_level(h)[0]
    pred = predict_from_coarser(q, disp, h.levels[1], ids)
    coarse = h.levels[1]
    n_inside = 0
    for j, n in enumerate(ids):
        tri_q = q[coarse.simplices]  # (m, 3, 2)
        p = q[n]
        u = [tri_q[:, (i + 1) % 3] - p for i in range(3)]
        v = [tri_q[:, (i + 2) % 3] - p for i in range(3)]
        w = [u[i][:, 0] * v[i][:, 1] - u[i][:, 1] * v[i][:, 0] for i in range(3)]
        inside = np.all(np.stack(w) >= 0, axis=0).any()
        if inside:
            n_inside += 1
            assert np.array_equal(pred[j], disp[n])
        else:  # outside every coarser triangle: the nearest coarser node's displacement
            d2 = ((q[coarse.node_ids] - p) ** 2).sum(axis=1)
            assert np.array_equal(pred[j], disp[coarse.node_ids[np.argmin(d2)]])
    assert n_inside > len(ids) // 2


@given(st.integers(0, 2**31 - 1), st.integers(1, 40), st.booleans())
def test_correct_fold_overs_always_ends_ccw(seed, amplitude, with_translation):
    h = kernel_hierarchy(64, 48, step=8, margin=4, levels=2, seed=3)
    rng = np.random.default_rng(seed)
    q = QUARTER * h.points
    disp = rng.integers(-amplitude * 4, amplitude * 4 + 1, size=q.shape).astype(np.int64)
    tris = np.concatenate([lv.simplices for lv in h.levels])
    is_new = np.zeros(len(q), dtype=bool)
    is_new[new_nodes_per_level(h)[0]] = True
    before = orientations(q + disp, tris) <= 0
    shift = rng.integers(-40, 41, size=2) if with_translation else None
    folded, touched = correct_fold_overs(q, disp, tris, is_new, translation=shift, shape=(48, 64))
    assert np.all(orientations(q + disp, tris) > 0)
    assert np.all(folded[before])  # every initially folded triangle is counted
    assert touched.any() == before.any()


def test_fold_over_damps_the_offender_only():
    h = kernel_hierarchy(96, 80, step=10, margin=10, levels=1, seed=4)
    q = QUARTER * h.points
    c = np.array([12, -4])
    disp = np.repeat(c[None], len(q), axis=0)
    centre = np.argmin(((h.points - [48, 40]) ** 2).sum(axis=1))
    disp[centre] += [160, 0]  # one wild estimate, 40 px off: it folds its triangles
    tris = h.levels[0].simplices
    assert np.any(orientations(q + disp, tris) <= 0)
    folded, touched = correct_fold_overs(q, disp, tris, np.ones(len(q), bool), translation=c, shape=(80, 96))
    assert np.all(orientations(q + disp, tris) > 0)
    assert np.flatnonzero(touched).tolist() == [centre]          # only the offender was damped ...
    others = np.arange(len(q)) != centre
    assert np.all(disp[others] == c)                             # ... the rest keep the common motion


def test_reference_first_frame_and_estimators_run(affine_case):
    frames, _, h, _ = affine_case
    tr = track(frames[:3], hierarchy=h, reference="first", estimator="block", code=False)
    assert tr.bits is None and tr.payload is None
    assert np.all(tr.psnr[:, 0] > tr.psnr_zero_motion)
    assert _all_ccw(tr)


def test_mesh2d_designed_track_on_sample_sequence():
    pytest.importorskip("hdmesh.image2d.hierarchy")
    from hdmesh.io.samples import affine_sequence

    frames, masks, aff = affine_sequence(4)
    tr = track(frames, masks=masks, nodes=150, levels=3)
    assert tr.hierarchy.n_levels == 3
    assert _all_ccw(tr)
    assert np.all(tr.psnr[:, 0] > tr.psnr_zero_motion + 5.0)
    p0 = tr.hierarchy.points.astype(np.float64)
    truth = p0 @ aff[3][:, :2].T + aff[3][:, 2]
    assert np.median(np.linalg.norm(tr.positions[3] - truth, axis=1)) < 0.5
