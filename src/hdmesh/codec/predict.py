"""Position prediction and residual coding for the stream's layers.

Positions are integer offsets ``q = p - bbox_min`` (all >= 0).  The coders,
each an ``encode_*`` / ``decode_*`` pair over a shared range coder, are
specified in ``docs/stream.md`` (section 6); the encoder tries every one that
applies to a layer and keeps the smallest:

* :func:`encode_in_triangles` (2D, mode 1): a finer level's node lies in a hole
  of the coarser Delaunay mesh (paper 2.1: removed nodes are an independent
  set), away from the coarse nodes: per coarse triangle the number of new nodes
  inside, then each one's rank among the triangle's lattice points that are at
  least ``sqrt(r2min)`` from its corners.  The decoder uses the coarse level's
  rebuilt triangles.
* :func:`encode_kd_set` (mode 3): a kd-tree (Morton trie) set coder whose split
  decisions take contexts from the coarser level's nodes in each half.
* :func:`encode_point_set` (mode 2): Morton (Z-order) key gaps, no reference.
* :func:`encode_children` (mode 0): offsets from the nearest coarse node (the
  coarse mesh's Voronoi dual), contexts from the parent's spacing class.
* :func:`encode_chain`: a closed 2D loop (base level, or a loop appearing at a
  finer level): first point, then steps.
* :func:`encode_loop_refinement`: 2D boundary nodes a finer level inserts into a
  coarser loop: per coarse segment how many, then offsets from the chord (paper
  2.2: removed boundary nodes lie within Dmax of it).
"""

from __future__ import annotations

import numpy as np

from numba import njit, prange

from hdmesh._delaunay3d import _sorted3
from hdmesh.codec.rangecoder import UIntModel
from hdmesh.errors import StreamCorruptError

__all__ = ["morton_keys", "morton_points", "spacing_classes", "box_bits",
           "encode_point_set", "decode_point_set", "encode_chain", "decode_chain",
           "encode_loop_refinement", "decode_loop_refinement", "encode_children", "decode_children",
           "N_CLASSES"]

N_CLASSES = 33  # spacing / length classes 0..32


def _bitlen(a) -> np.ndarray:
    """Bit length of non-negative int64 values (0 -> 0), exact."""
    a = np.ascontiguousarray(a, dtype=np.int64)
    out = np.zeros(a.shape, dtype=np.int64)
    _bitlen_kernel(a.reshape(-1), out.reshape(-1))
    return out


@njit(cache=True)
def _bitlen_kernel(a, out):
    for i in range(a.shape[0]):
        v = a[i]
        n = 0
        while v > 0:
            v >>= 1
            n += 1
        out[i] = n


def box_bits(span) -> int:
    """Bits per axis of the Morton keys: enough for every axis's largest offset."""
    return max(1, int(max(int(s) for s in span)).bit_length())


def morton_keys(q: np.ndarray, bits: int) -> np.ndarray:
    """Z-order keys of offsets ``q`` (n, d): bit ``b`` of axis ``a`` goes to bit ``b * d + a``."""
    q = np.asarray(q, dtype=np.int64)
    n, d = q.shape
    key = np.zeros(n, dtype=np.int64)
    for b in range(bits):
        for a in range(d):
            key |= ((q[:, a] >> b) & 1) << (b * d + a)
    return key


def morton_points(keys: np.ndarray, d: int, bits: int) -> np.ndarray:
    keys = np.asarray(keys, dtype=np.int64)
    q = np.zeros((len(keys), d), dtype=np.int64)
    for b in range(bits):
        for a in range(d):
            q[:, a] |= ((keys >> (b * d + a)) & 1) << b
    return q


