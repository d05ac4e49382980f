"""``hdmesh mesh2d --poly FILE.poly``: the constrained Delaunay mesh of a Triangle ``.poly`` PSLG.

mesh2d's own pipeline places nodes on an image (contour and salient points) and simplifies level
by level; a PSLG brings its own nodes and constraints, so there is nothing for that pipeline to
do.  This entry meshes the PSLG once, by Triangle's ``-p`` rule (``-pA`` where the file has
regions, ``-pc`` with ``--convex-hull``), and writes ``DIR/mesh.vtu`` and ``DIR/summary.json``
atomically (docs/outputs.md).  Kept in its own module so that mesh2d's image path is untouched.
"""

from __future__ import annotations

import os

import numpy as np

from hdmesh.errors import OptionError

#: mesh2d options of the image pipeline that a PSLG cannot use (refused rather than ignored)
IMAGE_ONLY = ("image", "mask", "size", "frame", "dmax", "remove", "levels", "spacing", "boundary_tolerance")


def add_arguments(p) -> None:
    p.add_argument("--poly", metavar="FILE.poly", default=None,
                   help="mesh a Triangle .poly PSLG instead of an image (writes DIR/mesh.vtu and summary.json)")
    p.add_argument("--convex-hull", action="store_true",
                   help="with --poly: keep the whole convex hull (Triangle's -c); default: concavities eaten")


def check_arguments(args) -> None:
    given = [name for name in IMAGE_ONLY if getattr(args, name, None) is not None]
    if given:
        shown = ", ".join("an image" if g == "image" else "--" + g.replace("_", "-") for g in given)
        raise OptionError(f"--poly meshes a PSLG file and takes no image options ({shown} given)")


def summary(poly, mesh, args) -> dict:
    from hdmesh._version import __version__

    tri = mesh.simplices
    P = mesh.points
    a, b, c = P[tri[:, 0]], P[tri[:, 1]], P[tri[:, 2]]
    area = 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))
    doc = {
        "command": "mesh2d --poly",
        "hdmesh_version": __version__,
        "input": {"poly": os.path.basename(args.poly),
                  "node": None if poly.node_file is None else os.path.basename(poly.node_file),
                  "vertices": len(poly.vertices), "segments": len(poly.segments),
                  "holes": len(poly.holes), "regions": len(poly.regions),
                  "first_number": poly.first_number},
        "parameters": {"rule": "pslg", "convex_hull": bool(args.convex_hull),
                       "coordinates": "integer" if mesh.scale == 1.0 else "quantized", "grid_step": mesh.scale},
        "triangles": len(tri),
        "vertices_used": len(np.unique(tri)),
        "area": float(area.sum()),
    }
    if mesh.attributes is not None:
        vals, inv = np.unique(mesh.attributes, return_inverse=True)
        doc["regions"] = [{"attribute": float(v), "triangles": int((inv == k).sum()), "area": float(area[inv == k].sum())}
                          for k, v in enumerate(vals)]
    return doc


def write_mesh_vtu(path, poly, mesh) -> None:
    """``mesh.vtu``: the file's vertices (z = 0), point data ``marker`` and ``attribute_<k>`` as the file has
    them, cell data ``region`` (the triangles' region attributes) where the file has regions."""
    import meshio

    from hdmesh.io.interop import meshio_mesh

    point_data = {}
    if poly.vertex_markers is not None:
        point_data["marker"] = poly.vertex_markers
    for k in range(poly.vertex_attributes.shape[1]):
        point_data[f"attribute_{k + 1}"] = poly.vertex_attributes[:, k]
    m = meshio_mesh(mesh.points, mesh.simplices, point_data)
    if mesh.attributes is not None:
        m.cell_data["region"] = [np.array(mesh.attributes, np.float64)]
    # binary + zlib, no timestamps: reruns are byte-identical
    meshio.vtu.write(path, m, binary=True, compression="zlib")


def run_poly(args) -> int:
    from hdmesh.io.outputs import atomic_output_dir, json_text, write_json
    from hdmesh.io.poly import read_poly

    check_arguments(args)
    out = os.path.abspath(args.output)
    if os.path.exists(out) and not os.path.isdir(out):
        raise OptionError(f"-o {args.output}: exists and is not a folder")
    poly = read_poly(args.poly)
    mesh = poly.triangulate(convex_hull=args.convex_hull)
    doc = summary(poly, mesh, args)
    protect = (args.poly,) if poly.node_file is None else (args.poly, poly.node_file)
    with atomic_output_dir(args.output, protect=protect, force=args.force) as tmp:
        write_mesh_vtu(os.path.join(tmp, "mesh.vtu"), poly, mesh)
        write_json(os.path.join(tmp, "summary.json"), doc)
    if args.json:
        print(json_text(doc))
    else:
        print(f"{args.poly}: {doc['input']['vertices']} vertices, {doc['input']['segments']} segments, "
              f"{doc['input']['holes']} holes, {doc['input']['regions']} regions -> {doc['triangles']} triangles "
              f"on {doc['vertices_used']} vertices, area {doc['area']:.6g}")
        print(f"wrote {args.output}/ (mesh.vtu, summary.json)")
    return 0
