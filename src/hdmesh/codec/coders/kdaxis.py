"""The kd box tree of mode 6 (:mod:`hdmesh.codec.coders.kdbox`): a point set coded as a kd-tree over the
coordinate box itself, with the split axis chosen per cell and empty halves coded by their own flags
(docs/stream.md section 6.12).

Mode 3 (:mod:`hdmesh.codec.coders.kdtrie`) walks the Morton trie: every cell is split along the axes in
turn, and how many points go left is one residual from an even split.  That costs most where the points
are not spread evenly: a CAD model's nodes on a few axis-aligned planes, a surface crossing a cell on
one side.  This coder (Draco's kind of kd-tree, with contexts from a reference set):

* the cells are boxes of the header's span (per-axis lengths, not a power-of-two cube), each cut in two
  halves along one axis, the left half holding the lower ``length // 2`` values;
* a cell of several points (``AXIS_MIN`` or more) says which axis it is cut along: the encoder takes the
  one that keeps the most points together on one side (a plane of nodes is found in a few cuts, while
  all its points are still in one cell, instead of once in every small cell); other cells are cut along
  their longest axis (no bits);
* a cell of two or more points first says whether one half is empty (contexts: the reference points in
  each half, the number of points, the cell's volume per point), then, when both halves hold points, how
  many go left as a residual from the reference points' proportion;
* a one-point cell says which half holds its point (contexts: the reference points, the half's size).

The reference points (the coarser level's nodes, or none) follow the cuts, so both sides know them in
every cell.  The decoder's work is bounded by its output: every cell it opens holds a point.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hdmesh.codec.coders.chains import _check_box
from hdmesh.codec.coders.kdtrie import _ref_class
from hdmesh.codec.rangecoder import BitModel, UIntModel, _bitlen, _dec_bit, _dec_uint, _enc_bit, _enc_uint
from hdmesh.errors import StreamCorruptError

__all__ = ["AXIS_MIN", "decode_kd_box", "encode_kd_box"]

#: a cell with at least this many points codes its cut axis (fewer: the longest axis, no bits)
AXIS_MIN = 8
N_REF = 6  # reference classes (_ref_class)
N_N = 8  # point-count classes
N_V = 16  # volume-per-point classes
N_LEN = 16  # length classes of a one-point cell's axis
CTX_EMPTY = N_REF * N_N * N_V  # "is one half empty"
CTX_SIDE = N_REF * N_N  # "which half is empty"
CTX_SINGLE = N_REF * N_LEN  # a one-point cell: "the point is in the right half"
CTX_AXIS = 2 * N_N  # "the longest axis" / "the lower of the two others"
N_BIT_CTX = CTX_EMPTY + CTX_SIDE + CTX_SINGLE + CTX_AXIS
O_SIDE, O_SINGLE, O_AXIS = CTX_EMPTY, CTX_EMPTY + CTX_SIDE, CTX_EMPTY + CTX_SIDE + CTX_SINGLE
N_SPLIT_CTX = 2 * 16  # the left count's residual: (any reference) x bit length of n
_COLS = 10  # stack row: lo[3], len[3], a | n, b, ra, rb


@njit(cache=True)
def _n_class(n):
    c = _bitlen(n) - 2  # n >= 2
    return c if c < N_N else N_N - 1


@njit(cache=True)
def _longest(ln, d):
    """The cell's longest axis (the lowest on a tie) and how many axes can still be cut."""
    best = 0
    k = 0
    for a in range(d):
        if ln[a] > 1:
            k += 1
        if ln[a] > ln[best]:
            best = a
    return best, k


@njit(cache=True)
def _vol_class(ln, d, n):
    v = 0
    for a in range(d):
        v += _bitlen(ln[a] - 1)
    v -= _bitlen(n)
    return 0 if v < 0 else (v if v < N_V else N_V - 1)


@njit(cache=True)
def _partition(P, a, b, axis, cut):
    """Points of rows a..b-1 with coordinate < cut first; returns the first row of the others."""
    i = a
    j = b - 1
    while True:
        while i <= j and P[i, axis] < cut:
            i += 1
        while i <= j and P[j, axis] >= cut:
            j -= 1
        if i >= j:
            return i
        for c in range(P.shape[1]):
            t = P[i, c]
            P[i, c] = P[j, c]
            P[j, c] = t
        i += 1
        j -= 1


