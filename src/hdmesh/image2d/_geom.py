"""Compiled geometric loops shared by node selection and the hierarchy (numba).

Exact decisions (is a node inside a closed triangle, a loop's area sign) use
int64 arithmetic on pixel coordinates: |coordinate| < 2^20 keeps every
product below 2^42, so nothing overflows.  Only the chord distances of
section 2.2 are floats: they choose *candidates*, never validity.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hdmesh.predicates import incircle, orient2d

__all__ = ["chord_removable", "chord_distances", "PointGrid", "triangle_is_empty", "select_spaced",
           "raster_inside", "greedy_independent"]


@njit(cache=True)
def _seg_dist(px, py, ax, ay, bx, by):
    dx = bx - ax
    dy = by - ay
    l2 = dx * dx + dy * dy
    if l2 == 0.0:
        return np.sqrt((px - ax) ** 2 + (py - ay) ** 2)
    t = ((px - ax) * dx + (py - ay) * dy) / l2
    if t < 0.0:
        t = 0.0
    elif t > 1.0:
        t = 1.0
    qx = ax + t * dx - px
    qy = ay + t * dy - py
    return np.sqrt(qx * qx + qy * qy)


@njit(cache=True)
def chord_removable(xy, dmax, max_len):
    """Section 2.2 on one closed loop ``xy`` (n, 2): which nodes become removable.

    Node 0 is the initial node.  A chord runs from the initial node ``i`` to
    the chord node ``j`` (first ``i + 2``); if every node strictly between is
    at distance ``< dmax`` from the chord (segment distance), ``j`` advances;
    otherwise the in-between node of largest distance (the first one on a
    tie) is retained, the nodes between it and ``i`` become removable, and it
    is the next initial node.  The loop closes at node ``n`` = node 0.
    ``max_len`` (> 0) additionally retains ``j - 1`` when the chord would be
    longer than it (used for the initial node selection only; ``inf`` off);
    the loop edges left are then at most ``max_length + 2 dmax`` long.
    """
    n = xy.shape[0]
    rem = np.zeros(n, dtype=np.bool_)
    if n < 4:
        return rem
    ml2 = max_len * max_len
    i = 0
    j = 2
    while j <= n:
        ax = float(xy[i, 0]); ay = float(xy[i, 1])
        jj = j % n
        bx = float(xy[jj, 0]); by = float(xy[jj, 1])
        if (bx - ax) ** 2 + (by - ay) ** 2 > ml2:
            for k in range(i + 1, j - 1):
                rem[k] = True
            i = j - 1
            j = i + 2
            continue
        best = -1.0
        m = -1
        for k in range(i + 1, j):
            d = _seg_dist(float(xy[k, 0]), float(xy[k, 1]), ax, ay, bx, by)
            if d > best:
                best = d
                m = k
        if best >= dmax:
            for k in range(i + 1, m):
                rem[k] = True
            i = m
            j = m + 2
        else:
            j += 1
    for k in range(i + 1, n):
        rem[k] = True
    return rem


@njit(cache=True)
def chord_distances(xy):
    """Distance of every loop node to the chord between its two loop neighbours (float64 (n,))."""
    n = xy.shape[0]
    out = np.zeros(n, dtype=np.float64)
    for k in range(n):
        a = (k - 1) % n
        b = (k + 1) % n
        out[k] = _seg_dist(float(xy[k, 0]), float(xy[k, 1]), float(xy[a, 0]), float(xy[a, 1]),
                           float(xy[b, 0]), float(xy[b, 1]))
    return out


class PointGrid:
    """A uniform bucket grid over integer points for small-window queries."""

    def __init__(self, points, cell: int):
        pts = np.ascontiguousarray(points, dtype=np.int64)
        self.points = pts
        self.cell = max(1, int(cell))
        if len(pts):
            self.x0, self.y0 = int(pts[:, 0].min()), int(pts[:, 1].min())
            self.nx = int((pts[:, 0].max() - self.x0) // self.cell) + 1
            self.ny = int((pts[:, 1].max() - self.y0) // self.cell) + 1
        else:
            self.x0 = self.y0 = 0
            self.nx = self.ny = 1
        cx = (pts[:, 0] - self.x0) // self.cell
        cy = (pts[:, 1] - self.y0) // self.cell
        cid = cy * self.nx + cx
        self.order = np.argsort(cid, kind="stable").astype(np.int64)
        self.start = np.searchsorted(cid[self.order], np.arange(self.nx * self.ny + 1)).astype(np.int64)

    def args(self):
        return (self.points, self.order, self.start, self.x0, self.y0, self.nx, self.ny, self.cell)


@njit(cache=True)
def _orient(ax, ay, bx, by, cx, cy):
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


@njit(cache=True)
def triangle_is_empty(u, v, w, alive, points, order, start, x0, y0, nx, ny, cell):
    """True when no alive point other than u, v, w lies in the *closed* triangle u-v-w.

    A degenerate (collinear) triangle is the segment hull of its corners.
    """
    ux, uy = points[u, 0], points[u, 1]
    vx, vy = points[v, 0], points[v, 1]
    wx, wy = points[w, 0], points[w, 1]
    s = _orient(ux, uy, vx, vy, wx, wy)
    lox = min(ux, vx, wx); hix = max(ux, vx, wx)
    loy = min(uy, vy, wy); hiy = max(uy, vy, wy)
    c0x = max((lox - x0) // cell, 0); c1x = min((hix - x0) // cell, nx - 1)
    c0y = max((loy - y0) // cell, 0); c1y = min((hiy - y0) // cell, ny - 1)
    for cy in range(c0y, c1y + 1):
        for cx in range(c0x, c1x + 1):
            c = cy * nx + cx
            for t in range(start[c], start[c + 1]):
                p = order[t]
                if p == u or p == v or p == w or not alive[p]:
                    continue
                px = points[p, 0]; py = points[p, 1]
                if px < lox or px > hix or py < loy or py > hiy:
                    continue
                if s == 0:
                    if _orient(ux, uy, wx, wy, px, py) == 0 and _orient(ux, uy, vx, vy, px, py) == 0:
                        return False
                    continue
                o1 = _orient(ux, uy, vx, vy, px, py)
                o2 = _orient(vx, vy, wx, wy, px, py)
                o3 = _orient(wx, wy, ux, uy, px, py)
                if s > 0:
                    if o1 >= 0 and o2 >= 0 and o3 >= 0:
                        return False
                else:
                    if o1 <= 0 and o2 <= 0 and o3 <= 0:
                        return False
    return True


@njit(cache=True)
def select_spaced(cand, fixed, spacing, max_count, width, height):
    """Greedy spaced selection: walk ``cand`` (m, 2) in order, keep a point when no kept or
    ``fixed`` point is closer than ``spacing``; stop after ``max_count``.  Returns kept rows."""
    cell = max(spacing, 1.0)
    nx = int(width / cell) + 2
    ny = int(height / cell) + 2
    head = -np.ones(nx * ny, dtype=np.int64)
    nfix = fixed.shape[0]
    total = nfix + cand.shape[0]
    nxt = -np.ones(total, dtype=np.int64)
    px = np.empty(total, dtype=np.float64)
    py = np.empty(total, dtype=np.float64)
    s2 = spacing * spacing
    cnt = 0
    for i in range(nfix):
        x = float(fixed[i, 0]); y = float(fixed[i, 1])
        c = int(y / cell) * nx + int(x / cell)
        px[cnt] = x; py[cnt] = y
        nxt[cnt] = head[c]; head[c] = cnt
        cnt += 1
    kept = np.empty(cand.shape[0], dtype=np.int64)
    nk = 0
    for i in range(cand.shape[0]):
        if nk >= max_count:
            break
        x = float(cand[i, 0]); y = float(cand[i, 1])
        gx = int(x / cell); gy = int(y / cell)
        ok = True
        for yy in range(max(gy - 1, 0), min(gy + 2, ny)):
            if not ok:
                break
            for xx in range(max(gx - 1, 0), min(gx + 2, nx)):
                q = head[yy * nx + xx]
                while q >= 0:
                    if (px[q] - x) ** 2 + (py[q] - y) ** 2 < s2:
                        ok = False
                        break
                    q = nxt[q]
                if not ok:
                    break
        if ok:
            c = gy * nx + gx
            px[cnt] = x; py[cnt] = y
            nxt[cnt] = head[c]; head[c] = cnt
            cnt += 1
            kept[nk] = i
            nk += 1
    return kept[:nk]


@njit(cache=True)
def raster_inside(seg, height, width):
    """Pixels strictly inside the polygon set ``seg`` (k, 4) ``x1 y1 x2 y2`` (even-odd rule)
    and pixels exactly on it: returns ``(inside, on)`` bool (height, width).

    Exact for integer vertices: a crossing abscissa ``x1 + (y - y1) dx / dy``
    is a rational with denominator <= 2^20, so it is an integer exactly when
    its float value is within 1e-7 of one, and otherwise at least 1e-6 away.
    """
    inside = np.zeros((height, width), dtype=np.bool_)
    on = np.zeros((height, width), dtype=np.bool_)
    counts = np.zeros(height + 1, dtype=np.int64)
    for k in range(seg.shape[0]):
        x1, y1, x2, y2 = seg[k, 0], seg[k, 1], seg[k, 2], seg[k, 3]
        if 0 <= y1 < height and 0 <= x1 < width:
            on[y1, x1] = True
        if y1 == y2:
            if 0 <= y1 < height:
                for x in range(max(min(x1, x2), 0), min(max(x1, x2), width - 1) + 1):
                    on[y1, x] = True
            continue
        lo = min(y1, y2); hi = max(y1, y2)
        for y in range(max(lo, 0), min(hi, height - 1) + 1):
            cx = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
            r = np.floor(cx + 0.5)
            if abs(cx - r) < 1e-7 and 0 <= r < width:
                on[y, int(r)] = True
            if y < hi:  # half-open rule for the crossing count
                counts[y + 1] += 1
    for y in range(height):
        counts[y + 1] += counts[y]
    xs = np.empty(counts[height], dtype=np.float64)
    fill = counts[:height].copy()
    for k in range(seg.shape[0]):
        x1, y1, x2, y2 = seg[k, 0], seg[k, 1], seg[k, 2], seg[k, 3]
        if y1 == y2:
            continue
        lo = min(y1, y2); hi = max(y1, y2)
        for y in range(max(lo, 0), min(hi, height)):
            xs[fill[y]] = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
            fill[y] += 1
    for y in range(height):
        row = np.sort(xs[counts[y]:counts[y + 1]])
        for p in range(0, row.shape[0] - 1, 2):
            a = int(np.ceil(row[p] - 1e-7)); b = int(np.floor(row[p + 1] + 1e-7))
            for x in range(max(a, 0), min(b, width - 1) + 1):
                inside[y, x] = True
    for y in range(height):
        for x in range(width):
            if on[y, x]:
                inside[y, x] = False
    return inside, on


@njit(cache=True)
def greedy_independent(order, eligible, indptr, indices, marked):
    """Section 2.3's greedy pass: walk ``order``; take an ``eligible`` node that is not marked,
    mark its neighbours (CSR ``indptr``/``indices``).  ``marked`` is updated in place; returns
    the taken ids in the order taken."""
    out = np.empty(order.shape[0], dtype=np.int64)
    k = 0
    for t in range(order.shape[0]):
        v = order[t]
        if marked[v] or not eligible[v]:
            continue
        out[k] = v
        k += 1
        marked[v] = True
        for q in range(indptr[v], indptr[v + 1]):
            marked[indices[q]] = True
    return out[:k]


@njit(cache=True)
def triangle_adjacency(simplices, n, seg_from, seg_to):
    """CSR vertex adjacency of a triangulated domain, without sorting.

    Every directed edge ``a -> b`` of a CCW triangle gives ``b`` as a neighbour
    of ``a``; an interior edge appears in both directions.  A boundary edge
    appears once, as the loop segment ``u -> v`` (object on the left), so ``u``
    is added to ``v``'s list from the segments ``seg_from -> seg_to``.
    Returns ``(indptr (n+1,), indices)``; each list holds distinct ids.
    """
    cnt = np.zeros(n + 1, dtype=np.int64)
    m = simplices.shape[0]
    for t in range(m):
        for i in range(3):
            cnt[simplices[t, i] + 1] += 1
    for s in range(seg_to.shape[0]):
        cnt[seg_to[s] + 1] += 1
    for v in range(n):
        cnt[v + 1] += cnt[v]
    fill = cnt[:n].copy()
    out = np.empty(cnt[n], dtype=np.int64)
    for t in range(m):
        for i in range(3):
            a = simplices[t, i]
            out[fill[a]] = simplices[t, (i + 1) % 3]
            fill[a] += 1
    for s in range(seg_to.shape[0]):
        v = seg_to[s]
        out[fill[v]] = seg_from[s]
        fill[v] += 1
    return cnt, out


@njit(cache=True, inline="always")
def _min_first(a, b, c):
    """The rotation of the triangle (a, b, c) that starts at its smallest id (orientation kept)."""
    if b < a and b < c:
        return b, c, a
    if c < a and c < b:
        return c, a, b
    return a, b, c


@njit(cache=True)
def rotate_min_first(s, n):
    """Rotate each triangle so its smallest id comes first; also return its sort key (ids < 2^21)."""
    m = s.shape[0]
    out = np.empty((m, 3), dtype=np.int64)
    key = np.empty(m, dtype=np.int64)
    for t in range(m):
        a, b, c = _min_first(s[t, 0], s[t, 1], s[t, 2])
        out[t, 0] = a; out[t, 1] = b; out[t, 2] = c
        key[t] = (a * n + b) * n + c
    return out, key


@njit(cache=True)
def sorted_triangles_min_first(s, n):
    """:func:`hdmesh.mesh.canonical_simplices` of triangles with ids in ``[0, n)``, in O(m + n).

    Each row rotated so its smallest id comes first (orientation kept); rows bucketed by that id
    (counting sort), and each bucket (a vertex's few triangles) sorted by ``(second, third)`` by
    insertion sort.  Rows are distinct in a triangulation, so the order is the lexicographic one.
    """
    m = s.shape[0]
    rot = np.empty((m, 3), dtype=np.int64)
    start = np.zeros(n + 1, dtype=np.int64)
    for t in range(m):
        a, b, c = _min_first(s[t, 0], s[t, 1], s[t, 2])
        rot[t, 0] = a
        rot[t, 1] = b
        rot[t, 2] = c
        start[a + 1] += 1
    for v in range(n):
        start[v + 1] += start[v]
    fill = start[:n].copy()
    out = np.empty((m, 3), dtype=np.int64)
    for t in range(m):
        a = rot[t, 0]
        r = fill[a]
        fill[a] += 1
        b, c = rot[t, 1], rot[t, 2]
        # insertion into the bucket's sorted prefix start[a] .. r-1
        while r > start[a] and (out[r - 1, 1] > b or (out[r - 1, 1] == b and out[r - 1, 2] > c)):
            out[r, 0] = out[r - 1, 0]
            out[r, 1] = out[r - 1, 1]
            out[r, 2] = out[r - 1, 2]
            r -= 1
        out[r, 0] = a
        out[r, 1] = b
        out[r, 2] = c
    return out


@njit(cache=True)
def _ear_clip(poly, k, xs, ys, out, no):
    """Constrained-Delaunay ears of the CCW polygon ``poly[:k]`` into ``out`` from row ``no``.

    An ear ``(a, b, c)`` goes when it is strictly convex and no other polygon
    vertex is inside its circle (the kernel's perturbed incircle).  Such a
    triangle is constrained Delaunay for the polygon, so it belongs to the
    unique CDT whatever the order.  Returns the new row count, or -1 when no
    ear qualifies (the caller then uses the kernel on this hole).
    """
    p = poly[:k].copy()
    while k > 3:
        found = False
        for i in range(k):
            a = p[(i - 1) % k]; b = p[i]; c = p[(i + 1) % k]
            if orient2d(xs[a], ys[a], xs[b], ys[b], xs[c], ys[c]) <= 0:
                continue
            ok = True
            for j in range(k):
                x = p[j]
                if x == a or x == b or x == c:
                    continue
                if incircle(xs[a], ys[a], xs[b], ys[b], xs[c], ys[c], xs[x], ys[x]) >= 0:
                    ok = False
                    break
            if ok:
                out[no, 0] = a; out[no, 1] = b; out[no, 2] = c
                no += 1
                for j in range(i, k - 1):
                    p[j] = p[j + 1]
                k -= 1
                found = True
                break
        if not found:
            return -1
    if k == 3:
        if orient2d(xs[p[0]], ys[p[0]], xs[p[1]], ys[p[1]], xs[p[2]], ys[p[2]]) <= 0:
            return -1
        out[no, 0] = p[0]; out[no, 1] = p[1]; out[no, 2] = p[2]
        no += 1
    return no


@njit(cache=True)
def remove_independent(simplices, removed, xs, ys):
    """Delete an independent set of nodes from a CDT and re-triangulate each hole locally.

    ``removed`` (n,) bool marks the nodes (no two share an edge, so each
    triangle has at most one of them).  The hole of a node is bounded by its
    link, closed (interior node) or open from its next to its previous loop
    neighbour and closed by the new chord (boundary node).  Returns
    ``(keep (m,) bool, new (q, 3) triangles, src (q,) removed node of each new
    triangle, failed node ids)``; the holes of ``failed`` nodes (no qualifying
    ear) are not filled here.
    """
    m = simplices.shape[0]
    n = removed.shape[0]
    owner = -np.ones(m, dtype=np.int64)
    cnt = np.zeros(n + 1, dtype=np.int64)
    keep = np.ones(m, dtype=np.bool_)
    for t in range(m):
        for i in range(3):
            v = simplices[t, i]
            if removed[v]:
                owner[t] = i
                cnt[v + 1] += 1
                keep[t] = False
    for v in range(n):
        cnt[v + 1] += cnt[v]
    fill = cnt[:n].copy()
    tri_of = np.empty(cnt[n], dtype=np.int64)
    for t in range(m):
        if owner[t] >= 0:
            v = simplices[t, owner[t]]
            tri_of[fill[v]] = t
            fill[v] += 1
    out = np.empty((cnt[n], 3), dtype=np.int64)  # a hole of d triangles gets at most d - 1 new ones
    src = np.empty(cnt[n], dtype=np.int64)
    no = 0
    failed = np.empty(n, dtype=np.int64)
    nf = 0
    maxd = 0
    for v in range(n):
        maxd = max(maxd, cnt[v + 1] - cnt[v])
    heads = np.empty(maxd, dtype=np.int64)
    tails = np.empty(maxd, dtype=np.int64)
    poly = np.empty(maxd + 1, dtype=np.int64)
    for v in range(n):
        d = cnt[v + 1] - cnt[v]
        if d == 0:
            continue
        for q in range(d):
            t = tri_of[cnt[v] + q]
            i = owner[t]
            heads[q] = simplices[t, (i + 1) % 3]
            tails[q] = simplices[t, (i + 2) % 3]
        # start: a head that is nobody's tail (open chain), else the first edge (closed link)
        s = 0
        for q in range(d):
            isTail = False
            for r in range(d):
                if tails[r] == heads[q]:
                    isTail = True
                    break
            if not isTail:
                s = q
                break
        k = 0
        poly[k] = heads[s]; k += 1
        cur = tails[s]
        steps = 0
        while cur != poly[0] and steps <= d:
            poly[k] = cur; k += 1
            nxt = -1
            for r in range(d):
                if heads[r] == cur:
                    nxt = tails[r]
                    break
            if nxt < 0:
                break
            cur = nxt
            steps += 1
        if k < 3:
            continue  # a boundary node with one triangle: its ear is simply cut off
        r = _ear_clip(poly, k, xs, ys, out, no)
        if r < 0:
            failed[nf] = v
            nf += 1
        else:
            for q in range(no, r):
                src[q] = v
            no = r
    return keep, out[:no].copy(), src[:no].copy(), failed[:nf].copy()


@njit(cache=True)
def _materialize(t, tri, nbr, cnt, vt):
    """Fill the unknown (-2) neighbours of triangle ``t`` from the vertex -> triangle lists.

    The lists are those of the triangulation before any flip.  Every triangle
    changed by a flip, and every neighbour of one, is materialized before the
    flip and kept exact by it, so an unknown entry only ever has unchanged
    neighbours, which the old lists still hold.
    """
    for i in range(3):
        if nbr[t, i] != -2:
            continue
        a = tri[t, (i + 1) % 3]
        b = tri[t, (i + 2) % 3]
        found = -1
        for q in range(cnt[b], cnt[b + 1]):
            s = vt[q]
            if s == t:
                continue
            for j in range(3):
                if tri[s, j] == b and tri[s, (j + 1) % 3] == a:
                    found = s
                    break
            if found >= 0:
                break
        nbr[t, i] = found


@njit(cache=True)
def lawson_flip(tri, seed, nxt_loop, xs, ys, n, dirty):
    """Make a triangulation constrained Delaunay by Lawson flips, in place; returns the flip count.

    ``tri`` (m, 3) CCW triangles; the edges of the triangles flagged in
    ``seed`` (m,) bool are the only ones that may not be locally Delaunay
    (an edge between two untouched triangles keeps its status: the test
    looks at those two triangles only), so they seed the flip stack.  An
    edge ``a-b`` with ``nxt_loop[a] == b`` or ``nxt_loop[b] == a`` is a
    constraint and is never flipped.  A triangulation whose unconstrained
    edges are all locally Delaunay is the constrained Delaunay
    triangulation, unique under the kernel's perturbed ``incircle``.
    Neighbours are found lazily, so the cost is the vertex -> triangle lists
    (one counting pass) plus the work near the seeds.  Flipped triangles are
    flagged in ``dirty`` (m,) bool.
    """
    m = tri.shape[0]
    cnt = np.zeros(n + 1, dtype=np.int64)
    for t in range(m):
        for i in range(3):
            cnt[tri[t, i] + 1] += 1
    for v in range(n):
        cnt[v + 1] += cnt[v]
    fill = cnt[:n].copy()
    vt = np.empty(cnt[n], dtype=np.int64)
    for t in range(m):
        for i in range(3):
            v = tri[t, i]
            vt[fill[v]] = t
            fill[v] += 1
    nbr = np.full((m, 3), -2, dtype=np.int64)
    ns = 0
    for t in range(m):
        if seed[t]:
            ns += 1
    cap = 3 * ns + 16
    stack_t = np.empty(cap, dtype=np.int64)
    stack_i = np.empty(cap, dtype=np.int64)
    sp = 0
    for t in range(m):
        if seed[t]:
            for i in range(3):
                stack_t[sp] = t; stack_i[sp] = i; sp += 1
    flips = 0
    while sp > 0:
        sp -= 1
        t = stack_t[sp]; i = stack_i[sp]
        _materialize(t, tri, nbr, cnt, vt)
        t2 = nbr[t, i]
        if t2 < 0:
            continue
        c = tri[t, i]; u = tri[t, (i + 1) % 3]; w = tri[t, (i + 2) % 3]
        if nxt_loop[u] == w or nxt_loop[w] == u:
            continue
        j = 0
        for jj in range(3):
            if tri[t2, jj] != u and tri[t2, jj] != w:
                j = jj
        d = tri[t2, j]
        if incircle(xs[c], ys[c], xs[u], ys[u], xs[w], ys[w], xs[d], ys[d]) <= 0:
            continue
        _materialize(t2, tri, nbr, cnt, vt)
        A = nbr[t, (i + 2) % 3]; B = nbr[t, (i + 1) % 3]
        C = nbr[t2, (j + 2) % 3]; D = nbr[t2, (j + 1) % 3]
        for x in (A, B, C, D):
            if x >= 0:
                _materialize(x, tri, nbr, cnt, vt)
        if tri[t2, (j + 1) % 3] != w:  # pragma: no cover - orientation guard
            return -1
        tri[t, 0] = c; tri[t, 1] = u; tri[t, 2] = d
        nbr[t, 0] = D; nbr[t, 1] = t2; nbr[t, 2] = A
        tri[t2, 0] = d; tri[t2, 1] = w; tri[t2, 2] = c
        nbr[t2, 0] = B; nbr[t2, 1] = t; nbr[t2, 2] = C
        dirty[t] = True
        dirty[t2] = True
        if D >= 0:
            for k in range(3):
                if nbr[D, k] == t2:
                    nbr[D, k] = t
        if B >= 0:
            for k in range(3):
                if nbr[B, k] == t:
                    nbr[B, k] = t2
        flips += 1
        if sp + 4 > stack_t.shape[0]:
            grow_t = np.empty(2 * stack_t.shape[0], dtype=np.int64)
            grow_i = np.empty(2 * stack_t.shape[0], dtype=np.int64)
            grow_t[:sp] = stack_t[:sp]; grow_i[:sp] = stack_i[:sp]
            stack_t = grow_t; stack_i = grow_i
        stack_t[sp] = t; stack_i[sp] = 0; sp += 1
        stack_t[sp] = t; stack_i[sp] = 2; sp += 1
        stack_t[sp] = t2; stack_i[sp] = 0; sp += 1
        stack_t[sp] = t2; stack_i[sp] = 2; sp += 1
    return flips


@njit(cache=True)
def usan_lut(pad, lut, span, offsets):
    """SUSAN USAN areas of an integer image padded by 3 (``lut[d + span] = exp(-(d/t)^6)``)."""
    h = pad.shape[0] - 6
    w = pad.shape[1] - 6
    out = np.zeros((h, w), dtype=np.float64)
    for y in range(h):
        for x in range(w):
            c0 = pad[y + 3, x + 3]
            acc = 0.0
            for k in range(offsets.shape[0]):
                acc += lut[pad[y + 3 + offsets[k, 0], x + 3 + offsets[k, 1]] - c0 + span]
            out[y, x] = acc
    return out


@njit(cache=True)
def usan_float(pad, t, offsets):
    """SUSAN USAN areas of a float image padded by 3."""
    h = pad.shape[0] - 6
    w = pad.shape[1] - 6
    out = np.zeros((h, w), dtype=np.float64)
    for y in range(h):
        for x in range(w):
            c0 = pad[y + 3, x + 3]
            acc = 0.0
            for k in range(offsets.shape[0]):
                d = (pad[y + 3 + offsets[k, 0], x + 3 + offsets[k, 1]] - c0) / t
                acc += np.exp(-(d ** 6))
            out[y, x] = acc
    return out


@njit(cache=True)
def merge_rows(a_rows, a_keys, b_rows, b_keys):
    """Merge two row sets sorted by their (distinct) keys into one sorted (m, 3) array."""
    na = a_keys.shape[0]
    nb = b_keys.shape[0]
    out = np.empty((na + nb, 3), dtype=np.int64)
    i = 0
    j = 0
    for k in range(na + nb):
        if j >= nb or (i < na and a_keys[i] < b_keys[j]):
            out[k, 0] = a_rows[i, 0]; out[k, 1] = a_rows[i, 1]; out[k, 2] = a_rows[i, 2]
            i += 1
        else:
            out[k, 0] = b_rows[j, 0]; out[k, 1] = b_rows[j, 1]; out[k, 2] = b_rows[j, 2]
            j += 1
    return out


@njit(cache=True)
def assemble_level(simplices, keep, extra, extra_seed, nxt_loop, xs, ys, n):
    """Kept triangles + re-filled holes -> the next level's canonical triangle array.

    ``simplices`` is the previous level in canonical form, ``keep`` its
    surviving rows, ``extra`` the new hole triangles with ``extra_seed``
    flagging those that seed the Lawson flips.  The untouched kept rows stay
    canonical and in order; new and flipped rows are rotated.  Returns
    ``(clean rows, their keys, changed rows, their keys, flips)``, flips < 0 on
    an internal error; the caller sorts the changed rows (numpy's sort is
    faster than numba's) and merges (:func:`merge_rows`).  Ids must be < 2^21.
    """
    m0 = simplices.shape[0]
    nk = 0
    for t in range(m0):
        if keep[t]:
            nk += 1
    m = nk + extra.shape[0]
    tri = np.empty((m, 3), dtype=np.int64)
    seed = np.zeros(m, dtype=np.bool_)
    k = 0
    for t in range(m0):
        if keep[t]:
            tri[k, 0] = simplices[t, 0]; tri[k, 1] = simplices[t, 1]; tri[k, 2] = simplices[t, 2]
            k += 1
    for q in range(extra.shape[0]):
        tri[k, 0] = extra[q, 0]; tri[k, 1] = extra[q, 1]; tri[k, 2] = extra[q, 2]
        seed[k] = extra_seed[q]
        k += 1
    dirty = np.zeros(m, dtype=np.bool_)
    for t in range(nk, m):
        dirty[t] = True
    flips = lawson_flip(tri, seed, nxt_loop, xs, ys, n, dirty)
    if flips < 0:
        return tri, np.zeros(0, dtype=np.int64), tri, np.zeros(0, dtype=np.int64), flips
    nd = 0
    for t in range(m):
        if dirty[t]:
            nd += 1
    clean = np.empty((m - nd, 3), dtype=np.int64)
    ckeys = np.empty(m - nd, dtype=np.int64)
    drows0 = np.empty((nd, 3), dtype=np.int64)
    a = 0
    b = 0
    for t in range(m):
        if dirty[t]:
            drows0[b, 0] = tri[t, 0]; drows0[b, 1] = tri[t, 1]; drows0[b, 2] = tri[t, 2]
            b += 1
        else:
            clean[a, 0] = tri[t, 0]; clean[a, 1] = tri[t, 1]; clean[a, 2] = tri[t, 2]
            ckeys[a] = (tri[t, 0] * n + tri[t, 1]) * n + tri[t, 2]
            a += 1
    drows, dkeys = rotate_min_first(drows0, n)
    return clean, ckeys, drows, dkeys, flips
