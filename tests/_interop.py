"""Shared small hierarchies for the interop tests: a real mesh2d and mesh3d, and a renumbering."""

from __future__ import annotations

import numpy as np

from hdmesh.mesh import Hierarchy, Level
from tests._images import texture


def disk_mask(h=64, w=72, r=24):
    """A filled disk, the object of a small video object plane."""
    yy, xx = np.mgrid[:h, :w]
    return ((yy - h / 2) ** 2 + (xx - w / 2) ** 2 <= r * r).astype(np.uint8)


def small_mesh2d():
    from hdmesh import mesh2d

    m = disk_mask()
    return mesh2d(texture(*m.shape, seed=3), mask=m, nodes=120)


def small_mesh3d():
    from hdmesh import mesh3d

    rng = np.random.default_rng(7)
    return mesh3d(rng.random((300, 3)) * [2.0, 1.0, 1.5] + [5.0, -1.0, 0.25], levels=3, quality=False)


def renumbered(h: Hierarchy, seed=0) -> Hierarchy:
    """``h`` with node ids shuffled, simplex rows and corners rotated, loops started elsewhere: the same
    hierarchy in another numbering."""
    rng = np.random.default_rng(seed)
    n = len(h.points)
    new = rng.permutation(n)  # old id i -> new id new[i]
    points = np.empty_like(h.points)
    points[new] = h.points
    levels = []
    for lv in h.levels:
        ids = new[lv.node_ids]
        srt = np.argsort(ids)
        s = new[lv.simplices][rng.permutation(len(lv.simplices))]
        if s.shape[1] == 3:  # a cyclic rotation keeps a triangle's orientation
            shift = rng.integers(0, 3, len(s))
            s = np.take_along_axis(s, (shift[:, None] + np.arange(3)) % 3, axis=1)
        else:  # a 3-cycle of the first three corners (even) keeps a tetrahedron's
            turn = rng.random(len(s)) < 0.5
            s[turn] = s[turn][:, [1, 2, 0, 3]]
        loops = [np.roll(new[lp], int(rng.integers(len(lp)))) for lp in lv.loops][::-1]
        levels.append(Level(lv.level, ids[srt], s, lv.is_boundary[srt], tuple(loops), dict(lv.info)))
    return Hierarchy(h.kind, points, levels, h.frame, dict(h.params), dict(h.meta))
