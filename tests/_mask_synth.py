"""A 3D hierarchy whose levels keep the tetrahedra inside a ball: kept sets no alpha gives (the
``mask`` alpha mode), for the codec tests of format 1.2."""

import numpy as np

from hdmesh.kernel import delaunay3d
from hdmesh.mesh import Frame, Hierarchy, Level
from hdmesh.tetra3d.alpha import mask_order


def ball_mask_hierarchy(seed=0, n=400, size=40, n_levels=3, radius=0.8):
    """Random integer points in a cube; level k keeps every ``k``-th-level subset's tetrahedra whose
    centroid lies in the ball of ``radius * size / 2`` about the centre (strictly, in integers)."""
    rng = np.random.default_rng(seed)
    pts = np.unique(rng.integers(0, size, (n, 3)), axis=0)
    pts = pts[rng.permutation(len(pts))]
    ids = np.arange(len(pts))
    levels = []
    c4 = np.full(3, 2 * size)  # 4 x the centre, so that 4 x centroids stay integers
    r4 = int(2 * size * radius)
    for k in range(n_levels):
        sub = pts[ids]
        full = delaunay3d(sub)
        d = sub[full].sum(axis=1) - c4
        inside = (d * d).sum(axis=1) < r4 * r4
        order = mask_order(sub, full)
        simp = ids[full[inside]]
        used = np.zeros(len(pts), bool)
        used[simp.ravel()] = True
        flags = np.zeros(len(ids), bool)
        levels.append(Level(k, ids.copy(), simp, flags, [], {"alpha": {"mode": "mask", "keep": inside[order]}}))
        ids = ids[rng.random(len(ids)) < 0.6] if k + 1 < n_levels else ids
        ids = np.sort(ids)
    return Hierarchy("3d", pts, levels, Frame.identity(3))


def alpha_modes_hierarchy(seed=0, n=150, size=24):
    """Four levels, one alpha description of each non-mask kind (local, fixed, global, hull, finest
    first), each level's simplices rebuilt by tetra3d's own ``level_simplices``."""
    from hdmesh.tetra3d import level_simplices

    rng = np.random.default_rng(seed)
    pts = np.unique(rng.integers(0, size, (n, 3)), axis=0)
    descs = [{"mode": "local", "grid": 2, "lo": [0, 0, 0], "extent": [size, size, size],
              "values": [3.0, 4.5, 6.25, 3.5, 5.0, 7.0, 4.0, 8.0], "counts": [1] * 8},
             {"mode": "fixed", "value": 6.5}, {"mode": "global", "value": 7.125}, {"mode": "hull"}]
    ids = np.arange(len(pts))
    levels = []
    for k, desc in enumerate(descs):
        info = {"alpha": desc}
        levels.append(Level(k, ids.copy(), level_simplices(pts, ids, info), np.zeros(len(ids), bool), [], info))
        ids = np.sort(ids[rng.random(len(ids)) < 0.7])
    return Hierarchy("3d", pts, levels, Frame.identity(3))


def density_hierarchy(seed=0, n=150, size=24):
    """Three levels with density alpha descriptions (octrees of 1, 15 and 8 leaves: a cut inside a cut,
    a plain cut, none), each level's simplices rebuilt by tetra3d's own ``level_simplices``."""
    from hdmesh.tetra3d import level_simplices

    rng = np.random.default_rng(seed)
    pts = np.unique(rng.integers(0, size, (n, 3)), axis=0)
    cube = {"mode": "density", "lo": [0, 0, 0], "size": 32}
    descs = [{**cube, "splits": [1, 1] + [0] * 15, "values": [2.5 + 0.25 * j for j in range(15)]},
             {**cube, "splits": [1] + [0] * 8, "values": [4.0, 6.5, 5.0, 7.25, 4.5, 8.0, 5.5, 6.0]},
             {**cube, "splits": [0], "values": [9.0]}]
    ids = np.arange(len(pts))
    levels = []
    for k, desc in enumerate(descs):
        info = {"alpha": desc}
        levels.append(Level(k, ids.copy(), level_simplices(pts, ids, info), np.zeros(len(ids), bool), [], info))
        ids = np.sort(ids[rng.random(len(ids)) < 0.7])
    return Hierarchy("3d", pts, levels, Frame.identity(3))

