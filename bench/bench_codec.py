"""Compression and speed of the .hdm stream against baselines timed/sized in the same run.

    .venv/bin/python bench/bench_codec.py            every 2D and 3D sample in ../shared/data + speed
    .venv/bin/python bench/bench_codec.py --quick    2 + 2 samples and a smaller speed test (< 1 min)
    .venv/bin/python bench/bench_codec.py --speed-only 2d --nodes 100000   one speed row alone (no shared data)

Per sample (hierarchies built with hdmesh.mesh2d / hdmesh.mesh3d), bits per node:
* hdm: the whole progressive stream (all levels), lean (``metadata=False``), full, and the command line's
  default (``metadata="lean"``: lean plus a provenance record);
  per layer: bits per new node;
* raw: fixed-length coordinates (2D ceil(log2 W) + ceil(log2 H), 3D 3 x quantization bits);
* draco-pc: DracoPy point cloud of the finest level's nodes, lossless (quantization range set to
  the integer box, checked by decoding), single level;
* draco-mesh: DracoPy mesh per level (2D triangles; 3D the boundary triangles of the tetrahedra, so
  Draco does NOT hold the tetrahedra: a lower bound), finest level and the sum over levels;
* zlib / lzma: int32 coordinates + explicit simplices (local ids), finest level and the sum;
* entropy-coder check: the layers' Morton-key gaps coded by the hand-written range coder vs
  zlib-9 / lzma of the same gaps (uint64);
* target (issue 16's size row): the CLI's default stream (all levels) over min(draco-pc, lzma of the
  finest level's sorted Morton gaps as uint64), both of the finest level alone; must <= 1.0.
Speed: a synthetic 10**6-node 2D hierarchy and a 10**5-node 3D one (levels made by removing maximal
independent sets, as the builders do): encode (best of 2; the first call, which also loads the compiled
kernels from numba's cache, as encode_first_s), decode (all levels; best of 2), the same decode with
every level rebuilt from scratch (``hdmesh.codec.levels.rebuild_only``, the previous decoder; best
of 2) and one build of the finest level's mesh with the builders' level_simplices (best of 2);
ratios decode / build; bytes per second.  Every decoded level is checked against the encoder's.
Results are also written to bench/results/codec.json.
"""

from __future__ import annotations

import argparse
import json
import lzma
import math
import os
import pathlib
import sys
import time
import zlib

import numpy as np

from _common import best_of

ROOT = pathlib.Path(__file__).resolve().parents[1]
DATA = pathlib.Path(os.environ.get("HDMESH_SHARED_DATA", ROOT.parent / "shared" / "data"))

SAMPLES_2D = [("davis_blackswan", "2d/davis_blackswan/images/00000.jpg", "2d/davis_blackswan/masks/00000.png"),
              ("davis_car-shadow", "2d/davis_car-shadow/images/00000.jpg", "2d/davis_car-shadow/masks/00000.png"),
              ("akiyo_cif_f000", "2d/akiyo_cif/akiyo_cif_f000.png", None),
              ("foreman_qcif_f000", "2d/foreman_qcif/foreman_qcif_f000.png", None)]
QUICK_2D = ["davis_blackswan", "foreman_qcif_f000"]
QUICK_3D = ["point_clouds/dragon-3000.off", "meshes/cow.obj"]


def samples_3d():
    out = []
    for sub in ("point_clouds", "meshes", "volumes"):
        for p in sorted((DATA / "3d" / sub).glob("*")):
            if p.suffix in (".off", ".obj", ".raw"):
                out.append(f"{sub}/{p.name}")
    return out


# ---------------------------------------------------------------- baselines
def _lossless_draco_pc(q):
    import DracoPy

    bits = max(1, int(q.max()).bit_length())
    pts = q.astype(np.float32)
    if pts.shape[1] == 2:
        pts = np.column_stack([pts, np.zeros(len(pts), np.float32)])
    data = DracoPy.encode(pts, quantization_bits=bits, quantization_range=float(2**bits - 1),
                          quantization_origin=[0.0, 0.0, 0.0], compression_level=10)
    back = np.asarray(DracoPy.decode(data).points)
    assert np.array_equal(np.unique(np.rint(back[:, :q.shape[1]]), axis=0), np.unique(q, axis=0)), "draco lossy"
    return len(data), bits


