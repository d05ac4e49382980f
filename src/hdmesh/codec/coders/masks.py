"""Keep masks (format 1.2): which of a 3D level's full Delaunay tetrahedra the level keeps.

A solid decided by a surface's winding number or a volume's iso-surface is not derivable from the
nodes (tetra3d's ``{"mode": "mask"}`` alpha description), so the stream codes one flag per
tetrahedron of the level's full Delaunay tetrahedralization, in the order of
:func:`hdmesh.tetra3d.alpha.mask_order` (by vertex positions).  docs/stream.md section 6.11.

Each flag is one adaptive bit (the range coder's, 6.1) in one of :data:`N_MASK_CTX` contexts:

* the tetrahedron's circumradius class against the layer's reference radius ``r`` (a float64 in the
  layer's parameters): 0 for ``R <= r/2``, 1 for ``R <= r``, 2 for ``R <= 2r``, 3 beyond, by the
  exact test of :func:`hdmesh.tetra3d.alpha.circumradius_within` (inside a solid, tetrahedra are
  small; the big ones span concavities and are dropped);
* whether it has a face on the convex hull (0/1);
* among its face neighbours coded before it: how many are kept (0, 1, 2 or more) and whether any is
  dropped (0/1): the kept set is a few large connected regions.

``ctx = ((radius_class * 2 + hull) * 3 + min(kept_before, 2)) * 2 + (dropped_before > 0)``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hdmesh.codec.rangecoder import _DOVER, _POS, BitModel, _dec_bit, _enc_bit
from hdmesh.errors import StreamCorruptError
from hdmesh.geometry.topology3d import face_neighbors

__all__ = ["N_MASK_CTX", "encode_mask", "decode_mask", "mask_static_classes", "parent_flags"]

N_MASK_CTX = 48


def mask_static_classes(points, tets_in_order, ref: float, neighbors=None):
    """Per tetrahedron (in mask order) ``radius_class * 2 + hull`` and the face neighbours as mask
    positions (-1 on the hull); what encoder and decoder both derive from the nodes.  ``neighbors``: those
    neighbours where the caller has them (the decoder's incremental tetrahedralization carries them), else
    they are matched here; only each row's set of neighbours is read, not which face each is across."""
    from hdmesh.tetra3d.alpha import circumradius_within

    t = np.ascontiguousarray(tets_in_order, dtype=np.int64).reshape(-1, 4)
    nb = face_neighbors(t) if neighbors is None else np.asarray(neighbors, dtype=np.int64)
    cls = np.full(len(t), 3, np.int64)
    for c, r in ((2, 2.0 * ref), (1, ref), (0, 0.5 * ref)):
        cls[circumradius_within(points, t, r)] = c  # nested thresholds: the smallest class wins
    hull = (nb < 0).any(axis=1).astype(np.int64)
    return cls * 2 + hull, np.ascontiguousarray(nb)


@njit(cache=True)
def _ctx(j, static, nb, flags):
    kept = 0
    dropped = 0
    for k in range(4):
        o = nb[j, k]
        if 0 <= o < j:
            if flags[o] == 1:
                kept += 1
            else:
                dropped += 1
    return ((static[j] * 3 + min(kept, 2)) * 2) + (1 if dropped > 0 else 0)


@njit(cache=True, inline="always")
def _ctx_parent(j, static, nb, flags, parent):
    """:func:`_ctx`, or with the coarser level's flag of the same tetrahedron (``parent[j]`` 0 / 1; -1: it
    has none) the context ``N_MASK_CTX + 2 * ctx + parent`` (format 1.3, ``FLAG_MASK_PARENT``)."""
    c = _ctx(j, static, nb, flags)
    if parent[j] >= 0:
        return N_MASK_CTX + 2 * c + parent[j]
    return c


@njit(cache=True)
def _encode(st, out, probs, static, nb, flags, parent):
    for j in range(flags.shape[0]):
        _enc_bit(st, out, probs, _ctx_parent(j, static, nb, flags, parent), flags[j])


@njit(cache=True)
def _decode(st, data, probs, static, nb, out, limit, parent):
    for j in range(out.shape[0]):
        out[j] = _dec_bit(st, data, probs, _ctx_parent(j, static, nb, out, parent))
        if st[_DOVER] > limit:  # zeros read past the end: damaged data cannot spin on
            return False
    return True


def _parent_or_none(parent, m):
    if parent is None:
        return np.full(m, -1, np.int64), N_MASK_CTX
    parent = np.ascontiguousarray(parent, dtype=np.int64)
    if parent.shape != (m,):
        raise ValueError(f"the coarser level's flags: {parent.shape} for {m} tetrahedra")
    return parent, 3 * N_MASK_CTX


def encode_mask(enc, points, tets_in_order, flags, ref: float, parent=None) -> None:
    """Code ``flags`` (one per tetrahedron of ``tets_in_order``, mask order) into ``enc``; ``parent``
    (format 1.3): per tetrahedron, in mask order, the coarser level's flag of it (-1: not a coarser
    tetrahedron), from :func:`parent_flags`."""
    static, nb = mask_static_classes(points, tets_in_order, ref)
    f = np.ascontiguousarray(flags, dtype=np.int64)
    par, nctx = _parent_or_none(parent, len(f))
    # a bit costs at most about 6 bits with 11-bit probabilities: one byte a flag is room enough
    while len(enc._out) < enc._st[_POS] + len(f) + 64:
        enc._grow()
    _encode(enc._st, enc._out, BitModel(nctx).probs, static, nb, f, par)


def decode_mask(dec, points, tets_in_order, ref: float, neighbors=None, parent=None) -> np.ndarray:
    """The flags :func:`encode_mask` coded, as a bool array in mask order (``neighbors``: as
    :func:`mask_static_classes` takes them; ``parent``: as :func:`encode_mask` was given)."""
    static, nb = mask_static_classes(points, tets_in_order, ref, neighbors)
    out = np.empty(len(static), np.int64)
    par, nctx = _parent_or_none(parent, len(out))
    if not _decode(dec._st, dec._data, BitModel(nctx).probs, static, nb, out, dec.OVERRUN_LIMIT, par):
        raise StreamCorruptError("the keep mask's coded data ended before every flag was decoded")
    return out.astype(bool)


@njit(cache=True)
def _row_cmp(a, i, b, j):
    for k in range(4):
        if a[i, k] != b[j, k]:
            return -1 if a[i, k] < b[j, k] else 1
    return 0


@njit(cache=True)
def _merge_parent(fine, coarse, keep):
    out = np.full(fine.shape[0], -1, np.int64)
    j = 0
    for i in range(fine.shape[0]):
        while j < coarse.shape[0] and _row_cmp(coarse, j, fine, i) < 0:
            j += 1
        if j < coarse.shape[0] and _row_cmp(coarse, j, fine, i) == 0:
            out[i] = 1 if keep[j] else 0
    return out


def parent_flags(fine_canonical, coarse_canonical, coarse_keep) -> np.ndarray:
    """Per row of ``fine_canonical`` (a level's full tetrahedra, canonical form and order), the coarser
    level's flag of the same tetrahedron (rows of ``coarse_canonical``, canonical too, ids shared: the levels
    are nested), -1 where the coarser level has no such tetrahedron: one merge of the two sorted arrays."""
    return _merge_parent(np.ascontiguousarray(fine_canonical, dtype=np.int64),
                         np.ascontiguousarray(coarse_canonical, dtype=np.int64),
                         np.ascontiguousarray(coarse_keep, dtype=np.bool_))
