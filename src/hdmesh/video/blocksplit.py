"""Variable block sizes for the block-matching baseline: a 16x16 macroblock split into four 8x8 blocks
where that lowers ``cost = SAD + lam * bits`` (H.264's inter 16x16 / 8x8 partitions, without the 16x8, 8x16
and sub-8x8 ones).

* Both searches are :func:`hdmesh.video.blockmatch.block_motion`'s (full search, half-pel, its tie rules), on
  the 16x16 grid and on the 8x8 grid (aligned: each macroblock holds four 8x8 blocks);
* vectors live on the 8x8 *cell* grid ``(2 BY, 2 BX)``; a macroblock that is not split gives its vector to its
  four cells.  Each partition's vector (half pixels) is coded as the difference from the median of its left
  (A), top (B) and top-right (C) neighbours' vectors, H.264's rule: the neighbours are the cells left of its
  top-left cell, above it, and above-right of its top-right cell; a neighbour outside the cell grid counts as
  zero; a C inside the grid but not yet coded (the bottom-right 8x8 block's) is replaced by the cell above-left
  (D); in the first cell row the prediction is A alone.  Each component's difference is a signed
  Exp-Golomb code.  With no macroblock split these are exactly
  :func:`~hdmesh.video.blockmatch.vector_bits` of the 16x16 vectors;
* each whole macroblock (16x16 inside the frame) costs one more bit, its split flag; a macroblock cut by the
  frame's right or bottom edge is never split and has no flag;
* the decision is made macroblock by macroblock in raster order (the coding order, so the neighbours of a
  partition are final when it is priced): split when ``SAD_8 + lam * (1 + bits_8) < SAD_16 + lam * (1 +
  bits_16)`` (ties: not split), the SADs of the blocks' final (half-pel) vectors.

``lam`` defaults to 4 (SAD units per bit, about H.264's motion lambda ``sqrt(0.85 * 2^((QP - 12) / 3))`` at
QP 24): measured in docs/video.md.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from hdmesh.video.blockmatch import block_motion

__all__ = ["SplitBlockMotion", "split_block_motion"]


@dataclass(frozen=True)
class SplitBlockMotion:
    """One frame's variable-block-size prediction.

    Attributes
    ----------
    prediction : ndarray of shape (H, W), float64
    vectors : ndarray of shape (2 BY, 2 BX, 2), int64
        Each 8x8 cell's vector ``(dy, dx)`` in half pixels (a 16x16 macroblock's four cells share one).
    split : ndarray of shape (BY, BX), bool
        The macroblocks coded as four 8x8 blocks.
    bits : int
        Split flags and vectors of the macroblocks counted (all, or those touching ``region``).
    """

    prediction: np.ndarray
    vectors: np.ndarray
    split: np.ndarray
    bits: int


def _block_sums(a, block, ny, nx):
    pad = np.zeros((ny * block, nx * block))
    pad[: a.shape[0], : a.shape[1]] = a
    return pad.reshape(ny, block, nx, block).sum(axis=(1, 3))


@njit(cache=True, inline="always")
def _med3(a, b, c):
    return max(min(a, b), min(max(a, b), c))


@njit(cache=True, inline="always")
def _se_len(v):
    # the length of H.264's se(v) code: 2 floor(log2(code + 1)) + 1 with code = 2v - 1 (v > 0) or -2v
    code = 2 * v - 1 if v > 0 else -2 * v
    n = 0
    code += 1
    while code > 1:
        code >>= 1
        n += 1
    return 2 * n + 1


@njit(cache=True)
def _partition_bits(cells, coded, cy, cx, wc, vy, vx):
    """Bits of vector (vy, vx) for a partition with top-left cell (cy, cx), ``wc`` cells wide: its difference
    from the median of A, B, C (module docstring)."""
    nx = coded.shape[1]
    ay = cells[cy, cx - 1, 0] if cx > 0 else 0
    ax = cells[cy, cx - 1, 1] if cx > 0 else 0
    if cy == 0:
        return _se_len(vy - ay) + _se_len(vx - ax)
    by_, bx_ = cells[cy - 1, cx, 0], cells[cy - 1, cx, 1]
    cy_, cx_ = 0, 0
    if cx + wc < nx:
        if coded[cy - 1, cx + wc]:
            cy_, cx_ = cells[cy - 1, cx + wc, 0], cells[cy - 1, cx + wc, 1]
        elif cx > 0:
            cy_, cx_ = cells[cy - 1, cx - 1, 0], cells[cy - 1, cx - 1, 1]
    return _se_len(vy - _med3(ay, by_, cy_)) + _se_len(vx - _med3(ax, bx_, cx_))


@njit(cache=True)
def _decide(v16, v8, sad16, sad8, h, w, lam, cells, coded, split, mb_bits):
    by_n, bx_n = v16.shape[0], v16.shape[1]
    for by in range(by_n):
        for bx in range(bx_n):
            cy, cx = 2 * by, 2 * bx
            whole = 16 * (by + 1) <= h and 16 * (bx + 1) <= w
            bits16 = _partition_bits(cells, coded, cy, cx, 2, v16[by, bx, 0], v16[by, bx, 1]) + (1 if whole else 0)
            choice = False
            bits8 = 1
            if whole:
                for q in range(4):  # the 8x8 blocks in coding (z) order, each coded before the next is priced
                    y, x = cy + q // 2, cx + q % 2
                    bits8 += _partition_bits(cells, coded, y, x, 1, v8[y, x, 0], v8[y, x, 1])
                    cells[y, x, 0] = v8[y, x, 0]
                    cells[y, x, 1] = v8[y, x, 1]
                    coded[y, x] = True
                cost8 = sad8[cy, cx] + sad8[cy, cx + 1] + sad8[cy + 1, cx] + sad8[cy + 1, cx + 1] + lam * bits8
                choice = cost8 < sad16[by, bx] + lam * bits16
            if choice:
                mb_bits[by, bx] = bits8
            else:
                for q in range(4):
                    y, x = cy + q // 2, cx + q % 2
                    cells[y, x, 0] = v16[by, bx, 0]
                    cells[y, x, 1] = v16[by, bx, 1]
                    coded[y, x] = True
                mb_bits[by, bx] = bits16
            split[by, bx] = choice


def split_block_motion(prev, cur, *, search: int = 8, half_pel: bool = True, lam: float = 4.0,
                       region=None) -> SplitBlockMotion:
    """Predict ``cur`` from ``prev`` (luma (H, W)) with 16x16 macroblocks split to 8x8 where it pays.

    ``lam`` : SAD units per bit (>= 0; 0: split wherever the four 8x8 blocks match better).
    ``region`` (H, W) bool, optional: ``bits`` counts the macroblocks that touch it only.

    >>> yy, xx = np.mgrid[0:32, 0:40]
    >>> big = 128 + 80 * np.sin(xx / 3.0) * np.cos(yy / 2.5)
    >>> f0 = big[:, 4:36]
    >>> f1 = f0.copy()
    >>> f1[:8, :16] = big[:8, 6:22]      # the top half of macroblock (0, 0) moves left by 2 pixels
    >>> sb = split_block_motion(f0, f1, search=3, lam=1.0)
    >>> sb.split.tolist(), sb.vectors[:2, :2, 1].tolist()   # dx of macroblock (0, 0)'s cells, half pixels
    ([[True, False], [False, False]], [[4, 4], [0, 0]])
    """
    if not np.isfinite(lam) or lam < 0:
        from hdmesh.errors import OptionError

        raise OptionError(f"lam must be a finite number >= 0, got {lam!r}")
    frame = np.ascontiguousarray(cur, dtype=np.float64)
    b16 = block_motion(prev, cur, block=16, search=search, half_pel=half_pel)
    b8 = block_motion(prev, cur, block=8, search=search, half_pel=half_pel)
    h, w = frame.shape
    by_n, bx_n = b16.vectors.shape[:2]
    sad16 = _block_sums(np.abs(frame - b16.prediction), 16, by_n, bx_n)
    sad8 = _block_sums(np.abs(frame - b8.prediction), 8, 2 * by_n, 2 * bx_n)
    cells = np.zeros((2 * by_n, 2 * bx_n, 2), dtype=np.int64)
    coded = np.zeros((2 * by_n, 2 * bx_n), dtype=np.bool_)
    split = np.zeros((by_n, bx_n), dtype=np.bool_)
    mb_bits = np.zeros((by_n, bx_n), dtype=np.int64)
    v8 = np.zeros((2 * by_n, 2 * bx_n, 2), dtype=np.int64)  # the 8x8 grid padded to whole macroblocks
    v8[: b8.vectors.shape[0], : b8.vectors.shape[1]] = b8.vectors
    _decide(np.ascontiguousarray(b16.vectors), v8, sad16, sad8, h, w, float(lam), cells, coded, split, mb_bits)
    pred = b16.prediction.copy()
    for by, bx in zip(*np.nonzero(split)):
        pred[16 * by:16 * by + 16, 16 * bx:16 * bx + 16] = b8.prediction[16 * by:16 * by + 16, 16 * bx:16 * bx + 16]
    if region is not None:
        r = np.zeros((by_n * 16, bx_n * 16), dtype=bool)
        r[:h, :w] = np.asarray(region, dtype=bool)
        mb_bits = mb_bits[r.reshape(by_n, 16, bx_n, 16).any(axis=(1, 3))]
    return SplitBlockMotion(pred, cells, split, int(mb_bits.sum()))
