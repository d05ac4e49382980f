"""``hdmesh mesh3d``: the 3D alpha-tetrahedral Delaunay hierarchy of a model, point set or volume."""

from __future__ import annotations

import argparse
import os
import sys

from hdmesh.errors import OptionError

EPILOG = """\
examples:
  hdmesh mesh3d cow.obj -o out/cow                          the solid the faces bound (default for faces)
  hdmesh mesh3d cow.obj -o out/cow --points-only            the alpha complex of the vertices instead
  hdmesh mesh3d cat.off -o out/cat                          a point set (no faces): global alpha, 4 levels
  hdmesh mesh3d cat.off -o out/cat --alpha local --dmax 2   local alpha, Dmax 2, 3, 4.5 (world units)
  hdmesh mesh3d cat.off -o out/cat --alpha density --dmax 2 --dmax-growth 1 --remove 0.1
      the paper's local alpha (one solid, every node used) and Cat run (Dmax 2.0), 10% of the nodes per step
  hdmesh mesh3d casting.off -o out/cast --levels 6 --dmax 0.002,0.004,0.006,0.008,0.01
  hdmesh mesh3d bunny.obj -o out/bunny --alpha 0            no filtering: the convex hull
  hdmesh mesh3d tooth.raw -o out/tooth --shape 161x94x103 --dtype uint8 --nodes 1500
  hdmesh mesh3d head.nii.gz -o out/head --nodes 3000       NIfTI volume (hdmesh[nifti]): nodes in world mm
  hdmesh mesh3d points.xyz -o out/p --alpha 0.05 --json     fixed alpha radius, JSON summary on stdout

The object: a surface with faces is meshed as the solid it bounds (interior nodes on a BCC lattice
added; a tetrahedron is kept when the generalized winding number at its centroid is >= 0.5), a volume
as its iso-solid (kept when the trilinear interpolation at the centroid is > iso); each level then
stores its kept set as a mask (alpha mode "mask") and --alpha is not used.  A point set, or any input
with --points-only, is meshed by its alpha complex.  The table shows per level the face-connected
pieces (comp), the nodes in no tetrahedron (iso) and the volume, with the object's own figures below.

outputs in DIR: summary.json (one row per level: nodes, boundary_nodes, tetrahedra,
volume_test, angle_test, alpha, components, removed_boundary/interior, dmax),
levels.pvd and level_<k>.vtu (k zero-padded: level_00.vtu; ParaView; point data
node_id, is_boundary, coarsest_level; cell quality radius_ratio, min_dihedral_angle;
field data level, dmax, alpha), hierarchy.npz, level_<k>.png (boundary surfaces),
levels.png (the levels side by side, removed nodes marked) and, for a point set,
alpha_global_vs_local.png (Fig. 3).
Alpha is a circumradius bound in world units (VTK and Open3D use a radius too;
CGAL uses the squared radius).
"""


def _alpha(text: str):
    if text in ("global", "local", "density"):
        return text
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected 'global', 'local', 'density' or a number, got {text!r}") from None
    return v


