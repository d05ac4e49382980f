"""The encoder's choice of each layer's coder (docs/stream.md section 9, "Coder choice per layer").

Every applicable coder of a layer used to be run in full and the smallest payload kept.  Now
(:func:`choose_payload`):

* the inputs several coders read are computed once a layer (:class:`LayerInputs`: one k-d tree of
  the coarse nodes for the children coder's parents and mode 4's children trials, the spacing
  classes (3D: from the coarse full Delaunay's edges), an exact grid nearest-neighbour search for the
  triangle coder's exclusion radius, the sorted Morton keys, the triangle location);
* triangles, kd and faces are coded; Morton (:func:`morton_estimate`) and, in 2D, children
  (:func:`children_estimate`) are first estimated and coded only where the estimate does not rule
  them out against the smallest payload of the others.

The payload kept is still the smallest of those coded, with the old order on a tie, so a stream
changes only where an estimate skips a coder that would have won (not seen on the goldens or the
benchmark's samples; ``tests/test_codec_choice.py`` compares with the exhaustive search, ``_EXHAUSTIVE``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hdmesh.codec.coders.points import N_CLASSES, _bitlen, morton_keys
from hdmesh.codec.rangecoder import zigzag
from hdmesh.codec.syntax import MODE_CHILDREN, MODE_MORTON

__all__ = ["CHILDREN_MARGIN", "LayerInputs", "children_estimate", "choose_payload", "morton_estimate"]


#: the encoder's search (tests): False = each layer's coder chosen as :func:`choose_payload` says; True = every
#: applicable coder coded in full and the smallest kept (the encoder before the estimates)
_EXHAUSTIVE = [False]
#: when a list, each layer appends ``{mode: payload bytes or None}`` of the coders it coded (tests, analysis)
_TRACE = None


def choose_payload(candidates, code, inputs, dim) -> bytes:
    """The layer's payload: the smallest of the coders coded (the first in ``candidates`` on a tie).
    ``code(mode)`` codes the layer with ``mode`` (None: it cannot); ``inputs``: the layer's
    :class:`LayerInputs` (None for the base layer).

    Exhaustive (``_EXHAUSTIVE``, and the base layer): every candidate.  Otherwise two coders are first
    estimated and coded only where the estimate does not rule them out against the smallest payload of
    the others (this module): Morton (mode 2) where its estimate exceeds that payload
    (the estimate stays below the coded size: 0.77-0.98 of it on every layer measured), and, in 2D,
    children (mode 0, the costly one: nearest neighbours and spacing classes) where its estimate exceeds
    it by ``CHILDREN_MARGIN``.  Mode 4 falls back to children where it cannot take the layer, as before."""
    exhaustive = _EXHAUSTIVE[-1] or inputs is None or len(candidates) < 2
    gated = {} if exhaustive else {MODE_MORTON: lambda: morton_estimate(inputs)}
    if not exhaustive and dim == 2:
        gated[MODE_CHILDREN] = lambda: children_estimate(inputs) / (1 + CHILDREN_MARGIN)
    sizes, best, best_k = {}, None, None

    def take(k, mode):
        nonlocal best, best_k
        payload = code(mode)
        sizes[mode] = None if payload is None else len(payload)
        if payload is not None and (best is None or len(payload) < len(best) or
                                    (len(payload) == len(best) and k < best_k)):
            best, best_k = payload, k

    for k, mode in enumerate(candidates):
        if mode not in gated:
            take(k, mode)
    for k, mode in enumerate(candidates):
        if mode in gated:
            est = gated[mode]()
            sizes[("estimate", mode)] = est
            if best is None or est <= len(best):
                take(k, mode)
    if best is None and inputs is not None:  # mode 4 could not take the layer: children then
        best = code(MODE_CHILDREN)
        sizes[MODE_CHILDREN] = len(best)
    if _TRACE is not None:
        _TRACE.append(sizes)
    return best



class LayerInputs:
    """Lazily computed inputs shared by a layer's coders.

    ``coarse_q`` (nc, d) int64: the coarse level's offsets (None for the base layer);
    ``new_q`` (m, d) int64: the layer's new nodes off the loops (the ones the modes code).
    The tree and its queries are those of :func:`hdmesh.codec.coders.children.assign_parents` and
    :func:`hdmesh.codec.coders.points.spacing_classes` (the same construction, so the same
    nearest neighbours and the same bytes).
    """

    def __init__(self, coarse_q, new_q, bits, coarse_full=None, coarse_box=None, fine_box=None):
        self.coarse_q = coarse_q
        self.new_q = new_q
        self.bits = bits
        self.coarse_full = coarse_full  # 3D: the coarse level's full Delaunay tetrahedra, when known
        self.coarse_box = coarse_box  # (lo, hi) of coarse_q, and of the finer level (holding new_q)
        self.fine_box = fine_box
        self._tree = self._nearest = self._spacing = self._keys = None

    def locate(self, tri):
        """:func:`hdmesh.codec.coders.tri_locate.locate_in_triangles` of the new nodes (2D)."""
        from hdmesh.codec.coders.tri_locate import locate_in_triangles

        if getattr(self, "_located", (None,))[0] is not tri:  # modes 6 and 1 read the same location
            self._located = (tri, locate_in_triangles(self.coarse_q, tri, self.new_q, self.coarse_box))
        return self._located[1]

    def keys(self):
        """Morton keys of the coarse and of the new nodes (the kd, Morton and faces coders'):
        ``(coarse keys sorted, new keys sorted, order)`` with ``new keys sorted = keys[order]``."""
        if self._keys is None:
            kn = morton_keys(self.new_q, self.bits)
            order = np.argsort(kn, kind="stable")
            self._keys = (np.sort(morton_keys(self.coarse_q, self.bits)), kn[order], order)
        return self._keys

    def tree(self):
        if self._tree is None:
            from scipy.spatial import cKDTree

            self._tree = cKDTree(self.coarse_q.astype(np.float64))
        return self._tree

    def nearest(self):
        """``(parent, d2)``: a nearest coarse node of each new node and the exact squared distance."""
        if self._nearest is None:
            if len(self.new_q) == 0:
                self._nearest = (np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64))
            else:
                _, j = self.tree().query(self.new_q.astype(np.float64), k=1)
                j = np.asarray(j, dtype=np.int64)
                self._nearest = (j, np.sum((self.coarse_q[j] - self.new_q) ** 2, axis=1))
        return self._nearest

    def parent(self):
        return self.nearest()[0]

    def nearest_any(self):
        """``(a nearest coarse node, d2)`` of each new node, exact distances; the node on a tie may
        differ from :meth:`nearest`'s (for the triangle coder's radius and the estimates, 2D only:
        a bucket grid, several times faster than the tree)."""
        if self._nearest is not None:
            return self._nearest
        if not hasattr(self, "_any"):
            q, new = self.coarse_q, self.new_q
            if len(new) == 0 or q.shape[1] != 2:
                self._any = self.nearest()
            else:
                if self.fine_box is not None:  # holds both sets
                    lo, ext = self.fine_box[0], self.fine_box[1] - self.fine_box[0] + 1
                else:
                    lo = np.minimum(q.min(axis=0), new.min(axis=0))
                    ext = np.maximum(q.max(axis=0), new.max(axis=0)) - lo + 1
                s = max(1, int(np.sqrt(float(ext[0]) * float(ext[1]) / len(q))))  # about one node a cell
                self._any = _grid_nearest(q - lo, new - lo, int(ext[0]), int(ext[1]), s)
        return self._any

    def r2min(self) -> int:
        """The triangle coder's exclusion radius: the least squared new-to-coarse distance (1: none)."""
        d2 = self.nearest_any()[1]
        return int(d2.min()) if len(d2) else 1

    def spacing(self):
        """:func:`hdmesh.codec.coders.points.spacing_classes` of the coarse nodes."""
        if self._spacing is None:
            q = self.coarse_q
            if len(q) < 2:
                self._spacing = np.zeros(len(q), dtype=np.int64)
            elif self.coarse_full is not None and len(self.coarse_full):
                # a nearest other node is joined to each node by a Delaunay edge (the ball on that
                # pair as diameter holds no other node, closed: a strongly Delaunay edge, in every
                # Delaunay tetrahedralization): the least squared edge length of each node, exact
                d2 = _least_edge_d2(np.ascontiguousarray(q, dtype=np.int64),
                                    np.ascontiguousarray(self.coarse_full, dtype=np.int64))
                self._spacing = np.minimum((_bitlen(d2) + 1) // 2, N_CLASSES - 1)
            else:
                _, nb = self.tree().query(q.astype(np.float64), k=2)
                d2 = np.sum((q[nb[:, 1]] - q) ** 2, axis=1)
                self._spacing = np.minimum((_bitlen(d2) + 1) // 2, N_CLASSES - 1)
        return self._spacing


#: 2D: the children coder is coded only where its estimate is below (1 + margin) x the best payload
#: (measured: the estimate within -23% / +2% of the coded size on every 2D layer of the benchmark's
#: samples and the speed hierarchy, children 1.2-2.7x the triangle coder's size there)
CHILDREN_MARGIN = 0.10


def children_estimate(inputs: LayerInputs) -> float:
    """Bytes the children coder (mode 0) would take, estimated in O(m) from the parents alone.

    Each value is priced as the Exp-Golomb binarisation the range coder uses (6.1): its bit-length
    class at the empirical entropy of the classes (per axis for the offsets; one set for the counts),
    plus the bits below the leading one at one bit each.  No spacing contexts: those only help, so
    this errs high where the contexts matter, which the margin absorbs."""
    parent = inputs.nearest_any()[0]
    q, new = inputs.coarse_q, inputs.new_q
    if len(new) == 0:
        return 0.0
    counts = np.bincount(parent, minlength=len(q))
    res = zigzag(new - q[parent])
    bits = _eg_bits(counts) + sum(_eg_bits(res[:, a]) for a in range(res.shape[1]))
    return bits / 8.0


def morton_estimate(inputs: LayerInputs) -> float:
    """Bytes of the Morton coder (mode 2) estimated from its gaps: the static cost of their
    Exp-Golomb binarisation (:func:`children_estimate`'s pricing).  The adaptive coder pays more than
    this on every layer measured (the estimate is 0.77-0.98 of the coded size: the benchmark's
    samples and speed hierarchies), so a layer where the estimate already exceeds another coder's
    payload skips it."""
    keys = inputs.keys()[1]
    if len(keys) == 0:
        return 0.0
    return _eg_bits(np.diff(keys, prepend=np.int64(-1)) - 1) / 8.0


def _eg_bits(v) -> float:
    nb = _bitlen(v)
    freq = np.bincount(nb)
    p = freq[freq > 0] / len(nb)
    return float(-np.sum(freq[freq > 0] * np.log2(p)) + np.sum(np.maximum(nb - 1, 0)))


@njit(cache=True)
def _grid_nearest(P, Q, w, h, s):
    """For each point of ``Q`` (m, 2) a nearest point of ``P`` (n >= 1, 2) and the squared distance,
    exact (int64), by rings of cells of size ``s`` around its cell in a bucket grid over the box
    ``[0, w) x [0, h)`` holding both sets: ring r is searched while ``(r - 1) s`` is below the best
    distance found (a point in ring r is at least that far)."""
    gx = (w - 1) // s + 1
    gy = (h - 1) // s + 1
    cnt = np.zeros(gx * gy + 1, dtype=np.int64)
    for i in range(P.shape[0]):
        cnt[(P[i, 0] // s) * gy + P[i, 1] // s + 1] += 1
    for c in range(gx * gy):
        cnt[c + 1] += cnt[c]
    fill = cnt[:-1].copy()
    rows = np.empty(P.shape[0], dtype=np.int64)
    for i in range(P.shape[0]):
        c = (P[i, 0] // s) * gy + P[i, 1] // s
        rows[fill[c]] = i
        fill[c] += 1
    near = np.empty(Q.shape[0], dtype=np.int64)
    d2 = np.empty(Q.shape[0], dtype=np.int64)
    big = np.iinfo(np.int64).max
    for k in range(Q.shape[0]):
        qx, qy = Q[k, 0], Q[k, 1]
        cx, cy = qx // s, qy // s
        best, arg = big, -1
        r = 0
        while True:
            if r > 0 and best < big:
                lim = (r - 1) * s
                if lim * lim >= best:
                    break
            if cx - r < 0 and cy - r < 0 and cx + r >= gx and cy + r >= gy:
                break  # the ring left the grid on every side: all cells seen
            for x in range(max(0, cx - r), min(gx - 1, cx + r) + 1):
                edge_x = x == cx - r or x == cx + r
                step = 1 if edge_x else 2 * r
                y = cy - r
                while y <= cy + r:
                    if 0 <= y < gy:
                        c = x * gy + y
                        for j in range(cnt[c], cnt[c + 1]):
                            i = rows[j]
                            dx = P[i, 0] - qx
                            dy = P[i, 1] - qy
                            dd = dx * dx + dy * dy
                            if dd < best:
                                best, arg = dd, i
                    if r == 0:
                        break
                    y += step
            r += 1
        near[k] = arg
        d2[k] = best
    return near, d2


@njit(cache=True)
def _least_edge_d2(P, tets):
    """Per node, the least squared length of the tetrahedra's edges at it (int64, exact)."""
    n = P.shape[0]
    out = np.full(n, np.iinfo(np.int64).max, dtype=np.int64)
    for t in range(tets.shape[0]):
        for a in range(3):
            u = tets[t, a]
            for b in range(a + 1, 4):
                v = tets[t, b]
                dd = 0
                for k in range(P.shape[1]):
                    e = P[u, k] - P[v, k]
                    dd += e * e
                if dd < out[u]:
                    out[u] = dd
                if dd < out[v]:
                    out[v] = dd
    return out
