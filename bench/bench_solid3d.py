"""Benchmark: the solid mesh of a surface with faces, all levels, against one canonical 3D Delaunay of the
same nodes in the same run, and the inside test (winding number) on many points.

    .venv/bin/python bench/bench_solid3d.py            # the Stanford bunny (35,947 vertices), an icosphere
                                                       # of 40,962 and a bumpy torus of 10^5 (the issue's
                                                       # size); inside test on 10^6 points
    .venv/bin/python bench/bench_solid3d.py --quick    # mannequin (6,743 vertices); 10^5 points, < 1 min

``solid / delaunay`` = ``mesh3d(path, levels=4, quality=False)`` (reading, interior lattice, every level's
Delaunay, inside test, mask, boundary, simplification) over ``delaunay3d(quantize(level-0 nodes))``.
Must: <= 6x; goal: <= 2x.  The inside test: ``Solid.inside`` (libigl's fast winding number, exact sum near
0.5; or the numba exact sum without libigl) on the centroids of random tetrahedra in the bounding box.
Times are the best of ``--repeat`` runs (the machine is shared).
"""

from __future__ import annotations

import argparse
import os
import pathlib
import sys
import tempfile

from _common import best_of

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parent
DATA = pathlib.Path(os.environ.get("HDMESH_SHARED_DATA", ROOT.parent / "shared" / "data"))
sys.path.insert(0, str(ROOT))


def _icosphere_file(subdiv: int) -> pathlib.Path:
    from tests._solids import icosphere, write_off

    v, f = icosphere(subdiv)
    path = pathlib.Path(tempfile.mkdtemp()) / f"icosphere{subdiv}.off"
    return write_off(path, v, f)


def _torus_file(nu: int, nv: int) -> pathlib.Path:
    """A closed bumpy torus of ``nu * nv`` vertices (a smooth surface, no lattice-aligned faces)."""
    import numpy as np

    from tests._solids import write_off

    u, v = np.meshgrid(2 * np.pi * np.arange(nu) / nu, 2 * np.pi * np.arange(nv) / nv, indexing="ij")
    r = 0.35 * (1 + 0.15 * np.sin(5 * u) * np.cos(3 * v))
    pts = np.stack([((1 + r * np.cos(v)) * np.cos(u)).ravel(), ((1 + r * np.cos(v)) * np.sin(u)).ravel(),
                    (r * np.sin(v)).ravel()], axis=1)
    i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    a, b = i * nv + j, ((i + 1) % nu) * nv + j
    c, d = ((i + 1) % nu) * nv + (j + 1) % nv, i * nv + (j + 1) % nv
    faces = np.concatenate([np.stack([a.ravel(), b.ravel(), c.ravel()], 1), np.stack([a.ravel(), c.ravel(), d.ravel()], 1)])
    path = pathlib.Path(tempfile.mkdtemp()) / f"torus{nu * nv}.off"
    return write_off(path, pts, faces)


def case(path, repeat: int, n_queries: int) -> None:
    import numpy as np

    from hdmesh.kernel import delaunay3d
    from hdmesh.kernel.quantization import quantize
    from hdmesh.tetra3d import mesh3d
    from hdmesh.tetra3d.inputs import read_object, solid_for
    from hdmesh.tetra3d.winding import backend

    mesh3d(path, levels=1, quality=False)  # warm the numba caches
    t_solid, h = best_of(lambda: mesh3d(path, levels=4, quality=False), repeat)
    nodes = h.world_points()[h.levels[0].node_ids]
    t_dt, _ = best_of(lambda: delaunay3d(quantize(nodes, 16).points), repeat)
    name = pathlib.Path(path).name
    print(f"{name}: {h.meta['input_points']} vertices + {h.meta['object']['interior_nodes']} lattice -> "
          f"{h.levels[0].n_nodes} nodes, {len(h.levels)} levels: solid {t_solid:.2f} s, one Delaunay "
          f"{t_dt:.2f} s, ratio {t_solid / t_dt:.2f}x (must <= 6x, goal <= 2x)")
    for lv in h.levels:
        i = lv.info
        print(f"    level {lv.level}: {lv.n_nodes} nodes, {len(lv.simplices)} tets, {i['components']} pieces, "
              f"{i['isolated_nodes']} isolated, volume {i['volume']:.5g} (object {h.meta['object']['volume']:.5g})")
    raw, _, prep = read_object(path, None, None, 0, None, "auto")
    q = quantize(raw, 16)
    solid, _ = solid_for(prep, np.asarray(q.points), np.asarray(q.origin), float(np.asarray(q.scale).ravel()[0]))
    rng = np.random.default_rng(7)
    lo, hi = solid.vertices.min(axis=0), solid.vertices.max(axis=0)
    tets = lo + (hi - lo) * rng.random((n_queries, 4, 3))
    cen = tets.mean(axis=1)
    t_in, inside = best_of(lambda: solid.inside(cen), repeat)
    print(f"    inside test ({backend()}): {n_queries} tetrahedra against {len(solid.faces)} faces: {t_in:.2f} s "
          f"({inside.mean():.1%} inside)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args(argv)
    if args.quick:
        case(DATA / "3d" / "meshes" / "mannequin_6743v.off", args.repeat, 10 ** 5)
    else:
        case(DATA / "3d" / "meshes" / "stanford-bunny.obj", args.repeat, 10 ** 6)
        case(_icosphere_file(6), args.repeat, 10 ** 6)
        case(_torus_file(500, 200), args.repeat, 10 ** 6)
    return 0


if __name__ == "__main__":
    sys.exit(main())
