"""Entropy coding of ranks shared by the triangle and face coders: uniform values by binary
splitting with adaptive probabilities, and the gap contexts (docs/stream.md section 6).
"""

from __future__ import annotations

from numba import njit

# ---------------------------------------------------------------- 2D: nodes inside coarse triangles
from hdmesh.codec.rangecoder import _dec_bit, _dec_uint, _enc_bit  # noqa: E402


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