def _remove(text: str | None):
    """``--remove F`` or ``F1,F2,...``: fractions in (0, 1); a bad value is a one-line OptionError."""
    if text is None:
        return None
    try:
        vals = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise OptionError(f"--remove must be comma-separated numbers, got {text!r}") from None
    if not vals or any(not 0 < v < 1 for v in vals):
        raise OptionError(f"--remove fractions must be in (0, 1) (exclusive), got {text!r}")
    return vals[0] if len(vals) == 1 else vals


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
                   help="OFF/NOFF, PLY, OBJ, STL, XYZ/CSV, .npy points, a meshio format (VTU, VTK, MSH, ...: its "
                        "points), or a volume (.raw with --shape, .npy 3-D, "
                        "NIfTI .nii/.nii.gz with hdmesh[nifti]: nodes in world mm)")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="output folder (replaced atomically)")
    add_force(p)
    p.add_argument("--bits", type=int, default=16, help="coordinate quantization bits, 1..20 (default 16)")
    p.add_argument("--levels", type=int, default=4, help="number of levels L, level 0 finest (default 4)")
    p.add_argument("--alpha", type=_alpha, default="global", metavar="global|density|local|VALUE",
                   help="global: mean Delaunay edge length per level (default); density: the paper's local "
                        "alpha, per octree region of the vertex density, one solid using every node, never "
                        "more volume than the optimal single alpha; local: per cell of a fixed grid; "
                        "0: convex hull; VALUE: fixed radius (world units)")
    p.add_argument("--alpha-min", type=float, default=None,
                   help="local / density alpha lower bound, world units (default: 1x / 0.5x global)")
    p.add_argument("--alpha-max", type=float, default=None,
                   help="local / density alpha upper bound, world units (default: 2x / 8x global)")
    p.add_argument("--regions", type=int, default=2,
                   help="local alpha regions per axis (default 2: 8 regions); density: an octree leaf holds at "
                        "most n0 / regions^3 of the level-0 nodes")
    p.add_argument("--dmax", type=_dmax, default=None, metavar="D|D1,D2,...",
                   help="boundary distance bound of level 1 (grows by --dmax-growth), or one per level; "
                        "world units (default 0.1 x mean boundary edge length)")
    p.add_argument("--dmax-growth", type=float, default=1.5, help="Dmax factor per level (default 1.5)")
    p.add_argument("--remove", default=None, metavar="F[,F2,...]",
                   help="fraction of a level's nodes each step removes, in (0, 1): one for every step or one "
                        "per step (the paper's 'certain percentage'; default: every independent candidate)")
    p.add_argument("--independent-in", choices=("delaunay", "mesh"), default="delaunay",
                   help="removed nodes share no edge of the level's full Delaunay tetrahedralization (default; "
                        "removed locally by the kernel) or only of its alpha mesh (a few more per level, rebuilt)")
    obj = p.add_mutually_exclusive_group()
    obj.add_argument("--points-only", action="store_true",
                     help="mesh the alpha complex of the nodes even when the input has faces or is a volume")
    obj.add_argument("--solid", action="store_true",
                     help="require a solid: an input without faces (a point set) is an error")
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
           "volume": i.get("volume"),
           "volume_histogram": i.get("volume_histogram"), "angle_histogram": i.get("angle_histogram")}
    if i["alpha"]["mode"] == "density":
        row["alpha_optimal"] = float(i["alpha"]["optimal"]) * scale  # the single alpha it is bounded by
    if lv.level >= 1:
        row.update(removed_boundary=i["removed_boundary"], removed_interior=i["removed_interior"], dmax=i["dmax"])
        if "removed_unused" in i:
            row["removed_unused"] = i["removed_unused"]
    if i["alpha"]["mode"] == "mask":
        keep = i["alpha"].get("keep")
        # never the flags themselves: they live in hierarchy.npz and the stream
        row["mask"] = {"tetrahedra": int(i.get("delaunay_tetrahedra", 0)),
                       "kept": int(len(lv.simplices)) if keep is None else int(sum(bool(x) for x in keep))}
    return row


def _fmt_alpha(a, mode=None):
    if mode == "mask":
        return "solid"
    if a is None:
        return "hull"
    if isinstance(a, list):
        return f"{len(a)} reg {min(a):.3g}..{max(a):.3g}" if a else "-"
    return f"{a:.4g}"


def table(rows) -> str:
    """The terminal table of Tables 3-4 (V, B.V., Volume Test, Angle Test) plus the hierarchy columns."""
    head = f"{'level':>5} {'V':>7} {'B.V.':>7} {'tets':>8} {'Volume':>7} {'Angle':>7} {'AngleB':>7} " \
           f"{'comp':>5} {'iso':>5} {'volume':>10} {'rem.B':>6} {'rem.I':>6} {'Dmax':>9}  alpha"
    out = [head, "-" * len(head)]
    for r in rows:
        vt = "-" if r["volume_test"] is None else f"{r['volume_test']:.3f}"
        at = "-" if r["angle_test"] is None else f"{r['angle_test']:.2f}"
        ab = "-" if r["angle_test_boundary"] is None else f"{r['angle_test_boundary']:.2f}"
        out.append(f"{r['level']:>5} {r['nodes']:>7} {r['boundary_nodes']:>7} {r['tetrahedra']:>8} {vt:>7} "
                   f"{at:>7} {ab:>7} {r['components']:>5} {r['isolated_nodes']:>5} "
                   f"{('-' if r.get('volume') is None else format(r['volume'], '.4g')):>10} "
                   f"{r.get('removed_boundary', '-'):>6} {r.get('removed_interior', '-'):>6} "
                   f"{(format(r['dmax'], '.4g') if 'dmax' in r else '-'):>9}  "
                   f"{_fmt_alpha(r['alpha'], r.get('alpha_mode'))}")
    return "\n".join(out)


