"""The ``mask`` alpha mode: a kept set given per tetrahedron, in an order of positions only."""

import numpy as np
import pytest

from hdmesh.errors import OptionError
from hdmesh.kernel import delaunay3d
from hdmesh.tetra3d.alpha import alpha_description_problem, keep_mask, mask_order


def _cloud(seed=1, n=200):
    rng = np.random.default_rng(seed)
    return np.unique(rng.integers(0, 100, (n, 3)), axis=0)


def _kept(points, tets, keep):
    return {tuple(sorted(map(tuple, points[t].tolist()))) for t in tets[keep]}


def test_mask_is_independent_of_numbering_and_tet_order():
    p = _cloud()
    t = delaunay3d(p)
    flags = np.random.default_rng(2).random(len(t)) < 0.5
    want = _kept(p, t, keep_mask(p, t, {"mode": "mask", "keep": flags}))
    perm = np.random.default_rng(3).permutation(len(p))
    p2 = p[perm]
    t2 = delaunay3d(p2)[::-1]
    t2 = t2[:, [2, 0, 3, 1]]  # another vertex order within each row
    assert _kept(p2, t2, keep_mask(p2, t2, {"mode": "mask", "keep": flags})) == want
    assert len(want) == int(flags.sum())


def test_mask_order_sorts_by_vertex_positions():
    p = _cloud(5, 60)
    t = delaunay3d(p)
    o = mask_order(p, t)
    keys = [sorted(map(tuple, p[s].tolist())) for s in t[o]]
    assert keys == sorted(keys)


def test_mask_flags_as_list_and_bad_masks():
    p = _cloud(7, 40)
    t = delaunay3d(p)
    flags = [1] * len(t)
    assert keep_mask(p, t, {"mode": "mask", "keep": flags}).all()
    assert alpha_description_problem({"mode": "mask", "keep": [0, 2]})
    assert alpha_description_problem({"mode": "mask", "keep": np.zeros(3)})  # not bool
    assert alpha_description_problem({"mode": "mask"})
    with pytest.raises(OptionError, match="flags for"):
        keep_mask(p, t, {"mode": "mask", "keep": flags[:-1]})
