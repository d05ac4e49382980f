"""Small synthetic hierarchies for the codec tests, built with the kernel only.

They follow the index contract (hdmesh.mesh) and the builders' rules (levels
made by removing independent sets of nodes, every level's simplices the
canonical (constrained) Delaunay of its nodes), but use simple removal choices,
so the codec is tested independently of the real builders' heuristics.
The reference rebuilders are registered as "test-cdt2d" and "test-alpha3d".
"""

from __future__ import annotations

import numpy as np

from hdmesh import constrained_delaunay2d, delaunay3d
from hdmesh.codec import register_rebuilder
from hdmesh.mesh import Frame, Hierarchy, Level, canonical_simplices


def cdt_rebuild(points, node_ids, loops, info):
    ids = np.asarray(node_ids, dtype=np.int64)
    seg = np.concatenate([np.column_stack([lp, np.roll(lp, -1)]) for lp in loops])
    local = np.searchsorted(ids, seg)
    tri = constrained_delaunay2d(np.asarray(points)[ids], local)
    return canonical_simplices(ids[np.asarray(tri)])


def _inside_alpha(p, alpha):
    """Exact integer test circumradius <= alpha for tetrahedra p (m, 4, 3) with small coordinates."""
    p = np.asarray(p, dtype=np.int64)
    assert np.abs(p).max() < 64 and float(alpha).is_integer()
    u, v, w = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0], p[:, 3] - p[:, 0]
    det = np.einsum("ij,ij->i", u, np.cross(v, w))
    num = (np.einsum("ij,ij->i", u, u)[:, None] * np.cross(v, w) + np.einsum("ij,ij->i", v, v)[:, None] * np.cross(w, u)
           + np.einsum("ij,ij->i", w, w)[:, None] * np.cross(u, v))
    a = int(alpha)
    return (det != 0) & (np.einsum("ij,ij->i", num, num) <= 4 * det * det * a * a)


def alpha_rebuild(points, node_ids, loops, info):
    ids = np.asarray(node_ids, dtype=np.int64)
    pts = np.asarray(points)[ids]
    tets = np.asarray(delaunay3d(pts))
    keep = _inside_alpha(pts[tets], info["alpha"])
    return canonical_simplices(ids[tets[keep]])


register_rebuilder("test-cdt2d", cdt_rebuild, info_keys=())
register_rebuilder("test-alpha3d", alpha_rebuild, info_keys=("alpha",))


def _edges(simplices):
    s = np.asarray(simplices)
    k = s.shape[1]
    e = np.concatenate([s[:, [i, j]] for i in range(k) for j in range(i + 1, k)])
    return np.unique(np.sort(e, axis=1), axis=0)


def _independent(rng, candidates, edges, fraction):
    nb = {}
    for a, b in edges:
        nb.setdefault(int(a), []).append(int(b))
        nb.setdefault(int(b), []).append(int(a))
    blocked, chosen = set(), []
    for v in rng.permutation(candidates):
        v = int(v)
        if v in blocked or rng.random() > fraction:
            continue
        chosen.append(v)
        blocked.add(v)
        blocked.update(nb.get(v, ()))
    return np.array(sorted(chosen), dtype=np.int64)


def synthetic_2d(seed=0, size=64, n_interior=120, n_levels=4, holes=False, shuffle=True) -> Hierarchy:
    """A square object (one loop; a second square hole loop with ``holes``) and random interior nodes."""
    rng = np.random.default_rng(seed)
    s = size
    border = [(x, 0) for x in range(0, s, 4)] + [(s, y) for y in range(0, s, 4)] + \
             [(x, s) for x in range(s, 0, -4)] + [(0, y) for y in range(s, 0, -4)]
    loops_xy = [border]
    if holes:
        a, b = s // 3, 2 * s // 3
        loops_xy.append([(a, a), (a, b), (b, b), (b, a)])  # clockwise: a hole
    pts = [p for lp in loops_xy for p in lp]
    taken = set(pts)
    while len(pts) < sum(map(len, loops_xy)) + n_interior:
        p = (int(rng.integers(1, s)), int(rng.integers(1, s)))
        if holes and s // 3 <= p[0] <= 2 * s // 3 and s // 3 <= p[1] <= 2 * s // 3:
            continue
        if p not in taken:
            taken.add(p)
            pts.append(p)
    pts = np.array(pts, dtype=np.int64)
    perm = rng.permutation(len(pts)) if shuffle else np.arange(len(pts))
    inv = np.empty_like(perm)
    inv[perm] = np.arange(len(perm))
    pts = pts[perm]
    loops, start = [], 0
    for lp in loops_xy:
        loops.append(inv[np.arange(start, start + len(lp))])
        start += len(lp)
    corners = set(int(inv[i]) for i in range(len(border)) if border[i][0] in (0, s) and border[i][1] in (0, s))
    protected = corners | (set(int(v) for v in loops[1]) if holes else set())
    ids = np.arange(len(pts))
    levels = []
    for k in range(n_levels):
        simp = cdt_rebuild(pts, ids, loops, {})
        on_loop = np.isin(ids, np.concatenate(loops))
        info = {"removed": int(len(pts) - len(ids)), "note": f"synthetic level {k}"}
        levels.append(Level(k, ids, simp, on_loop, tuple(loops), info))
        if k == n_levels - 1:
            break
        cand = np.array([v for v in ids if int(v) not in protected], dtype=np.int64)
        gone = _independent(rng, cand, _edges(simp), 0.6)
        ids = np.setdiff1d(ids, gone)
        loops = [lp[~np.isin(lp, gone)] for lp in loops]
    return Hierarchy("2d", pts, levels, Frame.identity(2), {"seed": seed, "size": size}, {"input": "synthetic"})


