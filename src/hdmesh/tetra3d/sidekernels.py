"""numba loops of :mod:`hdmesh.tetra3d.sides`: a grid of the closed surface's triangles and the sweeps that
carry each tetrahedron's side (winding number) to its face neighbours.

Every float sign here is filtered: an orientation whose magnitude is within a rigorous-style error bound
(Shewchuk's orient3d filter, widened) is *unsure*, and a crossing test with an unsure sign is not used
(the neighbour waits for another path or for the direct winding number).  So a side this walk gives is
the exact one.
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: |det| below this fraction of its permanent is unsure (Shewchuk's orient3d bound is 7.8e-16)
UNSURE = 1e-13


@njit(cache=True)
def _orient(a0, a1, a2, b0, b1, b2, c0, c1, c2, d0, d1, d2):
    """``(det[b - a, c - a, d - a], sure)``: positive when d is on the side the normal (b-a)x(c-a)
    points to."""
    bx, by, bz = b0 - a0, b1 - a1, b2 - a2
    cx, cy, cz = c0 - a0, c1 - a1, c2 - a2
    dx, dy, dz = d0 - a0, d1 - a1, d2 - a2
    det = bx * (cy * dz - cz * dy) - by * (cx * dz - cz * dx) + bz * (cx * dy - cy * dx)
    perm = (abs(bx) * (abs(cy * dz) + abs(cz * dy)) + abs(by) * (abs(cx * dz) + abs(cz * dx))
            + abs(bz) * (abs(cx * dy) + abs(cy * dx)))
    return det, abs(det) > UNSURE * perm


@njit(cache=True)
def triangle_tables(tri):
    """Per triangle ``(a, b, c)``: ``planes`` (m, 6), the normal ``(b - a) x (c - a)`` and the absolute
    values of its terms summed per component (the filter's permanent), and ``boxes`` (m, 6), the bounding
    box (min then max)."""
    m = tri.shape[0]
    planes = np.empty((m, 6))
    boxes = np.empty((m, 6))
    for t in range(m):
        bx, by, bz = tri[t, 1, 0] - tri[t, 0, 0], tri[t, 1, 1] - tri[t, 0, 1], tri[t, 1, 2] - tri[t, 0, 2]
        cx, cy, cz = tri[t, 2, 0] - tri[t, 0, 0], tri[t, 2, 1] - tri[t, 0, 1], tri[t, 2, 2] - tri[t, 0, 2]
        planes[t, 0] = by * cz - bz * cy
        planes[t, 1] = bz * cx - bx * cz
        planes[t, 2] = bx * cy - by * cx
        planes[t, 3] = abs(by * cz) + abs(bz * cy)
        planes[t, 4] = abs(bz * cx) + abs(bx * cz)
        planes[t, 5] = abs(bx * cy) + abs(by * cx)
        for d in range(3):
            boxes[t, d] = min(tri[t, 0, d], tri[t, 1, d], tri[t, 2, d])
            boxes[t, 3 + d] = max(tri[t, 0, d], tri[t, 1, d], tri[t, 2, d])
    return planes, boxes


@njit(cache=True)
def _plane_side(planes, tri, t, p):
    """``(det[b - a, c - a, p - a], sure)`` from the triangle's precomputed normal."""
    dx, dy, dz = p[0] - tri[t, 0, 0], p[1] - tri[t, 0, 1], p[2] - tri[t, 0, 2]
    det = planes[t, 0] * dx + planes[t, 1] * dy + planes[t, 2] * dz
    perm = planes[t, 3] * abs(dx) + planes[t, 4] * abs(dy) + planes[t, 5] * abs(dz)
    return det, abs(det) > UNSURE * perm


@njit(cache=True)
def triangle_grid(tri, lo, h, dims):
    """CSR ``(start, items)`` of the triangles ``tri`` (m, 3, 3) by the cells (of side ``h`` from ``lo``,
    ``dims`` cells a side) their bounding boxes overlap."""
    m = tri.shape[0]
    nx, ny, nz = dims[0], dims[1], dims[2]
    counts = np.zeros(nx * ny * nz + 1, np.int64)
    box = np.empty((m, 6), np.int64)
    for t in range(m):
        for d in range(3):
            mn = min(tri[t, 0, d], tri[t, 1, d], tri[t, 2, d])
            mx = max(tri[t, 0, d], tri[t, 1, d], tri[t, 2, d])
            i0 = int(np.floor((mn - lo[d]) / h))
            i1 = int(np.floor((mx - lo[d]) / h))
            box[t, d] = min(max(i0, 0), dims[d] - 1)
            box[t, 3 + d] = min(max(i1, 0), dims[d] - 1)
        for i in range(box[t, 0], box[t, 3] + 1):
            for j in range(box[t, 1], box[t, 4] + 1):
                for k in range(box[t, 2], box[t, 5] + 1):
                    counts[(i * ny + j) * nz + k + 1] += 1
    for c in range(1, len(counts)):
        counts[c] += counts[c - 1]
    fill = counts[:-1].copy()
    items = np.empty(counts[-1], np.int64)
    for t in range(m):
        for i in range(box[t, 0], box[t, 3] + 1):
            for j in range(box[t, 1], box[t, 4] + 1):
                for k in range(box[t, 2], box[t, 5] + 1):
                    c = (i * ny + j) * nz + k
                    items[fill[c]] = t
                    fill[c] += 1
    return counts, items


@njit(cache=True)
def _crossings(p, q, tri, planes, boxes, lo, h, dims, start, items, stamp, mark):
    """``(signed crossings of the segment p -> q with the triangles, sure)``: +1 for each triangle crossed
    from its front (normal side) to its back, -1 the other way."""
    ny, nz = dims[1], dims[2]
    # scalars, not small arrays: this runs once a segment, and an allocation costs more than the tests
    x0, x1 = min(p[0], q[0]), max(p[0], q[0])
    y0, y1 = min(p[1], q[1]), max(p[1], q[1])
    z0, z1 = min(p[2], q[2]), max(p[2], q[2])
    i0 = min(max(int(np.floor((x0 - lo[0]) / h)), 0), dims[0] - 1)
    i1 = min(max(int(np.floor((x1 - lo[0]) / h)), 0), dims[0] - 1)
    j0 = min(max(int(np.floor((y0 - lo[1]) / h)), 0), dims[1] - 1)
    j1 = min(max(int(np.floor((y1 - lo[1]) / h)), 0), dims[1] - 1)
    k0 = min(max(int(np.floor((z0 - lo[2]) / h)), 0), dims[2] - 1)
    k1 = min(max(int(np.floor((z1 - lo[2]) / h)), 0), dims[2] - 1)
    delta = 0
    for i in range(i0, i1 + 1):
        for j in range(j0, j1 + 1):
            for k in range(k0, k1 + 1):
                c = (i * ny + j) * nz + k
                for s in range(start[c], start[c + 1]):
                    t = items[s]
                    if stamp[t] == mark:
                        continue
                    stamp[t] = mark
                    if (boxes[t, 0] > x1 or boxes[t, 3] < x0 or boxes[t, 1] > y1 or boxes[t, 4] < y0
                            or boxes[t, 2] > z1 or boxes[t, 5] < z0):
                        continue  # disjoint boxes: exact comparisons of the inputs
                    vp, sp = _plane_side(planes, tri, t, p)
                    vq, sq = _plane_side(planes, tri, t, q)
                    if sp and sq and (vp > 0) == (vq > 0):
                        continue  # both ends surely on one side of the triangle's plane
                    a0, a1, a2 = tri[t, 0, 0], tri[t, 0, 1], tri[t, 0, 2]
                    b0, b1, b2 = tri[t, 1, 0], tri[t, 1, 1], tri[t, 1, 2]
                    c0, c1, c2 = tri[t, 2, 0], tri[t, 2, 1], tri[t, 2, 2]
                    e1, s1 = _orient(p[0], p[1], p[2], q[0], q[1], q[2], a0, a1, a2, b0, b1, b2)
                    e2, s2 = _orient(p[0], p[1], p[2], q[0], q[1], q[2], b0, b1, b2, c0, c1, c2)
                    e3, s3 = _orient(p[0], p[1], p[2], q[0], q[1], q[2], c0, c1, c2, a0, a1, a2)
                    if s1 and s2 and s3 and not ((e1 > 0) == (e2 > 0) == (e3 > 0)):
                        # the segment's line surely misses the triangle (so the segment does, even
                        # with an end near the triangle's plane)
                        continue
                    if not (sp and sq and s1 and s2 and s3):
                        return 0, False
                    delta += 1 if vp > 0 else -1
    return delta, True


@njit(cache=True, nogil=True)
def sweep(centres, nb, side, known, tri, planes, boxes, lo, h, dims, start, items, first=0, last=-1,
          max_passes=64):
    """Carry ``side`` from the ``known`` items (tetrahedra, or any points) to the others along ``nb``
    (``nb[a]`` the items joined to ``a``, -1 for none): ``side[a] = side[b] + crossings(centres[b],
    centres[a])`` from the first known neighbour ``b`` whose crossings are sure.  By sweeps over the items
    in their order, forward then backward, until a pass sets nothing: the order is spatial (canonical
    tetrahedra by their smallest node, nodes in lexicographic order), so a sweep reads memory in order
    (0.49 s against a breadth-first queue's 0.80 s on 1.2 million tetrahedra, the same sides).  Only the
    items ``first .. last - 1`` (``last = -1``: to the end) are read or written, so disjoint ranges run in
    threads (``nogil``).  Updates ``side`` and ``known`` in place; returns how many were set."""
    if last < 0:
        last = centres.shape[0]
    count = last - first
    stamp = np.full(tri.shape[0], -1, np.int64)
    mark = 0
    set_count = 0
    for p in range(max_passes):
        changed = 0
        for r in range(count):
            a = first + r if p % 2 == 0 else last - 1 - r
            if known[a]:
                continue
            for f in range(nb.shape[1]):
                b = nb[a, f]
                if b < first or b >= last or not known[b]:
                    continue
                delta, sure = _crossings(centres[b], centres[a], tri, planes, boxes, lo, h, dims, start, items,
                                         stamp, mark)
                mark += 1
                if sure:
                    side[a] = side[b] + delta
                    known[a] = True
                    changed += 1
                    break
        set_count += changed
        if changed == 0:
            break
    return set_count


@njit(cache=True)
def ray_seed(centres, rows, tri, planes, boxes, lo, h, dims, start, items):
    """``(a, W)``: the first item ``a`` of ``rows`` whose side the segment from a point beyond the
    triangles (``x`` below their least, ``W = 0`` there: that point joins infinity off ``S + C``) settles,
    with its ``W``; ``(-1, 0)`` when none does.  The segment runs along ``x``, through one row of cells."""
    stamp = np.full(tri.shape[0], -1, np.int64)
    q = np.empty(3)
    for i in range(rows.shape[0]):
        a = rows[i]
        q[0], q[1], q[2] = lo[0] - h, centres[a, 1], centres[a, 2]
        delta, sure = _crossings(q, centres[a], tri, planes, boxes, lo, h, dims, start, items, stamp, i)
        if sure:
            return a, delta
    return -1, 0

