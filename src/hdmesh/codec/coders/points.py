"""Mode 2, Morton: a point set as the gaps of its sorted Morton (Z-order) keys, no reference.

Also the shared helpers of the layer coders: bit lengths, box sizes, Morton keys and spacing classes
(docs/stream.md section 6).
"""

from __future__ import annotations

import numpy as np
from numba import njit


# ---------------------------------------------------------------- 2D: nodes inside coarse triangles
from hdmesh.codec.rangecoder import UIntModel  # noqa: E402
from hdmesh.errors import StreamCorruptError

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
    if d * bits <= 63:  # one compiled pass (the numpy loop below is 4 * d * bits array passes)
        return _morton_keys_kernel(np.ascontiguousarray(q), bits)
    key = np.zeros(n, dtype=np.int64)
    for b in range(bits):
        for a in range(d):
            key |= ((q[:, a] >> b) & 1) << (b * d + a)
    return key


@njit(cache=True)
def _morton_keys_kernel(q, bits):
    n, d = q.shape
    key = np.zeros(n, dtype=np.int64)
    for i in range(n):
        k = np.int64(0)
        for b in range(bits):
            for a in range(d):
                k |= ((q[i, a] >> b) & 1) << (b * d + a)
        key[i] = k
    return key


def morton_points(keys: np.ndarray, d: int, bits: int) -> np.ndarray:
    keys = np.asarray(keys, dtype=np.int64)
    if d * bits <= 63:
        return _morton_points_kernel(np.ascontiguousarray(keys), d, bits)
    q = np.zeros((len(keys), d), dtype=np.int64)
    for b in range(bits):
        for a in range(d):
            q[:, a] |= ((keys >> (b * d + a)) & 1) << b
    return q


@njit(cache=True)
def _morton_points_kernel(keys, d, bits):
    q = np.zeros((keys.shape[0], d), dtype=np.int64)
    for i in range(keys.shape[0]):
        k = keys[i]
        for b in range(bits):
            for a in range(d):
                q[i, a] |= ((k >> (b * d + a)) & 1) << b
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
def encode_point_set(enc, q: np.ndarray, bits: int, keys=None) -> None:
    """Mode 2; ``keys``: the points' Morton keys when the caller has them (best sorted: a stable sort
    of sorted runs is a merge)."""
    keys = np.sort(morton_keys(q, bits)) if keys is None else np.sort(keys, kind="stable")
    gaps = np.diff(keys, prepend=np.int64(-1)) - 1
    enc.encode_uints(UIntModel(1), np.zeros(len(gaps), dtype=np.int64), gaps)


def decode_point_set(dec, n: int, d: int, bits: int, span) -> np.ndarray:
    if n == 0:  # nothing coded (decoding no value reads no bit): no model to allocate
        return np.zeros((0, d), dtype=np.int64)
    gaps = dec.decode_uints(UIntModel(1), np.zeros(n, dtype=np.int64))
    if gaps.max() >= (1 << (d * bits)):
        raise StreamCorruptError("decoded point outside the coordinate box")
    keys = np.cumsum(gaps + 1) - 1  # a wrap past 2**63 shows as a decrease
    if keys[-1] >= (1 << (d * bits)) or keys[0] < 0 or (n > 1 and np.diff(keys).min() <= 0):
        raise StreamCorruptError("decoded point outside the coordinate box")
    q = morton_points(keys, d, bits)
    _check_box(q, span)
    return q


#: recent (weak reference to a read-only tets array, result) pairs of :func:`boundary_faces`: the
#: decoder asks for a level's faces twice (mode 4 of the next layer, then the level's boundary
#: flags), and each costs a sort of 4m keys
_BOUNDARY_FACES_RECENT: list = []


FACE_R2_QUANTILES = (0.0, 0.01, 0.03)


def _check_box(q, span):
    if len(q) and (q.min() < 0 or np.any(q > np.asarray(span, dtype=np.int64)[None, :])):
        raise StreamCorruptError("decoded node outside the coordinate box")
