"""Insertion orders along a 3D Hilbert curve (BRIO rounds of Amenta, Choi and Rote).

The order changes only the running time of the 3D kernel, never its result.
"""

from __future__ import annotations

import numpy as np
from numba import njit


# ---------------------------------------------------------------- ordering
@njit(cache=True)
def _hilbert_keys(Q, bits):
    n = Q.shape[0]
    keys = np.empty(n, np.int64)
    X = np.empty(3, np.int64)
    M = np.int64(1) << (bits - 1)
    for r in range(n):
        X[0] = Q[r, 0]
        X[1] = Q[r, 1]
        X[2] = Q[r, 2]
        # Skilling, "Programming the Hilbert curve" (2004): axes -> transpose
        q = M
        while q > 1:
            p = q - 1
            for i in range(3):
                if X[i] & q:
                    X[0] ^= p
                else:
                    t = (X[0] ^ X[i]) & p
                    X[0] ^= t
                    X[i] ^= t
            q >>= 1
        X[1] ^= X[0]
        X[2] ^= X[1]
        t = np.int64(0)
        q = M
        while q > 1:
            if X[2] & q:
                t ^= q - 1
            q >>= 1
        X[0] ^= t
        X[1] ^= t
        X[2] ^= t
        key = np.int64(0)
        for b in range(bits - 1, -1, -1):
            for i in range(3):
                key = (key << 1) | ((X[i] >> b) & 1)
        keys[r] = key
    return keys


def hilbert_keys(points: np.ndarray) -> np.ndarray:
    """16-bit-per-axis Hilbert keys of nonnegative int64 points (coordinates shifted down to fit)."""
    ext = int(points.max()) + 1 if len(points) else 1
    shift = max(0, ext.bit_length() - 16)
    return _hilbert_keys(points >> shift, 16)


def insertion_order(points: np.ndarray, *, seed: int = 0) -> np.ndarray:
    """BRIO rounds (each half the size of the next), each sorted along a Hilbert curve.

    ``points : ndarray of shape (n, 3), int64`` (nonnegative); returns a
    permutation of ``range(n)``, int64.  Deterministic for a given ``seed``.
    """
    n = points.shape[0]
    rng = np.random.default_rng(seed)
    perm = rng.permutation(n).astype(np.int64)
    keys = hilbert_keys(points)
    bounds = [n]
    while bounds[-1] > 2000:
        bounds.append(bounds[-1] // 8)
    bounds.append(0)
    bounds.reverse()
    parts = []
    for lo, hi in zip(bounds[:-1], bounds[1:]):
        seg = perm[lo:hi]
        parts.append(seg[np.argsort(keys[seg], kind="stable")])
    return np.concatenate(parts) if parts else perm
