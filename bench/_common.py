"""Pieces shared by the benchmarks (each bench_*.py runs as a script, so this imports as ``_common``)."""

from __future__ import annotations

import os


def random_points(n: int, dim: int, bits: int):
    """``n`` distinct uniform random integer points in ``[0, 2**bits)^dim`` (seeded, first-seen order)."""
    import numpy as np

    rng = np.random.default_rng(0)
    p = rng.integers(0, 2**bits, size=(int(n * 1.01) + 10, dim), dtype=np.int64)
    _, idx = np.unique(p, axis=0, return_index=True)
    return np.ascontiguousarray(p[np.sort(idx)][:n])


def rss_mb() -> float:
    """The current resident set size of this process, MiB."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def luby_independent_set(simplices, n: int, seed: int = 0):
    """One Luby round: the vertices whose random priority beats all their neighbours' (2D or 3D)."""
    import numpy as np

    pri = np.random.default_rng(seed).permutation(n)
    k = simplices.shape[1]
    e = np.concatenate([simplices[:, [i, j]] for i in range(k) for j in range(i + 1, k)])
    best = pri.copy()
    np.minimum.at(best, e[:, 0], pri[e[:, 1]])
    np.minimum.at(best, e[:, 1], pri[e[:, 0]])
    return np.flatnonzero(best == pri)
