"""``hdmesh encode``: a hierarchy (mesh2d/mesh3d output folder or hierarchy.npz) -> .hdm stream."""

from __future__ import annotations

import argparse
import os
import sys

EPILOG = """\
examples:
  hdmesh encode out/frame -o frame.hdm             the folder hdmesh mesh2d / mesh3d wrote
  hdmesh encode out/model/hierarchy.npz -o m.hdm   a hierarchy.npz directly
  hdmesh encode out/frame -o frame.hdm --verify    rebuild every level first to check exactness
  hdmesh encode out/frame -o f.hdm --metadata full params, provenance and every level's info too
  hdmesh encode out/frame -o - | hdmesh decode - -o out/copy   through a pipe
  hdmesh encode out/frame -o f.hdm --no-metadata   smallest stream: geometry + what rebuilding needs

The stream holds node positions only (lossless, integer frame) plus what a
decoder cannot derive; 'hdmesh decode' rebuilds every level's triangles or
tetrahedra with the builders' own functions.  Format: docs/stream.md.
"""


def register(sub) -> None:
    from hdmesh.cli.options import add_force

    p = sub.add_parser("encode", help="encode a hierarchy as a progressive node-only stream (.hdm)",
                       description="Encode a 2D or 3D hierarchy as a progressive stream: a base layer "
                                   "(the coarsest level) and one enhancement layer per finer level.",
                       epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("input", metavar="DIR_OR_NPZ", help="mesh2d/mesh3d output folder, or a hierarchy.npz")
    p.add_argument("-o", "--output", required=True, metavar="FILE.hdm",
                   help="stream to write (atomically); '-' writes it to standard output")
    add_force(p, folder=False)
    p.add_argument("--verify", action="store_true",
                   help="rebuild every level before writing and check it gives the same simplices")
    p.add_argument("--metadata", choices=("lean", "full", "none"), default="lean",
                   help="what the stream carries besides geometry: 'lean' (default: what rebuilding needs, e.g. "
                        "3D alpha, and a small provenance record), 'full' (also params, meta and every level's "
                        "info, so the decoded summary equals the encoded one) or 'none'")
    p.add_argument("--no-metadata", action="store_true", help="the same as --metadata none")
    p.add_argument("--json", action="store_true", help="print the stream info as JSON")
    p.add_argument("--progress", action="store_true", help="show progress on stderr even when not a TTY")
    p.set_defaults(func=run)


def run(args) -> int:
    from hdmesh.codec import encode, read_info
    from hdmesh.codec.syntax import MAGIC
    from hdmesh.io.outputs import checked_output_file, json_text, write_file_atomic
    from hdmesh.mesh import load

    npz = os.path.join(args.input, "hierarchy.npz") if os.path.isdir(args.input) else args.input
    to_stdout = args.output == "-"
    if not to_stdout:
        checked_output_file(args.output, protect=(npz,))  # before the work: `encode h.npz -o h.npz` refused at once
    from hdmesh.cli.progress import Phases, mode

    h = load(args.input)
    bar = Phases("hdmesh encode", mode=mode(args), units={"layers": "layers"})
    data = encode(h, verify=args.verify, metadata="none" if args.no_metadata else args.metadata, progress=bar)
    bar.close()
    if to_stdout:  # the stream on standard output, the report on standard error
        sys.stdout.buffer.write(data)
        sys.stdout.buffer.flush()
        info = read_info(data)
        print(f"encoded {info['kind']}, {info['nodes']} nodes, {info['n_levels']} levels, {len(data)} bytes "
              f"({info['bits_per_node']:.2f} bits per node) to standard output", file=sys.stderr)
        return 0
    write_file_atomic(args.output, data, protect=(npz,), replaces=(MAGIC, "an .hdm stream"), force=args.force)
    info = read_info(data)
    if args.json:
        print(json_text(info))
    else:
        print(f"wrote {args.output}: {info['kind']}, {info['nodes']} nodes, {info['n_levels']} levels, "
              f"{len(data)} bytes ({info['bits_per_node']:.2f} bits per node)", file=sys.stdout)
    return 0
