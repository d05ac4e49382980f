"""Independent references for the PSLG tests (Python integers and Fractions, no hdmesh code).

* :func:`flood_domain`: Triangle's ``-p`` rule written out as a flood fill over a triangulation
  of the convex hull (the one hdmesh returns with ``convex_hull=True``, whose own correctness is
  checked separately: it covers the hull and is constrained Delaunay).
* :func:`assert_constrained_delaunay`: the empty-circumcircle property against every visible
  point, by brute force.
* :func:`region_map`: a result as ``{triangle as a set of coordinates: attribute}``, which does
  not depend on row numbers, to compare results of permuted inputs.
"""

from __future__ import annotations

from collections import deque
from fractions import Fraction

from . import _kernel2d_oracle as orc


def _pt(P, i):
    return (int(P[i][0]), int(P[i][1]))


def orient_q(p, q, r):
    """Exact orientation of three points with Fraction or int coordinates."""
    return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])


def twice_ring_area(P, ring):
    """Twice the signed area of the polygon through the rows ``ring`` of ``P`` (shoelace)."""
    s = 0
    for k in range(len(ring)):
        (ax, ay), (bx, by) = _pt(P, ring[k]), _pt(P, ring[(k + 1) % len(ring)])
        s += ax * by - bx * ay
    return s


def twice_area(P, tri):
    return sum(orc.orient(P[a], P[b], P[c]) for a, b, c in tri)


def _edges(t):
    a, b, c = t
    return [(min(a, b), max(a, b)), (min(b, c), max(b, c)), (min(c, a), max(c, a))]


def contains_strictly(P, t, s) -> bool:
    a, b, c = (_pt(P, i) for i in t)
    return orient_q(a, b, s) > 0 and orient_q(b, c, s) > 0 and orient_q(c, a, s) > 0


def flood_domain(P, full, segments, holes=(), regions=(), convex_hull=False):
    """``{frozenset(vertex ids): attribute}`` of the triangles Triangle's ``-p`` rule keeps.

    ``full``: a triangulation of the convex hull with every segment an edge.  Seeds must lie
    strictly inside a triangle of ``full`` (the tests place them so).
    """
    full = [tuple(int(v) for v in t) for t in full]
    segs = {(min(int(a), int(b)), max(int(a), int(b))) for a, b in segments}
    by_edge = {}
    for k, t in enumerate(full):
        for e in _edges(t):
            by_edge.setdefault(e, []).append(k)

    def flood(starts):
        seen = set(starts)
        todo = deque(starts)
        while todo:
            k = todo.popleft()
            for e in _edges(full[k]):
                if e in segs:
                    continue
                for j in by_edge[e]:
                    if j not in seen:
                        seen.add(j)
                        todo.append(j)
        return seen

    def seed_triangle(s):
        s = (Fraction(s[0]), Fraction(s[1]))
        hits = [k for k, t in enumerate(full) if contains_strictly(P, t, s)]
        assert len(hits) == 1, f"test seed {s} is not strictly inside one triangle"
        return hits[0]

    removed = set()
    if not convex_hull:
        removed |= flood([by_edge[e][0] for e in by_edge if len(by_edge[e]) == 1 and e not in segs])
    for h in holes:
        removed |= flood([seed_triangle(h)])
    attr = {}
    for x, y, a in regions:
        for k in flood([seed_triangle((x, y))]):
            attr[k] = float(a)
    return {frozenset(t): attr.get(k, 0.0) for k, t in enumerate(full) if k not in removed}


def region_map(P, tri, attr=None):
    """``{frozenset of vertex coordinates: attribute}``: independent of row order."""
    out = {}
    for k, t in enumerate(tri.tolist()):
        key = frozenset(_pt(P, i) for i in t)
        assert key not in out, "a triangle repeats"
        out[key] = 0.0 if attr is None else float(attr[k])
    return out


def _crosses_properly(p, q, a, b) -> bool:
    d1, d2 = orient_q(p, q, a), orient_q(p, q, b)
    d3, d4 = orient_q(a, b, p), orient_q(a, b, q)
    return ((d1 > 0 and d2 < 0) or (d1 < 0 and d2 > 0)) and ((d3 > 0 and d4 < 0) or (d3 < 0 and d4 > 0))


def assert_constrained_delaunay(P, tri, segments):
    """No point strictly inside a kept triangle's circumcircle is visible from inside the triangle.

    Visibility is tested from the centroid and from a point near each corner (exact Fractions):
    a segment to the point that properly crosses a constraint hides it.  A constrained Delaunay
    triangle passes (it has no visible point inside its circle); a wrong diagonal does not.
    """
    segs = [(_pt(P, a), _pt(P, b)) for a, b in segments]
    n = len(P)
    for t in tri.tolist():
        a, b, c = (_pt(P, i) for i in t)
        assert orc.orient(a, b, c) > 0, "a triangle is not counter-clockwise"
        samples = [tuple(Fraction(wa * a[k] + wb * b[k] + wc * c[k], 6) for k in range(2))
                   for wa, wb, wc in ((2, 2, 2), (4, 1, 1), (1, 4, 1), (1, 1, 4))]
        for j in range(n):
            if j in t:
                continue
            p = _pt(P, j)
            if orc.incircle_det(a, b, c, p) <= 0:
                continue
            for s in samples:
                assert any(_crosses_properly(s, p, u, v) for u, v in segs), (
                    f"point {j} {p} lies inside the circumcircle of {t} and is visible from it")


def assert_segments_are_edges(tri, segments):
    edges = {e for t in tri.tolist() for e in _edges(t)}
    for a, b in segments:
        assert (min(a, b), max(a, b)) in edges, f"segment {a}-{b} is not an edge of the result"