def _draco_mesh(q, faces):
    import DracoPy

    bits = max(1, int(q.max()).bit_length())
    pts = q.astype(np.float32)
    if pts.shape[1] == 2:
        pts = np.column_stack([pts, np.zeros(len(pts), np.float32)])
    return len(DracoPy.encode(pts, faces=faces.astype(np.uint32), quantization_bits=bits,
                              quantization_range=float(2**bits - 1), quantization_origin=[0.0, 0.0, 0.0],
                              compression_level=10))


def _boundary_faces(tets):
    f = np.concatenate([tets[:, [1, 2, 3]], tets[:, [0, 3, 2]], tets[:, [0, 1, 3]], tets[:, [0, 2, 1]]])
    key = np.sort(f, axis=1)
    _, inv, cnt = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    return f[cnt[inv.reshape(-1)] == 1]


def baselines(h):
    from hdmesh.codec import canonical_hierarchy

    c = canonical_hierarchy(h)
    q = c.points - c.points.min(axis=0)
    n = len(q)
    if h.kind == "2d":
        w = int(h.meta.get("width", q[:, 0].max() + 1))
        hh = int(h.meta.get("height", q[:, 1].max() + 1))
        raw_bits = math.ceil(math.log2(w)) + math.ceil(math.log2(hh))
    else:
        raw_bits = 3 * int(h.params.get("bits", max(1, int(q.max()).bit_length())))
    pc, _ = _lossless_draco_pc(q)
    mesh_sizes, z_sizes, x_sizes = [], [], []
    for lv in c.levels:
        local = lv.local_simplices().astype(np.int64)
        faces = local if h.kind == "2d" else _boundary_faces(local)
        mesh_sizes.append(_draco_mesh(q[lv.node_ids], faces) if len(faces) else None)
        blob = q[lv.node_ids].astype(np.int32).tobytes() + local.astype(np.int32).tobytes()
        z_sizes.append(len(zlib.compress(blob, 9)))
        x_sizes.append(len(lzma.compress(blob, preset=9)))
    per = lambda b: round(8 * b / n, 3)  # noqa: E731
    return {
        "raw": raw_bits,
        "draco_pc": per(pc),
        "draco_mesh_finest": per(mesh_sizes[0]) if mesh_sizes[0] else None,
        "draco_mesh_sum": per(sum(s for s in mesh_sizes if s)) if all(mesh_sizes) else None,
        "zlib_conn_finest": per(z_sizes[0]), "zlib_conn_sum": per(sum(z_sizes)),
        "lzma_conn_finest": per(x_sizes[0]), "lzma_conn_sum": per(sum(x_sizes)),
    }


def coder_check(h):
    """The same residuals (Morton-key gaps of each layer's new nodes) through three entropy coders."""
    from hdmesh.codec import canonical_hierarchy
    from hdmesh.codec.coders.points import box_bits, encode_point_set, morton_keys
    from hdmesh.codec.rangecoder import RangeEncoder

    c = canonical_hierarchy(h)
    q = c.points - c.points.min(axis=0)
    bits = box_bits(q.max(axis=0))
    ours = zl = lz = 0
    prev = 0
    for lv in c.levels[::-1]:
        new = q[prev:lv.n_nodes]
        prev = lv.n_nodes
        keys = np.sort(morton_keys(new, bits))
        gaps = (np.diff(keys, prepend=np.int64(-1)) - 1).astype(np.uint64)
        enc = RangeEncoder()
        encode_point_set(enc, new, bits)
        ours += len(enc.finish())
        zl += len(zlib.compress(gaps.tobytes(), 9))
        lz += len(lzma.compress(gaps.tobytes(), preset=9))
    n = len(q)
    # the single-level reference: lzma of the finest level's sorted Morton gaps alone
    keys = np.sort(morton_keys(q, bits))
    gaps = (np.diff(keys, prepend=np.int64(-1)) - 1).astype(np.uint64)
    finest = len(lzma.compress(gaps.tobytes(), preset=9))
    return {"rangecoder": round(8 * ours / n, 3), "zlib": round(8 * zl / n, 3), "lzma": round(8 * lz / n, 3),
            "lzma_gaps_finest": round(8 * finest / n, 3)}


