"""``hdmesh mesh2d``: the content-based 2D mesh of a video object plane and its hierarchy."""

from __future__ import annotations

import argparse
import os

from hdmesh.errors import OptionError, OutputRefusedError

EPILOG = """\
examples:
  hdmesh mesh2d frame.png --mask mask.png -o out/frame
      hierarchy of the masked object, levels until a base size is reached
  hdmesh mesh2d akiyo.yuv --size 352x288 --frame 0 -o out/akiyo --nodes 210 --levels 4
      one frame of a raw I420 file, the whole frame as the object
  hdmesh mesh2d frame.png --mask mask.png -o out/f --levels 5 --dmax 0.9,1.6,1.8,2.1
      Dmax of each step given (section 2.2), as in the paper's Table 1
  hdmesh mesh2d frame.png --mask mask.png -o out/f --levels 5 --remove 0.15
      each step removes 15% of its level's nodes (the paper's "certain percentage")
  hdmesh mesh2d frame.png --mask mask.png -o out/f --nodes 165 --levels 5 --contour paper
         --dmax 0.8997,1.6246,1.8342,2.0613 --remove 0.15
      the paper's Table 1 run: its Dmax values, its contour nodes, 15% per step
  hdmesh mesh2d frame.png -o out/f --json
      the summary as JSON on stdout instead of the table
  hdmesh mesh2d --poly face.poly -o out/face
      the constrained Delaunay mesh of a Triangle .poly PSLG (Triangle's -p rule, holes,
      regional attributes); DIR gets mesh.vtu and summary.json (docs/kernel.md)

DIR gets summary.json, levels.pvd and level_<k>.vtu (k zero-padded: level_00.vtu;
ParaView / meshio; y up: x = column, y = -row; point data node_id, is_boundary,
coarsest_level; cell quality radius_ratio, min_angle; field data), hierarchy.npz
(hdmesh.load), levels.png (Figs. 1-2 style: the nodes the next step removes as
empty (boundary) and filled (interior) squares) and layers.png (Figs. 1(a)/2(a):
every node marked by the coarsest level it belongs to).  DIR is written atomically: on an error nothing is left behind.
"""


def register(sub) -> None:
    from hdmesh.cli.options import add_force

    p = sub.add_parser(
        "mesh2d",
        help="2D content-based mesh of an image / video object plane and its Delaunay hierarchy",
        description="Build the initial fine mesh of a video object plane (boundary nodes on the mask "
                    "contours, interior nodes at salient edge and corner points, constrained Delaunay) "
                    "and simplify it level by level (paper sections 2.1-2.3).",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("image", nargs="?", default=None,
                   help="frame: PNG/JPEG/TIFF (8/16-bit, grey/RGB/RGBA) or raw I420 .yuv (or --poly FILE.poly)")
    p.add_argument("--mask", help="object mask image (nonzero = object); default: the whole frame")
    p.add_argument("--size", help="WxH of a raw .yuv file (e.g. 352x288)")
    p.add_argument("--frame", type=int, default=None, help="frame index in a raw .yuv file (default 0)")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="output folder (replaced atomically)")
    add_force(p)
    p.add_argument("--nodes", type=int, default=250, help="target number of level-0 nodes (default 250)")
    p.add_argument("--levels", type=int, default=None,
                   help="number of levels incl. level 0 (default: until nothing can be removed or "
                        "25%% of the level-0 nodes are left)")
    p.add_argument("--dmax", default=None,
                   help="comma-separated Dmax per step, e.g. 0.9,1.6,1.8,2.1 (default: automatic schedule)")
    p.add_argument("--remove", default=None, metavar="F[,F2,...]",
                   help="fraction of a level's nodes each step removes, in (0, 1): one for every step or one "
                        "per step (default: as many as the rules allow, about 25%%)")
    p.add_argument("--saliency", choices=("unit", "object"), default="unit",
                   help="scales of the two terms of C_n: 'unit' (corner term in [0, 1], gradient as it is) or "
                        "'object' (each scaled to [0, 1] over the object)")
    p.add_argument("--contour", choices=("auto", "paper"), default="auto",
                   help="level-0 boundary nodes: 'auto' (contour simplified until 40%% of the nodes are on it) or "
                        "'paper' (its salient points, so the paper's Dmax values act as in its Table 1)")
    p.add_argument("--max-degree", type=int, default=6, help="largest degree of a removable interior node (6)")
    p.add_argument("--spacing", type=float, default=None,
                   help="minimum node spacing in pixels (default 0.8*sqrt(object area / nodes))")
    p.add_argument("--boundary-tolerance", type=float, default=None,
                   help="contour simplification tolerance in pixels (default: automatic)")
    p.add_argument("--no-png", action="store_true", help="skip levels.png and layers.png")
    p.add_argument("--json", action="store_true", help="print the summary as JSON instead of the table")
    p.add_argument("--progress", action="store_true", help="show progress on stderr even when not a TTY")
    from hdmesh.cli.poly2d import add_arguments

    add_arguments(p)
    p.set_defaults(func=run)


def _parse_numbers(text, option: str):
    if text is None:
        return None
    try:
        vals = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise OptionError(f"{option} must be comma-separated numbers, got {text!r}") from None
    if not vals:
        raise OptionError(f"{option} is empty")
    return vals