@njit(cache=True)
def _lattice(ln, d, axis, half):
    """Lattice points of the cell with ``axis`` of length ``half`` (capped at 2^62)."""
    t = np.int64(1)
    for a in range(d):
        m = half if a == axis else ln[a]
        if t > (np.int64(1) << 62) // m:
            return np.int64(1) << 62
        t *= m
    return t


@njit(cache=True)
def _pred(n, cl, cr):
    p = (n * (cl + 1) + (cl + cr + 2) // 2) // (cl + cr + 2)
    return 1 if p < 1 else (n - 1 if p > n - 1 else p)


@njit(cache=True)
def _encode(st, out, P, R, d, bitp, splitp, stk, spa):
    """Encode the distinct points P (rows are reordered); the stack ``stk`` and its size ``spa[0]``
    persist, so a call that returns False (output buffer full) resumes where it stopped."""
    cap = out.shape[0]
    sp = spa[0]
    ln = np.empty(3, dtype=np.int64)
    lo3 = np.empty(3, dtype=np.int64)
    while sp > 0:
        if st[4] + st[3] + 1024 > cap:
            spa[0] = sp
            return False
        sp -= 1
        for c in range(3):
            ln[c] = stk[sp, 3 + c]
        a, b, ra, rb = stk[sp, 6], stk[sp, 7], stk[sp, 8], stk[sp, 9]
        n = b - a
        if n == 1:  # one point: its cuts down to a lattice point in one loop (the order the stack would give)
            for c in range(3):
                lo3[c] = stk[sp, c]
            while True:
                axis, k = _longest(ln, d)
                if k == 0:
                    break
                if st[4] + st[3] + 1024 > cap:  # the cell back on the stack as it stands: resumed there
                    for c in range(3):
                        stk[sp, c] = lo3[c]
                        stk[sp, 3 + c] = ln[c]
                    stk[sp, 8], stk[sp, 9] = ra, rb
                    spa[0] = sp + 1
                    return False
                half = ln[axis] >> 1
                cut = lo3[axis] + half
                rm = _partition(R, ra, rb, axis, cut)
                lc = _bitlen(ln[axis])
                right = P[a, axis] >= cut
                ctx = O_SINGLE + _ref_class(rm - ra, rb - rm) * N_LEN + (lc if lc < N_LEN else N_LEN - 1)
                _enc_bit(st, out, bitp, ctx, 1 if right else 0)
                if right:
                    lo3[axis] = cut
                    ln[axis] -= half
                    ra = rm
                else:
                    ln[axis] = half
                    rb = rm
            continue
        axis, k = _longest(ln, d)
        if k == 0:
            continue  # a lattice point: the cell's one point is known
        if n >= AXIS_MIN and k >= 2:
            # the axis whose cut leaves the most points on one side (the longest on a tie, then the lowest)
            c0 = c1 = c2 = 0
            k0 = stk[sp, 0] + (ln[0] >> 1)
            k1 = stk[sp, 1] + (ln[1] >> 1)
            k2 = stk[sp, 2] + (ln[2] >> 1)
            for i in range(a, b):  # one pass for the three counts
                c0 += P[i, 0] < k0
                c1 += P[i, 1] < k1
                c2 += P[i, 2] < k2
            best, best_v = axis, -1
            for t in range(d + 1):
                ax = axis if t == 0 else t - 1
                if ln[ax] < 2 or (t > 0 and ax == axis):
                    continue
                nl = c0 if ax == 0 else (c1 if ax == 1 else c2)
                v = nl if nl > n - nl else n - nl
                if v > best_v:
                    best, best_v = ax, v
            actx = O_AXIS + _n_class(n)
            _enc_bit(st, out, bitp, actx, 0 if best == axis else 1)
            if best != axis and k == 3:
                lower = 0 if axis != 0 else 1
                _enc_bit(st, out, bitp, actx + N_N, 0 if best == lower else 1)
            axis = best
        half = ln[axis] >> 1
        cut = stk[sp, axis] + half
        m = _partition(P, a, b, axis, cut)
        rm = _partition(R, ra, rb, axis, cut)
        cl = rm - ra
        cr = rb - rm
        nl = m - a
        rc = _ref_class(cl, cr)
        if n == 1:
            lc = _bitlen(ln[axis])
            _enc_bit(st, out, bitp, O_SINGLE + rc * N_LEN + (lc if lc < N_LEN else N_LEN - 1), 1 if nl == 0 else 0)
        else:
            nc = _n_class(n)
            empty = 0 if (nl > 0 and nl < n) else 1
            _enc_bit(st, out, bitp, (rc * N_N + nc) * N_V + _vol_class(ln, d, n), empty)
            if empty:
                _enc_bit(st, out, bitp, O_SIDE + rc * N_N + nc, 1 if nl > 0 else 0)
            elif n > 2:
                r = nl - _pred(n, cl, cr)
                bl = _bitlen(n)
                _enc_uint(st, out, splitp, (1 if cl + cr > 0 else 0) * 16 + (bl if bl < 16 else 15),
                          2 * r if r >= 0 else -2 * r - 1)
        # right first on the stack, so the left half is coded first
        lo_ax = stk[sp, axis]
        row = sp
        if b - m > 0:
            for c in range(3):
                stk[row, 3 + c] = ln[c]
            stk[row, axis] = cut
            stk[row, 3 + axis] = ln[axis] - half
            stk[row, 6], stk[row, 7], stk[row, 8], stk[row, 9] = m, b, rm, rb
            row += 1
        if m - a > 0:
            for c in range(3):
                stk[row, c] = stk[sp, c]
                stk[row, 3 + c] = ln[c]
            stk[row, axis] = lo_ax
            stk[row, 3 + axis] = half
            stk[row, 6], stk[row, 7], stk[row, 8], stk[row, 9] = a, m, ra, rm
            row += 1
        sp = row
    spa[0] = 0
    return True


@njit(cache=True)
def _decode(st, data, n_all, R, span, d, bitp, splitp, out, limit):
    """Decode ``n_all`` points into ``out`` (rows); False where the data is inconsistent or exhausted."""
    if n_all == 0:
        return True
    stk = np.zeros((4 * 64 + 8, _COLS), dtype=np.int64)
    for c in range(3):
        stk[0, 3 + c] = span[c] + 1 if c < d else 1
    stk[0, 6] = n_all
    stk[0, 8] = 0
    stk[0, 9] = R.shape[0]
    sp = 1
    w = 0
    ln = np.empty(3, dtype=np.int64)
    lo3 = np.empty(3, dtype=np.int64)
    while sp > 0:
        sp -= 1
        for c in range(3):
            ln[c] = stk[sp, 3 + c]
        n, ra, rb = stk[sp, 6], stk[sp, 8], stk[sp, 9]
        if n == 1:  # one point: its cuts in one loop
            if w >= out.shape[0]:
                return False
            for c in range(3):
                lo3[c] = stk[sp, c]
            while True:
                axis, k = _longest(ln, d)
                if k == 0:
                    break
                half = ln[axis] >> 1
                cut = lo3[axis] + half
                rm = _partition(R, ra, rb, axis, cut)
                lc = _bitlen(ln[axis])
                if _dec_bit(st, data, bitp, O_SINGLE + _ref_class(rm - ra, rb - rm) * N_LEN +
                            (lc if lc < N_LEN else N_LEN - 1)):
                    lo3[axis] = cut
                    ln[axis] -= half
                    ra = rm
                else:
                    ln[axis] = half
                    rb = rm
                if st[3] > limit:
                    return False
            for c in range(d):
                out[w, c] = lo3[c]
            w += 1
            continue
        axis, k = _longest(ln, d)
        if k == 0:
            if n != 1 or w >= out.shape[0]:
                return False
            for c in range(d):
                out[w, c] = stk[sp, c]
            w += 1
            continue
        if n >= AXIS_MIN and k >= 2:
            actx = O_AXIS + _n_class(n)
            if _dec_bit(st, data, bitp, actx) == 1:
                lower = 0 if axis != 0 else 1
                if k == 3:
                    hi_ = _dec_bit(st, data, bitp, actx + N_N)
                    o1 = lower
                    o2 = 3 - axis - lower
                    axis = o2 if hi_ else o1
                else:  # two axes can be cut: the other one
                    for c in range(d):
                        if c != axis and ln[c] > 1:
                            axis = c
                            break
            if ln[axis] < 2:
                return False
        half = ln[axis] >> 1
        cut = stk[sp, axis] + half
        rm = _partition(R, ra, rb, axis, cut)
        cl = rm - ra
        cr = rb - rm
        rc = _ref_class(cl, cr)
        if n == 1:
            lc = _bitlen(ln[axis])
            nl = 1 - _dec_bit(st, data, bitp, O_SINGLE + rc * N_LEN + (lc if lc < N_LEN else N_LEN - 1))
        else:
            nc = _n_class(n)
            if _dec_bit(st, data, bitp, (rc * N_N + nc) * N_V + _vol_class(ln, d, n)):
                nl = n if _dec_bit(st, data, bitp, O_SIDE + rc * N_N + nc) else 0
            elif n > 2:
                bl = _bitlen(n)
                z = _dec_uint(st, data, splitp, (1 if cl + cr > 0 else 0) * 16 + (bl if bl < 16 else 15))
                nl = _pred(n, cl, cr) + (-(z >> 1) - 1 if z & 1 else z >> 1)
                if nl < 1 or nl > n - 1:
                    return False
            else:
                nl = 1
        if st[3] > limit:
            return False
        if nl > _lattice(ln, d, axis, half) or n - nl > _lattice(ln, d, axis, ln[axis] - half):
            return False
        lo_ax = stk[sp, axis]
        row = sp
        if n - nl > 0:
            for c in range(3):
                stk[row, 3 + c] = ln[c]
            stk[row, axis] = cut
            stk[row, 3 + axis] = ln[axis] - half
            stk[row, 6], stk[row, 8], stk[row, 9] = n - nl, rm, rb
            row += 1
        if nl > 0:
            for c in range(3):
                stk[row, c] = stk[sp, c]
                stk[row, 3 + c] = ln[c]
            stk[row, axis] = lo_ax
            stk[row, 3 + axis] = half
            stk[row, 6], stk[row, 8], stk[row, 9] = nl, ra, rm
            row += 1
        sp = row
    return w == n_all


def encode_kd_box(enc, q, ref_q, span) -> None:
    """Code the distinct offsets ``q`` (n, d) inside the box ``0 .. span``, contexts from ``ref_q``."""
    d = q.shape[1]
    P = np.zeros((len(q), 3), dtype=np.int64)
    P[:, :d] = q
    R = np.zeros((len(ref_q), 3), dtype=np.int64)
    if len(ref_q):
        R[:, :d] = ref_q
    stk = np.zeros((4 * 64 + 8, _COLS), dtype=np.int64)
    spa = np.zeros(1, dtype=np.int64)
    if len(q):
        for c in range(3):
            stk[0, 3 + c] = int(span[c]) + 1 if c < d else 1
        stk[0, 7] = len(q)
        stk[0, 9] = len(R)
        spa[0] = 1
    bitp, splitp = BitModel(N_BIT_CTX).probs, UIntModel(N_SPLIT_CTX).probs
    while not _encode(enc._st, enc._out, P, R, d, bitp, splitp, stk, spa):
        enc._grow()


def decode_kd_box(dec, n, ref_q, d, span) -> np.ndarray:
    """The ``n`` offsets coded by :func:`encode_kd_box` (in the coder's order), checked in the box."""
    if n == 0:
        return np.zeros((0, d), dtype=np.int64)
    R = np.zeros((len(ref_q), 3), dtype=np.int64)
    if len(ref_q):
        R[:, :d] = ref_q
    sp3 = np.zeros(3, dtype=np.int64)
    sp3[:d] = np.asarray(span, dtype=np.int64)
    out = np.zeros((n, d), dtype=np.int64)
    if not _decode(dec._st, dec._data, n, R, sp3, d, BitModel(N_BIT_CTX).probs, UIntModel(N_SPLIT_CTX).probs,
                   out, dec.OVERRUN_LIMIT):
        raise StreamCorruptError("kd box coded node set is inconsistent")
    _check_box(out, span)
    return out

