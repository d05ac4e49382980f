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


def best_of(fn, repeat: int):
    """``(seconds, result)``: the least wall time of ``repeat`` calls of ``fn`` (the machine is shared: the
    minimum is the least disturbed run) and the last call's result."""
    import time

    best, out = float("inf"), None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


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


def remove_vs_rebuild(points, build, remove, n: int, repeat: int, *, count_key: str = "simplices") -> dict:
    """Local removal of an independent set against rebuilding the remaining points, same process.

    ``points(n)`` makes the points, ``build`` is the kernel (2D or 3D), ``remove`` its local removal;
    ``same`` says whether both give the same mesh (canonical arrays equal); the simplex count goes
    under ``count_key``.
    """
    import resource
    import time

    import numpy as np

    from hdmesh.kernel.canonical import canonical_simplices

    small = points(1000)
    s_small = build(small)
    remove(small, s_small, luby_independent_set(s_small, 1000))  # compile / warm up
    pts = points(n)
    simp = build(pts)
    rem = luby_independent_set(simp, n)
    keep = np.setdiff1d(np.arange(n), rem)
    base = rss_mb()
    t_local = t_rebuild = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = remove(pts, simp, rem)
        t_local = min(t_local, time.perf_counter() - t0)
        t0 = time.perf_counter()
        ref = keep[build(pts[keep])]
        t_rebuild = min(t_rebuild, time.perf_counter() - t0)
    same = bool(np.array_equal(canonical_simplices(out), canonical_simplices(ref)))
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return dict(method="remove", n=n, removed=int(len(rem)), time_s=t_local, rebuild_s=t_rebuild, same=same,
                **{count_key: len(out)}, peak_rss_mb=peak, delta_rss_mb=peak - base, first_call_s=0.0)


def kernel_bench_args(description: str, quick_help: str, epilog: str | None = None):
    """The kernel benchmarks' common options: --quick, --repeat, --json and the hidden --child."""
    import argparse

    ap = argparse.ArgumentParser(description=description, formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog=epilog)
    ap.add_argument("--quick", action="store_true", help=quick_help)
    ap.add_argument("--repeat", type=int, default=None, help="timed calls per case (best is kept)")
    ap.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    ap.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    return ap