def stream_numbers(h):
    from hdmesh.codec import decode, encode, read_info

    t = time.perf_counter()
    lean = encode(h, metadata=False)
    t_enc = time.perf_counter() - t
    full = encode(h)
    cli = encode(h, metadata="lean")  # what `hdmesh encode` writes by default
    t = time.perf_counter()
    decode(lean)
    t_dec = time.perf_counter() - t
    info = read_info(lean)
    n = len(h.points)
    return {"hdm_lean": round(8 * len(lean) / n, 3), "hdm_full": round(8 * len(full) / n, 3),
            "hdm_cli_default": round(8 * len(cli) / n, 3),
            "hdm_layers_only": round(8 * sum(r["layer_bytes"] for r in info["layers"]) / n, 3),
            "layers_bits_per_new_node": [r["bits_per_new_node"] for r in info["layers"]],
            "layer_modes": _modes(lean), "bytes": len(lean), "encode_s": round(t_enc, 3),
            "decode_s": round(t_dec, 3)}


def _modes(data):
    from hdmesh.codec.format import parse_stream
    from hdmesh.codec.syntax import MODE_NAMES

    return [MODE_NAMES[p[0]] for p in parse_stream(data).layers][::-1]  # finest first


# ---------------------------------------------------------------- speed
def _independent_set(simplices, n, candidates, rng):
    """A maximal independent set of ``candidates`` in the edge graph of ``simplices``, greedy in a
    random order (the builders remove independent sets; the decoder's local removals rely on it)."""
    from scipy.sparse import coo_matrix

    from hdmesh.geometry.independent import greedy_independent

    s = np.asarray(simplices, dtype=np.int64)
    k = s.shape[1]
    e = np.concatenate([s[:, [i, j]] for i in range(k) for j in range(i + 1, k)])
    g = coo_matrix((np.ones(2 * len(e), np.int8), (np.concatenate([e[:, 0], e[:, 1]]),
                                                   np.concatenate([e[:, 1], e[:, 0]]))), shape=(n, n)).tocsr()

    order = rng.permutation(np.asarray(candidates, dtype=np.int64))
    return np.sort(greedy_independent(order, np.ones(n, np.bool_), g.indptr.astype(np.int64), g.indices.astype(np.int64),
                                      np.zeros(n, np.bool_)))


def speed_2d(n_target):
    """A jittered-grid object with one square loop; nested levels: a maximal independent set of the
    interior nodes (random greedy order) and, at the first 3 steps, of the non-corner border nodes."""
    from hdmesh.codec import decode, encode
    from hdmesh.image2d.hierarchy import level_simplices
    from hdmesh.mesh import Frame, Hierarchy, Level

    rng = np.random.default_rng(1)
    g = int(math.isqrt(n_target))
    x, y = np.meshgrid(np.arange(g), np.arange(g), indexing="ij")
    border = (x == 0) | (y == 0) | (x == g - 1) | (y == g - 1)
    p = np.column_stack([x.ravel() * 4, y.ravel() * 4])
    p[~border.ravel()] += rng.integers(-1, 2, size=(int((~border).sum()), 2))
    bidx = np.flatnonzero(border.ravel())
    bx, by = p[bidx, 0], p[bidx, 1]
    ang = np.arctan2(by - by.mean(), bx - bx.mean())
    loop = bidx[np.argsort(ang)]
    corners = set(np.flatnonzero(((x == 0) | (x == g - 1)) & ((y == 0) | (y == g - 1))).ravel().tolist())
    ids = np.arange(len(p))
    levels, loops = [], [loop]
    t_build = None
    for k in range(6):
        t = time.perf_counter()
        simp = level_simplices(p, ids, loops)
        if k == 0:
            t_build = time.perf_counter() - t
        levels.append(Level(k, ids, simp, np.isin(ids, loops[0]), tuple(loops), {}))
        lp = loops[0]
        cand = ids[~np.isin(ids, lp)]
        if k < 3:
            cand = np.concatenate([cand, [v for v in lp.tolist() if v not in corners]])
        gone = _independent_set(simp, len(p), cand, rng)
        loops = [lp[~np.isin(lp, gone)]]
        ids = np.setdiff1d(ids, gone)
    h = Hierarchy("2d", p, levels, Frame.identity(2))
    lv0 = levels[0]
    return _time_codec(h, t_build, encode, decode, lambda: level_simplices(p, lv0.node_ids, lv0.loops))


