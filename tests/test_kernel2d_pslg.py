"""General PSLG input of constrained_delaunay2d: Triangle's -p domain rule, hole seeds, region attributes.

Each small PSLG is checked exactly: every segment is an edge, every triangle is constrained
Delaunay (brute force against visible points), the domain is the one an independent flood fill
gives (tests/_pslg_oracle.py) and the one worked out by hand (areas by the shoelace formula),
attributes per region, and the result does not depend on the order of any input's rows.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from hdmesh.errors import (
    InputError,
    InvalidShapeError,
    NonFiniteError,
    OptionError,
    SegmentError,
)
from hdmesh.kernel.api import constrained_delaunay2d, delaunay2d

from . import _kernel2d_oracle as orc
from . import _pslg_oracle as po
from ._kernel2d_checks import check_triangulation


def ring(ids):
    ids = list(ids)
    return [[ids[i], ids[(i + 1) % len(ids)]] for i in range(len(ids))]


def with_free_points(pts, segs, free):
    """``pts`` plus the ``free`` points that are not already there and not on a segment (exact)."""
    P = [tuple(p) for p in pts]
    have = set(P)
    for q in free:
        q = tuple(int(v) for v in q)
        if q in have:
            continue
        on = False
        for a, b in segs:
            A, B = P[a], P[b]
            if po.orient_q(A, B, q) == 0 and min(A[0], B[0]) <= q[0] <= max(A[0], B[0]) \
                    and min(A[1], B[1]) <= q[1] <= max(A[1], B[1]):
                on = True
                break
        if not on:
            have.add(q)
            P.append(q)
    return np.array(P, dtype=np.int64)


def run_case(P, segs, *, holes=None, regions=None, convex_hull=False):
    """The checks every case shares; returns the result as a region map (coordinates -> attribute)."""
    P = np.asarray(P, dtype=np.int64)
    segs = np.asarray(segs, dtype=np.int64).reshape(-1, 2)
    out = constrained_delaunay2d(P, segs, holes=holes, regions=regions, convex_hull=convex_hull, rule="pslg")
    tri, attr = out if regions is not None else (out, None)
    assert tri.dtype == np.int64 and tri.shape[1] == 3
    # the triangulation of the whole hull that the domain is cut from: covers it, constrained Delaunay
    full = constrained_delaunay2d(P, segs, convex_hull=True)
    assert po.twice_area(P, full.tolist()) == orc.hull_twice_area(P)
    check_triangulation(P, full, constrained_edges=segs)
    po.assert_constrained_delaunay(P, full, segs.tolist())
    po.assert_segments_are_edges(full, segs.tolist())
    # the domain: Triangle's rule as an independent flood fill
    want = po.flood_domain(P, full.tolist(), segs.tolist(), holes or (), regions or (), convex_hull)
    got = {frozenset(t): (0.0 if attr is None else float(a)) for t, a in
           zip(tri.tolist(), attr.tolist() if attr is not None else [None] * len(tri))}
    assert got == want
    assert len(set(map(frozenset, tri.tolist()))) == len(tri)
    assert_row_order_free(P, segs, holes, regions, convex_hull, po.region_map(P, tri, attr))
    return tri, attr


def assert_row_order_free(P, segs, holes, regions, convex_hull, ref, rounds=4):
    rng = np.random.default_rng(len(P) * 7 + len(segs))
    for k in range(rounds):
        perm = rng.permutation(len(P))
        inv = np.empty_like(perm)
        inv[perm] = np.arange(len(perm))
        s = inv[segs][rng.permutation(len(segs))] if len(segs) else segs
        if len(s):
            flip = rng.random(len(s)) < 0.5
            s[flip] = s[flip][:, ::-1]
        h = None if holes is None else np.asarray(holes, float)[rng.permutation(len(holes))]
        r = None if regions is None else np.asarray(regions, float)[rng.permutation(len(regions))]
        shift = np.array([3 * k - 5, 2**40 * (k - 1)])
        out = constrained_delaunay2d(P[perm] + shift, s, holes=None if h is None else h + shift,
                                     regions=None if r is None else np.column_stack([r[:, :2] + shift, r[:, 2]]),
                                     convex_hull=convex_hull, rule="pslg")
        tri, attr = out if regions is not None else (out, None)
        assert po.region_map(P[perm], tri, attr) == ref


SQUARE = [[0, 0], [10, 0], [10, 10], [0, 10]]


def test_dangling_segments_inside_a_square():
    # a lone segment, an open path (its middle vertex of degree 2) and a "Y" (a vertex of degree 3)
    pts = SQUARE + [[1, 3], [4, 1], [2, 8], [4, 8], [5, 6], [8, 8], [8, 2], [6, 1]]
    segs = ring([0, 1, 2, 3]) + [[4, 5], [6, 7], [7, 8], [8, 9], [8, 10], [8, 11]]
    P = with_free_points(pts, segs, [[1, 5], [5, 3], [9, 5], [3, 5], [6, 9]])
    tri, _ = run_case(P, segs)
    po.assert_segments_are_edges(tri, segs)
    assert po.twice_area(P, tri.tolist()) == 200  # by hand: the whole square
    assert set(np.unique(tri).tolist()) == set(range(len(P)))


def test_dangling_segments_alone_are_eaten_unless_convex_hull():
    # no closed boundary: the hull flood goes around the segments and eats everything
    P = np.array(SQUARE + [[3, 3], [7, 6], [2, 7]])
    segs = [[4, 5], [5, 6]]
    tri, _ = run_case(P, segs)
    assert len(tri) == 0
    tri, _ = run_case(P, segs, convex_hull=True)
    assert po.twice_area(P, tri.tolist()) == 200
    po.assert_segments_are_edges(tri, segs)


def test_two_regions_sharing_a_boundary():
    # rectangle split by a shared segment 1-4; a third part (the top-right square) gets no region point
    pts = [[0, 0], [10, 0], [20, 0], [20, 10], [10, 10], [0, 10], [20, 20], [10, 20]]
    segs = ring([0, 1, 2, 3, 4, 5]) + [[1, 4], [3, 6], [6, 7], [7, 4]]
    P = with_free_points(pts, segs, [[3, 3], [6, 7], [15, 4], [12, 8], [17, 6], [14, 15], [5, 15]])
    regions = [[5.5, 5.25, 1.0], [15.0, 5.0, 2.5]]
    tri, attr = run_case(P, segs, regions=regions)
    po.assert_segments_are_edges(tri, segs)
    area = {}
    for t, a in zip(tri.tolist(), attr.tolist()):
        area[a] = area.get(a, 0) + orc.orient(*(P[i] for i in t))
    assert area == {1.0: 200, 2.5: 200, 0.0: 200}  # by hand: three 10x10 squares
    # the same with a hole seed in the unnamed square: it goes, the named ones stay
    tri, attr = run_case(P, segs, regions=regions, holes=[[15.5, 15.5]])
    assert po.twice_area(P, tri.tolist()) == 400 and set(attr.tolist()) == {1.0, 2.5}


def test_square_with_a_hole_seed_equals_even_odd():
    pts = SQUARE + [[3, 3], [7, 3], [7, 7], [3, 7]]
    segs = ring([0, 1, 2, 3]) + ring([4, 5, 6, 7])
    P = with_free_points(pts, segs, [[1, 1], [5, 5], [4, 6], [8, 9], [1, 8], [6, 4]])
    tri, _ = run_case(P, segs, holes=[[5.5, 4.25]])
    assert po.twice_area(P, tri.tolist()) == 200 - 32  # by hand
    # closed nested loops with the inner one a hole: the even-odd rule gives the same triangles
    assert po.region_map(P, tri) == po.region_map(P, constrained_delaunay2d(P, segs))
    # without the seed Triangle's rule keeps the inner square (even-odd would not)
    tri, _ = run_case(P, segs)
    assert po.twice_area(P, tri.tolist()) == 200


def test_concave_outline_is_eaten_from_the_hull():
    # a U: the notch (and the free points in it) is outside the domain
    pts = [[0, 0], [12, 0], [12, 10], [8, 10], [8, 4], [4, 4], [4, 10], [0, 10]]
    segs = ring(range(8))
    P = with_free_points(pts, segs, [[6, 8], [5, 6], [7, 9], [2, 2], [10, 6], [6, 2], [1, 9]])
    tri, _ = run_case(P, segs)
    assert po.twice_area(P, tri.tolist()) == po.twice_ring_area(P, list(range(8))) == 2 * (120 - 24)
    assert po.region_map(P, tri) == po.region_map(P, constrained_delaunay2d(P, segs))
    # a dangling segment in the notch lies outside the domain: eaten on both sides
    n = len(P)
    P2 = np.vstack([P, [[5, 9], [7, 5]]])
    tri2, _ = run_case(P2, segs + [[n, n + 1]])
    assert po.region_map(P2, tri2) == po.region_map(P, tri)
    # with convex_hull the notch stays
    tri3, _ = run_case(P, segs, convex_hull=True)
    assert po.twice_area(P, tri3.tolist()) == 240


def test_slits():
    # a slit from the boundary (vertex 1 of degree 3) and one floating free inside
    pts = [[0, 0], [5, 0], [10, 0], [10, 10], [0, 10], [5, 6], [2, 8], [4, 5]]
    segs = ring([0, 1, 2, 3, 4]) + [[1, 5], [6, 7]]
    P = with_free_points(pts, segs, [[4, 2], [6, 2], [5, 8], [8, 8], [1, 3]])
    tri, _ = run_case(P, segs)
    assert po.twice_area(P, tri.tolist()) == 200
    # both sides of each slit are in the domain
    for a, b in ([1, 5], [6, 7]):
        sides = [t for t in tri.tolist() if a in t and b in t]
        assert len(sides) == 2


def test_hole_seeds_in_a_removed_part_and_two_seeds_in_one_hole():
    pts = SQUARE + [[3, 3], [7, 3], [7, 7], [3, 7], [12, 5]]
    segs = ring([0, 1, 2, 3]) + ring([4, 5, 6, 7])
    P = np.array(pts + [[5, 5]])
    one, _ = run_case(P, segs, holes=[[4.5, 4.0]])
    two, _ = run_case(P, segs, holes=[[4.5, 4.0], [6.5, 6.0], [11.0, 5.0]])  # the last in the eaten hull part
    assert po.region_map(P, one) == po.region_map(P, two)


def test_no_segments():
    P = np.array(SQUARE + [[3, 4], [6, 7]])
    assert len(constrained_delaunay2d(P, [], rule="pslg")) == 0
    full = constrained_delaunay2d(P, np.zeros((0, 2), int), convex_hull=True)
    assert po.region_map(P, full) == po.region_map(P, delaunay2d(P))


def test_hull_segments_keep_the_hull():
    # the convex hull as segments: Triangle's rule keeps it all, as delaunay2d
    from ._kernel2d_checks import lattice_circle

    circ = lattice_circle(65)
    circ = circ[np.argsort(np.arctan2(circ[:, 1], circ[:, 0]))]
    segs = ring(range(len(circ)))
    assert po.region_map(circ, constrained_delaunay2d(circ, segs, rule="pslg")) == po.region_map(circ, delaunay2d(circ))


def test_seeds_on_a_non_segment_edge_are_fine():
    # (5, 5) is on the diagonal of the square (not a segment): both sides are one region
    P = np.array(SQUARE)
    tri, attr = constrained_delaunay2d(P, ring([0, 1, 2, 3]), regions=[[5, 5, 3.0]])
    assert len(tri) == 2 and attr.tolist() == [3.0, 3.0]
    assert len(constrained_delaunay2d(P, ring([0, 1, 2, 3]), holes=[[5, 5]])) == 0


def test_seed_coordinates_exact_far_from_the_origin():
    # points near 2**62: the seed must be compared exactly in the points' own coordinates
    base = 2**52  # float64 holds the seeds below exactly; the points are ints
    pts = np.array([[0, 0], [8, 0], [8, 8], [0, 8], [2, 2], [6, 2], [6, 6], [2, 6]], np.int64) + base
    segs = ring([0, 1, 2, 3]) + ring([4, 5, 6, 7])
    tri = constrained_delaunay2d(pts, segs, holes=[[base + 4.0, base + 3.0]])
    assert len(tri) == 8
    with pytest.raises(InputError, match="on the segment 4-5"):
        constrained_delaunay2d(pts, segs, holes=[[base + 4.0, base + 2.0]])
    # integer seeds are taken as given, also where float64 cannot hold them (2**62 + 4 is not a float)
    base = 2**62
    pts = pts - 2**52 + base
    tri, attr = constrained_delaunay2d(pts, segs, regions=[[base + 4, base + 3, 5], [base + 1, base + 4, 6]])
    assert len(tri) == 10 and sorted(attr.tolist()) == [5.0] * 2 + [6.0] * 8
    with pytest.raises(InputError, match=r"holes row 0 \(4611686018427387908, 4611686018427387906\) lies exactly on"):
        constrained_delaunay2d(pts, segs, holes=np.array([[base + 4, base + 2]], np.uint64))


@pytest.mark.parametrize("holes, match", [
    ([[11.0, 5.0]], "outside the convex hull"),
    ([[-1e300, 5.0]], "outside the convex hull"),
    ([[3.0, 3.0]], "exactly on point 4"),
    ([[5.0, 3.0]], "exactly on the segment 4-5"),
    ([[0.0, 4.0]], "exactly on the segment 0-3"),
])
def test_bad_hole_seeds(holes, match):
    pts = SQUARE + [[3, 3], [7, 3], [7, 7], [3, 7]]
    segs = ring([0, 1, 2, 3]) + ring([4, 5, 6, 7])
    with pytest.raises(InputError, match=match):
        constrained_delaunay2d(pts, segs, holes=holes)


def test_seed_on_the_hull_boundary_that_is_not_a_segment():
    pts = SQUARE + [[3, 3], [7, 3], [7, 7]]
    with pytest.raises(InputError, match="boundary of the convex hull"):
        constrained_delaunay2d(pts, ring([4, 5, 6]), holes=[[5.0, 0.0]])


@pytest.mark.parametrize("kw, err, match", [
    ({"holes": [[np.nan, 1.0]]}, NonFiniteError, "holes row 0 is not finite"),
    ({"holes": [[1.0, 2.0], [np.inf, 1.0]]}, NonFiniteError, "holes row 1 is not finite"),
    ({"regions": [[1.0, 2.0, np.nan]]}, NonFiniteError, "regions row 0 is not finite"),
    ({"holes": [[1.0, 2.0, 3.0]]}, InvalidShapeError, r"holes must have shape \(k, 2\)"),
    ({"holes": [1.0, 2.0]}, InvalidShapeError, r"holes must have shape \(k, 2\)"),
    ({"regions": [[1.0, 2.0]]}, InvalidShapeError, r"regions must have shape \(k, 3\)"),
    ({"regions": [[1.0, 2.0, 3.0, 0.5]]}, InvalidShapeError, "maximum area"),
    ({"regions": [["a", "b", "c"]]}, InvalidShapeError, "regions could not be read"),
    ({"holes": [[5.0, 5.0]], "rule": "even-odd"}, OptionError, "rule='pslg'"),
    ({"rule": "nonzero"}, OptionError, "rule must be one of"),
    ({"regions": [[1.0, 1.0, 1.0], [9.0, 9.0, 2.0]]}, InputError, "rows 0 and 1 lie in the same region"),
    ({"regions": [[5.0, 5.5, 1.0]], "holes": [[5.0, 4.5]]}, InputError, "regions row 0 .* in a hole"),
])
def test_bad_seed_arguments(kw, err, match):
    with pytest.raises(err, match=match):
        constrained_delaunay2d(SQUARE + [[4, 6]], ring([0, 1, 2, 3]), **kw)


def test_same_attribute_twice_in_one_region_is_fine():
    _tri, attr = constrained_delaunay2d(SQUARE, ring([0, 1, 2, 3]), regions=[[1, 1, 4.0], [9, 9, 4.0]])
    assert attr.tolist() == [4.0, 4.0]


def test_open_segments_need_the_pslg_rule():
    with pytest.raises(SegmentError, match="rule='pslg'"):
        constrained_delaunay2d(SQUARE + [[4, 6]], [[0, 1], [1, 2]])
    assert len(constrained_delaunay2d(SQUARE + [[4, 6]], [[0, 1], [1, 2]], rule="pslg")) == 0


def test_points_on_segments_and_crossings_stay_refused():
    pts = SQUARE + [[2, 2], [8, 8], [5, 5], [2, 8], [8, 1]]
    with pytest.raises(SegmentError, match="point 6 lies in the interior of segments row 4"):
        constrained_delaunay2d(pts, ring([0, 1, 2, 3]) + [[4, 5]], rule="pslg")
    with pytest.raises(SegmentError, match="crosses segments row"):
        constrained_delaunay2d(pts, ring([0, 1, 2, 3]) + [[4, 6], [7, 8]], rule="pslg")
    with pytest.raises(SegmentError, match="repeat"):
        constrained_delaunay2d(pts, ring([0, 1, 2, 3]) + [[4, 6], [6, 4]], rule="pslg")


# ---------------------------------------------------------------- random PSLGs against the flood fill


@st.composite
def random_pslg(draw):
    """Random points, a random subset of their Delaunay edges as segments (never crossing), seeds."""
    n = draw(st.integers(6, 40))
    coords = draw(st.lists(st.tuples(st.integers(0, 200), st.integers(0, 200)), min_size=n, max_size=n, unique=True))
    frac = draw(st.sampled_from([0.2, 0.5, 0.8]))
    nholes = draw(st.integers(0, 2))
    nregions = draw(st.integers(0, 3))
    convex = draw(st.booleans())
    seed = draw(st.integers(0, 2**31))
    return np.array(coords, np.int64), frac, nholes, nregions, convex, seed


@given(random_pslg())
def test_property_random_pslgs_match_the_flood_fill(case):
    P, frac, nholes, nregions, convex, seed = case
    if orc.hull_twice_area(P) == 0:
        return
    rng = np.random.default_rng(seed)
    dt = delaunay2d(P)
    edges = sorted({(min(a, b), max(a, b)) for t in dt.tolist() for a, b in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0]))})
    pick = rng.random(len(edges)) < frac
    segs = np.array([e for e, k in zip(edges, pick) if k], np.int64).reshape(-1, 2)
    try:
        full = constrained_delaunay2d(P, segs, convex_hull=True)
    except SegmentError:
        return  # a Delaunay edge through a collinear point
    # seeds: centroids of random triangles (floats, strictly inside), distinct regions per component
    cents = [tuple(float(v) for v in P[t].mean(axis=0)) for t in full.tolist()]
    picks = rng.permutation(len(cents))
    holes = [cents[k] for k in picks[:nholes]]
    regions = [(*cents[k], float(j + 1)) for j, k in enumerate(picks[nholes:nholes + nregions])]
    kw = {"holes": holes or None, "regions": regions or None, "convex_hull": convex}
    try:
        out = constrained_delaunay2d(P, segs, rule="pslg", **kw)
    except InputError as exc:
        # only the documented refusals: a region point in a removed part or two in one region
        assert "in a hole" in str(exc) or "same region" in str(exc), str(exc)
        return
    tri, attr = out if regions else (out, None)
    want = po.flood_domain(P, full.tolist(), segs.tolist(), holes, regions, convex)
    got = {frozenset(t): 0.0 if attr is None else float(a) for t, a in zip(tri.tolist(), [None] * len(tri) if attr is None else attr.tolist())}
    assert got == want
    po.assert_constrained_delaunay(P, tri, segs.tolist())


# ---------------------------------------------------------------- Triangle itself, where installed


def _triangle_or_skip():
    return pytest.importorskip("triangle", reason="the triangle package (Triangle's Python bindings) is not installed")


@pytest.mark.parametrize("seed", range(6))
def test_against_triangle_on_random_pslgs(seed):
    tr = _triangle_or_skip()
    rng = np.random.default_rng(100 + seed)
    P = np.unique(rng.integers(0, 10**6, size=(120, 2)), axis=0)
    dt = delaunay2d(P)
    edges = sorted({(min(a, b), max(a, b)) for t in dt.tolist() for a, b in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0]))})
    segs = np.array([e for e in edges if rng.random() < 0.3], np.int64)
    full = constrained_delaunay2d(P, segs, convex_hull=True)
    picks = rng.permutation(len(full))
    holes = [P[t].mean(axis=0) for t in full[picks[:2]]]
    regions = [[*P[t].mean(axis=0), float(k + 1)] for k, t in enumerate(full[picks[2:6]])]
    for switches, kw in (("p", {}), ("pc", {"convex_hull": True}), ("p", {"holes": holes}),
                         ("pA", {"regions": regions}), ("pcA", {"regions": regions, "holes": holes, "convex_hull": True})):
        data = {"vertices": P.astype(float), "segments": segs}
        if "holes" in kw:
            data["holes"] = np.array(kw["holes"])
        if "regions" in kw:
            data["regions"] = np.column_stack([np.array(regions), np.zeros(len(regions))])
        ref = tr.triangulate(data, switches)
        assert len(ref["vertices"]) == len(P), "Triangle added points"
        ref_tri = ref.get("triangles", np.zeros((0, 3), int))
        try:
            out = constrained_delaunay2d(P, segs, rule="pslg", **kw)
        except InputError as exc:
            assert "in a hole" in str(exc) or "same region" in str(exc)
            continue
        if "regions" in kw:
            tri, attr = out
            want = {frozenset(t): float(a) for t, a in zip(ref_tri.tolist(), ref["triangle_attributes"][:, 0])}
            assert {frozenset(t): float(a) for t, a in zip(tri.tolist(), attr.tolist())} == want
        else:
            assert set(map(frozenset, out.tolist())) == set(map(frozenset, ref_tri.tolist()))
