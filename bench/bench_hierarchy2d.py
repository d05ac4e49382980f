"""Benchmark: a 2D hierarchy on 10^6 nodes against ONE canonical Delaunay of the same nodes.

    .venv/bin/python bench/bench_hierarchy2d.py            # 10^6 nodes (a few minutes on 2 cores)
    .venv/bin/python bench/bench_hierarchy2d.py --quick    # 10^5 nodes, < 1 min
    .venv/bin/python bench/bench_hierarchy2d.py --paper    # the paper-sized case, CLI start-up included
    .venv/bin/python bench/bench_hierarchy2d.py --repeat 3 --no-paper   # also the best of 3 interleaved runs

The node set: a large synthetic object (a blob with holes, generated) with a
smooth texture, ``mesh2d(..., nodes=N, spacing=1.3)``: dense nodes at salient
pixels, every boundary lattice point kept as a candidate.  Printed, all timed
in this run:

* node selection (SUSAN, gradient, contours, spaced selection);
* level 0 (the CDT of all nodes with the contours, as ``mesh2d`` builds it: ``level0_simplices``;
  also timed through the public ``level_simplices``) and every coarser level
  (choosing the removed set + the rebuild by ``level_simplices``);
* the baseline: one ``hdmesh.delaunay2d`` of the same N points;
* ratio = (level 0 + all coarser levels) / baseline (issue: must <= 5, goal <= 2);
* the whole ``mesh2d`` call (node selection + level 0 + levels) / baseline (issue 16: must <= 4, goal <= 2.5);
* with ``--repeat R``: the whole call and the baseline R times each, interleaved, and the ratio of the
  best of each (the machine is shared; the least disturbed run is the one to compare);
* peak RSS of the process.

The same file runs on an older tree (``PYTHONPATH=old/src``), so two trees can be compared with one bench.

Levels are rebuilt from scratch (``level_simplices``), exactly as the stream
decoder does; no local vertex removal.
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import time

import numpy as np


def synthetic(n_nodes: int, seed: int = 0):
    from scipy import ndimage

    side = int(np.sqrt(n_nodes * 2.8 / 0.72)) + 16  # object ~72% of the frame at density ~1/2.6
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[:side, :side]
    c = side / 2
    r = np.hypot(xx - c, yy - c)
    ang = np.arctan2(yy - c, xx - c)
    mask = r < c * (0.92 + 0.06 * np.sin(5 * ang))
    for k in range(6):
        hx, hy = c + 0.5 * c * np.cos(k), c + 0.5 * c * np.sin(k)
        mask &= np.hypot(xx - hx, yy - hy) > 0.05 * c
    small = rng.random((side // 8 + 2, side // 8 + 2))
    tex = ndimage.zoom(ndimage.gaussian_filter(small, 1.0), 8, order=1)[:side, :side]
    tex = (tex - tex.min()) / (np.ptp(tex) + 1e-12)
    img = (tex * 255).astype(np.uint8)
    return img, mask


def _build(img, mask, n_nodes, levels, rebuild):
    from hdmesh.image2d.hierarchy import mesh2d

    stamps = []
    t0 = time.perf_counter()
    h = mesh2d(img, mask=mask, nodes=n_nodes, spacing=1.3, levels=levels, rebuild=rebuild,
               progress=lambda k, lv: stamps.append((k, time.perf_counter(), lv.n_nodes, len(lv.simplices))))
    return h, t0, stamps, time.perf_counter()


def run(n_nodes: int, levels: int | None, repeat: int = 1):
    import hdmesh
    from hdmesh.image2d import hierarchy
    from hdmesh.image2d.hierarchy import level_simplices, mesh2d

    # (older trees have no level0_simplices: their mesh2d builds level 0 with level_simplices)
    level0_simplices = getattr(hierarchy, "level0_simplices",
                               lambda pts, loops: level_simplices(pts, np.arange(len(pts)), loops))

    img, mask = synthetic(n_nodes)
    # warm the numba caches on a small case so compile time is not measured
    mesh2d(img[:200, :200], nodes=500, levels=3)
    mesh2d(img[:200, :200], nodes=500, levels=3, rebuild=True)
    hdmesh.delaunay2d(np.array([[0, 0], [5, 1], [2, 7], [9, 9]]))

    h, t0, stamps, t_end = _build(img, mask, n_nodes, levels, rebuild=False)
    lv0 = h.levels[0]
    # level 0 as mesh2d builds it (its own nodes: level0_simplices), and through the public path (the decoder's)
    t = time.perf_counter()
    s0 = level0_simplices(h.points, lv0.loops)
    t_cdt0 = time.perf_counter() - t
    assert np.array_equal(s0, lv0.simplices)
    t = time.perf_counter()
    s0 = level_simplices(h.points, lv0.node_ids, lv0.loops)
    t_pub0 = time.perf_counter() - t
    assert np.array_equal(s0, lv0.simplices)
    t = time.perf_counter()
    dt = hdmesh.delaunay2d(h.points)
    t_base = time.perf_counter() - t
    t_select = (stamps[0][1] - t0) - t_cdt0
    hr, r0, rstamps, r_end = _build(img, mask, n_nodes, levels, rebuild=True)
    same = all(np.array_equal(a.simplices, b.simplices) for a, b in zip(h.levels, hr.levels))
    print(f"image {img.shape[1]}x{img.shape[0]}, object {int(mask.sum())} px, {len(h.points)} nodes, "
          f"{h.n_levels} levels ({h.meta['stopped']})")
    print(f"{'level':>5} {'nodes':>9} {'triangles':>10} {'local s':>8} {'rebuild s':>9}")
    print(f"{0:>5} {lv0.n_nodes:>9} {len(lv0.simplices):>10} {t_cdt0:8.3f} {t_cdt0:9.3f}   (CDT of all nodes; "
          f"{t_pub0:.3f} s through level_simplices, the decoder's path)")
    for (_, a, _, _), (k, b, n, m), (_, ra, _, _), (_, rb, _, _) in zip(stamps[:-1], stamps[1:], rstamps[:-1],
                                                                         rstamps[1:]):
        print(f"{k:>5} {n:>9} {m:>10} {b - a:8.3f} {rb - ra:9.3f}")
    t_levels = t_cdt0 + (t_end - stamps[0][1])
    t_rlevels = t_cdt0 + (r_end - rstamps[0][1])
    print(f"node selection (SUSAN, gradient, contours, spacing): {t_select:.3f} s")
    print(f"baseline: one hdmesh.delaunay2d of the same {len(h.points)} points: {t_base:.3f} s "
          f"({len(dt)} triangles)")
    print(f"hierarchy, local re-triangulation (level 0 + {h.n_levels - 1} coarser levels): {t_levels:.3f} s  "
          f"-> ratio {t_levels / t_base:.2f}x one Delaunay (must <= 5, goal <= 2)")
    print(f"hierarchy, rebuild every level from scratch:                    {t_rlevels:.3f} s  "
          f"-> ratio {t_rlevels / t_base:.2f}x")
    print(f"local and rebuilt levels identical: {same}")
    print(f"whole mesh2d call (node selection + level 0 + levels, what hdmesh.mesh2d costs): {t_end - t0:.3f} s "
          f"= {(t_end - t0) / t_base:.2f}x one Delaunay (must <= 4, goal <= 2.5)")
    if repeat > 1:
        # the machine is shared: the least disturbed of `repeat` interleaved runs of each
        del hr  # the rebuilt hierarchy's memory
        walls, bases = [t_end - t0], [t_base]
        for _ in range(repeat - 1):
            _, a, _, b = _build(img, mask, n_nodes, levels, rebuild=False)
            walls.append(b - a)
            t = time.perf_counter()
            hdmesh.delaunay2d(h.points)
            bases.append(time.perf_counter() - t)
        print(f"best of {repeat} (interleaved): whole mesh2d call {min(walls):.3f} s, one Delaunay {min(bases):.3f} s "
              f"= {min(walls) / min(bases):.2f}x; per run " + " ".join(f"{w / b:.2f}x" for w, b in zip(walls, bases)))
    print(f"peak RSS: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB")


def paper():
    """The paper-sized case through the CLI, start-up included (numba cache warm after the first run)."""
    import os
    import tempfile

    from hdmesh.io.samples import coins_vop
    from PIL import Image

    image, mask = coins_vop()
    with tempfile.TemporaryDirectory() as d:
        Image.fromarray(image).save(os.path.join(d, "img.png"))
        Image.fromarray((mask * 255).astype(np.uint8)).save(os.path.join(d, "mask.png"))
        cmd = [sys.executable, "-m", "hdmesh", "mesh2d", os.path.join(d, "img.png"), "--mask",
               os.path.join(d, "mask.png"), "-o", os.path.join(d, "out"), "--nodes", "250"]
        subprocess.run(cmd, check=True, capture_output=True)  # warm the caches
        for extra in ([], ["--no-png"]):
            wall, cpu = min(_timed(cmd + extra) for _ in range(3))
            print(f"paper-sized case (coins VOP, 250 nodes){' --no-png' if extra else ''}: "
                  f"whole command {wall:.2f} s wall, {cpu:.2f} s CPU (best of 3; wall > CPU means a busy machine)")
        t = time.perf_counter()
        subprocess.run([sys.executable, "-c", "import hdmesh"], check=True)
        print(f"  of which python + import hdmesh: {time.perf_counter() - t:.2f} s")


def _timed(cmd):
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True)
    wall = time.perf_counter() - t
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="10^5 nodes (< 1 min)")
    ap.add_argument("--paper", action="store_true", help="only the paper-sized CLI timing")
    ap.add_argument("--nodes", type=int, default=None)
    ap.add_argument("--levels", type=int, default=8)
    ap.add_argument("--no-paper", action="store_true", help="skip the paper-sized CLI timing")
    ap.add_argument("--repeat", type=int, default=1,
                    help="also time the whole call and the baseline this many times, interleaved, and print the best")
    args = ap.parse_args(argv)
    if args.paper:
        paper()
        return 0
    n = args.nodes or (100_000 if args.quick else 1_000_000)
    run(n, args.levels, args.repeat)
    if not args.no_paper:
        paper()
    return 0


if __name__ == "__main__":
    sys.exit(main())
