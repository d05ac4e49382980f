"""The block-matching baseline against a brute-force reference."""

from __future__ import annotations

import numpy as np
import pytest

from hdmesh.video.blockmatch import block_motion, vector_bits


def _half(ref, y2, x2):
    y0, x0 = y2 // 2, x2 // 2
    y1, x1 = y0 + y2 % 2, x0 + x2 % 2
    return 0.25 * (ref[y0, x0] + ref[y0, x1] + ref[y1, x0] + ref[y1, x1])


def _reference(ref, cur, block, search):
    """Plain Python: every displacement of every block, the rules of the module docstring."""
    h, w = cur.shape
    out = np.zeros((-(-h // block), -(-w // block), 2), dtype=np.int64)
    pred = np.zeros_like(cur)
    for by in range(out.shape[0]):
        for bx in range(out.shape[1]):
            y, x = by * block, bx * block
            bh, bw = min(block, h - y), min(block, w - x)
            cands = []
            for dy in range(-search, search + 1):
                for dx in range(-search, search + 1):
                    if y + dy < 0 or x + dx < 0 or y + dy + bh > h or x + dx + bw > w:
                        continue
                    sad = np.abs(cur[y:y + bh, x:x + bw] - ref[y + dy:y + dy + bh, x + dx:x + dx + bw]).sum()
                    cands.append((sad, dy * dy + dx * dx, dy, dx))
            sad, _, dy, dx = min(cands)  # smallest SAD, then shortest, then raster order of (dy, dx)
            vy2, vx2 = 2 * dy, 2 * dx
            best, cy, cx = sad, vy2, vx2
            for ey in (-1, 0, 1):
                for ex in (-1, 0, 1):
                    ty, tx = cy + ey, cx + ex
                    if (ey, ex) == (0, 0) or 2 * y + ty < 0 or 2 * (y + bh - 1) + ty > 2 * (h - 1) \
                            or 2 * x + tx < 0 or 2 * (x + bw - 1) + tx > 2 * (w - 1):
                        continue
                    s = sum(abs(cur[y + i, x + j] - _half(ref, 2 * (y + i) + ty, 2 * (x + j) + tx))
                            for i in range(bh) for j in range(bw))
                    if s < best:
                        best, vy2, vx2 = s, ty, tx
            out[by, bx] = vy2, vx2
            for i in range(bh):
                for j in range(bw):
                    pred[y + i, x + j] = _half(ref, 2 * (y + i) + vy2, 2 * (x + j) + vx2)
    return out, pred


@pytest.mark.parametrize("seed", [0, 1])
def test_equals_brute_force_on_a_small_frame(seed):
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:37, 0:45]
    f0 = np.rint(128 + 60 * np.sin(xx / 4.0 + seed) * np.cos(yy / 5.0) + rng.normal(0, 4, xx.shape))
    f1 = np.roll(f0, (2, -1), axis=(0, 1)) + np.rint(rng.normal(0, 2, xx.shape))
    f1[:8, :8] = 128.0  # a flat block: many equal SADs, the tie rule decides
    bm = block_motion(f0, f1, block=8, search=3)
    ref_v, ref_p = _reference(f0, f1, 8, 3)
    assert np.array_equal(bm.vectors, ref_v)
    assert np.allclose(bm.prediction, ref_p, rtol=0, atol=1e-9)
    assert bm.bits == vector_bits(ref_v)


def test_translation_is_found_and_predicted_exactly():
    yy, xx = np.mgrid[0:64, 0:80]
    f0 = 128 + 80 * np.sin(xx / 6.0) * np.cos(yy / 4.0)
    f1 = np.zeros_like(f0)
    f1[3:, :-2] = f0[:-3, 2:]  # content moves 3 down, 2 left
    bm = block_motion(f0, f1, search=6)
    inner = bm.vectors[1:-1, 1:-1]
    assert np.all(inner[..., 0] == -6) and np.all(inner[..., 1] == 4)
    assert np.allclose(bm.prediction[16:48, 16:64], f1[16:48, 16:64])


def test_vector_bits_median_prediction():
    v = np.zeros((2, 2, 2), dtype=np.int64)
    v[0, 0] = (2, 0)
    # (0, 0): predicted (0, 0), diff (2, 0): se(2) is code 3, 5 bits, se(0) 1 bit; (0, 1): predicted by
    # its left (2, 0), diff (-2, 0): code 4, 5 bits + 1; row 1: median of (0, 0), (2, 0), (0, 0) is 0: 1 + 1 each
    assert vector_bits(v) == (5 + 1) + (5 + 1) + 2 + 2


def test_frames_of_different_shapes_are_refused():
    with pytest.raises(ValueError):
        block_motion(np.zeros((16, 16)), np.zeros((16, 17)))


def test_bits_count_only_the_blocks_touching_the_region():
    yy, xx = np.mgrid[0:64, 0:64]
    f0 = 128 + 80 * np.sin(xx / 6.0) * np.cos(yy / 4.0)
    f1 = np.roll(f0, (1, 1), axis=(0, 1))
    region = np.zeros((64, 64), bool)
    region[20:30, 20:30] = True  # touches blocks (1, 1) only
    full = block_motion(f0, f1)
    part = block_motion(f0, f1, region=region)
    assert np.array_equal(full.vectors, part.vectors)
    blocks = np.zeros((4, 4), bool)
    blocks[1, 1] = True
    assert part.bits == vector_bits(full.vectors, blocks) < full.bits
