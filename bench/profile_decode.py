"""Where a small object's decode goes: per-function wall time, against one build timed in the same run.

    .venv/bin/python bench/profile_decode.py            the demo's 2D coins VOP (2,000 nodes, 6 levels)
    .venv/bin/python bench/profile_decode.py --3d       the demo's bumpy-torus volume (about 2,000 nodes)
    .venv/bin/python bench/profile_decode.py --cprofile the same decode under cProfile (top 30 by self time)

The stream is the command line's (``metadata="lean"``), as in ``bench_codec.speed_small``.  Each listed
function is wrapped (a perf_counter pair a call: a microsecond or so) and its inclusive time summed per
decode; the table shows the least over the repetitions (this machine is shared: the least is the
repeatable part).  Delete the numba caches (``src/**/__pycache__/*.nbi``, ``*.nbc``) after editing a module
another compiled function calls into: numba does not recompile the caller (docs/stream.md, "Decoding
small objects").
"""

from __future__ import annotations

import argparse
import collections
import importlib
import time

from _common import best_of

D, I, T, L = ("hdmesh.codec.decoder", "hdmesh.kernel.incremental2d", "hdmesh.codec.coders.triangles",
              "hdmesh.codec.layer_nodes")
WRAP_2D = [f"{D}:_decode", f"{D}:_State.base", f"{D}:_State.enhancement", f"{D}:decode_in_triangles",
           f"{T}:_decode_small", f"{I}:IncrementalCDT.add", f"{I}:_continue", f"{I}:IncrementalCDT.level",
           f"{I}:_cut_loops", f"{I}:_cut_level", f"{I}:_fill_canonical", f"{I}:IncrementalCDT.extend_renumbered",
           f"{D}:refine_loops",
           f"{D}:merge_new_nodes", f"{D}:decode_loop_refinement", f"{D}:decode_chains", f"{D}:loop_segments_of",
           f"{D}:Level", f"{D}:parse_stream"]
WRAP_3D = [f"{D}:_decode", f"{D}:_State.base", f"{D}:_State.enhancement", f"{D}:decode_on_faces",
           "hdmesh.codec.coders.faces:_face_slots_of", "hdmesh.codec.coders.faces:_face_points",
           f"{D}:decode_children", f"{D}:decode_kd_mode", "hdmesh.codec.levels:_Incremental3DLevels.level",
           "hdmesh.codec.levels:_Incremental3DLevels.add", f"{D}:tets_boundary", f"{D}:Level"]


def _wrap(spec, acc, cnt):
    modname, attr = spec.split(":")
    owner = importlib.import_module(modname)
    parts = attr.split(".")
    for part in parts[:-1]:
        owner = getattr(owner, part)
    f = getattr(owner, parts[-1])
    key = f"{modname.rsplit('.', 1)[-1]}.{attr}"

    def timed(*a, **kw):
        t = time.perf_counter()
        try:
            return f(*a, **kw)
        finally:
            acc[key] += time.perf_counter() - t
            cnt[key] += 1

    setattr(owner, parts[-1], timed)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--3d", dest="three", action="store_true", help="the 3D sample instead of the 2D one")
    ap.add_argument("--cprofile", action="store_true", help="cProfile instead of the wrapped functions")
    ap.add_argument("--reps", type=int, default=30)
    args = ap.parse_args(argv)

    import hdmesh
    from hdmesh.codec import decode, encode
    from hdmesh.io.samples import bumpy_torus_volume, coins_vop

    if args.three:
        from hdmesh.tetra3d import level_simplices

        h = hdmesh.mesh3d(bumpy_torus_volume(), volume_target=2000)
        build = lambda: level_simplices(h.points, h.levels[0].node_ids, h.levels[0].info)
    else:
        from hdmesh.image2d.hierarchy import level_simplices

        img, mask = coins_vop()
        h = hdmesh.mesh2d(img, mask=mask, nodes=2000)
        build = lambda: level_simplices(h.points, h.levels[0].node_ids, h.levels[0].loops)
    data = encode(h, metadata="lean")
    decode(data)
    build()  # compiled (or loaded from the cache) before timing
    t_build, t_dec = best_of(build, args.reps)[0], best_of(lambda: decode(data), args.reps)[0]
    print(f"{'3d' if args.three else '2d'}: {len(h.points)} nodes, {h.n_levels} levels, {len(data)} bytes; "
          f"build {t_build * 1e3:.2f} ms, decode {t_dec * 1e3:.2f} ms = {t_dec / t_build:.2f}x")
    if args.cprofile:
        import cProfile
        import pstats

        pr = cProfile.Profile()
        pr.enable()
        for _ in range(args.reps):
            decode(data)
        pr.disable()
        pstats.Stats(pr).sort_stats("tottime").print_stats(30)
        return 0
    acc, cnt = collections.defaultdict(float), collections.Counter()
    for spec in (WRAP_3D if args.three else WRAP_2D):
        _wrap(spec, acc, cnt)
    runs = []
    for _ in range(args.reps):
        acc.clear()
        cnt.clear()
        decode(data)
        runs.append((dict(acc), dict(cnt)))
    for key in sorted(runs[0][0], key=lambda k: -min(r[0].get(k, 0.0) for r in runs)):
        least = min(r[0].get(key, 0.0) for r in runs)
        print(f"  {key:52s} {least * 1e3:8.3f} ms  {runs[0][1][key]:3d} calls")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
