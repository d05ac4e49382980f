"""The canonical row order of simplex arrays.

Every triangle is rotated so that its smallest vertex id comes first (orientation kept), and the
rows are sorted lexicographically; tetrahedra the same way (smallest first, an even permutation).
The same simplices therefore always give the same array, whatever built them: two meshes are the
same mesh exactly when their canonical arrays are equal.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hdmesh.errors import InvalidShapeError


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
        bucket_insert(out, start, fill, rot[t, 0], rot[t, 1], rot[t, 2])
    return out


@njit(cache=True, inline="always")
def bucket_insert(out, start, fill, a, b, c):
    """Place the triangle ``(a, b, c)`` (``a`` its smallest id) in bucket ``a`` of ``out`` (rows
    ``start[a]`` on, ``fill[a]`` the next free one), keeping the bucket sorted by ``(b, c)`` (insertion)."""
    r = fill[a]
    fill[a] += 1
    while r > start[a] and (out[r - 1, 1] > b or (out[r - 1, 1] == b and out[r - 1, 2] > c)):
        out[r, 0] = out[r - 1, 0]
        out[r, 1] = out[r - 1, 1]
        out[r, 2] = out[r - 1, 2]
        r -= 1
    out[r, 0] = a
    out[r, 1] = b
    out[r, 2] = c


def canonical_simplices(simplices: np.ndarray) -> np.ndarray:
    """Return ``simplices`` in canonical row form and row order.

    2D (triangles): each row is rotated so its smallest id comes first
    (orientation kept), rows sorted lexicographically.  3D (tetrahedra): each
    row is sorted ascending and, where that reverses the orientation, its
    last two entries are swapped; rows are then sorted lexicographically.
    Two meshes are the same mesh exactly when their canonical arrays are equal.

    Examples
    --------
    >>> canonical_simplices(np.array([[2, 0, 1], [3, 1, 2]]))
    array([[0, 1, 2],
           [1, 2, 3]])
    """
    s = np.asarray(simplices, dtype=np.int64)
    if s.ndim != 2 or s.shape[1] not in (3, 4):
        raise InvalidShapeError(f"simplices must have shape (m, 3) or (m, 4), got {s.shape}")
    if len(s) == 0:
        return s.reshape(0, s.shape[1]).copy()
    if len(s) >= 4096 and s.min() >= 0 and s.max() < 2**26:
        # the same array in O(m + n) by the kernels' counting sorts (numba), instead of a lexsort
        n = int(s.max()) + 1
        if s.shape[1] == 3:
            return sorted_triangles_min_first(np.ascontiguousarray(s), n)
        from hdmesh.kernel.tetrahedralize import _collect_canonical_inf

        tv = np.ascontiguousarray(s, dtype=np.int32)
        return _collect_canonical_inf(tv, tv, n, n, False)[0]
    if s.shape[1] == 3:
        shift = np.argmin(s, axis=1)
        idx = (shift[:, None] + np.arange(3)[None, :]) % 3
        out = np.take_along_axis(s, idx, axis=1)
    else:
        order = np.argsort(s, axis=1, kind="stable")
        out = np.take_along_axis(s, order, axis=1)
        # parity of the sorting permutation: odd -> orientation flipped
        parity = np.zeros(len(s), dtype=np.int64)
        o = order.copy()
        for i in range(4):
            for j in range(i + 1, 4):
                parity += o[:, i] > o[:, j]
        odd = (parity % 2) == 1
        out[odd, 2], out[odd, 3] = out[odd, 3].copy(), out[odd, 2].copy()
    keys = np.lexsort(out.T[::-1])
    return np.ascontiguousarray(out[keys])


@njit(cache=True, inline="always")
def sorted3(a, b, c):
    """``(a, b, c)`` in ascending order (a face key of a tetrahedral mesh)."""
    if a > b:
        a, b = b, a
    if b > c:
        b, c = c, b
    if a > b:
        a, b = b, a
    return a, b, c

def is_canonical_array(s: np.ndarray) -> bool:
    """O(m) check of canonical_simplices form (the builders' level_simplices already return it)."""
    if s.ndim != 2 or s.shape[1] not in (3, 4):
        return False
    if not np.issubdtype(s.dtype, np.integer):
        s = np.asarray(s, dtype=np.int64)
    return bool(_is_canonical(np.ascontiguousarray(s)))


@njit(cache=True)
def _is_canonical(s):
    """One pass: each row's smallest id first (triangles; tetrahedra: the first two ascending and below
    the last two), rows strictly increasing lexicographically."""
    d = s.shape[1]
    for i in range(s.shape[0]):
        if d == 3:
            if not (s[i, 0] < s[i, 1] and s[i, 0] < s[i, 2]):
                return False
        elif not (s[i, 0] < s[i, 1] and s[i, 1] < min(s[i, 2], s[i, 3])):
            return False
        if i > 0:
            for j in range(d + 1):
                if j == d:
                    return False  # equal rows
                if s[i, j] != s[i - 1, j]:
                    if s[i, j] < s[i - 1, j]:
                        return False
                    break
    return True


def as_canonical(s: np.ndarray) -> np.ndarray:
    """``s`` itself when already in canonical form (an O(m) check), else :func:`canonical_simplices` of it."""
    return s if is_canonical_array(s) else canonical_simplices(s)


def lexicographic_order(points) -> np.ndarray:
    """The rows of ``points`` (n, d) in lexicographic order (x, then y, then z): the kernel's own order,
    so a numbering by it depends on the point set only, never on the rows' order.

    >>> lexicographic_order(np.array([[2, 0], [1, 5], [1, 2]])).tolist()
    [2, 1, 0]
    """
    p = np.asarray(points)
    return np.lexsort(tuple(p[:, a] for a in range(p.shape[1] - 1, -1, -1)))


def canonical_node_order(points: np.ndarray, level_ids) -> np.ndarray:
    """The canonical numbering of a hierarchy's nodes: ``order[new_id]`` is the old id.

    ``level_ids`` lists the node ids of each level, finest first.  Nodes are ordered by the
    coarsest level that holds them (base nodes first; nodes of no level last), then by position
    (x, then y, then z): the numbering :func:`hdmesh.decode` gives, whatever numbering went in.

    >>> canonical_node_order(np.array([[5, 0], [1, 0], [3, 3]]), [[0, 1, 2], [1, 2]]).tolist()
    [1, 2, 0]
    """
    pts = np.asarray(points, dtype=np.int64)
    depth = np.full(len(pts), -1, dtype=np.int64)
    for k, ids in enumerate(level_ids):
        depth[np.asarray(ids, dtype=np.int64)] = k
    return np.lexsort(tuple(pts[:, a] for a in range(pts.shape[1] - 1, -1, -1)) + (-depth,))


def canonical_renumbering(points: np.ndarray, level_ids):
    """``(order, newid)``: :func:`canonical_node_order` and its inverse (``newid[old_id]`` the new id).

    >>> [a.tolist() for a in canonical_renumbering(np.array([[5, 0], [1, 0], [3, 3]]), [[0, 1, 2], [1, 2]])]
    [[1, 2, 0], [2, 0, 1]]
    """
    order = canonical_node_order(points, level_ids)
    newid = np.empty(len(order), dtype=np.int64)
    newid[order] = np.arange(len(order))
    return order, newid


def canonical_loops(loops) -> list:
    """Loops (arrays of ids) each rotated to start at its smallest id, sorted by that id.

    >>> [lp.tolist() for lp in canonical_loops([np.array([7, 5, 6]), np.array([3, 1, 2])])]
    [[1, 2, 3], [5, 6, 7]]
    """
    out = []
    for lp in loops:
        lp = np.asarray(lp, dtype=np.int64)
        out.append(np.roll(lp, -int(np.argmin(lp))) if len(lp) else lp)
    out.sort(key=lambda a: int(a[0]) if len(a) else -1)
    return out
