"""``hdmesh mesh3d``: the 3D alpha-tetrahedral Delaunay hierarchy of a model, point set or volume."""

from __future__ import annotations

import argparse
import os
import sys

from hdmesh.errors import OptionError

EPILOG = """\
examples:
  hdmesh mesh3d cat.off -o out/cat                          global alpha (the paper), 4 levels
  hdmesh mesh3d cat.off -o out/cat --alpha local --dmax 2   local alpha, Dmax 2, 3, 4.5 (world units)
  hdmesh mesh3d casting.off -o out/cast --levels 6 --dmax 0.002,0.004,0.006,0.008,0.01
  hdmesh mesh3d bunny.obj -o out/bunny --alpha 0            no filtering: the convex hull
  hdmesh mesh3d tooth.raw -o out/tooth --shape 161x94x103 --dtype uint8 --nodes 1500
  hdmesh mesh3d head.nii.gz -o out/head --nodes 3000       NIfTI volume (hdmesh[nifti]): nodes in world mm
  hdmesh mesh3d points.xyz -o out/p --alpha 0.05 --json     fixed alpha radius, JSON summary on stdout

outputs in DIR: summary.json (one row per level: nodes, boundary_nodes, tetrahedra,
volume_test, angle_test, alpha, components, removed_boundary/interior, dmax),
level_<k>.vtu (ParaView; point data node_id, is_boundary), hierarchy.npz,
level_<k>.png (boundary surfaces) and alpha_global_vs_local.png (Fig. 3).
Alpha is a circumradius bound in world units (VTK and Open3D use a radius too;
CGAL uses the squared radius).
"""


def _alpha(text: str):
    if text in ("global", "local"):
        return text
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected 'global', 'local' or a number, got {text!r}") from None
    return v


def _dmax(text: str):
    try:
        vals = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number or a comma-separated list, got {text!r}") from None
    if not vals:
        raise argparse.ArgumentTypeError("empty --dmax")
    return vals[0] if len(vals) == 1 else vals


def register(sub) -> None:
    from hdmesh.cli.options import add_force

    p = sub.add_parser(
        "mesh3d",
        help="3D hierarchical alpha-tetrahedral Delaunay mesh of a model, point set or volume",
        description="Build the fine-to-coarse hierarchy of Delaunay tetrahedral meshes of the paper's "
                    "section 3: canonical 3D Delaunay of the nodes, tetrahedra kept by circumradius <= alpha, "
                    "boundary vertices by solid angles, boundary vertices removed by the distance test "
                    "(Dmax), interior ones by importance IP (eq. 4), independent sets only.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("input", metavar="INPUT",
                   help="OFF/NOFF, PLY, OBJ, STL, XYZ/CSV, .npy points, or a volume (.raw with --shape, .npy 3-D, "
                        "NIfTI .nii/.nii.gz with hdmesh[nifti]: nodes in world mm)")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="output folder (replaced atomically)")
    add_force(p)
    p.add_argument("--bits", type=int, default=16, help="coordinate quantization bits, 1..20 (default 16)")
    p.add_argument("--levels", type=int, default=4, help="number of levels L, level 0 finest (default 4)")
    p.add_argument("--alpha", type=_alpha, default="global", metavar="global|local|VALUE",
                   help="global: mean Delaunay edge length per level (default); local: per region from the "
                        "vertex density; 0: convex hull; VALUE: fixed radius (world units)")
    p.add_argument("--alpha-min", type=float, default=None, help="local alpha lower clamp (default: global alpha)")
    p.add_argument("--alpha-max", type=float, default=None, help="local alpha upper clamp (default: 2x global)")
    p.add_argument("--regions", type=int, default=2, help="local alpha regions per axis (default 2: 8 regions)")
    p.add_argument("--dmax", type=_dmax, default=None, metavar="D|D1,D2,...",
                   help="boundary distance bound of level 1 (grows by --dmax-growth), or one per level; "
                        "world units (default 0.1 x mean boundary edge length)")
    p.add_argument("--dmax-growth", type=float, default=1.5, help="Dmax factor per level (default 1.5)")
    p.add_argument("--independent-in", choices=("delaunay", "mesh"), default="delaunay",
                   help="removed nodes share no edge of the level's full Delaunay tetrahedralization (default; "
                        "removed locally by the kernel) or only of its alpha mesh (a few more per level, rebuilt)")
    p.add_argument("--shape", default=None, metavar="ZxYxX", help="raw volume shape (x fastest)")
    p.add_argument("--dtype", default=None, help="raw volume dtype (default from the name, else uint8)")
    p.add_argument("--nodes", type=int, default=2000, help="volume input: target node count (default 2000)")
    p.add_argument("--iso", type=float, default=None, help="volume input: iso value (default Otsu)")
    p.add_argument("--on-duplicates", choices=("merge", "error"), default="merge",
                   help="points equal after quantization: merge them (reported) or fail (default merge)")
    p.add_argument("--no-pictures", action="store_true", help="skip the PNG pictures")
    p.add_argument("--json", action="store_true", help="print summary.json to stdout instead of the table")
    p.add_argument("--progress", action="store_true", help="progress messages on stderr (default: if a TTY)")
    p.set_defaults(func=run)


