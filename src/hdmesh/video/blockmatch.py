"""The block-matching baseline: the motion-compensated prediction every video coder since H.261 makes.

A mesh tracked through a sequence predicts each frame by warping the previous one through its triangles
(:mod:`hdmesh.video.warp`); the reference it must beat is the block matcher of MPEG-1/2/4 and H.263:

* frame t is cut into 16x16 blocks (smaller at the right and bottom edges);
* each block's integer motion vector is the full search over ``[-search, search]^2`` displacements into
  frame t-1 (the whole block inside the frame) minimising the sum of absolute differences (SAD); ties go to
  the shorter vector, then the earlier one in raster order of ``(dy, dx)``, so the result is deterministic;
* the vector is refined to half a pixel: the eight half-pel neighbours of the integer best, the reference
  interpolated bilinearly there (H.263's half-pel averages), kept only where the SAD strictly drops;
* the vectors are coded as in H.263/H.264: each component's difference from the median of the left, top
  and top-right neighbours' vectors, as a signed Exp-Golomb code (``se(v)``), in half-pel units.

:func:`block_motion` returns the prediction, the vectors and their bits; ``hdmesh track`` reports its
PSNR inside the object beside the mesh's, with the mesh's motion bits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

__all__ = ["BlockMotion", "block_motion", "vector_bits"]

_BIG = 1.0e300


@dataclass(frozen=True)
class BlockMotion:
    """One frame's block-matching prediction.

    Attributes
    ----------
    prediction : ndarray of shape (H, W), float64
        Frame t predicted from frame t-1 by the blocks' vectors.
    vectors : ndarray of shape (BY, BX, 2), int64
        Each block's vector ``(dy, dx)`` in half pixels (even values: integer positions).
    bits : int
        The vectors' coded size (median prediction, signed Exp-Golomb per component).
    """

    prediction: np.ndarray
    vectors: np.ndarray
    bits: int


@njit(cache=True, inline="always")
def _half_sample(ref, y2, x2):
    # the reference at (y2 / 2, x2 / 2): the average of the 1, 2 or 4 integer pixels around it
    y0, x0 = y2 >> 1, x2 >> 1
    y1 = y0 + (y2 & 1)
    x1 = x0 + (x2 & 1)
    return 0.25 * (ref[y0, x0] + ref[y0, x1] + ref[y1, x0] + ref[y1, x1])


@njit(cache=True)
def _sad_int(ref, cur, y, x, bh, bw, dy, dx, best):
    s = 0.0
    for i in range(bh):
        for j in range(bw):
            s += abs(cur[y + i, x + j] - ref[y + dy + i, x + dx + j])
        if s > best:
            return s  # the partial SAD is already worse: stop early (equal ones are finished, for the tie rule)
    return s


@njit(cache=True)
def _sad_half(ref, cur, y, x, bh, bw, vy2, vx2, best):
    s = 0.0
    for i in range(bh):
        for j in range(bw):
            s += abs(cur[y + i, x + j] - _half_sample(ref, 2 * (y + i) + vy2, 2 * (x + j) + vx2))
        if s >= best:
            return s
    return s


@njit(cache=True)
def _search(ref, cur, block, search, half_pel, vectors, pred):
    h, w = cur.shape
    by_n, bx_n = vectors.shape[0], vectors.shape[1]
    for by in range(by_n):
        for bx in range(bx_n):
            y, x = by * block, bx * block
            bh, bw = min(block, h - y), min(block, w - x)
            best, bdy, bdx, blen = _BIG, 0, 0, 0
            # (dy, dx) in raster order; a tie goes to the shorter vector, then the earlier one
            for dy in range(max(-search, -y), min(search, h - bh - y) + 1):
                for dx in range(max(-search, -x), min(search, w - bw - x) + 1):
                    ln = dy * dy + dx * dx
                    s = _sad_int(ref, cur, y, x, bh, bw, dy, dx, best)
                    if s < best or (s == best and ln < blen):
                        best, bdy, bdx, blen = s, dy, dx, ln
            vy2, vx2 = 2 * bdy, 2 * bdx
            if half_pel:
                cy, cx = vy2, vx2
                for ey in (-1, 0, 1):
                    for ex in (-1, 0, 1):
                        if ey == 0 and ex == 0:
                            continue
                        ty, tx = cy + ey, cx + ex
                        # every half-pel sample inside the frame
                        if 2 * y + ty < 0 or 2 * (y + bh - 1) + ty > 2 * (h - 1):
                            continue
                        if 2 * x + tx < 0 or 2 * (x + bw - 1) + tx > 2 * (w - 1):
                            continue
                        s = _sad_half(ref, cur, y, x, bh, bw, ty, tx, best)
                        if s < best:
                            best, vy2, vx2 = s, ty, tx
            vectors[by, bx, 0] = vy2
            vectors[by, bx, 1] = vx2
            for i in range(bh):
                for j in range(bw):
                    pred[y + i, x + j] = _half_sample(ref, 2 * (y + i) + vy2, 2 * (x + j) + vx2)


def _se_bits(v: np.ndarray) -> np.ndarray:
    """Length of the signed Exp-Golomb code of each integer (H.264's se(v))."""
    code = np.where(v > 0, 2 * v - 1, -2 * v)
    return 2 * np.floor(np.log2(code + 1)).astype(np.int64) + 1


def vector_bits(vectors: np.ndarray, blocks=None) -> int:
    """Bits of a frame's block vectors (BY, BX, 2): each component's difference from the median of the
    left, top and top-right neighbours (missing ones: 0; only the left one in the first row), coded by se(v).
    ``blocks`` (BY, BX) bool, optional: count only these blocks (an object-based coder sends the vectors of
    the blocks that touch the object), still predicted from the full grid.

    >>> vector_bits(np.zeros((2, 3, 2), dtype=np.int64))
    12
    """
    v = np.asarray(vectors, dtype=np.int64)
    by_n, bx_n = v.shape[:2]
    zero = np.zeros((by_n, 1, 2), np.int64)
    left = np.concatenate([zero, v[:, :-1]], axis=1)
    top = np.concatenate([np.zeros((1, bx_n, 2), np.int64), v[:-1]], axis=0)
    top_right = np.concatenate([top[:, 1:], zero], axis=1)
    pred = np.median(np.stack([left, top, top_right]), axis=0).astype(np.int64)
    pred[0] = left[0]  # the first row has only its left neighbour
    bits = _se_bits(v - pred).sum(axis=2)
    return int(bits.sum() if blocks is None else bits[np.asarray(blocks, dtype=bool)].sum())


def block_motion(prev, cur, *, block: int = 16, search: int = 8, half_pel: bool = True, region=None) -> BlockMotion:
    """Predict ``cur`` from ``prev`` (luma (H, W)) by full-search block matching (module docstring).

    ``region`` (H, W) bool, optional: the object; ``bits`` then counts the blocks that touch it only.

    >>> yy, xx = np.mgrid[0:48, 0:64]
    >>> f0 = 128 + 80 * np.sin(xx / 5.0) * np.cos(yy / 7.0)
    >>> f1 = np.roll(f0, (1, 2), axis=(0, 1))
    >>> bm = block_motion(f0, f1, search=4)
    >>> [int(v) for v in bm.vectors[1, 1]]   # (dy, dx) = (-1, -2) pixels, in half pixels
    [-2, -4]
    """
    ref = np.ascontiguousarray(prev, dtype=np.float64)
    frame = np.ascontiguousarray(cur, dtype=np.float64)
    if ref.shape != frame.shape or ref.ndim != 2:
        raise ValueError(f"frames must be two (H, W) arrays of one shape, got {ref.shape} and {frame.shape}")
    h, w = frame.shape
    vectors = np.zeros((-(-h // block), -(-w // block), 2), dtype=np.int64)
    pred = np.zeros_like(frame)
    _search(ref, frame, int(block), int(search), bool(half_pel), vectors, pred)
    touched = None
    if region is not None:
        r = np.asarray(region, dtype=bool)
        pad = np.zeros((vectors.shape[0] * block, vectors.shape[1] * block), dtype=bool)
        pad[:h, :w] = r
        touched = pad.reshape(vectors.shape[0], block, vectors.shape[1], block).any(axis=(1, 3))
    return BlockMotion(pred, vectors, vector_bits(vectors, touched))
