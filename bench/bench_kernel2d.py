"""Benchmark: hdmesh.delaunay2d against scipy.spatial.Delaunay on uniform random integer points.

Each (method, n) runs in its own subprocess, so its peak resident memory
(``resource.getrusage(...).ru_maxrss``, which sees numba's and Qhull's
allocations, unlike tracemalloc) is its own.  Reported per case:

* ``time_s``: best of ``--repeat`` calls on the same points, after a warm-up
  call on 1000 points (so numba compilation / cache loading is excluded);
* ``remove`` (10^5 and up): ``hdmesh.kernel.api.remove_vertices`` of an independent
  set (one Luby round, about n/7 vertices) against ``delaunay2d`` of the remaining
  points, timed in the same process, with a check that both give the same mesh;
* ``peak_rss_mb``: the process's peak RSS, and ``delta_rss_mb`` = peak minus
  the RSS just before the timed calls (points already built, libraries loaded);
* once, ``compile_s``: the first call in a fresh process with an empty numba
  cache (cold JIT compilation of the kernel), and the first call with the
  on-disk cache (what a user sees after the first run).

Points: ``n`` distinct integer points drawn uniformly in ``[0, 2**26)^2``
(seed 0), as int64.  ``triangle`` is timed too where it is installed (it is
not a dependency: its licence is non-commercial).

Usage::

    .venv/bin/python bench/bench_kernel2d.py            # 10^4, 10^5, 10^6
    .venv/bin/python bench/bench_kernel2d.py --quick    # 10^4, 10^5 (< 1 min)
    .venv/bin/python bench/bench_kernel2d.py --json     # machine-readable
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
import time

from _common import kernel_bench_args, remove_vs_rebuild
from _common import random_points, rss_mb as _rss_mb


def _points(n: int):
    return random_points(n, 2, 26)


def _child(method: str, n: int, repeat: int) -> dict:
    if method == "hdmesh":
        from hdmesh.kernel.api import delaunay2d as run
    elif method == "hdmesh_cdt":
        from hdmesh.kernel.api import constrained_delaunay2d

        def run(p):
            return constrained_delaunay2d(p, _hull_loop(p))
    elif method == "remove":
        return _remove_case(n, repeat)
    elif method == "scipy":
        from scipy.spatial import Delaunay

        def run(p):
            return Delaunay(p).simplices
    elif method == "triangle":
        import triangle

        def run(p):
            return triangle.triangulate({"vertices": p.astype(float)}, "Q")["triangles"]
    else:
        raise SystemExit(f"unknown method {method}")
    t0 = time.perf_counter()
    run(_points(1000))
    first = time.perf_counter() - t0
    pts = _points(n)
    base = _rss_mb()
    best = float("inf")
    m = 0
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = run(pts)
        best = min(best, time.perf_counter() - t0)
        m = len(out)
        del out
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return dict(method=method, n=n, time_s=best, triangles=m, peak_rss_mb=peak, delta_rss_mb=peak - base, first_call_s=first)


def _remove_case(n: int, repeat: int) -> dict:
    """Local removal of an independent set against rebuilding the remaining points, same process."""
    from hdmesh.kernel.api import delaunay2d, remove_vertices

    return remove_vs_rebuild(_points, delaunay2d, remove_vertices, n, repeat, count_key="triangles")


def _hull_loop(p):
    """The convex hull as a loop of segments (vertices only), for the CDT case."""
    from scipy.spatial import ConvexHull
    import numpy as np

    h = ConvexHull(p).vertices
    return np.stack([h, np.roll(h, -1)], axis=1)


def _run_child(method: str, n: int, repeat: int, env=None) -> dict | None:
    cmd = [sys.executable, __file__, "--child", method, str(n), str(repeat)]
    r = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if r.returncode != 0:
        if "No module named" in r.stderr:
            return None
        raise RuntimeError(f"{method} n={n} failed:\n{r.stderr}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    args = kernel_bench_args(__doc__, "only 10^4 and 10^5 points (< 1 minute)").parse_args(argv)
    if args.child:
        method, n, repeat = args.child
        print(json.dumps(_child(method, int(n), int(repeat))))
        return 0

    sizes = [10**4, 10**5] if args.quick else [10**4, 10**5, 10**6]
    results = []
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        cold = _run_child("hdmesh", 1000, 1, env=env)
        warm = _run_child("hdmesh", 1000, 1, env=env)
    compile_info = dict(cold_compile_s=cold["first_call_s"], cached_first_call_s=warm["first_call_s"])
    for n in sizes:
        repeat = args.repeat or (3 if n <= 10**5 else 1)
        row = {}
        for method in ("hdmesh", "hdmesh_cdt", "scipy", "triangle"):
            if method == "hdmesh_cdt" and n > 10**5 and args.quick:
                continue
            r = _run_child(method, n, repeat)
            if r is not None:
                row[method] = r
                results.append(r)
        if n >= 10**5:
            r = _run_child("remove", n, repeat)
            results.append(r)
        if "scipy" in row:
            row["hdmesh"]["speedup_vs_scipy"] = row["scipy"]["time_s"] / row["hdmesh"]["time_s"]
        if "triangle" in row:
            row["hdmesh"]["ratio_to_triangle"] = row["hdmesh"]["time_s"] / row["triangle"]["time_s"]
    if args.json:
        print(json.dumps(dict(compile=compile_info, results=results), sort_keys=True, indent=1))
        return 0
    print(f"numba: cold compile (first call, empty cache) {compile_info['cold_compile_s']:.1f} s; "
          f"first call with the on-disk cache {compile_info['cached_first_call_s']:.2f} s")
    print(f"{'method':<11} {'n':>8} {'time s':>8} {'peak RSS MB':>12} {'delta MB':>9} {'triangles':>10}  ratio")
    for r in results:
        extra = ""
        if "speedup_vs_scipy" in r:
            extra = f"{r['speedup_vs_scipy']:.1f}x faster than scipy"
        if r["method"] == "remove":
            extra = (f"local removal of {r['removed']} vertices; rebuild of the rest {r['rebuild_s']:.3f} s "
                     f"({r['rebuild_s'] / r['time_s']:.1f}x slower); identical: {r['same']}")
        if "ratio_to_triangle" in r:
            extra += f", {r['ratio_to_triangle']:.2f}x Triangle's time"
        print(f"{r['method']:<11} {r['n']:>8} {r['time_s']:>8.3f} {r['peak_rss_mb']:>12.0f} {r['delta_rss_mb']:>9.0f} {r['triangles']:>10}  {extra}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