def _parse_remove(text):
    vals = _parse_numbers(text, "--remove")
    if vals is not None and any(not 0 < v < 1 for v in vals):
        raise OptionError(f"--remove fractions must be in (0, 1) (exclusive), got {text!r}")
    return vals if vals is None or len(vals) > 1 else vals[0]


def _progress_steps(bar, *, by_levels: bool):
    """mesh2d's ``progress(k, level)`` drawn on ``bar``: one step a level where the level count is
    known (``--levels``, ``--dmax``); else in nodes removed, towards the base size the automatic
    schedule stops at (a quarter of level 0's nodes), so that the ETA means something."""
    import math

    from hdmesh.image2d.hierarchy import mesh2d

    base_fraction = mesh2d.__kwdefaults__["base_fraction"]
    state = {}

    def progress(k, lv):
        note = f"level {k}: {lv.n_nodes} nodes, {len(lv.simplices)} triangles"
        if by_levels:
            bar.update(1, note=note)
        elif k == 0:
            state["n"] = lv.n_nodes
            bar.set_total(max(lv.n_nodes - math.ceil(base_fraction * lv.n_nodes), 1))
            bar.update(0, note=note)
        else:
            step = state["n"] - lv.n_nodes
            state["n"] = lv.n_nodes
            bar.update(min(step, max(bar.total - bar.n, 0)), note=note)

    return progress


def format_table(rows) -> str:
    """The per-level table, like the paper's Tables 1-2 plus node and triangle counts."""
    head = f"{'level':>5}  {'Dmax':>8}  {'rem. boundary':>13}  {'rem. interior':>13}  {'nodes':>7}  " \
           f"{'boundary':>8}  {'triangles':>9}"
    lines = [head, "-" * len(head)]
    for r in rows:
        if r["level"] == 0:
            d, rb, ri = "-", "-", "-"
        else:
            d, rb, ri = f"{r['dmax']:.4f}", str(r["removed_boundary"]), str(r["removed_interior"])
        lines.append(f"{r['level']:>5}  {d:>8}  {rb:>13}  {ri:>13}  {r['nodes']:>7}  {r['boundary_nodes']:>8}  "
                     f"{r['triangles']:>9}")
    return "\n".join(lines)


def summary_doc(h, args_input) -> dict:
    from hdmesh._version import __version__

    return {
        "command": "mesh2d",
        "hdmesh_version": __version__,
        "input": args_input,
        "parameters": h.params,
        "stopped": h.meta.get("stopped"),
        "levels": h.level_table(),
    }


def run(args) -> int:
    if args.poly is not None:
        from hdmesh.cli.poly2d import run_poly

        return run_poly(args)
    if args.image is None:
        raise OptionError("mesh2d needs an image (or --poly FILE.poly for a PSLG)")
    from hdmesh.image2d.hierarchy import mesh2d
    from hdmesh.io.images import read_image
    from hdmesh.io.outputs import atomic_output_dir, json_text, write_hierarchy_files

    dmax = _parse_numbers(args.dmax, "--dmax")
    remove = _parse_remove(args.remove)
    out = os.path.abspath(args.output)
    if os.path.exists(out) and not os.path.isdir(out):
        raise OutputRefusedError(f"-o {args.output}: exists and is not a folder")
    size = args.size
    if args.frame is not None and size is None and not args.image.lower().endswith(".yuv"):
        raise OptionError("--frame applies to raw .yuv input only (give --size WxH)")
    from hdmesh.cli.progress import Progress, mode

    total = args.levels if args.levels is not None else None if dmax is None else len(dmax) + 1
    bar = Progress("hdmesh mesh2d", total=total, unit="levels" if total else "nodes removed", mode=mode(args))
    progress = _progress_steps(bar, by_levels=total is not None)

    h = mesh2d(args.image, mask=args.mask, nodes=args.nodes, levels=args.levels, dmax=dmax,
               max_degree=args.max_degree, spacing=args.spacing, boundary_tolerance=args.boundary_tolerance,
               size=size, frame=args.frame, progress=progress, remove=remove, contour=args.contour,
               saliency=args.saliency)
    bar.close()
    inp = {"image": os.path.basename(args.image), "mask": None if args.mask is None else os.path.basename(args.mask),
           "size": size, "frame": args.frame, "width": h.meta["width"], "height": h.meta["height"],
           "object_pixels": h.meta["object_pixels"]}
    doc = summary_doc(h, inp)
    with atomic_output_dir(args.output, protect=(args.image, args.mask), force=args.force) as tmp:
        write_hierarchy_files(tmp, h, doc)
        if not args.no_png:
            from hdmesh.viz.levels2d import layers_png, levels_png

            luma = read_image(args.image, size=size, frame=args.frame)
            levels_png(h, luma, os.path.join(tmp, "levels.png"))
            layers_png(h, luma, os.path.join(tmp, "layers.png"))
    if args.json:
        print(json_text(doc))
    else:
        print(f"{args.image}: {h.meta['width']}x{h.meta['height']}, {h.meta['object_pixels']} object pixels, "
              f"{h.n_levels} levels ({doc['stopped']})")
        print(format_table(doc["levels"]))
        print(f"wrote {args.output}/ (summary.json, levels.pvd, level_00..{h.levels[-1].level:02d}.vtu, hierarchy.npz"
              f"{'' if args.no_png else ', levels.png, layers.png'})")
    return 0
