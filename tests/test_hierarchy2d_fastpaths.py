"""The second round of issue-16 fast paths against the forms they replace (same arrays, bit for bit).

* ``level0_simplices`` (mesh2d's level 0: no facade checks, the kernel's triangles written in canonical
  order by ``cdt.inside_canonical``) against ``level_simplices`` (the public CDT + ``canonical_simplices``),
  on lattices (every square cocircular), random points, several loops and holes, tiny objects, and the
  fallbacks (a flat first loop, an extent beyond the predicates, crossing loops: the same error);
* ``merge_kept_unsorted`` (a counting sort on the smallest id) against ``np.argsort`` + ``merge_kept_rows``;
* ``susan_response`` finished inside the USAN loops against ``np.where`` on ``susan_usan``'s areas
  (integer and float images, with and without ``where``, geometric thresholds up to 1).

Every level of ``mesh2d`` is also compared with a rebuild by the hierarchy tests, and the whole outputs
with the previous code's on real frames (docs/results2d.md).
"""

from __future__ import annotations

import numpy as np
import pytest

from hdmesh.errors import HdmeshError
from hdmesh.image2d.hierarchy import level0_simplices, level_simplices, mesh2d
from hdmesh.kernel.canonical import canonical_simplices


def _raster(points, loops):
    """Points in raster order (y, then x) and loops renumbered, each starting at its smallest id."""
    pts = np.asarray(points, dtype=np.int64)
    order = np.lexsort((pts[:, 0], pts[:, 1]))
    rank = np.empty(len(order), dtype=np.int64)
    rank[order] = np.arange(len(order))
    out = []
    for lp in loops:
        ids = rank[np.asarray(lp)]
        out.append(np.roll(ids, -int(np.argmin(ids))))
    return pts[order], out


def _square_loop(x0, y0, x1, y1):
    """The lattice points of a rectangle's boundary, counter-clockwise (object on the left)."""
    b = [(x, y0) for x in range(x0, x1)] + [(x1, y) for y in range(y0, y1)]
    b += [(x, y1) for x in range(x1, x0, -1)] + [(x0, y) for y in range(y1, y0, -1)]
    return b


def _lattice_case(w, h, hole=None):
    outer = _square_loop(0, 0, w, h)
    pts = list(outer)
    loops = [list(range(len(outer)))]
    if hole is not None:
        hx0, hy0, hx1, hy1 = hole
        inner = _square_loop(hx0, hy0, hx1, hy1)[::-1]  # a hole: clockwise
        loops.append(list(range(len(pts), len(pts) + len(inner))))
        pts += inner
    on = set(pts)
    for y in range(1, h):
        for x in range(1, w):
            inside_hole = hole is not None and hole[0] <= x <= hole[2] and hole[1] <= y <= hole[3]
            if (x, y) not in on and not inside_hole:
                pts.append((x, y))
    return _raster(pts, loops)


def _same(points, loops):
    a = level0_simplices(points, loops)
    b = level_simplices(points, np.arange(len(points)), loops)
    assert a.dtype == b.dtype == np.int64
    assert np.array_equal(a, b)
    assert np.array_equal(a, canonical_simplices(a))
    return a


@pytest.mark.parametrize("w,h,hole", [(1, 1, None), (3, 2, None), (20, 13, None), (40, 40, (10, 12, 25, 30)),
                                      (64, 9, (2, 2, 60, 6))])
def test_level0_on_lattices(w, h, hole):
    pts, loops = _lattice_case(w, h, hole)
    tri = _same(pts, loops)
    holes_area = 0 if hole is None else (hole[2] - hole[0]) * (hole[3] - hole[1])
    assert len(tri) == 2 * (w * h - holes_area)  # every unit square in two triangles


def test_level0_random_points_and_two_components():
    rng = np.random.default_rng(5)
    outer_a = [(0, 0), (50, 0), (50, 40), (0, 40)]
    outer_b = [(60, 0), (90, 5), (80, 40)]
    pts = outer_a + outer_b
    inner = set(pts)
    while len(inner) < 400:
        p = (int(rng.integers(1, 50)), int(rng.integers(1, 40)))
        inner.add(p)
    pts += sorted(inner - set(pts))
    pts, loops = _raster(pts, [[0, 1, 2, 3], [4, 5, 6]])
    _same(pts, loops)


def test_level0_negative_coordinates_are_a_translation():
    pts, loops = _lattice_case(12, 7)
    _same(pts - np.array([5, 3]), loops)


