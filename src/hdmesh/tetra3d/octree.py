"""The octree regions of density alpha (``{"mode": "density"}``): coding, decoding, validation.

The regions are the leaves of an octree over level 0's integer bounding cube (``lo``, ``size`` a power
of two), coded as ``splits``: one int per cell in preorder, 1 = cut into its 8 octants (children in
octant order ``x + 2 y + 4 z``, bit set = upper half), 0 = a leaf; leaves are numbered in preorder.  A
vertex's leaf is found by walking down with integer comparisons only (:func:`density_regions`), so a
decoder finds the same regions from the level's nodes and the description.  How the octree is refined
and what each leaf's alpha is: :mod:`hdmesh.tetra3d.density`.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["octree_splits", "density_regions", "leaf_count", "density_description_problem", "DENSITY_MAX_CELLS"]

#: the most cells a description may code: bounds what a decoder accepts from a stream (its tables take
#: 72 bytes a cell).  A 10**6-node level with ``regions=16`` (cap 245) codes about 5 000 cells.
DENSITY_MAX_CELLS = 1 << 16


def _cube(points):
    p = np.asarray(points, dtype=np.int64)
    lo = p.min(axis=0)
    ext = int((p.max(axis=0) - lo).max()) + 1
    return [int(v) for v in lo], 1 << max(0, (ext - 1).bit_length())


def octree_splits(points, cap: int, *, lo=None, size=None) -> tuple[list, int, list]:
    """The preorder split flags of the octree over ``points`` (a cell with more than ``cap`` points is
    cut, down to side 1).  Returns ``(lo, size, splits)``; ``lo``/``size`` default to the points' cube."""
    p = np.asarray(points, dtype=np.int64)
    if lo is None or size is None:
        lo, size = _cube(p)
    splits: list[int] = []
    # an explicit stack instead of recursion: preorder, children pushed in reverse octant order
    stack = [(np.arange(len(p)), np.asarray(lo, dtype=np.int64), int(size))]
    while stack:
        idx, org, s = stack.pop()
        if len(idx) <= cap or s == 1:
            splits.append(0)
            continue
        splits.append(1)
        h = s // 2
        bits = (p[idx] - org) >= h
        octant = bits[:, 0] + 2 * bits[:, 1] + 4 * bits[:, 2]
        for o in range(7, -1, -1):
            off = np.array([o & 1, (o >> 1) & 1, (o >> 2) & 1], dtype=np.int64) * h
            stack.append((idx[octant == o], org + off, h))
    return [int(v) for v in lo], int(size), splits


def _tree(splits):
    """(first child of each cell or -1, leaf number of each cell or -1), cells in preorder; None when the
    flags are not one complete preorder tree."""
    n = len(splits)
    first = np.full(n, -1, np.int64)
    leaf = np.full(n, -1, np.int64)
    # preorder: a cut cell's 8 children follow as 8 consecutive subtrees; walk with a stack of open cells
    pending = []  # [cell, next child slot]
    children = {}
    nleaf = 0
    for c in range(n):
        if pending:
            parent = pending[-1]
            children.setdefault(parent[0], []).append(c)
            parent[1] += 1
            if parent[1] == 8:
                pending.pop()
        elif c > 0:
            return None
        if splits[c] == 1:
            pending.append([c, 0])
        else:
            leaf[c] = nleaf
            nleaf += 1
    if pending:
        return None
    kids = np.full((n, 8), -1, np.int64)
    for c, ks in children.items():
        kids[c] = ks
        first[c] = ks[0]
    return kids, leaf


def leaf_count(splits) -> int:
    """Number of leaves (regions) a preorder split list codes: 7 per cut plus one."""
    return 7 * int(sum(splits)) + 1


def density_regions(points, desc: dict) -> np.ndarray:
    """Leaf (region) number of each point under the octree of ``desc``, (n,) int64, integers only.

    Points outside the cube are clamped onto it (a level's nodes never are: they are level 0's).

    >>> p = np.array([[0, 0, 0], [1, 0, 0], [3, 3, 3], [3, 0, 0]])
    >>> lo, size, splits = octree_splits(p, 2)     # 4 points > cap 2: the root is cut into octants
    >>> size, splits
    (4, [1, 0, 0, 0, 0, 0, 0, 0, 0])
    >>> density_regions(p, {"lo": lo, "size": size, "splits": splits}).tolist()
    [0, 0, 7, 1]
    """
    p = np.asarray(points, dtype=np.int64).reshape(-1, 3)
    lo = np.asarray(desc["lo"], dtype=np.int64)
    size = int(desc["size"])
    kids, leaf = _tree([int(v) for v in desc["splits"]])
    q = np.clip(p - lo, 0, size - 1)
    cell = np.zeros(len(p), np.int64)
    h = size
    while True:
        cut = kids[cell, 0] >= 0
        if not cut.any():
            break
        h //= 2
        bits = (q[cut] // h) & 1  # the octant bit at this depth (every cut cell of a depth has side 2h)
        octant = bits[:, 0] + 2 * bits[:, 1] + 4 * bits[:, 2]
        cell[cut] = kids[cell[cut], octant]
    return leaf[cell]


def _int_list(v, lo, hi):
    return isinstance(v, list) and all(isinstance(x, int) and not isinstance(x, bool) and lo <= x <= hi for x in v)


def density_description_problem(desc: dict) -> str | None:
    """What is wrong with a ``density`` description, or None (the structure only; values checked by
    the caller's common rules)."""
    lo, size, splits = desc.get("lo"), desc.get("size"), desc.get("splits")
    if not (_int_list(lo, -2**32, 2**32) and len(lo) == 3):
        return "alpha: a 'density' description needs 'lo', 3 integers"
    if not isinstance(size, int) or isinstance(size, bool) or not 1 <= size <= 2**32 or size & (size - 1):
        return f"alpha: a 'density' description needs 'size', a power of two in 1..2**32, got {size!r}"
    if not _int_list(splits, 0, 1) or not 1 <= len(splits) <= DENSITY_MAX_CELLS:
        return "alpha: a 'density' description needs 'splits', a list of 0/1 flags (the octree in preorder)"
    if len(splits) != 8 * sum(splits) + 1 or _tree(splits) is None:
        return "alpha: a 'density' description's 'splits' are not one complete octree in preorder"
    if _depth(splits) > size.bit_length() - 1:
        return "alpha: a 'density' description's octree is deeper than its cube allows"
    values = desc.get("values")
    nleaf = leaf_count(splits)
    if (not isinstance(values, list) or len(values) != nleaf
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= 0
                       for v in values)):
        return f"alpha: a 'density' description needs 'values', {nleaf} finite numbers >= 0 (one per leaf)"
    counts = desc.get("counts")
    if counts is not None and not (_int_list(counts, 0, 2**63 - 1) and len(counts) == nleaf):
        return "alpha: a 'density' description's 'counts' must be one integer >= 0 per leaf"
    return None


def _depth(splits) -> int:
    """Depth of the deepest leaf of a valid preorder split list."""
    depth, best, open_ = 0, 0, []
    for f in splits:
        best = max(best, depth)
        if f == 1:
            open_.append(8)
            depth += 1
            continue
        while open_:
            open_[-1] -= 1
            if open_[-1] > 0:
                break
            open_.pop()
            depth -= 1
    return best