def synthetic_3d(seed=0, n=150, size=40, n_levels=3, stored_flags=False, step=1) -> Hierarchy:
    """Random points in a cube, independent-set levels, a fixed alpha per level; ``step``: the points'
    coordinates are multiples of it (per axis), as an exported model's take a sub-lattice of values."""
    rng = np.random.default_rng(seed)
    pts = np.unique(rng.integers(0, size, size=(n, 3)), axis=0) * np.asarray(step, dtype=np.int64)
    pts = pts[rng.permutation(len(pts))]
    ids = np.arange(len(pts))
    levels = []
    for k in range(n_levels):
        alpha = int(size * (0.35 + 0.15 * k)) * int(np.max(step))
        simp = alpha_rebuild(pts, ids, (), {"alpha": alpha})
        faces = np.sort(np.concatenate([simp[:, [1, 2, 3]], simp[:, [0, 2, 3]], simp[:, [0, 1, 3]],
                                        simp[:, [0, 1, 2]]]), axis=1)
        uf, cnt = np.unique(faces, axis=0, return_counts=True)
        bnd = np.isin(ids, uf[cnt == 1]) | ~np.isin(ids, simp)
        if stored_flags:  # flags the tetrahedra do not imply: the stream must store them
            bnd = bnd ^ (ids % 7 == 0)
        levels.append(Level(k, ids, simp, bnd, (), {"alpha": alpha, "components": 1}))
        if k == n_levels - 1:
            break
        full = np.asarray(delaunay3d(pts[ids]))
        gone = ids[_independent(rng, np.arange(len(ids)), _edges(full), 0.7)]
        ids = np.setdiff1d(ids, gone)
    return Hierarchy("3d", pts, levels, Frame(np.array([0.5, -1.0, 2.0]), 0.125), {"seed": seed}, {})


def synthetic_grid_2d(seed=0, g=14, n_levels=4) -> Hierarchy:
    """A jittered grid (nodes kept apart, as the builders' spacing does) inside one square loop;
    nested levels: random quarter of the interior and every other border node removed."""
    rng = np.random.default_rng(seed)
    x, y = np.meshgrid(np.arange(g), np.arange(g), indexing="ij")
    border = ((x == 0) | (y == 0) | (x == g - 1) | (y == g - 1)).ravel()
    p = np.column_stack([x.ravel() * 5, y.ravel() * 5])
    p[~border] += rng.integers(-1, 2, size=(int((~border).sum()), 2))
    b = np.flatnonzero(border)
    ang = np.arctan2(p[b, 1] - p[b, 1].mean(), p[b, 0] - p[b, 0].mean())
    loop = b[np.argsort(ang)]
    corners = {int(i) for i in b if p[i, 0] in (0, 5 * (g - 1)) and p[i, 1] in (0, 5 * (g - 1))}
    ids, loops, levels = np.arange(len(p)), [loop], []
    for k in range(n_levels):
        simp = cdt_rebuild(p, ids, loops, {})
        levels.append(Level(k, ids, simp, np.isin(ids, loops[0]), tuple(loops), {"step": k}))
        inner = ids[~np.isin(ids, loops[0])]
        gone = inner[rng.random(len(inner)) < 0.3]
        lp = loops[0]
        drop = np.array([v for v in lp[1::2] if int(v) not in corners and rng.random() < 0.5], dtype=np.int64)
        loops = [lp[~np.isin(lp, drop)]]
        ids = np.setdiff1d(ids, np.concatenate([gone, drop]))
    return Hierarchy("2d", p, levels, Frame.identity(2), {"g": g}, {"input": "grid"})


def synthetic_dense_3d(seed=0, g=7, n_levels=3) -> Hierarchy:
    """A jittered 3D grid (dense: children of coarse nodes pay), hull alpha."""
    rng = np.random.default_rng(seed)
    x, y, z = np.meshgrid(np.arange(g), np.arange(g), np.arange(g), indexing="ij")
    p = np.column_stack([x.ravel(), y.ravel(), z.ravel()]) * 6 + rng.integers(-1, 2, size=(g**3, 3))
    ids, levels = np.arange(len(p)), []
    for k in range(n_levels):
        simp = alpha_rebuild(p, ids, (), {"alpha": 63})
        faces = np.sort(np.concatenate([simp[:, [1, 2, 3]], simp[:, [0, 2, 3]], simp[:, [0, 1, 3]],
                                        simp[:, [0, 1, 2]]]), axis=1)
        uf, cnt = np.unique(faces, axis=0, return_counts=True)
        bnd = np.isin(ids, uf[cnt == 1]) | ~np.isin(ids, simp)
        levels.append(Level(k, ids, simp, bnd, (), {"alpha": 63}))
        ids = np.sort(ids[rng.random(len(ids)) >= 0.3])
    return Hierarchy("3d", p, levels, Frame.identity(3), {}, {})


def sphere_shell(n, seed=0, r=1000):
    """``n`` integer points in a thin shell around a sphere of radius ``r`` (a surface-like point set)."""
    rng = np.random.default_rng(seed)
    v = rng.normal(size=(n, 3))
    v /= np.linalg.norm(v, axis=1)[:, None]
    return np.rint(v * r * (1 + 0.05 * rng.random((n, 1)))).astype(np.int64)


def assert_every_bit_flip_rejected(data: bytes, decode_fn) -> None:
    """Flip each bit of ``data`` in turn: ``decode_fn`` must raise :class:`hdmesh.StreamError` every time."""
    import pytest

    from hdmesh.errors import StreamError

    for i in range(len(data)):
        for bit in range(8):
            bad = bytearray(data)
            bad[i] ^= 1 << bit
            with pytest.raises(StreamError):
                decode_fn(bytes(bad))