def _row(lv, scale):
    from hdmesh.tetra3d.alpha import alpha_values_world

    i = lv.info
    row = {"level": lv.level, "nodes": lv.n_nodes, "boundary_nodes": lv.n_boundary,
           "tetrahedra": int(len(lv.simplices)), "volume_test": i.get("volume_test"),
           "volume_test_min": i.get("volume_test_min"), "angle_test": i.get("angle_test"),
           "angle_test_boundary": i.get("angle_test_boundary"), "alpha": alpha_values_world(i["alpha"], scale),
           "alpha_mode": i["alpha"]["mode"], "components": i["components"], "isolated_nodes": i["isolated_nodes"],
           "volume_histogram": i.get("volume_histogram"), "angle_histogram": i.get("angle_histogram")}
    if lv.level >= 1:
        row.update(removed_boundary=i["removed_boundary"], removed_interior=i["removed_interior"], dmax=i["dmax"])
    return row


def _fmt_alpha(a):
    if a is None:
        return "hull"
    if isinstance(a, list):
        return f"{len(a)} reg {min(a):.3g}..{max(a):.3g}" if a else "-"
    return f"{a:.4g}"


def table(rows) -> str:
    """The terminal table of Tables 3-4 (V, B.V., Volume Test, Angle Test) plus the hierarchy columns."""
    head = f"{'level':>5} {'V':>7} {'B.V.':>7} {'tets':>8} {'Volume':>7} {'Angle':>7} {'AngleB':>7} " \
           f"{'comp':>5} {'rem.B':>6} {'rem.I':>6} {'Dmax':>9}  alpha"
    out = [head, "-" * len(head)]
    for r in rows:
        vt = "-" if r["volume_test"] is None else f"{r['volume_test']:.3f}"
        at = "-" if r["angle_test"] is None else f"{r['angle_test']:.2f}"
        ab = "-" if r["angle_test_boundary"] is None else f"{r['angle_test_boundary']:.2f}"
        out.append(f"{r['level']:>5} {r['nodes']:>7} {r['boundary_nodes']:>7} {r['tetrahedra']:>8} {vt:>7} "
                   f"{at:>7} {ab:>7} {r['components']:>5} {r.get('removed_boundary', '-'):>6} "
                   f"{r.get('removed_interior', '-'):>6} "
                   f"{(format(r['dmax'], '.4g') if 'dmax' in r else '-'):>9}  {_fmt_alpha(r['alpha'])}")
    return "\n".join(out)


def run(args) -> int:
    from hdmesh.io.outputs import atomic_output_dir, json_text, write_hierarchy_files
    from hdmesh.tetra3d import mesh3d

    from hdmesh.cli.progress import Progress, mode

    # one step a level (the library calls progress(message) after each) and one for the pictures
    bar = Progress("hdmesh mesh3d", total=max(args.levels, 1) + (not args.no_pictures), unit="steps",
                   mode=mode(args))

    def progress(msg):
        bar.update(1, note=msg)

    if args.shape is not None:
        from hdmesh.io.models import parse_shape

        shape = parse_shape(args.shape)
    else:
        shape = None
    if args.levels < 1:
        raise OptionError(f"--levels must be >= 1, got {args.levels}")
    h = mesh3d(args.input, bits=args.bits, levels=args.levels, alpha=args.alpha, alpha_min=args.alpha_min,
               alpha_max=args.alpha_max, regions=args.regions, dmax=args.dmax, dmax_growth=args.dmax_growth,
               duplicates=args.on_duplicates, shape=shape, dtype=args.dtype, volume_target=args.nodes,
               iso=args.iso, independent_in=args.independent_in, progress=progress)
    rows = [_row(lv, h.frame.scale) for lv in h.levels]
    summary = {"command": "mesh3d", "input": os.path.basename(args.input), "kind": "3d",
               "params": h.params, "meta": h.meta, "frame": {"origin": h.frame.origin.tolist(),
                                                            "scale": h.frame.scale},
               "levels": rows}
    from hdmesh.tetra3d.hierarchy import alpha_variants

    variants = alpha_variants(h, regions=args.regions, alpha_min=args.alpha_min, alpha_max=args.alpha_max)
    summary["alpha_comparison"] = {name: {k: v[k] for k in ("components", "tetrahedra", "boundary_nodes", "alpha")}
                                   for name, v in variants.items()}
    with atomic_output_dir(args.output, protect=(args.input,), force=args.force) as tmp:
        if not args.no_pictures:
            _pictures(h, variants, tmp)
            progress("pictures written")
        write_hierarchy_files(tmp, h, summary)
    bar.close()
    if h.meta.get("merged_duplicates"):
        print(f"hdmesh mesh3d: note: merged {h.meta['merged_duplicates']} input points that coincide after "
              f"quantization to {args.bits} bits (raise --bits to keep them apart)", file=sys.stderr)
    if h.meta.get("stopped"):
        print(f"hdmesh mesh3d: note: stopped early at {h.meta['stopped']}", file=sys.stderr)
    if args.json:
        print(json_text(summary))
    else:
        print(f"{os.path.basename(args.input)}: {h.meta['nodes']} nodes, {h.n_levels} levels -> {args.output}")
        print(table(rows))
        if "alpha_comparison" in summary:
            c = summary["alpha_comparison"]
            print(f"level 0 components: global alpha {c['global']['components']}, "
                  f"local alpha {c['local']['components']}")
    return 0


def _pictures(h, variants, folder) -> None:
    """Level pictures and the global-vs-local comparison of level 0 (Fig. 3)."""
    from hdmesh.viz.levels3d import render_alpha_comparison, save_level_pictures

    save_level_pictures(h, folder)
    panels = [(f"{name} alpha: {v['tetrahedra']} tets, {v['components']} components", v["simplices"])
              for name, v in variants.items()]
    render_alpha_comparison(h.world_points(), panels, os.path.join(folder, "alpha_global_vs_local.png"))
