"""Benchmark: what the ParaView-ready level files cost (issue 13, item 3).

In one run, on one 2D and one 3D hierarchy: the time and the bytes of ``write_level_files`` (every
``level_<k>.vtu`` with point data ``coarsest_level``, cell quality and field data, plus ``levels.pvd``)
against the bare files hdmesh wrote before (points, cells, ``node_id``, ``is_boundary``: meshio's VTU
writer alone), timed the same way in the same process; the ratios are what to read.

Usage::

    .venv/bin/python bench/bench_outputs.py            # 2D ~35k triangles, 3D ~125k tetrahedra at level 0
    .venv/bin/python bench/bench_outputs.py --quick    # small sizes
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time


def _bare(folder, h) -> None:
    """The level files before issue 13: meshio's VTU of points, cells, node_id and is_boundary."""
    import meshio

    from hdmesh.io.interop import meshio_mesh

    for k, lv in enumerate(h.levels):
        m = h.mesh(k)
        mesh = meshio_mesh(m.points, m.simplices, {"node_id": m.node_ids, "is_boundary": m.is_boundary})
        meshio.vtu.write(os.path.join(folder, f"bare_{k}.vtu"), mesh, binary=True, compression="zlib")


def _timed(write, h, repeat: int):
    best, size = float("inf"), 0
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as d:
            t = time.perf_counter()
            write(d, h)
            best = min(best, time.perf_counter() - t)
            size = sum(os.path.getsize(os.path.join(d, f)) for f in os.listdir(d))
    return best, size


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small sizes")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    import numpy as np

    import hdmesh
    from hdmesh.io.outputs import write_level_files

    side, nodes, n3 = (160, 1500, 2000) if args.quick else (512, 20000, 20000)
    yy, xx = np.mgrid[0:side, 0:side]
    image = (128 + 60 * np.sin(xx / 7.0) * np.cos(yy / 5.0)).astype(np.uint8)
    cases = {"2d": hdmesh.mesh2d(image, mask=(xx - side / 2) ** 2 + (yy - side / 2) ** 2 < (0.45 * side) ** 2,
                                 nodes=nodes, levels=4),
             "3d": hdmesh.mesh3d(np.random.default_rng(1).random((n3, 3)), levels=4, quality=False)}
    print(f"{'case':5} {'simplices@0':>12} {'bare s':>8} {'new s':>8} {'ratio':>6} {'bare MB':>8} {'new MB':>8} "
          f"{'ratio':>6}")
    for name, h in cases.items():
        _timed(write_level_files, h, 1)  # compile / warm up the quality kernels
        tb, sb = _timed(_bare, h, args.repeat)
        tn, sn = _timed(write_level_files, h, args.repeat)
        print(f"{name:5} {len(h.levels[0].simplices):12d} {tb:8.3f} {tn:8.3f} {tn / tb:6.2f} {sb / 2**20:8.2f} "
              f"{sn / 2**20:8.2f} {sn / sb:6.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
