"""Mode 3, kd trie: a point set coded as a kd-tree (Morton trie) whose split decisions take
contexts from the coarser level's nodes in each half (docs/stream.md section 6).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hdmesh.codec.coders.chains import _check_box
from hdmesh.codec.coders.points import morton_keys, morton_points

# ---------------------------------------------------------------- 2D: nodes inside coarse triangles
from hdmesh.codec.rangecoder import UIntModel, _dec_bit, _dec_uint, _enc_bit, _enc_uint  # noqa: E402
from hdmesh.errors import StreamCorruptError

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
        if n == 1:
            # one key: its cells down to a leaf, one bit each, in the order the stack would pop them (each
            # cell has one child, processed next) without the stack or the keys' binary search
            key = keys[a]
            while k < D:
                if st[4] + st[3] + 256 > cap:  # the cell back on the stack: resumed there
                    stk[sp, 0], stk[sp, 1], stk[sp, 2], stk[sp, 3], stk[sp, 4], stk[sp, 5] = lo_key, k, a, b, ra, rb
                    spa[0] = sp + 1
                    return False
                mid = lo_key + (np.int64(1) << (D - k - 1))
                rm = _lower(ref, ra, rb, mid)
                ctx = _ref_class(rm - ra, rb - rm) * KD_SIZE_CLASSES + _kd_size_class(D - k, d)
                if key < mid:
                    _enc_bit(st, out, bitp, ctx, 0)
                    rb = rm
                else:
                    _enc_bit(st, out, bitp, ctx, 1)
                    lo_key = mid
                    ra = rm
                k += 1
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


def encode_kd_set(enc, q, ref_q, bits, keys=None, ref_keys=None) -> None:
    """Code the point set ``q`` with the kd-tree coder, contexts from the reference points ``ref_q``.
    ``keys`` / ``ref_keys``: their Morton keys when the caller has them, best as a few sorted runs
    (the encoder's trials code many subsets of one layer's nodes)."""
    from hdmesh.codec.rangecoder import BitModel

    d = q.shape[1]
    # given keys come as a few sorted runs (the encoder's): a stable sort merges them in O(n)
    keys = np.ascontiguousarray(np.sort(morton_keys(q, bits)) if keys is None else np.sort(keys, kind="stable"))
    if ref_keys is not None:
        ref = np.ascontiguousarray(np.sort(ref_keys, kind="stable"))
    else:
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

    if n == 0:  # nothing is coded: skip the O(len(ref_q)) sort (a layer adding no node costs O(1))
        return np.zeros((0, d), dtype=np.int64)
    ref = np.ascontiguousarray(np.sort(morton_keys(ref_q, bits))) if len(ref_q) else np.zeros(0, dtype=np.int64)
    keys = np.zeros(n, dtype=np.int64)
    if not _kd_decode(dec._st, dec._data, n, ref, d * bits, d, BitModel(KD_BIT_CTX).probs,
                      UIntModel(KD_SPLIT_CTX).probs, keys, dec.OVERRUN_LIMIT):
        raise StreamCorruptError("kd-tree coded node set is inconsistent")
    q = morton_points(keys, d, bits)
    _check_box(q, span)
    return q
