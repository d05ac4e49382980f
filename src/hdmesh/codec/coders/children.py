"""Mode 0, children: each new node as an offset from its nearest coarse node (the coarse mesh's
Voronoi dual), contexts from the parent's spacing class (docs/stream.md section 6).
"""

from __future__ import annotations

import numpy as np

from hdmesh.codec.coders.chains import _check_box
from hdmesh.codec.coders.points import N_CLASSES, spacing_classes

# ---------------------------------------------------------------- 2D: nodes inside coarse triangles
from hdmesh.codec.rangecoder import UIntModel  # noqa: E402
from hdmesh.errors import StreamCorruptError


# ---------------------------------------------------------------- children of coarse nodes
def assign_parents(coarse_q: np.ndarray, new_q: np.ndarray) -> np.ndarray:
    """Encoder side: index of a nearest coarse node for each new node (any nearest will do:
    the decoder is told the assignment, it never recomputes it)."""
    from scipy.spatial import cKDTree

    if len(new_q) == 0:
        return np.zeros(0, dtype=np.int64)
    _, j = cKDTree(coarse_q.astype(np.float64)).query(new_q.astype(np.float64), k=1)
    return np.asarray(j, dtype=np.int64)


def encode_children(enc, coarse_q, new_q, cls=None, parent=None) -> np.ndarray:
    """Code ``new_q`` as children of ``coarse_q``; return each new node's parent, in the
    coded order (parents ascending, then the children's Morton order) as ``(order, parent)``.
    ``cls`` (:func:`spacing_classes` of ``coarse_q``) and ``parent`` (:func:`assign_parents`) may be
    given when the caller has them (the encoder shares them between a layer's coders)."""
    coarse_q = np.asarray(coarse_q, dtype=np.int64)
    new_q = np.asarray(new_q, dtype=np.int64)
    d = coarse_q.shape[1]
    if cls is None:
        cls = spacing_classes(coarse_q)
    if parent is None:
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