def test_level0_fallbacks_raise_what_level_simplices_raises():
    # a flat first loop (three collinear points): the facade's error, not a kernel status
    pts = np.array([[0, 0], [1, 0], [2, 0]])
    loops = [np.array([0, 1, 2])]
    with pytest.raises(HdmeshError) as e1:
        level_simplices(pts, np.arange(3), loops)
    with pytest.raises(type(e1.value)) as e2:
        level0_simplices(pts, loops)
    assert str(e1.value) == str(e2.value)
    # crossing loops: a kernel status, repeated through the facade
    pts, _ = _raster([(0, 0), (10, 0), (10, 10), (0, 10), (5, -5), (15, 5), (5, 15)], [])
    idx = {tuple(p): i for i, p in enumerate(pts.tolist())}
    loops = [np.array([idx[(0, 0)], idx[(10, 0)], idx[(10, 10)], idx[(0, 10)]]),
             np.array([idx[(5, -5)], idx[(15, 5)], idx[(5, 15)]])]
    with pytest.raises(HdmeshError) as e1:
        level_simplices(pts, np.arange(len(pts)), loops)
    with pytest.raises(type(e1.value)) as e2:
        level0_simplices(pts, loops)
    assert str(e1.value) == str(e2.value)
    # an extent beyond the predicates' range: the facade's range error
    pts = np.array([[0, 0], [2**27, 0], [0, 5]])
    with pytest.raises(HdmeshError) as e1:
        level_simplices(pts, np.arange(3), [np.array([0, 1, 2])])
    with pytest.raises(type(e1.value)):
        level0_simplices(pts, [np.array([0, 1, 2])])


def test_mesh2d_level0_is_the_rebuild_on_tiny_and_dense_objects():
    img = np.zeros((30, 34), dtype=np.uint8)
    img[8:20, 5:30] = 180
    img[12:15, 10:13] = 40
    tiny = np.zeros(img.shape, dtype=bool)
    tiny[3:6, 3:5] = True  # a 3x2 object
    for mask, kw in [(img > 100, dict(nodes=200, spacing=1.0)), (tiny, dict(nodes=30)),
                     (None, dict(nodes=500, spacing=1.0))]:
        h = mesh2d(img, mask=mask, levels=3, **kw)
        lv = h.levels[0]
        assert np.array_equal(lv.simplices, level_simplices(h.points, lv.node_ids, lv.loops))


def test_merge_kept_unsorted_is_the_argsort_merge():
    """Changed rows merged by a counting sort on their smallest id = argsort of their keys + merge_kept_rows,
    with crowded buckets (one vertex in many rows), empty and full kept sets."""
    from hdmesh.kernel.cdt_removal import merge_kept_rows, merge_kept_unsorted

    rng = np.random.default_rng(3)
    n = 60
    rows = set()
    while len(rows) < 400:
        a, b, c = (int(v) for v in rng.choice(n, 3, replace=False))
        if rng.random() < 0.3:
            a = 7  # a crowded bucket
            if b == 7 or c == 7 or b == c:
                continue
        m = min(a, b, c)
        rot = (a, b, c) if a == m else ((b, c, a) if b == m else (c, a, b))
        rows.add(rot)
    rows = np.array(sorted(rows), dtype=np.int64)  # canonical: rows sorted, min first
    for frac in (0.0, 0.5, 1.0):
        kept_mask = rng.random(len(rows)) < frac
        kept = rows.copy()
        changed = rows[~kept_mask][rng.permutation(int((~kept_mask).sum()))]
        keys = (changed[:, 0] * n + changed[:, 1]) * n + changed[:, 2]
        order = np.argsort(keys)
        ref = np.empty((len(rows), 3), dtype=np.int64)
        assert merge_kept_rows(kept, kept_mask, n, changed[order], keys[order], ref) == len(rows)
        out = np.empty_like(ref)
        assert merge_kept_unsorted(kept, kept_mask, n, np.ascontiguousarray(changed), out) == len(rows)
        assert np.array_equal(out, ref) and np.array_equal(out, rows)


@pytest.mark.parametrize("kind", ["uint8", "float"])
def test_susan_response_finished_in_the_loop_is_np_where_of_the_areas(kind):
    from hdmesh.image2d.saliency import N_MAX, susan_response, susan_usan

    rng = np.random.default_rng(11)
    img = rng.integers(0, 256, (23, 31)).astype(np.float64)
    img[5:15, 8:20] = 200.0  # flat block: corners and zero-response pixels
    if kind == "float":
        img = img + rng.random(img.shape) * 0.7
    where = np.zeros(img.shape, dtype=bool)
    where[3:20, 4:27] = True
    where[10:12] = False  # rows with nothing to compute
    for w in (None, where):
        for geometric in (0.5, 1.0, 0.1):
            g = geometric * N_MAX
            n = susan_usan(img, t=17.0, where=w)
            ref = np.where(n < g, g - n, 0.0)
            assert np.array_equal(susan_response(img, t=17.0, geometric=geometric, where=w), ref)


@pytest.mark.parametrize("shape", [(2, 2), (2, 7), (9, 2), (3, 3), (40, 57)])
def test_gradient_energy_is_numpys_gradient_squared(shape):
    from hdmesh.image2d.saliency import gradient, gradient_energy

    rng = np.random.default_rng(sum(shape))
    for img in (rng.integers(0, 256, shape).astype(np.uint8), rng.random(shape) * 1e3 - 300.0,
                rng.random(shape) * 1e-7):
        gx, gy = gradient(img)
        assert np.array_equal(gradient_energy(img), gx * gx + gy * gy)  # bit for bit (no fused multiply-add)
    with pytest.raises(ValueError):  # numpy's own error under 2 pixels along an axis, as before
        gradient_energy(np.zeros((1, 5)))
