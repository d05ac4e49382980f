"""Constrained Delaunay: segments present, even-odd domain, canonical, constrained Delaunay property."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import hdmesh
from hdmesh.kernel.api import constrained_delaunay2d, delaunay2d
from hdmesh.errors import SegmentError

from . import _kernel2d_oracle as orc
from ._kernel2d_checks import check_triangulation


def loop_segments(ids):
    ids = list(ids)
    return [[ids[i], ids[(i + 1) % len(ids)]] for i in range(len(ids))]


def inside_even_odd(q3, P3, segs):
    """Even-odd test of the point q3 (coordinates scaled by 3) against segments (points scaled by 3)."""
    x, y = q3
    cnt = 0
    for a, b in segs:
        (ax, ay), (bx, by) = P3[a], P3[b]
        if (ay > y) != (by > y):
            # x-coordinate of the crossing compared with x, exactly
            o = (bx - ax) * (y - ay) - (by - ay) * (x - ax)
            if (o > 0) == (by > ay):
                cnt += 1
    return cnt % 2 == 1


def loop_twice_area(P, loop):
    return sum(int(P[a][0]) * int(P[b][1]) - int(P[b][0]) * int(P[a][1]) for a, b in loop)


def check_cdt(points, segments, tri, loops):
    P = np.asarray(points, dtype=np.int64)
    P = P - P.min(axis=0)
    segs = np.asarray(segments)
    check_triangulation(P, tri, constrained_edges=segs)
    edges = set()
    for a, b, c in tri.tolist():
        edges |= {(min(a, b), max(a, b)), (min(b, c), max(b, c)), (min(c, a), max(c, a))}
    for a, b in segs.tolist():
        assert (min(a, b), max(a, b)) in edges, f"segment {a}-{b} missing"
    P3 = (3 * P).tolist()
    for t in tri.tolist():
        cx = sum(P3[i][0] for i in t) // 3
        cy = sum(P3[i][1] for i in t) // 3
        assert inside_even_odd((cx, cy), P3, segs.tolist()), "a triangle outside the domain"
    # the domain's area by nesting depth (even-odd): returned triangles cover all of it
    total = 0
    for k, L in enumerate(loops):
        A = abs(loop_twice_area(P, L))
        a0 = L[0][0]
        depth = sum(_vertex_in_loop(P, a0, M) for j, M in enumerate(loops) if j != k)
        total += A if depth % 2 == 0 else -A
    ar = sum(orc.orient(P[a], P[b], P[c]) for a, b, c in tri.tolist())
    assert ar == total, "triangles do not cover the domain exactly"


def _vertex_in_loop(P, v, loop):
    """Is vertex v (not on loop) inside loop? (exact ray casting)."""
    x, y = int(P[v][0]), int(P[v][1])
    cnt = 0
    for a, b in loop:
        ax, ay, bx, by = int(P[a][0]), int(P[a][1]), int(P[b][0]), int(P[b][1])
        if (ay > y) != (by > y):
            o = (bx - ax) * (y - ay) - (by - ay) * (x - ax)
            if (o > 0) == (by > ay):
                cnt += 1
    return cnt % 2


def grid(nx, ny, origin=(0, 0)):
    return [[origin[0] + x, origin[1] + y] for y in range(ny) for x in range(nx)]


def square_loop_ids(nx, x0, y0, x1, y1):
    """Ids (row-major grid of width nx) along the boundary of the box, CCW."""
    ids = [y0 * nx + x for x in range(x0, x1)]
    ids += [y * nx + x1 for y in range(y0, y1)]
    ids += [y1 * nx + x for x in range(x1, x0, -1)]
    ids += [y * nx + x0 for y in range(y1, y0, -1)]
    return ids


def test_square_with_hole_on_grid_and_island():
    nx = 20
    pts = grid(nx, 20)
    outer = loop_segments(square_loop_ids(nx, 1, 1, 18, 18))
    hole = loop_segments(square_loop_ids(nx, 5, 5, 14, 14))
    island = loop_segments(square_loop_ids(nx, 8, 8, 11, 11))
    segs = outer + hole + island
    tri = constrained_delaunay2d(pts, segs)
    check_cdt(pts, segs, tri, [outer, hole, island])
    # grid points outside the outer loop and inside the hole but outside the island are unused
    used = set(np.unique(tri).tolist())
    assert 0 not in used and (6 * nx + 6) not in used and (9 * nx + 9) in used


def diagonal_polygon():
    # a non-convex polygon whose edges are not Delaunay edges (long diagonals across a dense grid)
    pts = [[2 * x, 2 * y] for x, y in grid(12, 12)]
    ring = [[-9, -9], [33, -5], [31, 34], [9, 17], [-7, 31]]
    base = len(pts)
    pts = pts + ring
    keep_inside = pts
    segs = loop_segments(range(base, base + len(ring)))
    return keep_inside, segs


def test_segments_crossing_many_triangles():
    pts, segs = diagonal_polygon()
    dt = delaunay2d(pts)
    dt_edges = {tuple(sorted(e)) for t in dt.tolist() for e in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0]))}
    assert any(tuple(sorted(s)) not in dt_edges for s in segs), "test needs missing segments"
    tri = constrained_delaunay2d(pts, segs)
    check_cdt(pts, segs, tri, [segs])


def test_several_components_and_holes_canonical():
    rng = np.random.default_rng(4)
    pts, segs = [], []
    loops = []
    for cx, cy in ((0, 0), (1000, 0), (0, 1000)):
        b = len(pts)
        box = [[cx, cy], [cx + 300, cy + 10], [cx + 290, cy + 320], [cx - 5, cy + 300]]
        holes = [[cx + 100, cy + 100], [cx + 200, cy + 100], [cx + 150, cy + 180]]
        pts += box + holes
        L1 = loop_segments(range(b, b + 4))
        L2 = loop_segments(range(b + 4, b + 7))
        segs += L1 + L2
        loops += [L1, L2]
    inner = rng.integers(-50, 1400, size=(400, 2)).tolist()
    occupied = {tuple(p) for p in pts}
    for p in inner:
        if tuple(p) not in occupied:
            occupied.add(tuple(p))
            pts.append(p)
    pts = np.array(pts, dtype=np.int64)
    segs = np.array(segs)
    try:
        tri = constrained_delaunay2d(pts, segs)
    except SegmentError:
        pytest.skip("random point landed on a segment")
    check_cdt(pts, segs, tri, loops)
    ref = orc.triangle_set(pts, tri)
    for k in range(6):
        perm = rng.permutation(len(pts))
        inv = np.empty_like(perm)
        inv[perm] = np.arange(len(perm))
        s2 = inv[segs]
        s2 = s2[rng.permutation(len(s2))]
        flip = rng.random(len(s2)) < 0.5
        s2[flip] = s2[flip][:, ::-1]
        shift = np.array([2**40 * (k - 3), -7 * k])
        out = constrained_delaunay2d(pts[perm] + shift, s2)
        assert orc.triangle_set(pts[perm], out) == ref


def test_cocircular_domain_canonical():
    # a lattice circle as the boundary, grid points inside: maximal degeneracy
    from ._kernel2d_checks import lattice_circle

    circ = lattice_circle(65)
    ang = np.arctan2(circ[:, 1], circ[:, 0])
    circ = circ[np.argsort(ang)]
    inner = np.array([[x, y] for x in range(-40, 41, 8) for y in range(-40, 41, 8)])
    pts = np.vstack([circ, inner])
    segs = np.array(loop_segments(range(len(circ))))
    tri = constrained_delaunay2d(pts, segs)
    check_cdt(pts, segs, tri, [segs.tolist()])
    _assert_row_order_free(pts, segs, tri, seed=0, reverse_segments=True)


def test_convex_hull_loop_equals_delaunay():
    from ._kernel2d_checks import lattice_circle

    circ = lattice_circle(325)
    circ = circ[np.argsort(np.arctan2(circ[:, 1], circ[:, 0]))]
    segs = loop_segments(range(len(circ)))
    assert orc.triangle_set(circ, constrained_delaunay2d(circ, segs)) == orc.triangle_set(circ, delaunay2d(circ))


@pytest.mark.parametrize(
    "segments, match",
    [
        ([[0, 1], [1, 2], [2, 0], [0, 1]], "repeat"),
        ([[0, 1], [1, 2], [2, 0], [1, 0]], "repeat"),
        ([[0, 1], [1, 2]], "closed loops"),
        ([[0, 1], [1, 2], [2, 3], [3, 0], [0, 2]], "closed loops"),
        ([[0, 0], [1, 2], [2, 0]], "zero length"),
        ([[0, 1], [1, 9], [9, 0]], "outside"),
        ([[0, -1], [-1, 2], [2, 0]], "outside"),
        ([], "empty"),
        ([[0, 1, 2]], "shape"),
        ([[0.5, 1], [1, 2], [2, 0.5]], "integer"),
    ],
)
def test_bad_segments(segments, match):
    pts = [[0, 0], [4, 0], [4, 4], [0, 4], [2, 2]]
    with pytest.raises(SegmentError, match=match):
        constrained_delaunay2d(pts, segments)


def test_crossing_segments():
    pts = [[0, 0], [10, 0], [10, 10], [0, 10], [3, 1], [7, 1], [5, 12], [5, -3]]
    # triangle 4-6-5 pokes out through the square's top edge (segment 2-3)
    segs = loop_segments([0, 1, 2, 3]) + loop_segments([4, 6, 5])
    segs2 = loop_segments([0, 1, 2, 3]) + loop_segments([4, 7, 5, 6])
    with pytest.raises(SegmentError, match=r"crosses segments row"):
        constrained_delaunay2d(pts, segs)
    with pytest.raises(SegmentError, match=r"crosses"):
        constrained_delaunay2d(pts, segs2)


def test_point_on_segment():
    pts = [[0, 0], [4, 0], [4, 4], [0, 4], [2, 0]]  # point 4 lies on segment 0-1
    with pytest.raises(SegmentError, match=r"point 4 lies in the interior of segments row 0"):
        constrained_delaunay2d(pts, loop_segments([0, 1, 2, 3]))
    pts = [[0, 0], [4, 0], [4, 4], [0, 4], [2, 2]]  # point 4 on the diagonal segment 0-2
    with pytest.raises(SegmentError, match=r"point 4 lies in the interior"):
        constrained_delaunay2d(pts, loop_segments([0, 1, 2]))
    # overlapping collinear loops
    pts = [[0, 0], [2, 0], [4, 0], [6, 0], [3, 5], [3, -5]]
    with pytest.raises(SegmentError):
        constrained_delaunay2d(pts, loop_segments([0, 2, 4]) + loop_segments([1, 3, 5]))


def test_public_name():
    assert hdmesh.constrained_delaunay2d is constrained_delaunay2d


@st.composite
def star_polygon(draw):
    n = draw(st.integers(3, 25))
    angles = sorted(draw(st.lists(st.integers(0, 3599), min_size=n, max_size=n, unique=True)))
    radii = draw(st.lists(st.integers(5, 60), min_size=n, max_size=n))
    ring = [(int(round(r * np.cos(a * np.pi / 1800))), int(round(r * np.sin(a * np.pi / 1800)))) for a, r in zip(angles, radii)]
    inner = draw(st.lists(st.tuples(st.integers(-60, 60), st.integers(-60, 60)), max_size=40))
    return ring, inner


@given(star_polygon(), st.integers(0, 1000))
def test_property_star_polygons(poly, seed):
    ring, inner = poly
    if len(set(ring)) < len(ring):
        return
    pts = list(ring) + [p for p in dict.fromkeys(inner) if p not in set(ring)]
    P = np.array(pts, dtype=np.int64)
    segs = np.array(loop_segments(range(len(ring))))
    # skip rings that are not simple polygons (a star-shaped ring can still touch itself in rounding)
    try:
        tri = constrained_delaunay2d(P, segs)
    except SegmentError:
        return
    except hdmesh.DegenerateInputError:
        return
    if orc.hull_twice_area(P[: len(ring)]) == 0:
        return
    if loop_twice_area(P, segs.tolist()) <= 0:
        return  # rounding made the ring self-overlapping; even-odd still works but area check does not apply
    check_cdt(P, segs, tri, [segs.tolist()])
    perm = np.random.default_rng(seed).permutation(len(P))
    inv = np.empty_like(perm)
    inv[perm] = np.arange(len(perm))
    assert orc.triangle_set(P[perm], constrained_delaunay2d(P[perm], inv[segs])) == orc.triangle_set(P, tri)


def test_segment_passing_around_a_whole_star():
    # found by stress testing: the segment 2-0 crosses every triangle around grid
    # point (9, 9) without touching it, so the walk meets a chain vertex twice
    # (a "slit" pseudo-polygon); the flip-based insertion handles it
    ring = [[13, 14], [9, 14], [1, 7]]
    inner = [[x, y] for x in range(0, 19, 3) for y in range(0, 19, 3) if [x, y] not in ring]
    pts = np.array(ring + inner)
    segs = np.array(loop_segments([0, 1, 2]))
    tri = constrained_delaunay2d(pts, segs)
    check_cdt(pts, segs, tri, [segs.tolist()])
    _assert_row_order_free(pts, segs, tri, seed=5)


def _assert_row_order_free(pts, segs, tri, *, seed, reverse_segments=False):
    """Five random row orders of the points (and the segments reversed) give the same triangles."""
    ref = orc.triangle_set(pts, tri)
    rng = np.random.default_rng(seed)
    for _ in range(5):
        perm = rng.permutation(len(pts))
        inv = np.empty_like(perm)
        inv[perm] = np.arange(len(perm))
        s = inv[segs][::-1] if reverse_segments else inv[segs]
        assert orc.triangle_set(pts[perm], constrained_delaunay2d(pts[perm], s)) == ref