def spacing_classes(q: np.ndarray) -> np.ndarray:
    """Class of each point: ``(bit_length(d2) + 1) // 2`` with ``d2`` the exact squared distance
    to its nearest other point (about ``log2`` of the distance); 0 for a lone point."""
    q = np.asarray(q, dtype=np.int64)
    n = len(q)
    if n < 2:
        return np.zeros(n, dtype=np.int64)
    from scipy.spatial import cKDTree

    # integer coordinates below 2**25: squared distances are exact in float64, so the
    # tree finds a true nearest neighbour; d2 is then recomputed exactly in int64
    _, nb = cKDTree(q.astype(np.float64)).query(q.astype(np.float64), k=2)
    j = nb[:, 1]
    d2 = np.sum((q[j] - q) ** 2, axis=1)
    return np.minimum((_bitlen(d2) + 1) // 2, N_CLASSES - 1)


# ---------------------------------------------------------------- point sets
def encode_point_set(enc, q: np.ndarray, bits: int) -> None:
    keys = np.sort(morton_keys(q, bits))
    gaps = np.diff(keys, prepend=np.int64(-1)) - 1
    enc.encode_uints(UIntModel(1), np.zeros(len(gaps), dtype=np.int64), gaps)


def decode_point_set(dec, n: int, d: int, bits: int, span) -> np.ndarray:
    gaps = dec.decode_uints(UIntModel(1), np.zeros(n, dtype=np.int64))
    if n == 0:
        return np.zeros((0, d), dtype=np.int64)
    if gaps.max() >= (1 << (d * bits)):
        raise StreamCorruptError("decoded point outside the coordinate box")
    keys = np.cumsum(gaps + 1) - 1  # a wrap past 2**63 shows as a decrease
    if keys[-1] >= (1 << (d * bits)) or keys[0] < 0 or (n > 1 and np.diff(keys).min() <= 0):
        raise StreamCorruptError("decoded point outside the coordinate box")
    q = morton_points(keys, d, bits)
    _check_box(q, span)
    return q


def _check_box(q, span):
    if len(q) and (q.min() < 0 or np.any(q > np.asarray(span, dtype=np.int64)[None, :])):
        raise StreamCorruptError("decoded node outside the coordinate box")


# ---------------------------------------------------------------- chains (closed loops)
def encode_chain(enc, q: np.ndarray) -> None:
    """Code one loop whose length the decoder already knows."""
    q = np.asarray(q, dtype=np.int64)
    d = q.shape[1]
    m = UIntModel(2 * d)
    enc.encode_uints(m, np.arange(d), q[0])
    steps = np.diff(q, axis=0)
    enc.encode_sints(m, np.tile(np.arange(d, 2 * d), len(steps)), steps.reshape(-1))


def decode_chain(dec, length: int, d: int, span) -> np.ndarray:
    m = UIntModel(2 * d)
    first = dec.decode_uints(m, np.arange(d))
    steps = dec.decode_sints(m, np.tile(np.arange(d, 2 * d), length - 1)).reshape(length - 1, d)
    q = np.concatenate([first[None, :], first[None, :] + np.cumsum(steps, axis=0)])
    _check_box(q, span)
    return q


# ---------------------------------------------------------------- 2D loop refinement
def _segment_classes(coarse_loops_q):
    """Per coarse segment: (a, b, class); class from the segment's Chebyshev length."""
    if not coarse_loops_q:
        z = np.zeros((0, 2), dtype=np.int64)
        return z, z, np.zeros(0, dtype=np.int64)
    a = np.concatenate([lp for lp in coarse_loops_q])
    b = np.concatenate([np.roll(lp, -1, axis=0) for lp in coarse_loops_q])
    cls = np.minimum(_bitlen(np.max(np.abs(b - a), axis=1)), N_CLASSES - 1)
    return a, b, cls


def _interpolate(a, b, counts):
    """Predicted positions of the inserted nodes: node j of c on segment a->b is
    ``floor((a * (c + 1 - j) + b * j + (c + 1) // 2) / (c + 1))``, j = 1..c."""
    seg = np.repeat(np.arange(len(counts)), counts)
    c = counts[seg]
    start = np.cumsum(counts) - counts
    j = np.arange(len(seg)) - start[seg] + 1
    num = a[seg] * (c + 1 - j)[:, None] + b[seg] * j[:, None] + ((c + 1) // 2)[:, None]
    return seg, np.floor_divide(num, (c + 1)[:, None])


def _residual_ctx(a, b, cls, seg, d):
    # per (class, axis-is-the-segment's-major-axis): a chord's along-axis offsets are wide,
    # its across-axis offsets narrow
    major = np.argmax(np.abs(b - a), axis=1)[seg]
    axis = np.tile(np.arange(d), len(seg)).reshape(len(seg), d)
    return (2 * cls[seg][:, None] + (axis == major[:, None])).reshape(-1)


def encode_loop_refinement(enc, coarse_loops_q, counts, inserted_q) -> None:
    """``counts[s]`` nodes inserted after segment ``s``'s start (segments in loop order,
    loops in order); ``inserted_q`` their positions in the same order."""
    a, b, cls = _segment_classes(coarse_loops_q)
    counts = np.asarray(counts, dtype=np.int64)
    enc.encode_uints(UIntModel(N_CLASSES), cls, counts)
    if counts.sum():
        seg, pred = _interpolate(a, b, counts)
        res = np.asarray(inserted_q, dtype=np.int64) - pred
        enc.encode_sints(UIntModel(2 * N_CLASSES), _residual_ctx(a, b, cls, seg, 2), res.reshape(-1))


def decode_loop_refinement(dec, coarse_loops_q, max_new: int, span):
    """Return ``(counts, inserted_q)``."""
    a, b, cls = _segment_classes(coarse_loops_q)
    counts = dec.decode_uints(UIntModel(N_CLASSES), cls)
    total = int(counts.sum()) if len(counts) else 0
    if len(counts) and (counts.max() > max_new or total > max_new):
        raise StreamCorruptError("layer inserts more boundary nodes than it has new nodes")
    if total == 0:
        return counts, np.zeros((0, 2), dtype=np.int64)
    seg, pred = _interpolate(a, b, counts)
    res = dec.decode_sints(UIntModel(2 * N_CLASSES), _residual_ctx(a, b, cls, seg, 2)).reshape(-1, 2)
    q = pred + res
    _check_box(q, span)
    return counts, q


# ---------------------------------------------------------------- children of coarse nodes
def assign_parents(coarse_q: np.ndarray, new_q: np.ndarray) -> np.ndarray:
    """Encoder side: index of a nearest coarse node for each new node (any nearest will do:
    the decoder is told the assignment, it never recomputes it)."""
    from scipy.spatial import cKDTree

    if len(new_q) == 0:
        return np.zeros(0, dtype=np.int64)
    _, j = cKDTree(coarse_q.astype(np.float64)).query(new_q.astype(np.float64), k=1)
    return np.asarray(j, dtype=np.int64)


def encode_children(enc, coarse_q, new_q, cls=None) -> np.ndarray:
    """Code ``new_q`` as children of ``coarse_q``; return each new node's parent, in the
    coded order (parents ascending, then the children's Morton order) as ``(order, parent)``."""
    coarse_q = np.asarray(coarse_q, dtype=np.int64)
    new_q = np.asarray(new_q, dtype=np.int64)
    d = coarse_q.shape[1]
    if cls is None:
        cls = spacing_classes(coarse_q)
    parent = assign_parents(coarse_q, new_q)
    res = new_q - coarse_q[parent]
    order = np.lexsort(tuple(res[:, a] for a in range(d - 1, -1, -1)) + (parent,))
    counts = np.bincount(parent, minlength=len(coarse_q))
    enc.encode_uints(UIntModel(N_CLASSES), cls, counts)
    p = parent[order]
    ctx = (cls[p][:, None] * d + np.arange(d)[None, :]).reshape(-1)
    enc.encode_sints(UIntModel(N_CLASSES * d), ctx, res[order].reshape(-1))
    return order, p


def decode_children(dec, coarse_q, n_new: int, span, cls=None):
    """Return ``(new_q, parent)`` in the coded order."""
    coarse_q = np.asarray(coarse_q, dtype=np.int64)
    d = coarse_q.shape[1]
    if cls is None:
        cls = spacing_classes(coarse_q)
    counts = dec.decode_uints(UIntModel(N_CLASSES), cls)
    if len(counts) and (counts.max() > n_new or int(counts.sum()) != n_new):
        raise StreamCorruptError("children counts do not add up to the layer's new nodes")
    p = np.repeat(np.arange(len(coarse_q)), counts)
    ctx = (cls[p][:, None] * d + np.arange(d)[None, :]).reshape(-1)
    res = dec.decode_sints(UIntModel(N_CLASSES * d), ctx).reshape(-1, d)
    q = coarse_q[p] + res
    _check_box(q, span)
    return q, p


# ---------------------------------------------------------------- 2D: nodes inside coarse triangles
from hdmesh.codec.rangecoder import _dec_bit, _dec_uint, _enc_bit, _enc_uint  # noqa: E402

_BIG = 1 << 62


@njit(cache=True, inline="always")
def _edge(t0, t1, t2, e):
    """Edge ``e`` (0, 1, 2) of the triangle (t0, t1, t2), in its orientation."""
    if e == 0:
        return t0, t1
    if e == 1:
        return t1, t2
    return t2, t0


@njit(cache=True)
def _col_range(P, t0, t1, t2, x, ymin, ymax):
    """Rows y of column x inside the closed CCW triangle (t0, t1, t2): [lo, hi], exact."""
    lo = ymin
    hi = ymax
    for e in range(3):
        u, v = _edge(t0, t1, t2, e)
        ux, uy, vx, vy = P[u, 0], P[u, 1], P[v, 0], P[v, 1]
        a = vx - ux
        b = a * uy + (vy - uy) * (x - ux)
        # orient(u, v, p) >= 0  <=>  a * py >= b
        if a > 0:
            c = -((-b) // a)
            if c > lo:
                lo = c
        elif a < 0:
            c = b // a
            if c < hi:
                hi = c
        elif b > 0:
            return 1, 0
    return lo, hi


@njit(cache=True)
def _allowed(P, t0, t1, t2, x, y, r2min):
    for v in (t0, t1, t2):
        dx = x - P[v, 0]
        dy = y - P[v, 1]
        if dx * dx + dy * dy < r2min:
            return False
    return True


@njit(cache=True)
def _tri_box(P, t0, t1, t2):
    xmin = min(P[t0, 0], min(P[t1, 0], P[t2, 0]))
    xmax = max(P[t0, 0], max(P[t1, 0], P[t2, 0]))
    ymin = min(P[t0, 1], min(P[t1, 1], P[t2, 1]))
    ymax = max(P[t0, 1], max(P[t1, 1], P[t2, 1]))
    return xmin, xmax, ymin, ymax


@njit(cache=True)
def _isqrt(v):
    r = np.int64(np.sqrt(np.float64(v)))
    while r * r > v:
        r -= 1
    while (r + 1) * (r + 1) <= v:
        r += 1
    return r


@njit(cache=True, inline="always")
def _excl(P, v, x, lo, hi, r2min):
    """Rows [a, b] of column x within [lo, hi] closer than sqrt(r2min) to vertex v (a > b: none)."""
    dx = x - P[v, 0]
    rest = r2min - dx * dx - 1  # excluded: dy * dy <= rest
    if rest < 0:
        return 1, 0
    h = _isqrt(rest)
    return max(lo, P[v, 1] - h), min(hi, P[v, 1] + h)


@njit(cache=True, inline="always")
def _excl_sorted(P, t0, t1, t2, x, lo, hi, r2min):
    """The three vertices' excluded row intervals of column x, sorted by start (empty: a > b)."""
    a0, b0 = _excl(P, t0, x, lo, hi, r2min)
    a1, b1 = _excl(P, t1, x, lo, hi, r2min)
    a2, b2 = _excl(P, t2, x, lo, hi, r2min)
    if a1 < a0:
        a0, b0, a1, b1 = a1, b1, a0, b0
    if a2 < a1:
        a1, b1, a2, b2 = a2, b2, a1, b1
    if a1 < a0:
        a0, b0, a1, b1 = a1, b1, a0, b0
    return a0, b0, a1, b1, a2, b2


@njit(cache=True)
def _col_allowed(P, t0, t1, t2, x, lo, hi, r2min):
    """Allowed rows of column x within [lo, hi]: hi - lo + 1 minus the union of the three
    vertices' excluded intervals."""
    a0, b0, a1, b1, a2, b2 = _excl_sorted(P, t0, t1, t2, x, lo, hi, r2min)
    covered = 0
    end = lo - 1
    if a0 <= b0:
        s0 = max(a0, end + 1)
        if b0 >= s0:
            covered += b0 - s0 + 1
        end = max(end, b0)
    if a1 <= b1:
        s1 = max(a1, end + 1)
        if b1 >= s1:
            covered += b1 - s1 + 1
        end = max(end, b1)
    if a2 <= b2:
        s2 = max(a2, end + 1)
        if b2 >= s2:
            covered += b2 - s2 + 1
    return hi - lo + 1 - covered


@njit(cache=True, parallel=True)
def _tri_counts(P, tri, r2min, out):
    """Number of allowed lattice points (inside, at squared distance >= r2min from the 3 vertices),
    O(1) a column."""
    for t in prange(tri.shape[0]):
        t0, t1, t2 = tri[t, 0], tri[t, 1], tri[t, 2]
        xmin, xmax, ymin, ymax = _tri_box(P, t0, t1, t2)
        n = 0
        for x in range(xmin, xmax + 1):
            lo, hi = _col_range(P, t0, t1, t2, x, ymin, ymax)
            if hi >= lo:
                n += _col_allowed(P, t0, t1, t2, x, lo, hi, r2min)
        out[t] = n


@njit(cache=True)
def _rasterize(P, tri, x0, y0, owner):
    """owner[x - x0, y - y0] = the first triangle (lowest index) holding lattice point (x, y)."""
    for t in range(tri.shape[0]):
        t0, t1, t2 = tri[t, 0], tri[t, 1], tri[t, 2]
        xmin, xmax, ymin, ymax = _tri_box(P, t0, t1, t2)
        for x in range(xmin, xmax + 1):
            lo, hi = _col_range(P, t0, t1, t2, x, ymin, ymax)
            for y in range(lo, hi + 1):
                if owner[x - x0, y - y0] < 0:
                    owner[x - x0, y - y0] = t


@njit(cache=True)
def _rank_in_tri(P, t0, t1, t2, r2min, px, py):
    xmin, xmax, ymin, ymax = _tri_box(P, t0, t1, t2)
    n = 0
    for x in range(xmin, xmax + 1):
        lo, hi = _col_range(P, t0, t1, t2, x, ymin, ymax)
        if hi < lo:
            continue
        if x < px:
            n += _col_allowed(P, t0, t1, t2, x, lo, hi, r2min)
            continue
        if x > px or py < lo or py > hi or not _allowed(P, t0, t1, t2, px, py, r2min):
            return -1
        for y in range(lo, py):
            if _allowed(P, t0, t1, t2, x, y, r2min):
                n += 1
        return n
    return -1


@njit(cache=True)
def _point_in_tri(P, t0, t1, t2, r2min, rank, out):
    xmin, xmax, ymin, ymax = _tri_box(P, t0, t1, t2)
    n = 0
    for x in range(xmin, xmax + 1):
        lo, hi = _col_range(P, t0, t1, t2, x, ymin, ymax)
        if hi < lo:
            continue
        c = _col_allowed(P, t0, t1, t2, x, lo, hi, r2min)
        if n + c <= rank:
            n += c
            continue
        for y in range(lo, hi + 1):
            if _allowed(P, t0, t1, t2, x, y, r2min):
                if n == rank:
                    out[0] = x
                    out[1] = y
                    return True
                n += 1
    return False


@njit(cache=True)
def _uniform_prob(lo, mid, hi):
    p = ((mid - lo) * 2048 + (hi - lo) // 2) // (hi - lo)
    if p < 1:
        p = 1
    if p > 2047:
        p = 2047
    return p


@njit(cache=True)
def _enc_uniform(st, out, scratch, v, n):
    """v in [0, n): bisection, each half chosen with its exact share (11-bit, never adapted)."""
    lo = 0
    hi = n
    while hi - lo > 1:
        mid = (lo + hi) // 2
        scratch[0] = _uniform_prob(lo, mid, hi)
        if v >= mid:
            _enc_bit(st, out, scratch, 0, 1)
            lo = mid
        else:
            _enc_bit(st, out, scratch, 0, 0)
            hi = mid


@njit(cache=True)
def _dec_uniform(st, data, scratch, n):
    lo = 0
    hi = n
    while hi - lo > 1:
        mid = (lo + hi) // 2
        scratch[0] = _uniform_prob(lo, mid, hi)
        if _dec_bit(st, data, scratch, 0) == 1:
            lo = mid
        else:
            hi = mid
    return lo


@njit(cache=True)
def _encode_tri_ranks(st, out, P, tri, slots, counts, gap_probs, seq_tri, seq_pt, r2min, start):
    """For each (triangle, point) in order: rank among the triangle's allowed points still
    free after the earlier points of the same triangle (ranks ascending within a triangle).
    Returns the index reached (the output buffer filled up), or -1 - k if point k is not
    an allowed point of its triangle."""
    scratch = np.zeros(1, dtype=np.int32)
    prev_t = -1
    prev_r = -1
    if start > 0:
        prev_t = seq_tri[start - 1]
        prev_r = _rank_in_tri(P, tri[prev_t, 0], tri[prev_t, 1], tri[prev_t, 2], r2min,
                              seq_pt[start - 1, 0], seq_pt[start - 1, 1])
    for k in range(start, seq_tri.shape[0]):
        t = seq_tri[k]
        r = _rank_in_tri(P, tri[t, 0], tri[t, 1], tri[t, 2], r2min, seq_pt[k, 0], seq_pt[k, 1])
        if r < 0:
            return -1 - k
        base = prev_r + 1 if t == prev_t else 0
        if st[4] + st[3] + 256 > out.shape[0]:
            return k
        if counts[t] == 1:
            _enc_uniform(st, out, scratch, r - base, slots[t] - base)
        else:
            _enc_uint(st, out, gap_probs, _gap_ctx(slots[t], counts[t]), r - base)
        prev_t = t
        prev_r = r
    return seq_tri.shape[0]


@njit(cache=True)
def _gap_ctx(n, c):
    v = n // c
    b = 0
    while v > 0:
        v >>= 1
        b += 1
    return min(b, 32)


@njit(cache=True, inline="always")
def _dec_rank(st, data, scratch, gap_probs, slots, count, base, limit):
    """One rank of 6.5 step 4 (``base`` = the previous rank + 1 in the same triangle, else 0), or -1
    where the data are inconsistent (no slot left, past the end, beyond the slots)."""
    if slots - base < 1:
        return -1
    if count == 1:
        r = base + _dec_uniform(st, data, scratch, slots - base)
    else:
        r = base + _dec_uint(st, data, gap_probs, _gap_ctx(slots, count))
    if st[3] > limit or r >= slots:
        return -1
    return r


@njit(cache=True)
def _decode_tri_ranks(st, data, P, tri, slots, counts, gap_probs, seq_tri, out_pts, r2min, limit):
    scratch = np.zeros(1, dtype=np.int32)
    prev_t = -1
    prev_r = -1
    pt = np.zeros(2, dtype=np.int64)
    for k in range(seq_tri.shape[0]):
        t = seq_tri[k]
        base = prev_r + 1 if t == prev_t else 0
        r = _dec_rank(st, data, scratch, gap_probs, slots[t], counts[t], base, limit)
        if r < 0:
            return False
        if not _point_in_tri(P, tri[t, 0], tri[t, 1], tri[t, 2], r2min, r, pt):
            return False
        out_pts[k, 0] = pt[0]
        out_pts[k, 1] = pt[1]
        prev_t = t
        prev_r = r
    return True


#: triangle mode is allowed only while the coarse triangles' bounding boxes hold at most this many
#: lattice points, plus TRI_WORK_PER_NODE per coarse node (the decoder checks it before any work)
TRI_WORK_BASE = 1 << 24
TRI_WORK_PER_NODE = 1024
#: the encoder's owner map (one int32 per lattice point of the coarse box) stays below this
TRI_RASTER_MAX = 1 << 25


@njit(cache=True)
def _tri_work(P, tri):
    w = 0
    for t in range(tri.shape[0]):
        xmin, xmax, ymin, ymax = _tri_box(P, tri[t, 0], tri[t, 1], tri[t, 2])
        w += (xmax - xmin + 1) * (ymax - ymin + 1)
    return w


def triangle_work(coarse_q, tri) -> int:
    """Lattice points in the triangles' bounding boxes: a bound on the triangle mode's work."""
    if len(tri) == 0:
        return 0
    return int(_tri_work(np.ascontiguousarray(coarse_q, dtype=np.int64), np.ascontiguousarray(tri, dtype=np.int64)))


def triangle_mode_allowed(coarse_q, tri) -> bool:
    return triangle_work(coarse_q, tri) <= TRI_WORK_BASE + TRI_WORK_PER_NODE * len(coarse_q)


def _nearest_d2(coarse_q, new_q):
    from scipy.spatial import cKDTree

    _, j = cKDTree(coarse_q.astype(np.float64)).query(new_q.astype(np.float64), k=1)
    return np.sum((coarse_q[np.asarray(j, dtype=np.int64)] - new_q) ** 2, axis=1)


def encode_in_triangles(enc, coarse_q, tri, new_q, bits) -> np.ndarray:
    """Code ``new_q`` by the coarse triangle holding each (2D); the rest as a Morton set.

    Returns, for each new node (in ``new_q`` order), its triangle (-1: outside).
    """
    coarse_q = np.ascontiguousarray(coarse_q, dtype=np.int64)
    new_q = np.ascontiguousarray(new_q, dtype=np.int64)
    tri = np.ascontiguousarray(tri, dtype=np.int64)
    r2min = int(_nearest_d2(coarse_q, new_q).min()) if len(new_q) else 1
    enc.encode_uints(UIntModel(1), [0], [r2min])
    slots = np.zeros(len(tri), dtype=np.int64)
    _tri_counts(coarse_q, tri, r2min, slots)
    lo = coarse_q.min(axis=0)
    ext = coarse_q.max(axis=0) - lo + 1
    owner = np.full((int(ext[0]), int(ext[1])), -1, dtype=np.int32)
    _rasterize(coarse_q, tri, int(lo[0]), int(lo[1]), owner)
    rel = new_q - lo
    inbox = np.all((rel >= 0) & (rel < ext), axis=1)
    t_of = np.full(len(new_q), -1, dtype=np.int64)
    t_of[inbox] = owner[rel[inbox, 0], rel[inbox, 1]]
    inside = t_of >= 0
    counts = np.bincount(t_of[inside], minlength=len(tri))
    live = slots > 0
    assert not np.any(counts[~live])
    enc.encode_uints(UIntModel(N_CLASSES), np.minimum(_bitlen(slots[live]), N_CLASSES - 1), counts[live])
    idx = np.flatnonzero(inside)
    idx = idx[np.lexsort((new_q[idx, 1], new_q[idx, 0], t_of[idx]))]
    seq_tri = np.ascontiguousarray(t_of[idx])
    seq_pt = np.ascontiguousarray(new_q[idx])
    gap = UIntModel(N_CLASSES)
    k = 0
    while True:
        k = _encode_tri_ranks(enc._st, enc._out, coarse_q, tri, slots, counts, gap.probs, seq_tri, seq_pt, r2min, k)
        if k < 0:
            raise AssertionError("a new node is not an allowed point of its triangle")
        if k == len(seq_tri):
            break
        enc._grow()
    encode_point_set(enc, new_q[~inside], bits)
    return t_of


def decode_in_triangles(dec, coarse_q, tri, n_new, bits, span):
    """Return ``(new_q, triangle)`` (triangle -1: coded as outside)."""
    coarse_q = np.ascontiguousarray(coarse_q, dtype=np.int64)
    tri = np.ascontiguousarray(tri, dtype=np.int64)
    if not triangle_mode_allowed(coarse_q, tri):
        raise StreamCorruptError("triangle mode used where the coarse mesh is too large for it")
    (r2min,) = dec.decode_uints(UIntModel(1), [0])
    if r2min < 1 or r2min > (1 << 54):
        raise StreamCorruptError(f"exclusion radius {r2min} out of range")
    slots = np.zeros(len(tri), dtype=np.int64)
    _tri_counts(coarse_q, tri, int(r2min), slots)
    live = np.flatnonzero(slots > 0)
    counts = dec.decode_uints(UIntModel(N_CLASSES), np.minimum(_bitlen(slots[live]), N_CLASSES - 1))
    if len(counts) and (counts.max() > n_new or int(counts.sum()) > n_new):
        raise StreamCorruptError("triangle counts exceed the layer's new nodes")
    seq_tri = np.ascontiguousarray(np.repeat(live, counts))
    pts = np.zeros((len(seq_tri), 2), dtype=np.int64)
    full = np.zeros(len(tri), dtype=np.int64)
    full[live] = counts
    if not _decode_tri_ranks(dec._st, dec._data, coarse_q, tri, slots, full, UIntModel(N_CLASSES).probs, seq_tri,
                             pts, int(r2min), dec.OVERRUN_LIMIT):
        raise StreamCorruptError("node ranks inside triangles are inconsistent")
    out = decode_point_set(dec, n_new - len(seq_tri), 2, bits, span)
    return np.concatenate([pts, out]), np.concatenate([seq_tri, np.full(len(out), -1, dtype=np.int64)])


# ---------------------------------------------------------------- kd-tree (Morton trie) set coder
# A set of points = a set of D-bit Morton keys (D = d * bits).  The coder walks the binary trie of
# key prefixes depth first, left half first; for a cell holding n new points it codes how many lie
# in its left half.  The contexts come from the REFERENCE points (the coarser level's nodes, which
# the decoder has) in the two halves: new nodes lie where the coarser ones are (on the object, on
# the surface), so the coarser level predicts the split.
KD_SIZE_CLASSES = 16
KD_BIT_CTX = 6 * KD_SIZE_CLASSES
KD_SPLIT_CTX = 2 * 16


@njit(cache=True)
def _lower(keys, lo, hi, x):
    """First index in keys[lo:hi] whose key is >= x."""
    while lo < hi:
        m = (lo + hi) // 2
        if keys[m] < x:
            lo = m + 1
        else:
            hi = m
    return lo


@njit(cache=True)
def _ref_class(cl, cr):
    if cl == 0 and cr == 0:
        return 0
    if cr == 0:
        return 1
    if cl == 0:
        return 2
    if cl > cr:
        return 3
    if cl < cr:
        return 4
    return 5


@njit(cache=True)
def _kd_pred(n, cl, cr):
    return (n * (cl + 1) + (cl + cr + 2) // 2) // (cl + cr + 2)


@njit(cache=True)
def _kd_size_class(rem, d):
    c = rem // d
    return c if c < KD_SIZE_CLASSES else KD_SIZE_CLASSES - 1


@njit(cache=True)
def _kd_encode(st, out, keys, ref, D, d, bitp, splitp, stk, spa):
    """Encode the sorted distinct keys.  The cell stack ``stk`` (rows: lo_key, depth, a, b, ra, rb)
    and its size ``spa[0]`` persist, so a call that returns False (output buffer full) resumes."""
    cap = out.shape[0]
    sp = spa[0]
    while sp > 0:
        if st[4] + st[3] + 256 > cap:
            spa[0] = sp
            return False
        sp -= 1
        lo_key, k, a, b, ra, rb = stk[sp, 0], stk[sp, 1], stk[sp, 2], stk[sp, 3], stk[sp, 4], stk[sp, 5]
        n = b - a
        if k == D:
            continue
        mid = lo_key + (np.int64(1) << (D - k - 1))
        m = _lower(keys, a, b, mid)
        rm = _lower(ref, ra, rb, mid)
        cl = rm - ra
        cr = rb - rm
        nl = m - a
        if n == 1:
            ctx = _ref_class(cl, cr) * KD_SIZE_CLASSES + _kd_size_class(D - k, d)
            _enc_bit(st, out, bitp, ctx, 1 if nl == 0 else 0)
        else:
            pred = _kd_pred(n, cl, cr)
            r = nl - pred
            z = 2 * r if r >= 0 else -2 * r - 1
            bl = 0
            v = n
            while v > 0:
                v >>= 1
                bl += 1
            ctx = (1 if cl + cr > 0 else 0) * 16 + (bl if bl < 16 else 15)
            _enc_uint(st, out, splitp, ctx, z)
        # right first on the stack, so the left half is processed first
        if b - m > 0:
            stk[sp, 0] = mid
            stk[sp, 1] = k + 1
            stk[sp, 2] = m
            stk[sp, 3] = b
            stk[sp, 4] = rm
            stk[sp, 5] = rb
            sp += 1
        if m - a > 0:
            stk[sp, 0] = lo_key
            stk[sp, 1] = k + 1
            stk[sp, 2] = a
            stk[sp, 3] = m
            stk[sp, 4] = ra
            stk[sp, 5] = rm
            sp += 1
    spa[0] = 0
    return True


@njit(cache=True)
def _kd_decode(st, data, n_all, ref, D, d, bitp, splitp, out_keys, limit):
    if n_all == 0:
        return True
    stk = np.zeros((2 * D + 8, 6), dtype=np.int64)
    stk[0, 0] = 0
    stk[0, 1] = 0
    stk[0, 2] = n_all
    stk[0, 3] = 0
    stk[0, 4] = ref.shape[0]
    sp = 1
    w = 0
    while sp > 0:
        sp -= 1
        lo_key, k, n, ra, rb = stk[sp, 0], stk[sp, 1], stk[sp, 2], stk[sp, 3], stk[sp, 4]
        if k == D:
            if n != 1 or w >= out_keys.shape[0]:
                return False
            out_keys[w] = lo_key
            w += 1
            continue
        mid = lo_key + (np.int64(1) << (D - k - 1))
        rm = _lower(ref, ra, rb, mid)
        cl = rm - ra
        cr = rb - rm
        if n == 1:
            ctx = _ref_class(cl, cr) * KD_SIZE_CLASSES + _kd_size_class(D - k, d)
            nl = 1 - _dec_bit(st, data, bitp, ctx)
        else:
            pred = _kd_pred(n, cl, cr)
            bl = 0
            v = n
            while v > 0:
                v >>= 1
                bl += 1
            ctx = (1 if cl + cr > 0 else 0) * 16 + (bl if bl < 16 else 15)
            z = _dec_uint(st, data, splitp, ctx)
            r = -(z >> 1) - 1 if z & 1 else z >> 1
            nl = pred + r
            if nl < 0 or nl > n:
                return False
        # a half of 2**(D-k-1) lattice points cannot hold more points than that
        half = np.int64(1) << (D - k - 1) if D - k - 1 < 62 else np.int64(1) << 62
        if nl > half or n - nl > half:
            return False
        if st[3] > limit:
            return False
        if n - nl > 0:
            stk[sp, 0] = mid
            stk[sp, 1] = k + 1
            stk[sp, 2] = n - nl
            stk[sp, 3] = rm
            stk[sp, 4] = rb
            sp += 1
        if nl > 0:
            stk[sp, 0] = lo_key
            stk[sp, 1] = k + 1
            stk[sp, 2] = nl
            stk[sp, 3] = ra
            stk[sp, 4] = rm
            sp += 1
    return w == n_all


def encode_kd_set(enc, q, ref_q, bits) -> None:
    """Code the point set ``q`` with the kd-tree coder, contexts from the reference points ``ref_q``."""
    from hdmesh.codec.rangecoder import BitModel

    d = q.shape[1]
    keys = np.ascontiguousarray(np.sort(morton_keys(q, bits)))
    ref = np.ascontiguousarray(np.sort(morton_keys(ref_q, bits))) if len(ref_q) else np.zeros(0, dtype=np.int64)
    bitp, splitp = BitModel(KD_BIT_CTX).probs, UIntModel(KD_SPLIT_CTX).probs
    D = d * bits
    stk = np.zeros((2 * D + 8, 6), dtype=np.int64)
    spa = np.zeros(1, dtype=np.int64)
    if len(keys):
        stk[0] = (0, 0, 0, len(keys), 0, len(ref))
        spa[0] = 1
    while not _kd_encode(enc._st, enc._out, keys, ref, D, d, bitp, splitp, stk, spa):
        enc._grow()


def decode_kd_set(dec, n, ref_q, d, bits, span) -> np.ndarray:
    from hdmesh.codec.rangecoder import BitModel

    ref = np.ascontiguousarray(np.sort(morton_keys(ref_q, bits))) if len(ref_q) else np.zeros(0, dtype=np.int64)
    keys = np.zeros(n, dtype=np.int64)
    if not _kd_decode(dec._st, dec._data, n, ref, d * bits, d, BitModel(KD_BIT_CTX).probs,
                      UIntModel(KD_SPLIT_CTX).probs, keys, dec.OVERRUN_LIMIT):
        raise StreamCorruptError("kd-tree coded node set is inconsistent")
    q = morton_points(keys, d, bits)
    _check_box(q, span)
    return q


# ---------------------------------------------------------------- 3D: nodes near the coarse surface (mode 4)
# A finer level's boundary node was removed because it lies close to the plane of its neighbours
# (tetra3d's decimation criterion), so it sits near a boundary face of the coarser alpha mesh.  Each
# face is projected along its normal's dominant axis (a 2D triangle, exact integers); a new node is
# coded by its face (counts), the rank of its projection among the projected triangle's lattice
# points (the 2D triangle coder's enumeration, 6.5), and its signed offset from the face's plane
# along the dropped axis.  Nodes near no face go to a kd set.
#: mode 4 needs bit_length(max span) <= FACE_MAX_BITS so that the plane arithmetic fits int64
FACE_MAX_BITS = 18
#: candidate faces (nearest centroids) the encoder examines per new node (its choice, not the format's)
FACE_CANDIDATES = 32
#: the decoder's work bound for mode 4 (column steps): sum over faces of (projected width + 1), and
#: sum over the coded nodes of (their face's projected width + height + 2), each at most this
FACE_WORK_BASE = 1 << 26
FACE_WORK_PER_NODE = 4096


class NotApplicable(Exception):
    """The encoder's: this coder cannot take the layer (it is not tried)."""


@njit(cache=True)
def _face_extents(P, tri):
    """(width + 1, height + 1) of each projected triangle's bounding box."""
    out = np.zeros((tri.shape[0], 2), dtype=np.int64)
    for t in range(tri.shape[0]):
        xmin, xmax, ymin, ymax = _tri_box(P, tri[t, 0], tri[t, 1], tri[t, 2])
        out[t, 0] = xmax - xmin + 1
        out[t, 1] = ymax - ymin + 1
    return out


#: recent (weak reference to a read-only tets array, result) pairs of :func:`boundary_faces`: the
#: decoder asks for a level's faces twice (mode 4 of the next layer, then the level's boundary
#: flags), and each costs a sort of 4m keys
_BOUNDARY_FACES_RECENT: list = []
_BOUNDARY_FACES_KEEP = 16


def boundary_faces(tets):
    """Faces held by exactly one tetrahedron, corners ascending, rows in lexicographic order, and
    the fourth corner of that tetrahedron (inside the mesh).  The results are read-only; those of
    the last few read-only arrays are kept and given again for the same array."""
    recent = _BOUNDARY_FACES_RECENT
    frozen = isinstance(tets, np.ndarray) and not tets.flags.writeable
    if frozen:
        for ref, res in recent:
            if ref() is tets:
                return res
    out = _boundary_faces(tets)
    for a in out:
        a.flags.writeable = False
    if frozen:
        import weakref

        recent[:] = [(r, v) for r, v in recent if r() is not None][-(_BOUNDARY_FACES_KEEP - 1):]
        recent.append((weakref.ref(tets), out))
    return out


def _boundary_faces(tets):
    t = np.asarray(tets, dtype=np.int64)
    if len(t) == 0:
        return np.zeros((0, 3), dtype=np.int64), np.zeros(0, dtype=np.int64)
    if t.min() >= 0 and t.max() < (1 << 21):
        k, opp = _face_keys_opp(np.ascontiguousarray(t))
        # the single keys by a plain sort (5-10x faster than an argsort of the 4m keys), then the
        # fourth corner of each through a small hash of those keys
        ks = np.sort(k)
        single = np.ones(len(ks), dtype=bool)
        same = ks[1:] == ks[:-1]
        single[1:] &= ~same
        single[:-1] &= ~same
        kb = ks[single]
        m21 = (1 << 21) - 1
        return np.stack([kb >> 42, (kb >> 21) & m21, kb & m21], axis=1), _opp_of_keys(k, opp, kb)
    f = np.sort(np.concatenate([t[:, [1, 2, 3]], t[:, [0, 2, 3]], t[:, [0, 1, 3]], t[:, [0, 1, 2]]]), axis=1)
    opp = np.concatenate([t[:, 0], t[:, 1], t[:, 2], t[:, 3]])
    if t.max() < (1 << 21):
        k = (f[:, 0] << 42) | (f[:, 1] << 21) | f[:, 2]
    else:
        k = np.unique(f, axis=0, return_inverse=True)[1].reshape(-1)
    o = np.argsort(k, kind="stable")
    k = k[o]
    single = np.ones(len(k), dtype=bool)
    same = k[1:] == k[:-1]
    single[1:] &= ~same
    single[:-1] &= ~same
    return f[o[single]], opp[o[single]]


def face_geometry(coarse_q, faces, opp):
    """Per face: normal N (exact cross product, turned to point out of the mesh: away from ``opp``),
    dropped axis (largest |N_a|, lowest axis on a tie), the kept axes, and the projected
    counter-clockwise 2D triangles as (P2, tri2)."""
    Q = np.asarray(coarse_q, dtype=np.int64)
    A, B, C = Q[faces[:, 0]], Q[faces[:, 1]], Q[faces[:, 2]]
    N0 = np.cross(B - A, C - A)
    N = np.where((np.sum(N0 * (Q[opp] - A), axis=1) > 0)[:, None], -N0, N0)
    ax = np.argmax(np.abs(N), axis=1)
    keep = np.array([[1, 2], [0, 2], [0, 1]], dtype=np.int64)[ax]
    nf = len(faces)
    P2 = np.empty((3 * nf, 2), dtype=np.int64)
    for j, X in enumerate((A, B, C)):
        P2[j::3] = np.take_along_axis(X, keep, axis=1)
    tri2 = np.arange(3 * nf, dtype=np.int64).reshape(nf, 3)
    na = N0[np.arange(nf), ax]
    # orient2d of the projection (kept axes in increasing order) is +-N[ax]: + for ax 0 and 2, - for ax 1
    cw = np.where(ax == 1, -na, na) < 0
    tri2[cw] = tri2[cw][:, [0, 2, 1]]
    return N, ax, keep, P2, tri2


def face_prediction(coarse_q, faces, N, ax, keep, f, uv):
    """Predicted dropped coordinate of projected points ``uv`` on face rows ``f``: the plane through
    the face, rounded half up: ``floor((2 num + den) / (2 den))``, den = |N_ax| (exact int64)."""
    Q = np.asarray(coarse_q, dtype=np.int64)
    A = Q[faces[f, 0]]
    n = N[f]
    a = ax[f]
    r = np.arange(len(f))
    nu = np.take_along_axis(n, keep[f], axis=1)
    au = np.take_along_axis(A, keep[f], axis=1)
    den = n[r, a]
    num = den * A[r, a] - nu[:, 0] * (uv[:, 0] - au[:, 0]) - nu[:, 1] * (uv[:, 1] - au[:, 1])
    sg = np.where(den < 0, -1, 1)
    num, den = num * sg, np.maximum(den * sg, 1)  # den 0: a degenerate face (holds no node)
    return np.floor_divide(2 * num + den, 2 * den)


def faces_mode_allowed(coarse_q, tets, bits) -> bool:
    if bits > FACE_MAX_BITS or len(tets) == 0:
        return False
    faces, opp = boundary_faces(tets)
    if len(faces) == 0:
        return False
    N, ax = face_geometry(coarse_q, faces, opp)[:2]
    return bool(np.any(N[np.arange(len(faces)), ax] != 0))


def _size_class(N, ax):
    """Per face: ``min(bit_length(|N_ax|), 32)`` (|N_ax| = twice the projected area), O(1) a face."""
    return np.minimum(_bitlen(np.abs(N[np.arange(len(N)), ax])), N_CLASSES - 1)


def _face_slots_of(P2, tri2, r2min, which):
    """slots (6.10 step 4) of the faces ``which``; 0 elsewhere."""
    slots = np.zeros(len(tri2), dtype=np.int64)
    if len(which):
        sub = np.zeros(len(which), dtype=np.int64)
        _face_slots(P2, np.ascontiguousarray(tri2[which]), r2min, sub)
        slots[which] = sub
    return slots


@njit(cache=True)
def _gcd(a, b):
    while b:
        a, b = b, a % b
    return a


@njit(cache=True, parallel=True)
def _face_slots(P, tri, r2min, out):
    """``_tri_counts`` by Pick's theorem: the closed triangle's lattice points ``(2A + B) / 2 + 1``
    (2A = |orient|, B = lattice points on the edges), minus the excluded points near the corners,
    counted only on the columns within ``sqrt(r2min)`` of a corner: O(sqrt(r2min)) a triangle."""
    h = _isqrt(r2min - 1) if r2min >= 1 else -1
    for t in prange(tri.shape[0]):
        t0, t1, t2 = tri[t, 0], tri[t, 1], tri[t, 2]
        ax_, ay_ = P[t0, 0], P[t0, 1]
        a2 = (P[t1, 0] - ax_) * (P[t2, 1] - ay_) - (P[t1, 1] - ay_) * (P[t2, 0] - ax_)
        if a2 < 0:
            a2 = -a2
        if a2 == 0:  # a degenerate face holds no node
            out[t] = 0
            continue
        b = (_gcd(abs(P[t1, 0] - P[t0, 0]), abs(P[t1, 1] - P[t0, 1]))
             + _gcd(abs(P[t2, 0] - P[t1, 0]), abs(P[t2, 1] - P[t1, 1]))
             + _gcd(abs(P[t0, 0] - P[t2, 0]), abs(P[t0, 1] - P[t2, 1])))
        n = (a2 + b) // 2 + 1
        if h >= 0:
            xmin, xmax, ymin, ymax = _tri_box(P, t0, t1, t2)
            # the union of the corners' column windows, in x order
            w0, w1, w2 = _sorted3(P[t0, 0], P[t1, 0], P[t2, 0])
            x = max(xmin, w0 - h)
            for wc in (w0, w1, w2):
                x = max(x, max(xmin, wc - h))
                end = min(xmax, wc + h)
                while x <= end:
                    lo, hi = _col_range(P, t0, t1, t2, x, ymin, ymax)
                    if hi >= lo:
                        n -= (hi - lo + 1) - _col_allowed(P, t0, t1, t2, x, lo, hi, r2min)
                    x += 1
        out[t] = n


@njit(cache=True, parallel=True)
def _face_ranks(P, tri, r2min, seq_tri, seq_pt, out):
    """Rank of each point among its face's allowed points (-1: not an allowed point), in parallel."""
    for k in prange(seq_tri.shape[0]):
        t = seq_tri[k]
        out[k] = _rank_in_tri_fast(P, tri[t, 0], tri[t, 1], tri[t, 2], r2min, seq_pt[k, 0], seq_pt[k, 1])


@njit(cache=True)
def _floor_sum(n, m, a, b):
    """``sum(floor((a * i + b) / m) for i in range(n))`` for ``m > 0``, in O(log m) (the Euclid-like
    reduction of the AtCoder Library); exact in int64 for the face sizes mode 4 allows (at most 18
    bits an axis: every term stays below 2**55)."""
    ans = 0
    if a < 0:
        a2 = a % m
        ans -= (n * (n - 1) // 2) * ((a2 - a) // m)
        a = a2
    if b < 0:
        b2 = b % m
        ans -= n * ((b2 - b) // m)
        b = b2
    while True:
        if a >= m:
            ans += (n * (n - 1) // 2) * (a // m)
            a %= m
        if b >= m:
            ans += n * (b // m)
            b %= m
        y_max = a * n + b
        if y_max < m:
            break
        n = y_max // m
        b = y_max % m
        m, a = a, m
    return ans


@njit(cache=True)
def _closed_before(P, t0, t1, t2, xmin, x):
    """Lattice points of the closed CCW triangle in the columns ``xmin .. x - 1`` (``x <= xmax``):
    the sum of ``hi - lo + 1`` of :func:`_col_range` by floor sums along its edges.  The edges going
    right (``vx > ux``) are the lower chain and tile ``[xmin, xmax)`` half-open, those going left the
    upper chain; on each, ``lo = ceil(b / a)`` / ``hi = floor(b / a)`` exactly as in ``_col_range``
    (the chains are the max / min of their lines on a convex polygon, and never leave the box)."""
    tot = x - xmin
    for e in range(3):
        u, v = _edge(t0, t1, t2, e)
        ux, uy, vx, vy = P[u, 0], P[u, 1], P[v, 0], P[v, 1]
        a = vx - ux
        dy = vy - uy
        if a > 0:  # lower: sum of ceil(b / a) = -sum of floor(-b / a)
            c0 = ux
            c1 = min(vx, x)
            if c1 > c0:
                tot += _floor_sum(c1 - c0, a, -dy, -dy * (c0 - ux) - a * uy)
        elif a < 0:  # upper: sum of floor(b / a) = floor(-b / -a)
            c0 = vx
            c1 = min(ux, x)
            if c1 > c0:
                tot += _floor_sum(c1 - c0, -a, -dy, -a * uy - dy * (c0 - ux))
    return tot


@njit(cache=True)
def _nth_allowed_row(P, t0, t1, t2, x, lo, hi, r2min, j):
    """The ``j``-th (from 0) allowed row of column ``x`` within ``[lo, hi]``, ascending, or ``lo - 1``."""
    a0, b0, a1, b1, a2, b2 = _excl_sorted(P, t0, t1, t2, x, lo, hi, r2min)
    y = lo  # the next candidate row
    for k in range(3):
        if k == 0:
            ea, eb = a0, b0
        elif k == 1:
            ea, eb = a1, b1
        else:
            ea, eb = a2, b2
        if ea > eb or eb < y:
            continue
        free = ea - y  # allowed rows y .. ea - 1
        if free > 0:
            if j < free:
                return y + j
            j -= free
        y = eb + 1
    if y + j <= hi:
        return y + j
    return lo - 1


@njit(cache=True)
def _corner_columns(P, t0, t1, t2, r2min, h, xmin, xmax, ymin, ymax):
    """The columns within ``h = isqrt(r2min - 1)`` of a corner (merged, ascending) and the prefix sums
    of their excluded points: ``(cols, pre, nc)``."""
    w0, w1, w2 = _sorted3(P[t0, 0], P[t1, 0], P[t2, 0])
    cols = np.empty(3 * (2 * h + 1), dtype=np.int64)
    pre = np.zeros(3 * (2 * h + 1) + 1, dtype=np.int64)
    nc = 0
    x = xmin
    for wc in (w0, w1, w2):
        x = max(x, max(xmin, wc - h))
        end = min(xmax, wc + h)
        while x <= end:
            lo, hi = _col_range(P, t0, t1, t2, x, ymin, ymax)
            ex = 0
            if hi >= lo:
                ex = (hi - lo + 1) - _col_allowed(P, t0, t1, t2, x, lo, hi, r2min)
            cols[nc] = x
            pre[nc + 1] = pre[nc] + ex
            nc += 1
            x += 1
    return cols, pre, nc


@njit(cache=True)
def _allowed_before(P, t0, t1, t2, xmin, cols, pre, nc, x):
    """Allowed points in the columns ``xmin .. x - 1``: the closed triangle's minus the excluded."""
    k = 0
    while k < nc and cols[k] < x:
        k += 1
    return _closed_before(P, t0, t1, t2, xmin, x) - pre[k]


@njit(cache=True)
def _point_in_tri_fast(P, t0, t1, t2, r2min, rank, out):
    """:func:`_point_in_tri` in O(sqrt(r2min) + log(width) log(size)): the column by a binary search
    on the allowed points before it (floor sums for the closed triangle, the few columns within
    ``sqrt(r2min)`` of a corner counted one by one), then the row within the column.  The same point
    (tested against the scan); falls back to the scan where the corner windows cover the triangle."""
    xmin, xmax, ymin, ymax = _tri_box(P, t0, t1, t2)
    h = _isqrt(r2min - 1) if r2min >= 1 else -1
    if h < 0 or 3 * (2 * h + 1) >= xmax - xmin + 1:
        return _point_in_tri(P, t0, t1, t2, r2min, rank, out)
    cols, pre, nc = _corner_columns(P, t0, t1, t2, r2min, h, xmin, xmax, ymin, ymax)
    # the last column x with allowed_before(x) <= rank
    a = xmin
    b = xmax + 1
    while b - a > 1:
        mid = (a + b) // 2
        if _allowed_before(P, t0, t1, t2, xmin, cols, pre, nc, mid) <= rank:
            a = mid
        else:
            b = mid
    lo, hi = _col_range(P, t0, t1, t2, a, ymin, ymax)
    if hi < lo:
        return False
    y = _nth_allowed_row(P, t0, t1, t2, a, lo, hi, r2min, rank - _allowed_before(P, t0, t1, t2, xmin, cols, pre,
                                                                                  nc, a))
    if y < lo:
        return False
    out[0] = a
    out[1] = y
    return True


@njit(cache=True)
def _rank_in_tri_fast(P, t0, t1, t2, r2min, px, py):
    """:func:`_rank_in_tri` (-1: not an allowed point) without the column scan, as
    :func:`_point_in_tri_fast`."""
    xmin, xmax, ymin, ymax = _tri_box(P, t0, t1, t2)
    h = _isqrt(r2min - 1) if r2min >= 1 else -1
    if h < 0 or 3 * (2 * h + 1) >= xmax - xmin + 1:
        return _rank_in_tri(P, t0, t1, t2, r2min, px, py)
    if px < xmin or px > xmax:
        return -1
    lo, hi = _col_range(P, t0, t1, t2, px, ymin, ymax)
    if py < lo or py > hi or not _allowed(P, t0, t1, t2, px, py, r2min):
        return -1
    cols, pre, nc = _corner_columns(P, t0, t1, t2, r2min, h, xmin, xmax, ymin, ymax)
    below = _col_allowed(P, t0, t1, t2, px, lo, py - 1, r2min) if py > lo else 0
    return _allowed_before(P, t0, t1, t2, xmin, cols, pre, nc, px) + below


@njit(cache=True, parallel=True)
def _face_points(P, tri, r2min, seq_tri, ranks, slots, out):
    """The allowed point of each rank (ranks already checked below the face's slots), in parallel
    (:func:`_point_in_tri_fast`); returns the number of failures (0 on consistent data)."""
    bad = 0
    for k in prange(seq_tri.shape[0]):
        t = seq_tri[k]
        pt = np.zeros(2, dtype=np.int64)
        if _point_in_tri_fast(P, tri[t, 0], tri[t, 1], tri[t, 2], r2min, ranks[k], pt):
            out[k, 0] = pt[0]
            out[k, 1] = pt[1]
        else:
            bad += 1
    return bad


@njit(cache=True)
def _encode_face_ranks(st, out, slots, counts, gap_probs, seq_tri, ranks, start):
    """6.5 step 4 on precomputed ranks; returns the index reached (the output buffer filled up)."""
    scratch = np.zeros(1, dtype=np.int32)
    for k in range(start, seq_tri.shape[0]):
        t = seq_tri[k]
        base = ranks[k - 1] + 1 if k > 0 and seq_tri[k - 1] == t else 0
        if st[4] + st[3] + 256 > out.shape[0]:
            return k
        if counts[t] == 1:
            _enc_uniform(st, out, scratch, ranks[k] - base, slots[t] - base)
        else:
            _enc_uint(st, out, gap_probs, _gap_ctx(slots[t], counts[t]), ranks[k] - base)
    return seq_tri.shape[0]


@njit(cache=True)
def _decode_face_ranks(st, data, slots, counts, gap_probs, seq_tri, ranks, limit):
    scratch = np.zeros(1, dtype=np.int32)
    for k in range(seq_tri.shape[0]):
        t = seq_tri[k]
        base = ranks[k - 1] + 1 if k > 0 and seq_tri[k - 1] == t else 0
        r = _dec_rank(st, data, scratch, gap_probs, slots[t], counts[t], base, limit)
        if r < 0:
            return False
        ranks[k] = r
    return True


@njit(cache=True, inline="always")
def _key_hash(key, mask):
    # Fibonacci hashing in uint64 (wrapping multiplication is defined there, not in int64)
    return np.int64((np.uint64(key) * np.uint64(0x9E3779B97F4A7C15)) >> np.uint64(40)) & mask


@njit(cache=True)
def _opp_of_keys(keys, opp, wanted):
    """``opp`` of the (single) occurrence of each of the distinct ``wanted`` keys in ``keys``."""
    size = 16
    while size < 4 * len(wanted):
        size *= 2
    mask = size - 1
    table = np.full(size, -1, dtype=np.int64)
    slot = np.empty(size, dtype=np.int64)
    for i in range(len(wanted)):
        h = _key_hash(wanted[i], mask)
        while table[h] >= 0:
            h = (h + 1) & mask
        table[h] = wanted[i]
        slot[h] = i
    out = np.full(len(wanted), -1, dtype=np.int64)
    for j in range(len(keys)):
        h = _key_hash(keys[j], mask)
        while table[h] >= 0:
            if table[h] == keys[j]:
                out[slot[h]] = opp[j]
                break
            h = (h + 1) & mask
    return out


@njit(cache=True)
def _face_keys_opp(tets):
    """(4m,) keys ``(a << 42) | (b << 21) | c`` of the tetrahedra's faces (corners a < b < c) and the
    fourth corner of each."""
    m = tets.shape[0]
    keys = np.empty(4 * m, dtype=np.int64)
    opp = np.empty(4 * m, dtype=np.int64)
    for t in range(m):
        for f in range(4):
            a = -1
            b = -1
            c = -1
            for j in range(4):
                if j == f:
                    continue
                v = tets[t, j]
                if a < 0:
                    a = v
                elif b < 0:
                    b = v
                else:
                    c = v
            a, b, c = _sorted3(a, b, c)
            keys[4 * t + f] = (a << 42) | (b << 21) | c
            opp[4 * t + f] = tets[t, f]
    return keys, opp


def _faces_assign(Q, faces, N, ax, keep, P2, tri2, new_q):
    """Encoder: for each new node the face whose closed projected triangle holds its projection,
    with the least |offset| from the face's plane (lowest index on a tie; -1: none), that offset,
    the projection and its least squared distance to the projected corners."""
    from scipy.spatial import cKDTree

    nf, m = len(faces), len(new_q)
    best = np.full(m, -1, dtype=np.int64)
    boff = np.full(m, np.iinfo(np.int64).max, dtype=np.int64)
    if m and nf:
        cen = (Q[faces[:, 0]] + Q[faces[:, 1]] + Q[faces[:, 2]]).astype(np.float64) / 3.0
        k = min(FACE_CANDIDATES, nf)
        _, cand = cKDTree(cen).query(new_q.astype(np.float64), k=k)
        cand = np.asarray(cand, dtype=np.int64).reshape(m, k)
        for j in range(k):
            f = cand[:, j]
            uv = np.take_along_axis(new_q, keep[f], axis=1)
            t = tri2[f]
            ins = N[f, ax[f]] != 0
            for e0, e1 in ((0, 1), (1, 2), (2, 0)):
                U, V = P2[t[:, e0]], P2[t[:, e1]]
                ins &= (V[:, 0] - U[:, 0]) * (uv[:, 1] - U[:, 1]) - (V[:, 1] - U[:, 1]) * (uv[:, 0] - U[:, 0]) >= 0
            off = np.abs(new_q[np.arange(m), ax[f]] - face_prediction(Q, faces, N, ax, keep, f, uv))
            better = ins & ((off < boff) | ((off == boff) & (f < best)))
            best[better] = f[better]
            boff[better] = off[better]
    on = best >= 0
    uv_all = np.zeros((m, 2), dtype=np.int64)
    d2 = np.zeros(m, dtype=np.int64)
    if on.any():
        uv_all[on] = np.take_along_axis(new_q[on], keep[best[on]], axis=1)
        d2[on] = np.iinfo(np.int64).max
        for j in range(3):
            dd = uv_all[on] - P2[tri2[best[on], j]]
            d2[on] = np.minimum(d2[on], np.sum(dd * dd, axis=1))
        # two nodes of one face with one projection: the later one is not coded on the face
        idx = np.flatnonzero(on)
        o = idx[np.lexsort((uv_all[idx, 1], uv_all[idx, 0], best[idx]))]
        dup = np.zeros(len(o), dtype=bool)
        dup[1:] = (best[o[1:]] == best[o[:-1]]) & np.all(uv_all[o[1:]] == uv_all[o[:-1]], axis=1)
        best[o[dup]] = -1
    return best, boff, uv_all, d2


def _faces_write(enc, Q, faces, N, ax, keep, P2, tri2, new_q, bits, face, uv_all, r2min, rest_coder, cache=None):
    """Write mode 4's coded part: the nodes with ``face >= 0`` on their faces, the others by
    ``rest_coder`` (0 kd, 1 children).  False if the decoder's work bound would be exceeded."""
    nf, m = len(faces), len(new_q)
    on = face >= 0
    enc.encode_uints(UIntModel(2), [0, 1], [r2min, rest_coder])
    cache = {} if cache is None else cache
    if "ext" not in cache:
        cache["ext"] = _face_extents(P2, tri2)
        cache["cls"] = _size_class(N, ax)
    ext, cls = cache["ext"], cache["cls"]
    counts = np.bincount(face[on], minlength=nf)
    live = N[np.arange(nf), ax] != 0
    assert not np.any(counts[~live])
    if int(np.sum(counts * (ext[:, 0] + ext[:, 1]))) > FACE_WORK_BASE + FACE_WORK_PER_NODE * (len(Q) + m):
        return False
    slots = _face_slots_of(P2, tri2, r2min, np.flatnonzero(counts))
    enc.encode_uints(UIntModel(N_CLASSES), cls[live], counts[live])
    idx = np.flatnonzero(on)
    idx = idx[np.lexsort((uv_all[idx, 1], uv_all[idx, 0], face[idx]))]
    seq_tri = np.ascontiguousarray(face[idx])
    seq_pt = np.ascontiguousarray(uv_all[idx])
    gap = UIntModel(N_CLASSES)
    ranks = np.zeros(len(seq_tri), dtype=np.int64)
    _face_ranks(P2, tri2, r2min, seq_tri, seq_pt, ranks)
    if np.any(ranks < 0):
        raise AssertionError("a new node is not an allowed point of its face")
    k = 0
    while True:
        k = _encode_face_ranks(enc._st, enc._out, slots, counts, gap.probs, seq_tri, ranks, k)
        if k == len(seq_tri):
            break
        enc._grow()
    if len(idx):
        res = new_q[idx, ax[seq_tri]] - face_prediction(Q, faces, N, ax, keep, seq_tri, seq_pt)
        res = res * np.sign(N[seq_tri, ax[seq_tri]])  # positive: out of the coarse mesh
        enc.encode_sints(UIntModel(N_CLASSES), cls[seq_tri] >> 3, res)
    if rest_coder == 1:
        if "spacing" not in cache:
            cache["spacing"] = spacing_classes(Q)
        encode_children(enc, Q, new_q[~on], cache["spacing"])
    else:
        encode_kd_set(enc, new_q[~on], np.concatenate([Q, new_q[on]]), bits)
    return True


#: the encoder's trials (its choice, not the format's): nodes farther than ``L * median + 1`` from
#: their face's plane (L None: no limit), or closer than the ``R``-th quantile of the corner
#: distances, are coded with the rest
FACE_OFF_LIMITS = (None, 4, 2, 1)
FACE_R2_QUANTILES = (0.0, 0.01, 0.03)


def encode_on_faces(enc, coarse_q, tets, new_q, bits) -> np.ndarray:
    """Mode 4: code ``new_q`` by the coarse boundary face each lies near; the rest as a kd set or
    as children.  Returns each new node's face (-1: coded with the rest).  Raises NotApplicable
    where the decoder's work bound would be exceeded."""
    from hdmesh.codec.rangecoder import RangeEncoder

    Q = np.ascontiguousarray(coarse_q, dtype=np.int64)
    new_q = np.ascontiguousarray(new_q, dtype=np.int64)
    faces, opp = boundary_faces(tets)
    geo = face_geometry(Q, faces, opp)
    best, boff, uv_all, d2 = _faces_assign(Q, faces, *geo, new_q)
    ok = best >= 0
    med = int(np.median(boff[ok])) if ok.any() else 0

    def choice(lim, rq):
        on = ok.copy()
        if lim is not None:
            on &= boff <= lim * med + 1
        r2 = 1
        if on.any():
            r2 = max(1, int(np.quantile(d2[on], rq, method="lower")))
        on &= d2 >= r2
        return np.where(on, best, -1), (int(d2[on].min()) if on.any() else 1)

    cache = {}

    def size(face, r2, rc):
        e = RangeEncoder()
        return len(e.finish()) if _faces_write(e, Q, faces, *geo, new_q, bits, face, uv_all, r2, rc, cache) else None

    trials = {}
    for lim in FACE_OFF_LIMITS:  # the nodes on faces, then the rest coder, then the exclusion radius
        for rc in (0, 1):
            face, r2 = choice(lim, 0.0)
            trials[(lim, 0.0, rc)] = size(face, r2, rc)
    valid = {k: v for k, v in trials.items() if v is not None}
    if not valid:
        raise NotApplicable("faces too large for the decoder's work bound")
    lim, _, rc = min(valid, key=lambda k: (valid[k], list(trials).index(k)))
    for rq in FACE_R2_QUANTILES[1:]:
        face, r2 = choice(lim, rq)
        trials[(lim, rq, rc)] = size(face, r2, rc)
    valid = {k: v for k, v in trials.items() if v is not None}
    lim, rq, rc = min(valid, key=lambda k: (valid[k], list(trials).index(k)))
    face, r2 = choice(lim, rq)
    _faces_write(enc, Q, faces, *geo, new_q, bits, face, uv_all, r2, rc, cache)
    return face


def decode_on_faces(dec, coarse_q, tets, n_new, bits, span):
    """Return ``(new_q, face)`` (face -1: coded in the kd set)."""
    Q = np.ascontiguousarray(coarse_q, dtype=np.int64)
    if bits > FACE_MAX_BITS:
        raise StreamCorruptError("faces mode used with coordinates wider than it allows")
    faces, opp = boundary_faces(tets)
    if len(faces) == 0:
        raise StreamCorruptError("faces mode used where the coarse level has no boundary face")
    N, ax, keep, P2, tri2 = face_geometry(Q, faces, opp)
    r2min, rest_coder = dec.decode_uints(UIntModel(2), [0, 1])
    if r2min < 1 or r2min > (1 << 40) or rest_coder > 1:
        raise StreamCorruptError(f"exclusion radius {r2min} or rest coder {rest_coder} out of range")
    nf = len(faces)
    cls = _size_class(N, ax)
    live = np.flatnonzero(N[np.arange(nf), ax] != 0)
    counts = dec.decode_uints(UIntModel(N_CLASSES), cls[live])
    if len(counts) and (counts.max() > n_new or int(counts.sum()) > n_new):
        raise StreamCorruptError("face counts exceed the layer's new nodes")
    ext = _face_extents(P2, np.ascontiguousarray(tri2[live]))
    if len(counts) and int(np.sum(counts * (ext[:, 0] + ext[:, 1]))) > (FACE_WORK_BASE + FACE_WORK_PER_NODE
                                                                         * (len(Q) + n_new)):
        raise StreamCorruptError("face counts exceed the faces mode's work bound")
    slots = _face_slots_of(P2, tri2, int(r2min), live[counts > 0])
    seq_tri = np.ascontiguousarray(np.repeat(live, counts))
    uv = np.zeros((len(seq_tri), 2), dtype=np.int64)
    full = np.zeros(nf, dtype=np.int64)
    full[live] = counts
    ranks = np.zeros(len(seq_tri), dtype=np.int64)
    if not _decode_face_ranks(dec._st, dec._data, slots, full, UIntModel(N_CLASSES).probs, seq_tri, ranks,
                              dec.OVERRUN_LIMIT) or _face_points(P2, tri2, int(r2min), seq_tri, ranks, slots, uv):
        raise StreamCorruptError("node ranks inside faces are inconsistent")
    on_q = np.zeros((len(seq_tri), 3), dtype=np.int64)
    if len(seq_tri):
        res = dec.decode_sints(UIntModel(N_CLASSES), cls[seq_tri] >> 3)
        lim = 1 << (FACE_MAX_BITS + 1)
        if np.abs(res).max() > lim:
            raise StreamCorruptError("face offset outside the coordinate box")
        r = np.arange(len(seq_tri))
        np.put_along_axis(on_q, keep[seq_tri], uv, axis=1)
        on_q[r, ax[seq_tri]] = face_prediction(Q, faces, N, ax, keep, seq_tri, uv) + res * np.sign(N[r * 0 + seq_tri, ax[seq_tri]])
        _check_box(on_q, span)
    if rest_coder == 1:
        rest, _ = decode_children(dec, Q, n_new - len(seq_tri), span)
    else:
        rest = decode_kd_set(dec, n_new - len(seq_tri), np.concatenate([Q, on_q]), 3, bits, span)
    return np.concatenate([on_q, rest]), np.concatenate([seq_tri, np.full(len(rest), -1, dtype=np.int64)])
