"""Mode 6 (format 1.3), kd box: a layer's nodes as per-axis value tables plus a kd box tree over the
tables' ranks (docs/stream.md section 6.12).

Mesh nodes share coordinates: a CAD model's vertices lie on a few axis-aligned planes, a scanned or
exported model's coordinates take a sub-lattice of values (the casting's 6,058 nodes use 457 of the
20,436 values of its y axis; the rocker arm's steps are multiples of about 8.5).  Where it pays, an
axis codes the table of values its nodes take (the coarser level's values are known to the decoder,
so only the new ones are coded) and the nodes are coded by their ranks in the tables, in a box of
``len(table)`` values instead of the axis's span.  The ranks go to the kd box tree
(:mod:`hdmesh.codec.coders.kdaxis`), with the reference points (the coarser level) in the same ranks.
"""

from __future__ import annotations

import numpy as np

from hdmesh.codec.coders.kdaxis import decode_kd_box, encode_kd_box
from hdmesh.codec.coders.kdtrie import decode_kd_set
from hdmesh.codec.rangecoder import _POS, BitModel, RangeEncoder, UIntModel
from hdmesh.codec.syntax import MODE_KD
from hdmesh.errors import StreamCorruptError

__all__ = ["ALWAYS_BELOW", "decode_kd_mode", "decode_kdbox", "encode_kdbox", "table_flags", "worth_coding"]

#: the encoder codes mode 6 on every layer of fewer new nodes than this (a few ms); larger ones only where
#: :func:`worth_coding` says the coordinates repeat
ALWAYS_BELOW = 2**12


def _distinct(v):
    """The distinct values of ``v``, ascending (a sort: numpy's hashing ``unique`` is several times slower here)."""
    v = np.sort(np.asarray(v, dtype=np.int64))
    return v[np.concatenate(([True], v[1:] != v[:-1]))] if len(v) else v


def _known(ref_q, a):
    return _distinct(ref_q[:, a]) if len(ref_q) else np.zeros(0, dtype=np.int64)


def _new_values(v, known):
    """The distinct values of ``v`` not in the sorted ``known``, ascending."""
    u = _distinct(v)
    if len(known) == 0 or len(u) == 0:
        return u
    i = np.minimum(np.searchsorted(known, u), len(known) - 1)
    return u[known[i] != u]


def _free_ranks(new, known):
    """Each value of ``new`` (sorted, none in ``known``) as its rank among the values not in ``known``."""
    return new - np.searchsorted(known, new)


def _from_free_ranks(f, known):
    """The inverse of :func:`_free_ranks`: the ``f``-th value (from 0) not in the sorted ``known``."""
    return f + np.searchsorted(known - np.arange(len(known)), f, side="right")


def _table_cost(new_free) -> int:
    """Bits of one axis's new values (count and gaps), coded alone (the encoder's estimate)."""
    enc = RangeEncoder()
    m = UIntModel(2)
    enc.encode_uints(m, [0], [len(new_free)])
    gaps = np.diff(new_free, prepend=np.int64(-1)) - 1
    enc.encode_uints(m, np.ones(len(gaps), dtype=np.int64), gaps)
    return 8 * len(enc.finish())


def table_flags(q, ref_q, span):
    """The encoder's choice of the axes that code a value table: where the table's bits are less than
    what the nodes save, estimated as ``log2(span + 1) - log2(len(table))`` bits a node an axis."""
    flags = []
    for a in range(q.shape[1]):
        known = _known(ref_q, a)
        new = _new_values(q[:, a], known)
        size = len(known) + len(new)
        save = len(q) * (np.log2(int(span[a]) + 1) - np.log2(max(size, 1)))
        flags.append(bool(len(q) and save > _table_cost(_free_ranks(new, known))))
    return flags


def worth_coding(q, ref_q, span) -> bool:
    """The encoder's gate for mode 6 on a large layer (:data:`ALWAYS_BELOW` nodes or more): True where some
    axis's coordinates (of the layer's and the reference's nodes together) take fewer distinct values than
    0.9 x those of as many uniform random ones.  Mode 6 wins where values repeat (tables, planes of nodes:
    the meshes); on nodes whose coordinates do not repeat (a scanned point cloud, the benchmark's sphere
    shell) it was measured 0.5-1 bit a node behind mode 3, and coding it costs a 10^5-node encode ~10%."""
    if len(q) < ALWAYS_BELOW:
        return True
    allq = np.concatenate([q, ref_q]) if len(ref_q) else q
    n = len(allq)
    for a in range(q.shape[1]):
        m = int(span[a]) + 1
        if len(_distinct(allq[:, a])) < 0.9 * m * -np.expm1(-n / m):
            return True
    return False


