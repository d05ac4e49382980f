"""Benchmark: hdmesh.delaunay3d against scipy.spatial.Delaunay on uniform random integer points.

Each (method, n) runs in its own subprocess, so its peak resident memory
(``resource.getrusage(...).ru_maxrss``, which sees numba's and Qhull's
allocations, unlike tracemalloc) is its own.  Reported per case:

* ``time_s``: best of ``--repeat`` calls on the same points, after a warm-up
  call on 1000 points (numba compilation / cache loading excluded); ``cpu_s``
  the best process CPU time (steadier than wall time on a shared machine;
  scipy/Qhull and hdmesh are both single-threaded here);
* ``peak_rss_mb``: the process's peak RSS, and ``delta_rss_mb`` = peak minus
  the RSS just before the timed calls (points built, libraries loaded);
* once, ``compile_s``: the first call in a fresh process with an empty numba
  cache (cold JIT compilation of the 3D kernel), and ``first_call_s`` with
  the on-disk cache (what a user sees after the first run);
* ``remove`` (10^5): removing an independent set of vertices (one Luby
  round on the tetrahedra's edges) locally (``hdmesh.kernel.removal3d.remove_vertices``)
  against rebuilding the remaining points from scratch, same process, with a
  check that both give the same mesh (the measurement behind the choice of
  local removal, see docs/kernel3d.md).

Points: ``n`` distinct integer points drawn uniformly in ``[0, 2**16)^3``
(seed 0), int64.  ``tetgen`` (AGPL, never a dependency) is timed too where it
happens to be installed.

Usage::

    .venv/bin/python bench/bench_kernel3d.py            # 10^4, 10^5 (both), 10^6 (hdmesh)
    .venv/bin/python bench/bench_kernel3d.py --quick    # 10^4, 10^5 (< 1 min)
    .venv/bin/python bench/bench_kernel3d.py --json     # machine-readable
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
    return random_points(n, 3, 16)


def _runner(method: str):
    if method == "hdmesh":
        from hdmesh.kernel.api import delaunay3d

        return delaunay3d
    if method == "scipy":
        from scipy.spatial import Delaunay

        return lambda p: Delaunay(p).simplices
    if method == "tetgen":
        import tetgen  # noqa: F401  (optional, AGPL: benchmark only)

        def run(p):
            import numpy as np

            t = tetgen.TetGen(p.astype(np.float64), np.zeros((0, 3), np.int64))
            return t.tetrahedralize()[1]

        return run
    raise SystemExit(f"unknown method {method}")


def _child(method: str, n: int, repeat: int) -> dict:
    if method == "remove":
        return _remove_case(n, repeat)
    run = _runner(method)
    t0 = time.perf_counter()
    run(_points(1000))
    first = time.perf_counter() - t0
    pts = _points(n)
    base = _rss_mb()
    best = cpu = float("inf")
    m = 0
    for _ in range(repeat):
        t0 = time.perf_counter()
        c0 = time.process_time()
        out = run(pts)
        cpu = min(cpu, time.process_time() - c0)
        best = min(best, time.perf_counter() - t0)
        m = len(out)
        del out
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return dict(method=method, n=n, time_s=best, cpu_s=cpu, tets=m, peak_rss_mb=peak, delta_rss_mb=peak - base,
                first_call_s=first)


def _remove_case(n: int, repeat: int) -> dict:
    from hdmesh.kernel.api import delaunay3d
    from hdmesh.kernel.removal3d import remove_vertices

    return dict(remove_vs_rebuild(_points, delaunay3d, remove_vertices, n, repeat, count_key="tets"), cpu_s=float("nan"))


def _run_child(method: str, n: int, repeat: int, env=None) -> dict | None:
    cmd = [sys.executable, __file__, "--child", method, str(n), str(repeat)]
    r = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if r.returncode != 0:
        if method == "tetgen" and "No module named" in r.stderr:
            return None
        raise SystemExit(f"{method} n={n} failed:\n{r.stderr[-2000:]}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def _compile_time() -> float:
    """First call in a fresh process with an empty numba cache: cold compilation."""
    with tempfile.TemporaryDirectory() as d:
        env = dict(os.environ, NUMBA_CACHE_DIR=d)
        code = ("import time,numpy as np;from hdmesh.kernel.api import delaunay3d;"
                "p=np.array([[0,0,0],[1,0,0],[0,1,0],[0,0,1],[1,1,1]]);"
                "t=time.perf_counter();delaunay3d(p);print(time.perf_counter()-t)")
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
        return float(r.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    args = kernel_bench_args(__doc__.split("\n")[0], "10^4 and 10^5 only, one repeat (< 1 min)",
                             "example: .venv/bin/python bench/bench_kernel3d.py --quick").parse_args(argv)
    if args.child:
        method, n, repeat = args.child[0], int(args.child[1]), int(args.child[2])
        print(json.dumps(_child(method, n, repeat)))
        return 0
    repeat = args.repeat or (1 if args.quick else 3)
    cases = [("hdmesh", 10**4), ("scipy", 10**4), ("hdmesh", 10**5), ("scipy", 10**5), ("tetgen", 10**5),
             ("remove", 10**5)]
    if not args.quick:
        cases += [("hdmesh", 10**6)]
    results = {"compile_s": _compile_time(), "cases": []}
    for method, n in cases:
        r = _run_child(method, n, 1 if n >= 10**6 else repeat)
        if r is not None:
            results["cases"].append(r)
    by = {(r["method"], r["n"]): r for r in results["cases"]}
    ratios = {}
    for n in (10**4, 10**5):
        h = by.get(("hdmesh", n))
        for base in ("scipy", "tetgen"):
            b = by.get((base, n))
            if h and b:
                ratios[f"{base}/hdmesh n={n}"] = b["time_s"] / h["time_s"]
                ratios[f"{base}/hdmesh n={n} (cpu)"] = b["cpu_s"] / h["cpu_s"]
    results["ratios"] = ratios
    if args.json:
        print(json.dumps(results, indent=2, sort_keys=True))
        return 0
    print(f"3D Delaunay, uniform random integer points in [0, 2**16)^3; best of {repeat}")
    print(f"numba cold compile (empty cache, first call): {results['compile_s']:.1f} s")
    print(f"{'method':8s} {'n':>8s} {'time_s':>8s} {'cpu_s':>8s} {'tets':>9s} {'peak_MB':>8s} {'delta_MB':>8s} "
          f"{'1st_call_s':>10s}")
    for r in results["cases"]:
        print(f"{r['method']:8s} {r['n']:8d} {r['time_s']:8.3f} {r['cpu_s']:8.3f} {r['tets']:9d} "
              f"{r['peak_rss_mb']:8.0f} {r['delta_rss_mb']:8.0f} {r['first_call_s']:10.2f}")
    rb = by.get(("remove", 10**5))
    if rb:
        print(f"removing {rb['removed']} of 10^5 vertices (independent set): local {rb['time_s']:.3f} s, "
              f"rebuild {rb['rebuild_s']:.3f} s, ratio {rb['rebuild_s'] / rb['time_s']:.2f}x, same mesh: {rb['same']}")
    for k, v in ratios.items():
        print(f"ratio {k}: {v:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
