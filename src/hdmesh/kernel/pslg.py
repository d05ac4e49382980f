"""The domain of a planar straight-line graph (PSLG) by Triangle's ``-p`` rule, hole seeds and regions.

Private: call :func:`hdmesh.constrained_delaunay2d` with ``rule="pslg"`` (or ``holes=`` /
``regions=`` / ``convex_hull=True``), which validates the arguments once and hands this module
the constrained Delaunay triangulation of the whole convex hull (ghosts included, constraint
flags ``tc`` from :func:`hdmesh.kernel.cdt.insert_segments`).

Why components
--------------
Triangle's rule removes triangles by *flooding*: from the convex hull inward through hull edges
that are not segments (concavities are eaten; Triangle's ``-c`` keeps the hull), and from each
hole seed outward, never crossing a segment.  Both floods move between triangles that share a
non-segment edge, so the removed set is a union of *components* of the graph "real triangles,
adjacent across an edge that is not a segment".  We label those components once
(:func:`components`); then the hull flood removes every component that touches a ghost triangle
across a non-segment edge, a hole seed removes its component, and a region point gives its
component an attribute.  Every decision is per component, so it depends only on the point set,
the segment set and the seed set: the labelling is canonical because the CDT is.

Locating a seed exactly
-----------------------
Seeds are floats in the points' coordinates.  A float is a dyadic rational, so the seed minus the
(integer) origin of the local frame is an exact :class:`fractions.Fraction`.  A numba scan
(:func:`_scan`) evaluates the three orientations of the seed against every triangle in float64
with a bound on their error: a triangle where all three are certainly positive holds the seed
strictly inside, and is the answer; otherwise the few triangles that may hold it (all three
orientations above minus the bound) are decided with exact rational arithmetic in Python.  The
rules for seeds on the boundary of triangles (depending only on the input, not on which
triangulation was built):

* on a point (a vertex): refused, the seed is ambiguous;
* in the interior of a segment: refused, it is on both sides;
* in the interior of an edge that is not a segment: fine, both triangles are in one component;
* on or outside the boundary of the convex hull of the points: refused.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
from numba import njit

from hdmesh.errors import InputError, InvalidShapeError, NonFiniteError

__all__ = ["as_seeds", "pslg_domain"]

# error bound factor of the float orientation filter (see _scan): generous on purpose, a loose
# bound only sends a few more triangles to the exact test
_FILTER = 2.0**-45


def as_seeds(seeds, name: str, columns: int) -> np.ndarray:
    """``seeds`` as a (k, columns) array, or a one-line typed error naming the row.

    Integer input stays int64 (a seed near ``2**62`` given as an integer is located as given, not
    rounded to a float first); anything else becomes float64.
    """
    try:
        raw = np.asarray(seeds)
        if raw.dtype.kind == "i" or (raw.dtype.kind == "u" and raw.size and int(raw.max()) < 2**63):
            return _checked(raw.astype(np.int64), name, columns)
        a = np.asarray(seeds, dtype=np.float64)
    except (ValueError, TypeError) as exc:
        raise InvalidShapeError(f"{name} could not be read as a numeric array: {exc}") from None
    return _checked(a, name, columns)


def _checked(a, name: str, columns: int) -> np.ndarray:
    if a.size == 0:
        return np.zeros((0, columns), np.float64)
    if a.ndim != 2 or a.shape[1] != columns:
        want = "(k, 2) (x, y)" if columns == 2 else "(k, 3) (x, y, attribute)"
        hint = ""
        if columns == 3 and a.ndim == 2 and a.shape[1] == 4:
            hint = ("; Triangle's fourth column (a maximum area) is not supported: hdmesh adds no points, "
                    "drop the column")
        raise InvalidShapeError(f"{name} must have shape {want}, got shape {a.shape}{hint}")
    finite = np.isfinite(a).all(axis=1)
    if not finite.all():
        i = int(np.argmin(finite))
        raise NonFiniteError(f"{name} row {i} is not finite: {a[i].tolist()}")
    return a


@njit(cache=True)
def components(tv, tn, tc, ntri):
    """Label real triangles by components across non-segment edges.

    Returns ``(comp, ncomp, on_hull)``: ``comp[t]`` the component of triangle ``t`` (-1 for
    ghosts), and ``on_hull[c]`` True when component ``c`` reaches a ghost triangle across a hull
    edge that is not a segment (the hull flood of Triangle's ``-p`` enters it there).
    """
    comp = np.full(ntri, -1, np.int32)
    stack = np.empty(ntri, np.int32)
    on_hull = np.zeros(ntri, np.bool_)
    ncomp = 0
    for s in range(ntri):
        if tv[s, 2] < 0 or comp[s] >= 0:
            continue
        comp[s] = ncomp
        sp = 0
        stack[sp] = s
        sp += 1
        while sp > 0:
            sp -= 1
            t = stack[sp]
            for i in range(3):
                if tc[t, i] != 0:
                    continue
                o = tn[t, i]
                if tv[o, 2] < 0:
                    on_hull[ncomp] = True
                elif comp[o] < 0:
                    comp[o] = ncomp
                    stack[sp] = o
                    sp += 1
        ncomp += 1
    return comp, ncomp, on_hull[:ncomp].copy()


@njit(cache=True)
def _scan(xs, ys, tv, ntri, sx, sy):
    """Float filter: (a triangle certainly holding (sx, sy) strictly inside or -1, candidate triangles).

    The orientation ``o = (bx-ax)(sy-ay) - (by-ay)(sx-ax)`` is computed in float64 with the
    integer differences exact (below 2**27) and ``sx``, ``sy`` correctly rounded; its error is
    below a few units of 2**-53 times ``(|bx-ax| + |by-ay|) (|sx| + |sy| + |ax| + |ay|)``, so
    ``_FILTER = 2**-45`` times that bounds it with a wide margin.
    """
    cand = np.empty(16, np.int64)
    nc = 0
    for t in range(ntri):
        if tv[t, 2] < 0:
            continue
        sure = True
        maybe = True
        for i in range(3):
            a = tv[t, (i + 1) % 3]
            b = tv[t, (i + 2) % 3]
            ax = float(xs[a])
            ay = float(ys[a])
            dx = float(xs[b] - xs[a])
            dy = float(ys[b] - ys[a])
            o = dx * (sy - ay) - dy * (sx - ax)
            err = _FILTER * (abs(dx) + abs(dy)) * (abs(sx) + abs(sy) + abs(ax) + abs(ay) + 1.0)
            if o <= err:
                sure = False
            if o < -err:
                maybe = False
                break
        if sure:
            return t, cand[:0].copy()
        if maybe:
            if nc == cand.shape[0]:
                bigger = np.empty(2 * nc, np.int64)
                bigger[:nc] = cand[:nc]
                cand = bigger
            cand[nc] = t
            nc += 1
    return -1, cand[:nc].copy()


def _orient_exact(local, a: int, b: int, s) -> int:
    ax, ay = int(local[a, 0]), int(local[a, 1])
    o = (int(local[b, 0]) - ax) * (s[1] - ay) - (int(local[b, 1]) - ay) * (s[0] - ax)
    return (o > 0) - (o < 0)


def locate(local, tv, tn, tc, ntri, exact, what: str) -> int:
    """The triangle holding the seed ``exact`` under the module's rules, or a one-line InputError.

    ``exact`` is the seed in the local frame as a pair of Fractions; ``what`` names it in
    messages (``holes row 2 (x, y)``).
    """
    hi = local.max(axis=0)
    if exact[0] < 0 or exact[1] < 0 or exact[0] > int(hi[0]) or exact[1] > int(hi[1]):
        raise InputError(f"{what} lies outside the convex hull of the points")
    xs = np.ascontiguousarray(local[:, 0])
    ys = np.ascontiguousarray(local[:, 1])
    # correctly rounded from the exact value: the filter's error bound assumes it
    t, cand = _scan(xs, ys, tv, ntri, float(exact[0]), float(exact[1]))
    if t >= 0:
        return int(t)
    on_edge = -1
    for t in cand.tolist():
        o = [_orient_exact(local, int(tv[t, (i + 1) % 3]), int(tv[t, (i + 2) % 3]), exact) for i in range(3)]
        if min(o) < 0:
            continue
        zeros = [i for i in range(3) if o[i] == 0]
        if not zeros:
            return t
        if len(zeros) == 2:
            v = int(tv[t, 3 - zeros[0] - zeros[1]])
            raise InputError(f"{what} lies exactly on point {v}; move it off the points")
        i = zeros[0]
        a, b = int(tv[t, (i + 1) % 3]), int(tv[t, (i + 2) % 3])
        if tc[t, i]:
            raise InputError(f"{what} lies exactly on the segment {min(a, b)}-{max(a, b)}; move it to one side")
        if tv[tn[t, i], 2] < 0:
            raise InputError(f"{what} lies on the boundary of the convex hull of the points (edge {a}-{b})")
        on_edge = t  # interior of a non-segment edge: both sides are one component
    if on_edge >= 0:
        return on_edge
    raise InputError(f"{what} lies outside the convex hull of the points")


def _exact_local(row, origin) -> tuple:
    # Fraction of a float or an int is exact: the seed as given, in the local frame
    return (Fraction(row[0].item()) - int(origin[0]), Fraction(row[1].item()) - int(origin[1]))


def _seed_name(name: str, i: int, row) -> str:
    return f"{name} row {i} ({row[0].item()!r}, {row[1].item()!r})"


def pslg_domain(local, origin, tv, tn, tc, ntri, holes, regions, convex_hull: bool):
    """Kept triangles (m, 3) int64 and their attributes (m,) float64 by Triangle's ``-p`` rule.

    ``holes`` (h, 2) and ``regions`` (r, 3) are validated float64 arrays in the points'
    coordinates, ``origin`` the integer translation of the local frame.  A component without a
    region point gets attribute 0.0 (Triangle's default).  Two region points in one component
    with different attributes are refused (Triangle would let the later row win, which depends
    on row order); a region point in a removed component is refused (Triangle ignores it
    silently, which hides a misplaced point).
    """
    comp, ncomp, on_hull = components(tv, tn, tc, ntri)
    removed = np.zeros(ncomp, bool) if convex_hull else on_hull.copy()
    for i, row in enumerate(holes):
        what = _seed_name("holes", i, row)
        t = locate(local, tv, tn, tc, ntri, _exact_local(row, origin), what)
        removed[comp[t]] = True
    attr = np.zeros(ncomp, np.float64)
    owner = np.full(ncomp, -1, np.int64)
    for i, row in enumerate(regions):
        what = _seed_name("regions", i, row)
        t = locate(local, tv, tn, tc, ntri, _exact_local(row, origin), what)
        c = comp[t]
        if removed[c]:
            raise InputError(f"{what} lies in a hole or outside the domain (a removed part)")
        if owner[c] >= 0 and attr[c] != float(row[2]):
            j = int(owner[c])
            raise InputError(f"regions rows {j} and {i} lie in the same region with different attributes "
                             f"({attr[c]!r} and {float(row[2])!r})")
        owner[c] = i
        attr[c] = float(row[2])
    return _kept(tv, comp, removed, attr, ntri)


@njit(cache=True)
def _kept(tv, comp, removed, attr, ntri):
    m = 0
    for t in range(ntri):
        if comp[t] >= 0 and not removed[comp[t]]:
            m += 1
    out = np.empty((m, 3), np.int64)
    val = np.empty(m, np.float64)
    k = 0
    for t in range(ntri):
        c = comp[t]
        if c >= 0 and not removed[c]:
            out[k, 0] = tv[t, 0]
            out[k, 1] = tv[t, 1]
            out[k, 2] = tv[t, 2]
            val[k] = attr[c]
            k += 1
    return out, val
