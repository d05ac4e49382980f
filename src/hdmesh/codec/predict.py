"""Position prediction and residual coding for the stream's layers.

Positions are integer offsets ``q = p - bbox_min`` (all >= 0).  Four coders,
each an ``encode_*`` / ``decode_*`` pair over a shared range coder, specified in
``docs/stream.md`` ("Coding of positions"):

* :func:`encode_point_set`: a set of points with no coarser reference (the base
  level's interior nodes): sorted by Morton (Z-order) key, the key gaps coded;
  costs about ``log2(volume / n) + 1.5`` bits a point.
* :func:`encode_chain`: a closed loop of points (a base-level or newly appearing
  2D contour): the first point absolute, then the steps.
* :func:`encode_loop_refinement`: 2D boundary nodes that a finer level inserts
  into a coarser loop: for each coarse segment the number of nodes inserted,
  then each one's offset from its position interpolated along the segment (the
  chord: the boundary simplification keeps removed nodes within ``Dmax`` of it).
* :func:`encode_children`: nodes predicted from the coarser level's nodes: each
  new node is a child of its nearest coarse node (the coarse Delaunay mesh's
  Voronoi dual); per coarse node the number of children, then each child's offset
  from its parent, the adaptive models chosen by the parent's spacing class (the
  distance to its nearest coarse neighbour), so dense regions cost few bits.

The decoder never needs the coarser mesh's simplices to decode positions.
"""

from __future__ import annotations

import numpy as np

from hdmesh.codec.rangecoder import UIntModel
from hdmesh.errors import StreamCorruptError

__all__ = ["morton_keys", "morton_points", "spacing_classes", "box_bits",
           "encode_point_set", "decode_point_set", "encode_chain", "decode_chain",
           "encode_loop_refinement", "decode_loop_refinement", "encode_children", "decode_children",
           "N_CLASSES"]

N_CLASSES = 33  # spacing / length classes 0..32


def _bitlen(a) -> np.ndarray:
    """Bit length of non-negative int64 values (0 -> 0), exact."""
    a = np.asarray(a, dtype=np.int64)
    out = np.zeros(a.shape, dtype=np.int64)
    v = a.copy()
    for s in (32, 16, 8, 4, 2, 1):
        m = v >= (np.int64(1) << s)
        out[m] += s
        v[m] >>= s
    out[v > 0] += 1
    return out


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