def object_line(o) -> str:
    """The object's own figures, beside the table's per-level comp / iso / volume."""
    if o.get("kind") == "surface":
        return (f"object: surface of {o['faces']} faces, {o['shells']} shell(s), enclosed volume "
                f"{o['volume']:.4g}; {o['interior_nodes']} interior lattice nodes (spacing "
                f"{o['interior_spacing']:.3g}); {o['dropped_nodes']} node(s) in no tetrahedron dropped")
    return (f"object: {o['voxels']} voxels above iso {o['iso']:.4g} ({o['pieces']} piece(s)), volume "
            f"{o['volume']:.4g}; {o['dropped_nodes']} node(s) in no tetrahedron dropped")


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
    remove = _remove(args.remove)
    h = mesh3d(args.input, bits=args.bits, levels=args.levels, alpha=args.alpha, alpha_min=args.alpha_min,
               alpha_max=args.alpha_max, regions=args.regions, dmax=args.dmax, dmax_growth=args.dmax_growth,
               duplicates=args.on_duplicates, shape=shape, dtype=args.dtype, volume_target=args.nodes,
               iso=args.iso, independent_in=args.independent_in, remove=remove,
               solid=False if args.points_only else (True if args.solid else "auto"), progress=progress)
    rows = [_row(lv, h.frame.scale) for lv in h.levels]
    summary = {"command": "mesh3d", "input": os.path.basename(args.input), "kind": "3d",
               "params": h.params, "meta": h.meta, "frame": {"origin": h.frame.origin.tolist(),
                                                            "scale": h.frame.scale},
               "levels": rows}
    from hdmesh.tetra3d.hierarchy import alpha_variants

    variants = None
    if "object" not in h.meta:
        # Fig. 3's global against local alpha: a point set's question; a solid's levels have no alpha
        names = ("global", "density") if args.alpha == "density" else ("global", "local")
        variants = alpha_variants(h, regions=args.regions, alpha_min=args.alpha_min, alpha_max=args.alpha_max,
                                  names=names)
        summary["alpha_comparison"] = {name: {k: v[k] for k in ("components", "tetrahedra", "boundary_nodes",
                                                                "alpha")} for name, v in variants.items()}
    with atomic_output_dir(args.output, protect=(args.input,), force=args.force) as tmp:
        if not args.no_pictures:
            _pictures(h, variants, tmp)
            progress("pictures written")
        write_hierarchy_files(tmp, h, summary)
    bar.close()
    if h.meta.get("merged_duplicates"):
        print(f"hdmesh mesh3d: note: merged {h.meta['merged_duplicates']} input points that coincide after "
              f"quantization to {args.bits} bits (raise --bits to keep them apart)", file=sys.stderr)
    if h.meta.get("object", {}).get("hint"):
        print(f"hdmesh mesh3d: note: the inside test ran as an exact sum without libigl; {h.meta['object']['hint']}",
              file=sys.stderr)
    if h.meta.get("stopped"):
        print(f"hdmesh mesh3d: note: stopped early at {h.meta['stopped']}", file=sys.stderr)
    if args.json:
        print(json_text(summary))
    else:
        print(f"{os.path.basename(args.input)}: {h.meta['nodes']} nodes, {h.n_levels} levels -> {args.output}")
        print(table(rows))
        if "object" in h.meta:
            print(object_line(h.meta["object"]))
        if "alpha_comparison" in summary:
            c = summary["alpha_comparison"]
            other = "density" if "density" in c else "local"
            print(f"level 0 components: global alpha {c['global']['components']}, "
                  f"{other} alpha {c[other]['components']}")
    return 0


def _pictures(h, variants, folder) -> None:
    """Level pictures and the global-vs-local comparison of level 0 (Fig. 3)."""
    from hdmesh.viz.levels3d import render_alpha_comparison, save_level_pictures
    from hdmesh.viz.nodes3d import levels3d_png

    save_level_pictures(h, folder)
    levels3d_png(h, os.path.join(folder, "levels.png"))
    if variants is None:
        return
    panels = [(f"{name} alpha: {v['tetrahedra']} tets, {v['components']} components", v["simplices"])
              for name, v in variants.items()]
    render_alpha_comparison(h.world_points(), panels, os.path.join(folder, "alpha_global_vs_local.png"))
