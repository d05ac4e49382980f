"""Boundary loops of an object mask as simple, pairwise disjoint integer polygons.

The choice (robust for pinches, 1-pixel-wide parts and holes)
------------------------------------------------------------
Mesh nodes sit at pixel centres ``(x, y) = (column, row)``.  The object region
that such nodes can span is the union of the unit squares
``[c, c+1] x [r, r+1]`` whose four corner pixels ``(r..r+1, c..c+1)`` are all
object pixels: the mask *eroded by a 2x2 block*, ``E``, of shape (H-1, W-1).
Its boundary is traced as a *crack* boundary (along square sides, every
lattice point on the way is a loop vertex), which gives closed polygons with
integer vertices that are all object pixel centres.

* 1-pixel-wide parts (lines, spurs, single pixels) have no 2x2 block: they are
  dropped (they have no area in pixel-centre geometry).  An object with no
  2x2 block at all is rejected by :func:`hdmesh.mesh2d`.
* A pinch is a 2x2 block of squares of ``E`` set as a checkerboard: there the
  crack boundary would visit one lattice point twice.  Each such block is
  filled (the square right of the upper-left one, or the upper-left one for
  the other diagonal), repeated until none is left; a filled square may have
  one corner on a background pixel next to the object.  After that every
  lattice point has at most one outgoing boundary side, so the loops are
  simple and no two loops share a point (they never touch).
* Orientation: the object is on the *left* of every loop in the (x, y) frame
  where counter-clockwise means ``det[b - a, c - a] > 0`` (the triangles'
  sense): outer loops have positive signed area, holes negative.  On screen
  (y down) outer loops therefore run clockwise.
* Each loop starts at its smallest vertex in raster order (``y``, then ``x``);
  loops are listed in the raster order of their start points.
"""

from __future__ import annotations

import numpy as np

__all__ = ["block_squares", "mask_loops", "loop_signed_area2"]


def block_squares(mask) -> np.ndarray:
    """The squares ``E`` (bool, (H-1, W-1)) of the mask, pinches filled (see module docstring)."""
    m = np.asarray(mask, dtype=bool)
    e = m[:-1, :-1] & m[1:, :-1] & m[:-1, 1:] & m[1:, 1:]
    while True:
        a, b, c, d = e[:-1, :-1], e[:-1, 1:], e[1:, :-1], e[1:, 1:]
        diag = a & d & ~b & ~c        # upper-left and lower-right only
        anti = b & c & ~a & ~d        # upper-right and lower-left only
        if not (diag.any() or anti.any()):
            return e
        ys, xs = np.nonzero(diag)
        e[ys, xs + 1] = True
        ys, xs = np.nonzero(anti)
        e[ys, xs] = True


def loop_signed_area2(xy) -> int:
    """Twice the signed area of a closed polygon with integer vertices (exact python int).

    Examples
    --------
    >>> loop_signed_area2(np.array([[0, 0], [2, 0], [2, 1], [0, 1]]))
    4
    """
    p = np.asarray(xy, dtype=np.int64)
    x, y = p[:, 0], p[:, 1]
    # products of pixel coordinates fit int64 by far; the sum too for any image size
    return int(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def mask_loops(mask) -> list[np.ndarray]:
    """Boundary loops of the mask's object: list of (n, 2) int64 ``(x, y)`` vertex arrays.

    Every lattice point along the boundary is a vertex (unit steps); see the
    module docstring for the region, the pinch rule and the orientation.

    Examples
    --------
    >>> m = np.zeros((5, 6), dtype=bool); m[1:4, 1:5] = True
    >>> [lp.tolist() for lp in mask_loops(m)]
    [[[1, 1], [2, 1], [3, 1], [4, 1], [4, 2], [4, 3], [3, 3], [2, 3], [1, 3], [1, 2]]]
    """
    e = block_squares(mask)
    h, w = e.shape
    p = np.zeros((h + 2, w + 2), dtype=bool)
    p[1:-1, 1:-1] = e
    inner = p[1:-1, 1:-1]
    W1 = w + 1
    starts, ends = [], []
    # (neighbour empty, start vertex (x, y), end vertex (x, y)) for the four sides of square (r, c)
    r, c = np.nonzero(inner & ~p[:-2, 1:-1])          # top side, walk +x
    starts.append(r * W1 + c); ends.append(r * W1 + c + 1)
    r, c = np.nonzero(inner & ~p[2:, 1:-1])           # bottom side, walk -x
    starts.append((r + 1) * W1 + c + 1); ends.append((r + 1) * W1 + c)
    r, c = np.nonzero(inner & ~p[1:-1, :-2])          # left side, walk -y
    starts.append((r + 1) * W1 + c); ends.append(r * W1 + c)
    r, c = np.nonzero(inner & ~p[1:-1, 2:])           # right side, walk +y
    starts.append(r * W1 + c + 1); ends.append((r + 1) * W1 + c + 1)
    s = np.concatenate(starts).astype(np.int64)
    t = np.concatenate(ends).astype(np.int64)
    if len(s) == 0:
        return []
    order = np.argsort(s, kind="stable")
    s, t = s[order], t[order]
    if np.any(s[1:] == s[:-1]):  # pragma: no cover - excluded by the pinch rule
        raise AssertionError("crack boundary is not simple (pinch left)")
    # successor as position in s: successor of edge i is the edge starting at t[i]
    succ = np.searchsorted(s, t)
    return [np.column_stack([ids % W1, ids // W1]).astype(np.int64) for ids in _cycles(s, succ)]


def _cycles(s: np.ndarray, succ: np.ndarray) -> list[np.ndarray]:
    """Vertex ids of every cycle of the permutation ``succ``, each from its smallest position."""
    n = len(s)
    seen = np.zeros(n, dtype=bool)
    out = []
    succ_l = succ.tolist()
    for i0 in range(n):
        if seen[i0]:
            continue
        cyc = [i0]
        seen[i0] = True
        j = succ_l[i0]
        while j != i0:
            cyc.append(j)
            seen[j] = True
            j = succ_l[j]
        out.append(s[np.array(cyc, dtype=np.int64)])
    return out
