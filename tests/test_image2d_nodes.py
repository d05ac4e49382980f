"""Node selection: the chord rule by hand, simplified loops stay valid, interior nodes strictly inside."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from hdmesh.geometry.chord import chord_removable
from hdmesh.image2d.raster import raster_inside
from hdmesh.image2d.contours import loop_signed_area2, mask_loops
from hdmesh.image2d.nodes import interior_nodes, simplify_loops


def test_chord_rule_by_hand():
    # a square-ish loop with a small bump (node 2) and a big corner (node 4)
    xy = np.array([[0, 0], [2, 0], [4, 1], [6, 0], [8, 0], [8, 8], [0, 8]], dtype=np.int64)
    # Dmax 2: chords 0-2, 0-3, 0-4 pass (bump 1 < 2), 0-5 fails (node 4 at distance 5.66 from 0-(8,8))
    rem = chord_removable(xy, 2.0, np.inf)
    assert rem.tolist() == [False, True, True, True, False, False, False]
    # Dmax 0.5: chord 0-2 fails on node 1? no: node 1 is on chord 0-2 ((0,0)-(4,1)) at distance 0.485 < 0.5;
    # chord 0-3 fails (node 2 at distance 1): retained 2, node 1 removable
    rem = chord_removable(xy, 0.5, np.inf)
    assert rem[1] and not rem[2]
    # chord length cap 3: no chord longer than 3 -> only node 1 (chord 0-2 has length 4.1 > 3: retains 1)
    assert not chord_removable(xy, 2.0, 3.0).any()


def _segments_cross(p, q, r, s):
    def o(a, b, c):
        return int(np.sign((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])))

    def on(a, b, c):
        return min(a[0], b[0]) <= c[0] <= max(a[0], b[0]) and min(a[1], b[1]) <= c[1] <= max(a[1], b[1])

    d1, d2, d3, d4 = o(r, s, p), o(r, s, q), o(p, q, r), o(p, q, s)
    if d1 * d2 < 0 and d3 * d4 < 0:
        return True
    return (d1 == 0 and on(r, s, p)) or (d2 == 0 and on(r, s, q)) or (d3 == 0 and on(p, q, r)) or \
        (d4 == 0 and on(p, q, s))


def _check_simple(loops):
    segs = []
    for li, lp in enumerate(loops):
        assert len(lp) >= 3 and loop_signed_area2(lp) != 0
        for k in range(len(lp)):
            segs.append((li, k, len(lp), tuple(lp[k]), tuple(lp[(k + 1) % len(lp)])))
    for i in range(len(segs)):
        for j in range(i + 1, len(segs)):
            li, ki, ni, a, b = segs[i]
            lj, kj, nj, c, d = segs[j]
            if li == lj and ((ki + 1) % ni == kj or (kj + 1) % nj == ki):
                continue  # consecutive segments share a vertex
            assert not _segments_cross(np.array(a), np.array(b), np.array(c), np.array(d)), (segs[i], segs[j])


@settings(max_examples=25)
@given(st.integers(0, 10_000), st.floats(0.8, 4.0), st.floats(3.0, 20.0))
def test_simplified_loops_stay_simple_and_disjoint(seed, tol, cap):
    rng = np.random.default_rng(seed)
    m = ndimage.gaussian_filter(rng.random((40, 40)), 2.0) > 0.5
    raw = mask_loops(m)
    out = simplify_loops(raw, tolerance=tol, max_length=cap)
    assert len(out) == len(raw)
    for a, b in zip(raw, out):
        # a sub-sequence of the contour with the same start, orientation kept
        assert tuple(a[0]) == tuple(b[0])
        assert (loop_signed_area2(a) > 0) == (loop_signed_area2(b) > 0)
        pos = [int(np.flatnonzero((a == v).all(axis=1))[0]) for v in b]
        assert pos == sorted(pos)
        # the cap bounds the chords; removed runs lie within tol of them, so edges are <= cap + 2 tol
        assert np.all(np.hypot(*(np.roll(b, -1, axis=0) - b).T) <= max(cap, 1.0) + 2 * tol + 1e-9)
    _check_simple(out)


def _inside_exact(loops, x, y):
    """Even-odd point-in-polygon with python ints; None when on the boundary."""
    crossings = 0
    for lp in loops:
        for k in range(len(lp)):
            (x1, y1), (x2, y2) = lp[k].tolist(), lp[(k + 1) % len(lp)].tolist()
            if (x2 - x1) * (y - y1) - (y2 - y1) * (x - x1) == 0 and min(x1, x2) <= x <= max(x1, x2) \
                    and min(y1, y2) <= y <= max(y1, y2):
                return None
            if (y1 <= y < y2) or (y2 <= y < y1):
                # crossing abscissa > x  <=>  x1 + (y - y1)(x2 - x1)/(y2 - y1) > x
                num = (x1 - x) * (y2 - y1) + (y - y1) * (x2 - x1)
                if (num > 0) == (y2 - y1 > 0):
                    crossings += 1
    return crossings % 2 == 1


@settings(max_examples=15)
@given(st.integers(0, 10_000))
def test_raster_inside_is_exact(seed):
    rng = np.random.default_rng(seed)
    m = ndimage.gaussian_filter(rng.random((30, 34)), 2.0) > 0.5
    loops = simplify_loops(mask_loops(m), tolerance=2.5, max_length=12)
    if not loops:
        return
    seg = np.concatenate([np.column_stack([lp, np.roll(lp, -1, axis=0)]) for lp in loops])
    inside, on = raster_inside(seg, 30, 34)
    for y in range(30):
        for x in range(34):
            want = _inside_exact(loops, x, y)
            assert bool(on[y, x]) == (want is None), (x, y)
            assert bool(inside[y, x]) == bool(want), (x, y)


def test_interior_nodes_spacing_count_and_inside():
    m = np.zeros((50, 60), bool); m[5:45, 5:55] = True; m[20:30, 20:40] = False
    img = np.zeros(m.shape); img[:, 30:] = 200.0
    loops = simplify_loops(mask_loops(m), tolerance=1.0, max_length=10)
    from hdmesh.image2d.saliency import gradient, susan_response

    gx, gy = gradient(img)
    pts = interior_nodes(m, loops, count=40, spacing=5.0, corner_response=susan_response(img), grad2=gx * gx + gy * gy)
    assert len(pts) == 40
    for x, y in pts.tolist():
        assert _inside_exact(loops, x, y) is True and m[y, x]
    allp = np.concatenate([pts] + loops)
    d = np.hypot(*(allp[:, None, :] - pts[None, :, :]).transpose(2, 0, 1))
    d[d == 0] = np.inf
    assert d.min() >= 5.0
    # the edge at x = 30 is salient: the first nodes lie on it
    assert set(pts[:4, 0].tolist()) <= {29, 30} and 29 not in pts[4:, 0]
