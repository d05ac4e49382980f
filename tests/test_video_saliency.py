"""Temporal saliency: the rebuild matches mesh2d, and active nodes survive to coarser levels."""

from __future__ import annotations

import numpy as np
import pytest

from hdmesh.video import motion_activity, track
from hdmesh.video.saliency import activity_cost, rebuild_with_cost
from tests._video_util import affine_frames, rotation_affines, textured

pytest.importorskip("hdmesh.image2d.hierarchy")


@pytest.fixture(scope="module")
def design():
    from hdmesh import mesh2d

    w, h = 128, 96
    img = np.rint(textured(w, h, seed=7)).astype(np.uint8)
    yy, xx = np.mgrid[0:h, 0:w]
    mask = (xx - 64) ** 2 / 56.0**2 + (yy - 48) ** 2 / 42.0**2 < 1
    return img, mask, mesh2d(img, mask=mask, nodes=150, levels=4)


def _depth(h):
    """Index of the coarsest level holding each node."""
    depth = np.zeros(len(h.points), dtype=int)
    for k, lv in enumerate(h.levels):
        depth[lv.node_ids] = k
    return depth


def test_zero_activity_rebuild_equals_mesh2d(design):
    img, _, h0 = design
    h1, _ = rebuild_with_cost(h0, img, np.zeros(len(h0.points)))
    assert h1.n_levels == h0.n_levels
    for a, b in zip(h0.levels, h1.levels):
        assert np.array_equal(a.node_ids, b.node_ids)
        assert np.array_equal(a.simplices, b.simplices)


def test_active_nodes_survive_longer(design):
    img, _, h0 = design
    lv0 = h0.levels[0]
    interior = lv0.node_ids[~lv0.is_boundary]
    depth0 = _depth(h0)
    chosen = interior[depth0[interior] <= 1][:12]  # nodes that go early without temporal saliency
    act = np.zeros(len(h0.points))
    act[chosen] = 5.0
    h1, cost = rebuild_with_cost(h0, img, act)
    _, spatial = rebuild_with_cost(h0, img, np.zeros(len(h0.points)))
    assert np.all(cost[chosen] >= np.percentile(spatial, 90))  # active nodes rank with the most salient
    assert np.array_equal(cost[act == 0], spatial[act == 0])
    depth1 = _depth(h1)
    assert depth1[chosen].sum() > depth0[chosen].sum()
    assert np.array_equal(h1.levels[0].node_ids, lv0.node_ids)


def test_activity_cost_scaling():
    c = np.linspace(0.0, 1.0, 11)
    assert np.array_equal(activity_cost(c, np.zeros(11)), c)
    out = activity_cost(c, np.r_[np.zeros(10), 1.0], weight=2.0)
    assert out[-1] > c[-1] and np.array_equal(out[:-1], c[:-1])


def test_motion_activity_is_small_for_affine_motion(design):
    img, _, h0 = design
    w, h = 128, 96
    frames = affine_frames(img.astype(np.float64), rotation_affines(3, w, h))
    act = motion_activity(h0, frames)
    inner = ~np.isin(np.arange(len(h0.points)), h0.levels[0].node_ids[h0.levels[0].is_boundary])
    assert np.median(act[inner]) < 0.3  # an affine motion is not local motion activity


def test_track_with_temporal_saliency(design):
    img, mask, _ = design
    w, h = 128, 96
    frames = affine_frames(img.astype(np.float64), rotation_affines(4, w, h))
    tr = track(frames, mask=mask, nodes=150, levels=4, temporal_saliency=True, saliency_frames=3)
    assert tr.activity is not None and tr.activity.shape == (len(tr.hierarchy.points),)
    assert tr.params["temporal_saliency"] is True
    assert "temporal_saliency" in tr.hierarchy.params
