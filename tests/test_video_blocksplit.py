"""Variable block sizes (16x16 split to 8x8) against a brute-force reference on a small frame."""

from __future__ import annotations

import numpy as np
import pytest

from hdmesh.errors import OptionError
from hdmesh.video.blockmatch import block_motion, vector_bits
from hdmesh.video.blocksplit import split_block_motion
from tests.test_video_blockmatch import _half, _reference


def _se(v):
    code = 2 * v - 1 if v > 0 else -2 * v
    return 2 * int(np.floor(np.log2(code + 1))) + 1


def _sad(ref, cur, y, x, bh, bw, v):
    return sum(abs(cur[y + i, x + j] - _half(ref, 2 * (y + i) + v[0], 2 * (x + j) + v[1]))
               for i in range(bh) for j in range(bw))


def _split_reference(ref, cur, search, lam):
    """Plain Python: the rules of hdmesh.video.blocksplit's docstring, with the coded partitions kept as a list."""
    h, w = cur.shape
    v16, _ = _reference(ref, cur, 16, search)
    v8, _ = _reference(ref, cur, 8, search)
    by_n, bx_n = v16.shape[:2]
    ny, nx = 2 * by_n, 2 * bx_n
    done = []  # (cy, cx, vector) of every coded cell, in coding order

    def vec(cy, cx):
        for y, x, v in done:
            if (y, x) == (cy, cx):
                return v
        return None

    def pred(cy, cx, wc, extra):
        coded = done + extra
        get = lambda y, x: next((v for yy, xx, v in coded if (yy, xx) == (y, x)), None)  # noqa: E731
        a = get(cy, cx - 1) if cx > 0 else (0, 0)
        if cy == 0:
            return a
        b = get(cy - 1, cx)
        if cx + wc >= nx:
            c = (0, 0)
        else:
            c = get(cy - 1, cx + wc)
            if c is None:
                c = get(cy - 1, cx - 1) if cx > 0 else (0, 0)
        return tuple(sorted([a[k], b[k], c[k]])[1] for k in range(2))

    total = {}
    split = np.zeros((by_n, bx_n), bool)
    for by in range(by_n):
        for bx in range(bx_n):
            y, x, cy, cx = 16 * by, 16 * bx, 2 * by, 2 * bx
            whole = y + 16 <= h and x + 16 <= w
            a16 = tuple(int(t) for t in v16[by, bx])
            p = pred(cy, cx, 2, [])
            bits16 = _se(a16[0] - p[0]) + _se(a16[1] - p[1]) + (1 if whole else 0)
            cost16 = _sad(ref, cur, y, x, min(16, h - y), min(16, w - x), a16) + lam * bits16
            if whole:
                extra, bits8, sad8 = [], 1, 0.0
                for dy, dx in ((0, 0), (0, 1), (1, 0), (1, 1)):
                    a8 = tuple(int(t) for t in v8[cy + dy, cx + dx])
                    p = pred(cy + dy, cx + dx, 1, extra)
                    bits8 += _se(a8[0] - p[0]) + _se(a8[1] - p[1])
                    sad8 += _sad(ref, cur, y + 8 * dy, x + 8 * dx, 8, 8, a8)
                    extra.append((cy + dy, cx + dx, a8))
                if sad8 + lam * bits8 < cost16:
                    done.extend(extra)
                    split[by, bx] = True
                    total[(by, bx)] = bits8
                    continue
            done.extend([(cy + i, cx + j, a16) for i in range(2) for j in range(2)])
            total[(by, bx)] = bits16
    cells = np.zeros((ny, nx, 2), np.int64)
    for y, x, v in done:
        cells[y, x] = v
    pred_img = np.zeros_like(cur)
    for yy in range(h):
        for xx in range(w):
            v = cells[yy // 8, xx // 8]
            pred_img[yy, xx] = _half(ref, 2 * yy + v[0], 2 * xx + v[1])
    return cells, split, sum(total.values()), pred_img


def _frames(seed):
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:37, 0:45]
    f0 = np.rint(128 + 60 * np.sin(xx / 3.0 + seed) * np.cos(yy / 2.5) + rng.normal(0, 3, xx.shape))
    f1 = np.roll(f0, (1, -1), axis=(0, 1)) + np.rint(rng.normal(0, 2, xx.shape))
    f1[0:8, 16:24] = np.roll(f0, (-2, 2), axis=(0, 1))[0:8, 16:24]  # one 8x8 block of macroblock (0, 1) moves apart
    f1[16:24, 8:16] = np.roll(f0, (2, 1), axis=(0, 1))[16:24, 8:16]  # and one of macroblock (1, 0)
    return f0, f1


@pytest.mark.parametrize("seed,lam", [(0, 0.0), (0, 4.0), (0, 80.0), (1, 80.0), (1, 160.0)])
def test_equals_brute_force_on_a_small_frame(seed, lam):
    f0, f1 = _frames(seed)
    sb = split_block_motion(f0, f1, search=3, lam=lam)
    cells, split, bits, pred = _split_reference(f0, f1, 3, lam)
    assert np.array_equal(sb.split, split)
    assert np.array_equal(sb.vectors, cells)
    assert sb.bits == bits
    assert np.allclose(sb.prediction, pred, rtol=0, atol=1e-9)
    if lam <= 4.0:
        assert sb.split.any()  # the moved-apart blocks are worth their bits: the test exercises the split


def test_without_splits_it_is_the_16x16_matcher_plus_flags():
    f0, f1 = _frames(0)
    sb = split_block_motion(f0, f1, search=3, lam=1e9)
    bm = block_motion(f0, f1, search=3)
    assert not sb.split.any()
    assert np.array_equal(sb.prediction, bm.prediction)
    assert sb.bits == vector_bits(bm.vectors) + 4  # one split flag per whole macroblock (2 x 2 here)
    assert np.array_equal(sb.vectors[::2, ::2], bm.vectors)


def test_region_counts_touching_macroblocks_and_bad_lam():
    f0, f1 = _frames(1)
    region = np.zeros(f0.shape, bool)
    region[20:30, 20:30] = True  # macroblock (1, 1) only
    full = split_block_motion(f0, f1, search=3)
    part = split_block_motion(f0, f1, search=3, region=region)
    assert np.array_equal(full.vectors, part.vectors) and 0 < part.bits < full.bits
    with pytest.raises(OptionError, match="lam"):
        split_block_motion(f0, f1, lam=-1.0)