def encode_kdbox(enc, q, ref_q, span, flags=None) -> None:
    """Code the distinct offsets ``q`` (n, d) in the box ``0 .. span``, reference offsets ``ref_q``;
    ``flags[a]``: axis ``a`` codes its value table.  Default: :func:`table_flags` and each choice one
    axis away from it are coded, the smallest kept (the estimate misses by up to 1.8 bits a node on a
    few layers measured; these trials find the best of the 8 choices on all but one)."""
    d = q.shape[1]
    q = np.asarray(q, dtype=np.int64)
    ref_q = np.asarray(ref_q, dtype=np.int64).reshape(-1, d)
    if flags is None:
        est = table_flags(q, ref_q, span)
        trials = [est] + ([est[:a] + [not est[a]] + est[a + 1:] for a in range(d)] if len(q) else [])
        best = None
        for f in trials:
            e = enc.copy()
            _encode_with(e, q, ref_q, span, f)
            if best is None or e._st[_POS] < best._st[_POS]:  # bytes out so far: the trials share a prefix
                best = e
        enc._st[:] = best._st
        enc._out = best._out
        return
    _encode_with(enc, q, ref_q, span, flags)


def _encode_with(enc, q, ref_q, span, flags) -> None:
    d = q.shape[1]
    enc.encode_bits(BitModel(d), np.arange(d), np.asarray(flags, dtype=np.int64))
    m = UIntModel(1 + d)
    tq, tr, tspan = q.copy(), ref_q.copy(), np.asarray(span, dtype=np.int64).copy()
    for a in range(d):
        if not flags[a]:
            continue
        known = _known(ref_q, a)
        new = _new_values(q[:, a], known)
        f = _free_ranks(new, known)
        enc.encode_uints(m, [0], [len(f)])
        enc.encode_uints(m, np.full(len(f), 1 + a, dtype=np.int64), np.diff(f, prepend=np.int64(-1)) - 1)
        table = np.sort(np.concatenate([known, new]))  # disjoint
        tq[:, a] = np.searchsorted(table, q[:, a])
        tr[:, a] = np.searchsorted(table, ref_q[:, a])
        tspan[a] = max(len(table) - 1, 0)
    encode_kd_box(enc, tq, tr, tspan)


def decode_kdbox(dec, n, ref_q, d, span) -> np.ndarray:
    """The ``n`` offsets of :func:`encode_kdbox` (in the coder's order), checked in the box."""
    flags = dec.decode_bits(BitModel(d), np.arange(d))
    if n == 0:
        return np.zeros((0, d), dtype=np.int64)
    m = UIntModel(1 + d)
    ref_q = np.asarray(ref_q, dtype=np.int64).reshape(-1, d)
    tr, tspan, tables = ref_q.copy(), np.asarray(span, dtype=np.int64).copy(), [None] * d
    for a in range(d):
        if not flags[a]:
            continue
        known = _known(ref_q, a)
        (cnt,) = dec.decode_uints(m, [0])
        free = int(span[a]) + 1 - len(known)
        if cnt > min(n, free):  # every new value is some new node's: at most n of them
            raise StreamCorruptError(f"kd box layer: {cnt} new values on axis {a} for {n} nodes")
        gaps = dec.decode_uints(m, np.full(int(cnt), 1 + a, dtype=np.int64))
        f = np.cumsum(gaps + 1) - 1 if cnt and gaps.max() < free else gaps  # no overflow: each gap < 2^26
        if cnt and f[-1] >= free:
            raise StreamCorruptError(f"kd box layer: a new value of axis {a} beyond its span")
        tables[a] = np.sort(np.concatenate([known, _from_free_ranks(f, known)]))  # disjoint: not in known, distinct
        if len(tables[a]) == 0:
            raise StreamCorruptError(f"kd box layer: axis {a} has an empty value table")
        tr[:, a] = np.searchsorted(tables[a], ref_q[:, a])
        tspan[a] = len(tables[a]) - 1
    out = decode_kd_box(dec, n, tr, d, tspan)
    for a in range(d):
        if tables[a] is not None:
            out[:, a] = tables[a][out[:, a]]
    return out


def decode_kd_mode(mode, dec, n, ref_q, d, bits, span) -> np.ndarray:
    """A kd-coded layer's ``n`` offsets: mode 3 (:func:`~hdmesh.codec.coders.kdtrie.decode_kd_set`) or
    mode 6 (:func:`decode_kdbox`), with reference offsets ``ref_q``."""
    if mode == MODE_KD:
        return decode_kd_set(dec, n, ref_q, d, bits, span)
    return decode_kdbox(dec, n, ref_q, d, span)
