"""Benchmark: the 3D hierarchy (all levels) against one canonical 3D Delaunay of the same points.

    .venv/bin/python bench/bench_hierarchy3d.py            # 10^5 uniform + the bunny's vertices + paper size
    .venv/bin/python bench/bench_hierarchy3d.py --quick    # 2*10^4 uniform + bunny-1000, < 1 min
    .venv/bin/python bench/bench_hierarchy3d.py --million  # also 10^6 uniform points (minutes, ~GBs)

Times are the best of ``--repeat`` runs (default 3): the machine is shared.  ``cpu ratio`` is the same
ratio on process CPU time, which other engineers' jobs disturb less (the build is single-threaded; the
kernel's local removals and the solids' walk use every numba thread, so cpu ratio > ratio there).
``--phases`` adds a per-phase table from one more, instrumented run (the functions of ``PHASES`` wrapped
with timers; "other" is the rest: numpy glue between the phases).

Each case runs in a fresh interpreter (warm numba cache) so that its peak RSS
is its own.  In one process it times ``delaunay3d(quantize(points, 16))``
(the baseline: one build), then ``mesh3d(points, levels=4, quality=False)``
(every level: the kernel's local removal of the independent set, alpha filter,
boundary, IP, selection: what an encoder needs) and ``mesh3d(points, levels=4)`` (plus the Volume / Angle Tests
of every level, as the CLI reports them), and prints both ratios.  Must: <= 6x; goal: <= 2x.  The paper-sized case times the whole
``hdmesh mesh3d cat.off -o DIR`` command (pictures included) as a user runs it.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import resource
import subprocess
import sys
import tempfile
import time

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parent
DATA = pathlib.Path(os.environ.get("HDMESH_SHARED_DATA", ROOT.parent / "shared" / "data"))


def _points(case: str, n: int):
    import numpy as np

    if case == "uniform":
        return np.random.default_rng(12345).random((n, 3))
    from hdmesh.io.models import read_points

    path = {"bunny": DATA / "3d" / "meshes" / "stanford-bunny.obj",
            "bunny-1000": DATA / "3d" / "point_clouds" / "bunny-1000.off"}[case]
    return read_points(path)


#: (phase, [(module, function name), ...]): the functions the per-phase table times (none nests in another)
PHASES = [
    ("kernel: level-0 build", [("hdmesh.tetra3d.hierarchy", "_delaunay3d_with_neighbors")]),
    ("kernel: local removals", [("hdmesh.tetra3d.hierarchy", "_remove_locally")]),
    ("edge table + adjacency", [("hdmesh.geometry.tables3d", "edge_table"),
                                ("hdmesh.geometry.tables3d", "csr_from_sorted_edges"),
                                ("hdmesh.geometry.tables3d", "kept_edge_mask")]),
    ("face neighbours", [("hdmesh.tetra3d.hierarchy", "face_neighbors"),
                         ("hdmesh.geometry.tables3d", "kept_neighbors")]),
    ("alpha value + exact filter", [("hdmesh.tetra3d.hierarchy", "describe_alpha"),
                                    ("hdmesh.tetra3d.hierarchy", "keep_mask")]),
    ("boundary vertices", [("hdmesh.tetra3d.hierarchy", "boundary_vertices")]),
    ("components", [("hdmesh.tetra3d.hierarchy", "face_components")]),
    ("boundary distances", [("hdmesh.tetra3d.hierarchy", "boundary_distances")]),
    ("importance (IP)", [("hdmesh.tetra3d.hierarchy", "importance")]),
    ("independent sets", [("hdmesh.tetra3d.hierarchy", "_greedy_independent")]),
    ("canonical level rows", [("hdmesh.tetra3d.hierarchy", "_canonical")]),
    ("input: quantize + dedup", [("hdmesh.tetra3d.hierarchy", "_quantize"),
                                 ("hdmesh.tetra3d.hierarchy", "_dedup")]),
]
KERNEL_PHASES = ("kernel: level-0 build", "kernel: local removals")


def _instrument(acc: dict):
    """Wrap the PHASES functions so that their time adds up in ``acc``; returns an undo callable."""
    import importlib

    undo = []
    for phase, funcs in PHASES:
        acc.setdefault(phase, 0.0)
        for mod_name, fn_name in funcs:
            mod = importlib.import_module(mod_name)
            inner = getattr(mod, fn_name, None)
            if inner is None:   # an older tree (before/after comparisons): that phase reads 0
                continue

            def timed(*a, _inner=inner, _phase=phase, **kw):
                t = time.perf_counter()
                try:
                    return _inner(*a, **kw)
                finally:
                    acc[_phase] += time.perf_counter() - t

            setattr(mod, fn_name, timed)
            undo.append((mod, fn_name, inner))

    def restore():
        for mod, fn_name, inner in undo:
            setattr(mod, fn_name, inner)

    return restore


def run_case(case: str, n: int, levels: int, repeat: int = 1) -> dict:
    import numpy as np

    from hdmesh import delaunay3d, quantize
    from hdmesh.tetra3d import mesh3d

    pts = _points(case, n)
    # warm-up on a small set so that numba compilation / cache loading is not timed
    mesh3d(np.random.default_rng(0).random((200, 3)), levels=2)
    # the same integer points, in the same order, as mesh3d hands to the kernel (first of each duplicate kept)
    qz = quantize(pts, 16).points
    q = qz[np.sort(np.unique(qz, axis=0, return_index=True)[1])]

    t_build = t_hier = t_q = c_build = c_hier = float("inf")
    for _ in range(repeat):   # best of `repeat`: the machine is shared, the minimum is the least disturbed
        t0, c0 = time.perf_counter(), time.process_time()
        tets = delaunay3d(q)
        t_build, c_build = min(t_build, time.perf_counter() - t0), min(c_build, time.process_time() - c0)
        t0, c0 = time.perf_counter(), time.process_time()
        h = mesh3d(pts, levels=levels, quality=False)
        t_hier, c_hier = min(t_hier, time.perf_counter() - t0), min(c_hier, time.process_time() - c0)
        t0 = time.perf_counter()
        mesh3d(pts, levels=levels)
        t_q = min(t_q, time.perf_counter() - t0)
    # one more, instrumented run for the per-phase table (wrappers cost microseconds per call)
    acc = {}
    restore = _instrument(acc)
    try:
        t0 = time.perf_counter()
        mesh3d(pts, levels=levels, quality=False)
        t_phased = time.perf_counter() - t0
    finally:
        restore()
    acc["other (glue, numpy)"] = t_phased - sum(acc.values())
    return {"case": case, "points": int(len(pts)), "levels": h.n_levels, "tets_level0": int(len(tets)),
            "nodes_per_level": [lv.n_nodes for lv in h.levels], "delaunay_s": t_build, "hierarchy_s": t_hier,
            "ratio": t_hier / t_build, "cpu_ratio": c_hier / c_build, "kernel_builds_s": sum(acc[p] for p in KERNEL_PHASES),
            "phases_s": acc, "phased_run_s": t_phased,
            "with_quality_s": t_q, "ratio_with_quality": t_q / t_build,
            "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def run_command() -> dict:
    cat = DATA / "3d" / "point_clouds" / "cat.off"
    exe = pathlib.Path(sys.executable).with_name("hdmesh")
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [str(exe), "mesh3d", str(cat), "-o", os.path.join(tmp, "cat"), "--alpha", "local"]
        subprocess.run(cmd, check=True, capture_output=True)  # warm numba cache
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        dt = time.perf_counter() - t0
        t0 = time.perf_counter()
        subprocess.run(cmd + ["--no-pictures"], check=True, capture_output=True)
        dt_np = time.perf_counter() - t0
    return {"case": "paper-size command", "command": "hdmesh mesh3d cat.off -o DIR --alpha local",
            "seconds": dt, "seconds_no_pictures": dt_np}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--million", action="store_true")
    ap.add_argument("--levels", type=int, default=4)
    ap.add_argument("--repeat", type=int, default=None, help="best of N runs (default 3, 1 with --quick)")
    ap.add_argument("--phases", action="store_true", help="also print the per-phase table of each case")
    ap.add_argument("--one", nargs=2, metavar=("CASE", "N"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.repeat is None:
        args.repeat = 1 if args.quick else 3
    if args.one:
        print(json.dumps(run_case(args.one[0], int(args.one[1]), args.levels, args.repeat)))
        return 0
    cases = [("uniform", 20000), ("bunny-1000", 0)] if args.quick else [("uniform", 100000), ("bunny", 0)]
    if args.million:
        cases.append(("uniform", 1000000))
    print(f"{'case':<12} {'points':>8} {'levels':>6} {'delaunay s':>10} {'hierarchy s':>11} {'ratio':>6} "
          f"{'cpu ratio':>9} {'+quality s':>10} {'ratio':>6} {'peak RSS MiB':>12}  nodes per level")
    for case, n in cases:
        if case != "uniform" and not DATA.exists():
            print(f"{case:<12} skipped: {DATA} not found")
            continue
        rep = 1 if n >= 10 ** 6 else args.repeat
        out = subprocess.run([sys.executable, __file__, "--one", case, str(n), "--levels", str(args.levels),
                              "--repeat", str(rep)],
                             check=True, capture_output=True, text=True).stdout
        r = json.loads(out.strip().splitlines()[-1])
        verdict = "goal" if r["ratio"] <= 2 else ("ok (<= 6x)" if r["ratio"] <= 6 else "OVER 6x")
        print(f"{case:<12} {r['points']:>8} {r['levels']:>6} {r['delaunay_s']:>10.2f} {r['hierarchy_s']:>11.2f} "
              f"{r['ratio']:>6.2f} {r['cpu_ratio']:>9.2f} {r['with_quality_s']:>10.2f} {r['ratio_with_quality']:>6.2f} "
              f"{r['peak_rss_mib']:>12.0f}  {r['nodes_per_level']}  {verdict}", flush=True)
        k_share = r["kernel_builds_s"] / r["phased_run_s"] * r["hierarchy_s"]
        print(f"{'':<12} of which ~{k_share:.2f} s in the kernel (level-0 build + {r['levels'] - 1} local "
              f"removals) ({k_share / r['delaunay_s']:.2f} builds), "
              f"{(r['hierarchy_s'] - k_share) / r['delaunay_s']:.2f} builds' worth of our own work", flush=True)
        if args.phases:
            print(f"{'':<12} per phase (one instrumented run, {r['phased_run_s']:.2f} s; in builds = / delaunay s):")
            for name, sec in sorted(r["phases_s"].items(), key=lambda kv: -kv[1]):
                print(f"{'':<14}{name:<30} {sec:>7.3f} s {sec / r['delaunay_s']:>6.2f} builds")
    if DATA.exists():
        c = run_command()
        print(f"\n{c['command']}: {c['seconds']:.2f} s whole command (warm numba cache), "
              f"{c['seconds_no_pictures']:.2f} s with --no-pictures")
    return 0


if __name__ == "__main__":
    sys.exit(main())
