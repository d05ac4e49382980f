"""Invariant checks for 2D hierarchies (used by the other test_hierarchy2d_* files), and their own tests.

Every check is exact and independent of how the hierarchy was built:

* each level is a constrained Delaunay triangulation: every triangle CCW,
  every loop segment an edge, every edge that is not a segment and has two
  triangles passes the kernel's exact (symbolically perturbed) incircle test,
  the triangles' area equals the area inside the loops (so they cover the
  domain exactly), every node is used;
* each level's simplices equal ``level_simplices`` of its own nodes and loops;
* the removed nodes of each step form an independent set of the finer level,
  interior ones have degree <= max_degree there, counts add up, the coarser
  loops are the finer loops with the removed nodes dropped, and the removed
  boundary node's triangle with its loop neighbours held no other node.
"""

from __future__ import annotations

import numpy as np
import pytest

from hdmesh.image2d.hierarchy import level_simplices


def _area2(p, lp):
    q = p[lp].astype(object)
    x, y = q[:, 0], q[:, 1]
    return int(sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def check_level(h, lv):
    from hdmesh.kernel.predicates2d import incircle

    p = h.points
    s = lv.simplices
    assert s.shape[1] == 3 and len(s) > 0
    a, b, c = p[s[:, 0]], p[s[:, 1]], p[s[:, 2]]
    orient = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    assert np.all(orient > 0), "a triangle is not counter-clockwise"
    assert set(np.unique(s).tolist()) == set(lv.node_ids.tolist()), "a node is unused or foreign"
    # exact coverage: triangles' area == area inside the loops (outer positive, holes negative)
    assert int(orient.astype(object).sum()) == sum(_area2(p, lp) for lp in lv.loops)
    opposite = {}
    for t in s.tolist():
        for i in range(3):
            u, v, w = t[i], t[(i + 1) % 3], t[(i + 2) % 3]
            assert (u, v) not in opposite, "an edge is used twice in the same direction"
            opposite[(u, v)] = w
    segs = set()
    for lp in lv.loops:
        for u, v in zip(lp.tolist(), np.roll(lp, -1).tolist()):
            segs.add((min(u, v), max(u, v)))
            assert (u, v) in opposite, f"loop segment {u}-{v} is not an edge with the object on its left"
            assert (v, u) not in opposite, f"loop segment {u}-{v} has a triangle outside the object"
    for (u, v), w in opposite.items():
        if (v, u) in opposite and (min(u, v), max(u, v)) not in segs and u < v:
            d = opposite[(v, u)]
            pu, pv, pw, pd = p[u], p[v], p[w], p[d]
            assert incircle(pu[0], pu[1], pv[0], pv[1], pw[0], pw[1], pd[0], pd[1]) < 0, \
                f"edge {u}-{v} is not locally Delaunay"
        elif (v, u) not in opposite:
            assert (min(u, v), max(u, v)) in segs, f"edge {u}-{v} is on the hull of the mesh but not a segment"
    rebuilt = level_simplices(p, lv.node_ids, lv.loops)
    assert np.array_equal(rebuilt, s), "level simplices differ from level_simplices of its nodes and loops"
    ib = set(lv.node_ids[lv.is_boundary].tolist())
    assert ib == set(np.concatenate(lv.loops).tolist()), "is_boundary differs from the loop nodes"


def check_step(h, fine, coarse, max_degree):
    p = h.points
    removed = np.setdiff1d(fine.node_ids, coarse.node_ids)
    assert np.all(np.isin(coarse.node_ids, fine.node_ids))
    rb = removed[np.isin(removed, fine.node_ids[fine.is_boundary])]
    ri = removed[~np.isin(removed, fine.node_ids[fine.is_boundary])]
    assert coarse.n_nodes == fine.n_nodes - len(removed)
    assert coarse.info["removed_boundary"] == len(rb) and coarse.info["removed_interior"] == len(ri)
    rem = np.zeros(len(p), dtype=bool)
    rem[removed] = True
    s = fine.simplices
    for i, j in ((0, 1), (1, 2), (2, 0)):
        assert not np.any(rem[s[:, i]] & rem[s[:, j]]), "two removed nodes share an edge of the finer level"
    deg = {}
    for t in s.tolist():
        for i in range(3):
            e = (min(t[i], t[(i + 1) % 3]), max(t[i], t[(i + 1) % 3]))
            deg.setdefault(e[0], set()).add(e[1])
            deg.setdefault(e[1], set()).add(e[0])
    for v in ri.tolist():
        assert len(deg[v]) <= max_degree, f"interior node {v} of degree {len(deg[v])} was removed"
    alive = set(fine.node_ids.tolist())
    assert len(fine.loops) == len(coarse.loops)
    for lf, lc in zip(fine.loops, coarse.loops):
        assert lf[~rem[lf]].tolist() == lc.tolist(), "coarse loop is not the fine loop minus removed nodes"
        n = len(lf)
        for k in np.flatnonzero(rem[lf]).tolist():
            u, v, w = lf[k - 1], lf[k], lf[(k + 1) % n]
            tri = p[[u, v, w]].astype(object)
            sgn = (tri[1][0] - tri[0][0]) * (tri[2][1] - tri[0][1]) - (tri[1][1] - tri[0][1]) * (tri[2][0] - tri[0][0])
            for q in alive - {int(u), int(v), int(w)}:
                x, y = int(p[q, 0]), int(p[q, 1])
                if not (min(tri[:, 0]) <= x <= max(tri[:, 0]) and min(tri[:, 1]) <= y <= max(tri[:, 1])):
                    continue
                o = [(tri[(i + 1) % 3][0] - tri[i][0]) * (y - tri[i][1]) - (tri[(i + 1) % 3][1] - tri[i][1])
                     * (x - tri[i][0]) for i in range(3)]
                inside = all(v_ * sgn >= 0 for v_ in o) if sgn != 0 else all(v_ == 0 for v_ in o)
                assert not inside, f"node {q} lies in the closed triangle of removed boundary node {v}"
        assert len(lc) >= 3 and _area2(p, lc) != 0 and (_area2(p, lc) > 0) == (_area2(p, lf) > 0)


def check_hierarchy(h, *, max_degree=6):
    assert h.kind == "2d" and h.points.dtype == np.int64
    assert len(np.unique(h.points, axis=0)) == len(h.points)
    assert np.array_equal(h.levels[0].node_ids, np.arange(len(h.points)))
    for k, lv in enumerate(h.levels):
        assert lv.level == k
        check_level(h, lv)
    for fine, coarse in zip(h.levels[:-1], h.levels[1:]):
        check_step(h, fine, coarse, max_degree)


# ---------------------------------------------------------------------------- the checks catch faults
def _small():
    from hdmesh.image2d.hierarchy import mesh2d

    img = np.zeros((40, 48), dtype=np.uint8)
    img[8:30, 10:38] = 180
    img[14:20, 16:24] = 60
    return mesh2d(img, nodes=80, levels=3)


def test_checks_pass_on_a_small_hierarchy():
    check_hierarchy(_small())


def test_checks_catch_a_flipped_edge_and_a_dependent_removal():
    from hdmesh.mesh import Hierarchy, Level

    h = _small()
    lv = h.levels[0]
    s = lv.simplices.copy()
    # flip one unconstrained interior edge: the result is no longer Delaunay
    segs = {tuple(sorted(e)) for lp in lv.loops for e in zip(lp.tolist(), np.roll(lp, -1).tolist())}
    opp = {}
    for ti, t in enumerate(s.tolist()):
        for i in range(3):
            opp[(t[i], t[(i + 1) % 3])] = (ti, t[(i + 2) % 3])
    for (u, v), (ti, w) in opp.items():
        if (v, u) in opp and tuple(sorted((u, v))) not in segs:
            tj, d = opp[(v, u)]
            s[ti] = [u, d, w]
            s[tj] = [v, w, d]
            break
    bad = Level(0, lv.node_ids, s, lv.is_boundary, lv.loops, lv.info)
    with pytest.raises(AssertionError):
        check_level(h, bad)
    # a coarse level that drops both ends of an interior edge (counts and loops kept consistent)
    interior = set(lv.node_ids[~lv.is_boundary].tolist())
    e = next(t[:2] for t in lv.simplices.tolist() if t[0] in interior and t[1] in interior)
    ids = np.setdiff1d(lv.node_ids, e)
    fake = Level(1, ids, lv.simplices, lv.is_boundary[np.isin(lv.node_ids, ids)], lv.loops,
                 {"removed_boundary": 0, "removed_interior": 2})
    with pytest.raises(AssertionError, match="share an edge"):
        check_step(Hierarchy("2d", h.points, (lv, fake), h.frame), lv, fake, 6)
