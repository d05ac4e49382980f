"""An adaptive binary range coder (LZMA style) with an Exp-Golomb binarisation.

The coder is specified bit-exactly in ``docs/stream.md`` (section "The range
coder"); this module is the reference implementation.  In short:

* probabilities are 11-bit integers ``p`` (the probability of a 0 bit is
  ``p / 2048``), initialised to 1024 and adapted after each bit by
  ``p += (2048 - p) >> 4`` (bit 0) or ``p -= p >> 4`` (bit 1);
* a 32-bit ``range`` and a 33-bit ``low`` with carry propagation through a
  cached byte and a count of pending ``0xFF`` bytes (as in LZMA); the very first
  output byte of LZMA is always 0 and is not written; the flush picks the value in
  ``[low, low + range)`` with the most trailing zero bits and does not write up to 4
  trailing zero bytes of the flush (a decoder reads zeros past the end of its data);
* unsigned integers are binarised as ``nb = bit_length(v)`` in unary (``nb``
  one-bits then a zero-bit, each with its own adaptive probability, the zero
  omitted when ``nb == NB_MAX``), then the ``nb - 1`` bits below the leading one,
  most significant first, each with a probability chosen by ``(nb, position)``;
  every context class ``c`` has its own set of ``(NB_MAX + 1) ** 2``
  probabilities;
* signed integers are mapped to unsigned ones by the zigzag map
  ``v >= 0 -> 2v``, ``v < 0 -> -2v - 1``.

The inner loops are numba-compiled; the Python classes :class:`RangeEncoder`
and :class:`RangeDecoder` keep the coder state between batches, so a stream can
interleave batches of values whose contexts depend on earlier values.

Measured against zlib / lzma of the same residuals in ``bench/bench_codec.py``
and ``docs/stream.md``.

>>> enc = RangeEncoder()
>>> m = UIntModel(2)
>>> enc.encode_uints(m, np.array([0, 1, 1, 0]), np.array([5, 0, 3, 1000]))
>>> data = enc.finish()
>>> dec = RangeDecoder(data)
>>> dec.decode_uints(UIntModel(2), np.array([0, 1, 1, 0])).tolist()
[5, 0, 3, 1000]
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["RangeEncoder", "RangeDecoder", "UIntModel", "BitModel", "zigzag", "unzigzag", "NB_MAX"]

PROB_BITS = 11
PROB_INIT = 1 << (PROB_BITS - 1)
MOVE_BITS = 4
TOP = 1 << 24
NB_MAX = 63  # values < 2**63 (every non-negative int64)
MODEL_WIDTH = (NB_MAX + 1) * (NB_MAX + 1)  # unary part, then (nb, bit) for nb = 0..NB_MAX
MAX_BYTES_PER_VALUE = 2 * NB_MAX * 12 // 8 + 8  # every decision costs < 12 bits

# encoder state: [low, range, cache, cache_size, pos, first]
_LOW, _RANGE, _CACHE, _CSIZE, _POS, _FIRST = range(6)
# decoder state: [range, code, pos, overrun]
_DRANGE, _DCODE, _DPOS, _DOVER = range(4)


def zigzag(v: np.ndarray) -> np.ndarray:
    """Signed -> unsigned: 0, -1, 1, -2, 2 ... -> 0, 1, 2, 3, 4 ..."""
    v = np.asarray(v, dtype=np.int64)
    return np.where(v >= 0, 2 * v, -2 * v - 1)


def unzigzag(u: np.ndarray) -> np.ndarray:
    u = np.asarray(u, dtype=np.int64)
    return np.where(u & 1, -(u >> 1) - 1, u >> 1)


class UIntModel:
    """Adaptive probabilities for unsigned integers in ``n_contexts`` classes."""

    def __init__(self, n_contexts: int):
        self.n_contexts = int(n_contexts)
        self.probs = np.full((self.n_contexts, MODEL_WIDTH), PROB_INIT, dtype=np.int32)


class BitModel:
    """Adaptive probabilities for single bits in ``n_contexts`` classes."""

    def __init__(self, n_contexts: int):
        self.n_contexts = int(n_contexts)
        self.probs = np.full(self.n_contexts, PROB_INIT, dtype=np.int32)


# ---------------------------------------------------------------- encoder kernels
@njit(cache=True)
def _shift_low(st, out):
    low = st[_LOW]
    if low < 0xFF000000 or low >= 0x100000000:
        carry = low >> 32
        temp = st[_CACHE]
        while True:
            if st[_FIRST] == 1:
                st[_FIRST] = 0  # LZMA's first byte is always 0: not written
            else:
                out[st[_POS]] = (temp + carry) & 0xFF
                st[_POS] += 1
            temp = 0xFF
            st[_CSIZE] -= 1
            if st[_CSIZE] == 0:
                break
        st[_CACHE] = (low >> 24) & 0xFF
    st[_CSIZE] += 1
    st[_LOW] = (low & 0x00FFFFFF) << 8


@njit(cache=True)
def _enc_bit(st, out, probs, i, bit):
    p = probs[i]
    rng = st[_RANGE]
    bound = (rng >> PROB_BITS) * p
    if bit == 0:
        st[_RANGE] = bound
        probs[i] = p + ((2048 - p) >> MOVE_BITS)
    else:
        st[_LOW] += bound
        st[_RANGE] = rng - bound
        probs[i] = p - (p >> MOVE_BITS)
    while st[_RANGE] < TOP:
        st[_RANGE] = st[_RANGE] << 8
        _shift_low(st, out)


@njit(cache=True)
def _bitlen(v):
    n = 0
    while v > 0:
        v >>= 1
        n += 1
    return n


@njit(cache=True)
def _enc_uint(st, out, probs, c, v):
    row = probs[c]
    nb = _bitlen(v)
    for i in range(nb):
        _enc_bit(st, out, row, i, 1)
    if nb < NB_MAX:
        _enc_bit(st, out, row, nb, 0)
    base = NB_MAX + 1 + nb * NB_MAX
    for j in range(nb - 2, -1, -1):
        _enc_bit(st, out, row, base + j, (v >> j) & 1)


@njit(cache=True, inline="always")
def _shift_low_local(out, low, cache, csize, pos, first):
    """:func:`_shift_low` on the state held in locals: returns ``(low, cache, csize, pos, first)``."""
    if low < 0xFF000000 or low >= 0x100000000:
        carry = low >> 32
        temp = cache
        while True:
            if first == 1:
                first = 0  # LZMA's first byte is always 0: not written
            else:
                out[pos] = (temp + carry) & 0xFF
                pos += 1
            temp = 0xFF
            csize -= 1
            if csize == 0:
                break
        cache = (low >> 24) & 0xFF
    csize += 1
    low = (low & 0x00FFFFFF) << 8
    return low, cache, csize, pos, first


@njit(cache=True)
def _encode_uints(st, out, probs, ctx, vals, start):
    """:func:`_enc_uint` of each value from ``start`` on (returns the index reached where the output may
    not hold the next one).  The coder's state is kept in locals for the loop (the same bits as
    :func:`_enc_bit`; one load and store of ``st`` a call instead of several a bit)."""
    cap = out.shape[0]
    low, rng, cache, csize, pos, first = st[_LOW], st[_RANGE], st[_CACHE], st[_CSIZE], st[_POS], st[_FIRST]
    k = start
    while k < vals.shape[0]:
        if pos + MAX_BYTES_PER_VALUE + csize + 8 > cap:
            break
        row = probs[ctx[k]]
        v = vals[k]
        nb = _bitlen(v)
        # the unary bit length, its end, then the bits below the leading one
        n_bits = nb + (1 if nb < NB_MAX else 0) + max(nb - 1, 0)
        for q in range(n_bits):
            if q < nb:
                i = q
                bit = 1
            elif q == nb and nb < NB_MAX:
                i = nb
                bit = 0
            else:
                j = nb - 2 - (q - nb - (1 if nb < NB_MAX else 0))
                i = NB_MAX + 1 + nb * NB_MAX + j
                bit = (v >> j) & 1
            p = row[i]
            bound = (rng >> PROB_BITS) * p
            if bit == 0:
                rng = bound
                row[i] = p + ((2048 - p) >> MOVE_BITS)
            else:
                low += bound
                rng = rng - bound
                row[i] = p - (p >> MOVE_BITS)
            while rng < TOP:
                rng = rng << 8
                low, cache, csize, pos, first = _shift_low_local(out, low, cache, csize, pos, first)
        k += 1
    st[_LOW], st[_RANGE], st[_CACHE], st[_CSIZE], st[_POS], st[_FIRST] = low, rng, cache, csize, pos, first
    return k


@njit(cache=True)
def _encode_bits(st, out, probs, ctx, bits, start):
    cap = out.shape[0]
    for k in range(start, bits.shape[0]):
        if st[_POS] + 16 + st[_CSIZE] > cap:
            return k
        _enc_bit(st, out, probs, ctx[k], bits[k])
    return bits.shape[0]


# ---------------------------------------------------------------- decoder kernels
@njit(cache=True)
def _next_byte(st, data):
    pos = st[_DPOS]
    st[_DPOS] = pos + 1
    if pos < data.shape[0]:
        return np.int64(data[pos])
    st[_DOVER] += 1
    return np.int64(0)


@njit(cache=True)
def _dec_bit(st, data, probs, i):
    p = probs[i]
    rng = st[_DRANGE]
    bound = (rng >> PROB_BITS) * p
    code = st[_DCODE]
    if code < bound:
        st[_DRANGE] = bound
        probs[i] = p + ((2048 - p) >> MOVE_BITS)
        bit = 0
    else:
        st[_DCODE] = code - bound
        st[_DRANGE] = rng - bound
        probs[i] = p - (p >> MOVE_BITS)
        bit = 1
    while st[_DRANGE] < TOP:
        st[_DRANGE] = st[_DRANGE] << 8
        st[_DCODE] = ((st[_DCODE] << 8) | _next_byte(st, data)) & 0xFFFFFFFF
    return bit


@njit(cache=True)
def _dec_uint(st, data, probs, c):
    row = probs[c]
    nb = 0
    while nb < NB_MAX and _dec_bit(st, data, row, nb) == 1:
        nb += 1
    if nb == 0:
        return np.int64(0)
    v = np.int64(1)
    base = NB_MAX + 1 + nb * NB_MAX
    for j in range(nb - 2, -1, -1):
        v = (v << 1) | _dec_bit(st, data, row, base + j)
    return v


@njit(cache=True)
def _decode_uints(st, data, probs, ctx, out, limit):
    # stops early (returns False) once more than `limit` zero bytes were read past the end:
    # damaged data cannot make the decoder spin on forever-implied zeros
    for k in range(out.shape[0]):
        out[k] = _dec_uint(st, data, probs, ctx[k])
        if st[_DOVER] > limit:
            return False
    return True


@njit(cache=True)
def _decode_bits(st, data, probs, ctx, out, limit):
    for k in range(out.shape[0]):
        out[k] = _dec_bit(st, data, probs, ctx[k])
        if st[_DOVER] > limit:
            return False
    return True


# ---------------------------------------------------------------- Python front ends
def _check_ctx(model, ctx, n):
    ctx = np.ascontiguousarray(ctx, dtype=np.int64)
    if ctx.shape != (n,):
        raise ValueError(f"ctx must have shape ({n},), got {ctx.shape}")
    if n and (ctx.min() < 0 or ctx.max() >= model.n_contexts):
        raise ValueError("context index out of range")
    return ctx


class RangeEncoder:
    """Encoder state kept between batches; :meth:`finish` returns the bytes."""

    def __init__(self):
        self._st = np.array([0, 0xFFFFFFFF, 0, 1, 0, 1], dtype=np.int64)
        self._out = np.zeros(4096, dtype=np.uint8)
        self._done = False

    def _grow(self):
        self._out = np.concatenate([self._out, np.zeros(len(self._out), dtype=np.uint8)])

    def copy(self) -> RangeEncoder:
        """An independent encoder in this one's state: what both go on to code is coded after the
        same prefix (the encoder codes a layer's shared prefix once, then each trial from a copy)."""
        if self._done:
            raise RuntimeError("copy() after finish()")
        out = RangeEncoder.__new__(RangeEncoder)
        out._st = self._st.copy()
        out._out = self._out.copy()
        out._done = False
        return out

    def encode_uints(self, model: UIntModel, ctx, values) -> None:
        """Code unsigned integers ``values``, value ``i`` with class ``ctx[i]``."""
        vals = np.ascontiguousarray(values, dtype=np.int64)
        if vals.ndim != 1:
            raise ValueError("values must be one-dimensional")
        if len(vals) and (vals.min() < 0 or vals.max() >= (1 << NB_MAX)):
            raise ValueError(f"values must lie in [0, 2**{NB_MAX})")
        ctx = _check_ctx(model, ctx, len(vals))
        k = 0
        while k < len(vals):
            k = _encode_uints(self._st, self._out, model.probs, ctx, vals, k)
            if k < len(vals):
                self._grow()

    def encode_sints(self, model: UIntModel, ctx, values) -> None:
        """Code signed integers through the zigzag map."""
        self.encode_uints(model, ctx, zigzag(values))

    def encode_bits(self, model: BitModel, ctx, bits) -> None:
        b = np.ascontiguousarray(bits, dtype=np.int64)
        if len(b) and (b.min() < 0 or b.max() > 1):
            raise ValueError("bits must be 0 or 1")
        ctx = _check_ctx(model, ctx, len(b))
        k = 0
        while k < len(b):
            k = _encode_bits(self._st, self._out, model.probs, ctx, b, k)
            if k < len(b):
                self._grow()

    def finish(self) -> bytes:
        """Flush and return the coded bytes.

        The final value is the number in ``[low, low + range)`` with the most trailing zero
        bits; up to 4 trailing zero bytes of the flush are not written (a decoder reads zeros
        past the end).
        """
        if self._done:
            raise RuntimeError("finish() called twice")
        self._done = True
        if len(self._out) < self._st[_POS] + self._st[_CSIZE] + 16:
            self._grow()
        low, rng = int(self._st[_LOW]), int(self._st[_RANGE])
        for sh in range(32, -1, -1):
            v = ((low + (1 << sh) - 1) >> sh) << sh
            if v <= low + rng - 1:
                self._st[_LOW] = v
                break
        pos0 = int(self._st[_POS])
        for _ in range(5):
            _shift_low(self._st, self._out)
        data = bytes(self._out[: self._st[_POS]])
        # at most 4 zero bytes dropped, so a decoder never reads more than 4 past the end
        # (a carry through a long run of 0xFF could otherwise leave many zeros here)
        keep = max(len(data.rstrip(b"\x00")), len(data) - 4, pos0)
        return data[:keep]


class RangeDecoder:
    """Decoder over ``data``; reads zeros past its end (see :attr:`overrun`)."""

    #: zero bytes a decoder may read past the end before the data counts as exhausted;
    #: a correct stream never needs more than 4 (the flushed low)
    OVERRUN_LIMIT = 8

    def __init__(self, data: bytes):
        data = bytes(data)
        self._data = np.frombuffer(data, dtype=np.uint8)
        # the first 4 bytes into the code, as 4 _next_byte calls do (zeros past the end, each counted)
        head = data[:4]
        self._st = np.array([0xFFFFFFFF, int.from_bytes(head + bytes(4 - len(head)), "big"), 4, 4 - len(head)],
                            dtype=np.int64)

    @property
    def overrun(self) -> int:
        """Zero bytes read past the end of the data so far."""
        return int(self._st[_DOVER])

    def _exhausted(self):
        from hdmesh.errors import StreamCorruptError

        raise StreamCorruptError("coded data ended before all values were decoded")

    def decode_uints(self, model: UIntModel, ctx) -> np.ndarray:
        ctx = _check_ctx(model, ctx, len(np.asarray(ctx)))
        out = np.empty(len(ctx), dtype=np.int64)
        if not _decode_uints(self._st, self._data, model.probs, ctx, out, self.OVERRUN_LIMIT):
            self._exhausted()
        return out

    def decode_sints(self, model: UIntModel, ctx) -> np.ndarray:
        return unzigzag(self.decode_uints(model, ctx))

    def decode_bits(self, model: BitModel, ctx) -> np.ndarray:
        ctx = _check_ctx(model, ctx, len(np.asarray(ctx)))
        out = np.empty(len(ctx), dtype=np.int64)
        if not _decode_bits(self._st, self._data, model.probs, ctx, out, self.OVERRUN_LIMIT):
            self._exhausted()
        return out