def speed_3d(n_target):
    from hdmesh.codec import decode, encode
    from hdmesh.codec.layers import tets_boundary
    from hdmesh.mesh import Frame, Hierarchy, Level
    from hdmesh.tetra3d import level_simplices

    rng = np.random.default_rng(2)
    # points on a sphere shell (a surface, like the point clouds) in a 16-bit frame
    v = rng.normal(size=(int(n_target * 1.02), 3))
    v /= np.linalg.norm(v, axis=1)[:, None]
    r = 30000 + rng.integers(-300, 300, size=len(v))
    p = np.unique(np.rint(v * r[:, None]).astype(np.int64) + 32768, axis=0)[:n_target]
    p = p[rng.permutation(len(p))]
    ids = np.arange(len(p))
    info = {"alpha": {"mode": "hull"}}
    levels, t_build = [], None
    for k in range(4):
        t = time.perf_counter()
        simp = level_simplices(p, ids, info)
        if k == 0:
            t_build = time.perf_counter() - t
        levels.append(Level(k, ids, simp, tets_boundary(ids, simp), (), info))
        ids = np.setdiff1d(ids, _independent_set(simp, len(p), ids, rng))  # hull alpha: simp = full Delaunay
    h = Hierarchy("3d", p, levels, Frame(np.zeros(3), 1.0 / 32768))
    lv0 = levels[0]
    return _time_codec(h, t_build, encode, decode, lambda: level_simplices(p, lv0.node_ids, info))


def speed_small():
    """The issue's "2,000-node object" rows: the demo's own samples (a 2D object plane with 2,000
    nodes, a 3D volume of about 2,000), the command line's stream; build = one level_simplices of the
    finest level, timed in the same run (best of 5: these take milliseconds)."""
    import hdmesh
    from hdmesh.codec import decode, encode
    from hdmesh.image2d.hierarchy import level_simplices as ls2
    from hdmesh.io.samples import bumpy_torus_volume, coins_vop
    from hdmesh.tetra3d import level_simplices as ls3

    img, mask = coins_vop()
    rows = {}
    for name, h, build in (
            ("2d", hdmesh.mesh2d(img, mask=mask, nodes=2000), lambda h: ls2(h.points, h.levels[0].node_ids,
                                                                            h.levels[0].loops)),
            ("3d", hdmesh.mesh3d(bumpy_torus_volume(), volume_target=2000),
             lambda h: ls3(h.points, h.levels[0].node_ids, h.levels[0].info))):
        data = encode(h, metadata="lean")
        t_build = best_of(lambda: build(h), 5)[0]
        t_dec = best_of(lambda: decode(data), 5)[0]
        t_enc = best_of(lambda: encode(h, metadata="lean"), 2)[0]
        rows[name] = {"nodes": len(h.points), "levels": h.n_levels, "bytes": len(data),
                      "build_finest_s": round(t_build, 4), "decode_s": round(t_dec, 4), "encode_s": round(t_enc, 3),
                      "decode_over_build": round(t_dec / t_build, 1), "encode_over_build": round(t_enc / t_build, 1)}
    return rows


def _time_codec(h, t_build, encode, decode, rebuild_finest=None):
    from hdmesh.codec import canonical_hierarchy, decode_stream
    from hdmesh.codec.levels import rebuild_only

    # encode best of 2, as decode and build below: the first call in a process also loads the compiled code of
    # every kernel it calls from numba's cache (reported apart as encode_first_s)
    t_enc = float("inf")
    for k in range(2):
        t = time.perf_counter()
        data = encode(h, metadata=False)
        t_enc = min(t_enc, time.perf_counter() - t)
        if k == 0:
            t_enc_first = t_enc
    t_dec = t_old = float("inf")
    for _ in range(2):  # best of 2 (shared machine), as for the build below
        t = time.perf_counter()
        g = decode(data)
        t_dec = min(t_dec, time.perf_counter() - t)
        with rebuild_only():  # the reference path: every level rebuilt from scratch
            t = time.perf_counter()
            g_old = decode(data)
            t_old = min(t_old, time.perf_counter() - t)
        if rebuild_finest is not None:
            t = time.perf_counter()
            rebuild_finest()
            t_build = min(t_build, time.perf_counter() - t)
    sources = decode_stream(data).level_sources
    c = canonical_hierarchy(h)
    for a, b, r in zip(g.levels, c.levels, g_old.levels):  # exactness: the encoder's meshes, both paths
        assert np.array_equal(a.simplices, b.simplices) and np.array_equal(a.simplices, r.simplices)
    return {"nodes": len(h.points), "levels": h.n_levels, "level_nodes": [len(lv.node_ids) for lv in h.levels],
            "bytes": len(data), "bits_per_node": round(8 * len(data) / len(h.points), 3),
            "level_sources_coarsest_first": list(sources),
            "encode_s": round(t_enc, 3), "encode_first_s": round(t_enc_first, 3),
            "decode_all_levels_s": round(t_dec, 3),
            "decode_rebuild_every_level_s": round(t_old, 3),
            "build_finest_s": round(t_build, 3), "decode_over_build": round(t_dec / t_build, 2),
            "encode_over_build": round(t_enc / t_build, 2),
            "rebuild_decode_over_build": round(t_old / t_build, 2),
            "encode_MB_per_s": round(len(data) / t_enc / 1e6, 3), "decode_MB_per_s": round(len(data) / t_dec / 1e6, 3),
            "decode_Mnodes_per_s": round(len(h.points) / t_dec / 1e6, 3)}


