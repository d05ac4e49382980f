"""Level 0 of :func:`hdmesh.image2d.hierarchy.mesh2d`: the CDT of the builder's own nodes, checks trimmed.

Issue 16 (the whole ``mesh2d`` call near one Delaunay build).  The public
:func:`hdmesh.constrained_delaunay2d` validates any caller's points (dtype,
finiteness, duplicates, collinearity: a few passes over 10^6 rows) and
returns its triangles in kernel order, which :func:`~hdmesh.mesh.canonical_simplices`
then copies twice more.  ``mesh2d``'s nodes are its own (distinct pixel
positions), so here only the two checks that protect the kernel stay, both
cheap: the extent fits the exact predicates, and the first loop is not flat;
the loops are still checked as segments.  The kernel's triangles are written
straight in canonical order (:func:`hdmesh.kernel.cdt.inside_canonical`).
Same triangles, bit for bit; anything declined returns None and the caller
takes the public path (which raises its usual error).
"""

from __future__ import annotations

import numpy as np

__all__ = ["trusted_level0"]


def trusted_level0(points, loops):
    """Canonical even-odd CDT triangles of ``points`` (N, 2) with closed ``loops`` (global ids), or None.

    None when a check declines or the kernel reports anything but OK: then
    ``level_simplices(points, arange(N), loops)`` gives the answer or the error.
    """
    from hdmesh.errors import HdmeshError
    from hdmesh.kernel.cdt import OK, loops_cdt_canonical
    from hdmesh.kernel.predicates2d import MAX_EXTENT_BITS
    from hdmesh.kernel.validate import _as_segments

    pts = np.asarray(points)
    n = len(pts)
    if pts.dtype.kind not in "iu" or pts.ndim != 2 or pts.shape[1] != 2 or n < 3 or not len(loops):
        return None
    pts = pts.astype(np.int64, copy=False)
    local = pts - pts.min(axis=0)
    if local.max() >= 2**MAX_EXTENT_BITS:
        return None
    lp = np.asarray(loops[0], dtype=np.int64)
    if len(lp) < 3 or lp.min() < 0 or lp.max() >= n:
        return None
    d = local[lp[1:]] - local[lp[0]]
    if not np.any(d[:, 0] * d[0, 1] - d[:, 1] * d[0, 0]):  # exact: |d| < 2**26
        return None  # a flat first loop (perhaps all points collinear): the facade decides
    try:
        seg = np.concatenate([np.column_stack([q, np.roll(q, -1)]) for q in loops]).astype(np.int64)
        segs = _as_segments(seg, n, closed=True)
    except HdmeshError:
        return None
    status, simp = loops_cdt_canonical(np.ascontiguousarray(local), segs)
    return simp if status == OK else None