# ---------------------------------------------------------------- main
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="2 + 2 samples, smaller speed test (< 1 min)")
    ap.add_argument("--no-speed", action="store_true", help="skip the speed test")
    ap.add_argument("--only", action="append", default=None, metavar="TEXT",
                    help="only samples whose name contains TEXT (repeatable); 'none' for the speed test alone")
    ap.add_argument("--speed-only", choices=("2d", "3d"), default=None,
                    help="only this speed row (synthetic hierarchy: no shared data needed), e.g. --speed-only 2d")
    ap.add_argument("--nodes", type=int, default=None, help="nodes of the --speed-only hierarchy (default 10**5)")
    args = ap.parse_args(argv)
    if args.speed_only:
        r = (speed_2d if args.speed_only == "2d" else speed_3d)(args.nodes or 100_000)
        print(f"{args.speed_only}: {r['nodes']} nodes, {r['levels']} levels, {r['bytes']} bytes: encode {r['encode_s']} s "
              f"= {r['encode_over_build']}x build (first call {r['encode_first_s']} s), decode all levels {r['decode_all_levels_s']} s = "
              f"{r['decode_over_build']}x build (build finest {r['build_finest_s']} s)")
        return 0
    if not (DATA / "README.md").is_file():
        print(f"bench_codec: shared data not found at {DATA}", file=sys.stderr)
        return 1
    import hdmesh

    results = {"samples": [], "speed": {}}
    rows2 = [s for s in SAMPLES_2D if not args.quick or s[0] in QUICK_2D]
    rows3 = [s for s in samples_3d() if not args.quick or s in QUICK_3D]
    if args.only:
        rows2 = [s for s in rows2 if any(t in s[0] for t in args.only)]
        rows3 = [s for s in rows3 if any(t in s for t in args.only)]
    hdr = (f"{'sample':<34} {'nodes':>6} {'lv':>2} {'hdm':>7} {'full':>7} {'raw':>5} {'draco-pc':>8} "
           f"{'dr-mesh0':>8} {'dr-meshΣ':>8} {'lzma0':>7} {'lzmaΣ':>7}  {'rc/zlib/lzma(gaps)':>20}")
    print("bits per node (hdm = all levels, lean; draco-pc = finest level only)")
    print(hdr)
    for kind, items in (("2d", rows2), ("3d", rows3)):
        for item in items:
            t = time.perf_counter()
            try:
                if kind == "2d":
                    name, img, mask = item
                    h = hdmesh.mesh2d(DATA / img, mask=(DATA / mask) if mask else None, nodes=2000)
                else:
                    name = item
                    kw = {"volume_target": 3000} if item.endswith(".raw") else {}
                    h = hdmesh.mesh3d(DATA / "3d" / item, **kw)
            except Exception as exc:  # a builder failing on one sample must not hide the others
                print(f"{item!s:<34} build failed: {type(exc).__name__}: {exc}")
                results["samples"].append({"sample": str(item), "error": f"{type(exc).__name__}: {exc}"})
                continue
            t_build = time.perf_counter() - t
            row = {"sample": name, "kind": kind, "nodes": len(h.points), "levels": h.n_levels,
                   "build_s": round(t_build, 2)}
            row.update(stream_numbers(h))
            row.update(baselines(h))
            row["coder_check"] = coder_check(h)
            # the size target (issue 16): the CLI's default stream, all levels, against the better of
            # Draco and lzma of the sorted Morton gaps, both of the finest level alone (must <= 1.0)
            row["target_ref"] = min(row["draco_pc"], row["coder_check"]["lzma_gaps_finest"])
            row["target_ratio"] = round(row["hdm_cli_default"] / row["target_ref"], 4)
            results["samples"].append(row)
            cc = row["coder_check"]
            fmt = lambda v: f"{v:8.2f}" if v is not None else f"{'-':>8}"  # noqa: E731
            print(f"{name[:34]:<34} {row['nodes']:>6} {row['levels']:>2} {row['hdm_lean']:7.2f} {row['hdm_full']:7.2f} "
                  f"{row['raw']:>5} {row['draco_pc']:8.2f} {fmt(row['draco_mesh_finest'])} "
                  f"{fmt(row['draco_mesh_sum'])} {row['lzma_conn_finest']:7.2f} {row['lzma_conn_sum']:7.2f}  "
                  f"{cc['rangecoder']:6.2f}/{cc['zlib']:6.2f}/{cc['lzma']:6.2f}", flush=True)
            print(f"{'':<34} layers (finest first) bits/new node: {row['layers_bits_per_new_node']} "
                  f"modes {row['layer_modes']}", flush=True)
            print(f"{'':<34} target: CLI default {row['hdm_cli_default']:.2f} / min(draco-pc, lzma gaps finest "
                  f"{cc['lzma_gaps_finest']:.2f}) = {row['target_ratio']:.3f} (must <= 1.0)", flush=True)
    ok = [r for r in results["samples"] if "error" not in r]
    for kind in ("2d", "3d"):
        rs = [r for r in ok if r["kind"] == kind]
        if rs:
            tot = lambda key: sum(r[key] * r["nodes"] for r in rs) / sum(r["nodes"] for r in rs)  # noqa: E731
            print(f"{kind} node-weighted means: hdm {tot('hdm_lean'):.2f} (CLI default {tot('hdm_cli_default'):.2f}), "
                  f"draco-pc {tot('draco_pc'):.2f}, "
                  f"lzma+connectivity (finest) {tot('lzma_conn_finest'):.2f}, raw {tot('raw'):.2f}; "
                  f"hdm < draco-pc on {sum(r['hdm_lean'] < r['draco_pc'] for r in rs)}/{len(rs)}; "
                  f"size target met (CLI default <= min(draco-pc, lzma gaps finest)) on "
                  f"{sum(r['target_ratio'] <= 1.0 for r in rs)}/{len(rs)}, worst {max(r['target_ratio'] for r in rs):.3f}")
    if not args.no_speed:
        n2, n3 = (200_000, 20_000) if args.quick else (1_000_000, 100_000)
        print("\nspeed (synthetic hierarchies; build = one level_simplices of the finest level)")
        for name, fn, n in (("2d", speed_2d, n2), ("3d", speed_3d, n3)):
            r = fn(n)
            results["speed"][name] = r
            print(f"{name}: {r['nodes']} nodes, {r['levels']} levels, {r['bytes']} bytes ({r['bits_per_node']} bits/node): "
                  f"encode {r['encode_s']} s ({r['encode_MB_per_s']} MB/s), decode all levels {r['decode_all_levels_s']} s "
                  f"({r['decode_MB_per_s']} MB/s, {r['decode_Mnodes_per_s']} Mnodes/s), build finest {r['build_finest_s']} s "
                  f"-> decode/build {r['decode_over_build']}x (goal 2x, must 5x); rebuilding every level instead: "
                  f"{r['decode_rebuild_every_level_s']} s = {r['rebuild_decode_over_build']}x; levels "
                  f"{r['level_sources_coarsest_first']}", flush=True)
        small = speed_small()
        results["speed"]["small_objects"] = small
        for name, r in small.items():
            print(f"{name} object ({r['nodes']} nodes, {r['levels']} levels, CLI stream {r['bytes']} bytes): "
                  f"build finest {r['build_finest_s']} s, decode {r['decode_s']} s = {r['decode_over_build']}x "
                  f"(must 3x, goal 1.5x), encode {r['encode_s']} s = {r['encode_over_build']}x (must 4x)", flush=True)
    out = ROOT / "bench" / "results"
    out.mkdir(parents=True, exist_ok=True)
    name = "codec_quick.json" if args.quick else ("codec_part.json" if args.only else "codec.json")
    (out / name).write_text(json.dumps(results, indent=2, sort_keys=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
