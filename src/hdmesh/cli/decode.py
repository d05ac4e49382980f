"""``hdmesh decode``: .hdm stream -> levels.pvd, level_<k>.vtu, hierarchy.npz, summary.json."""

from __future__ import annotations

import argparse
import os
import sys

EPILOG = """\
examples:
  hdmesh decode frame.hdm -o out/decoded              every level
  hdmesh decode frame.hdm -o out/coarse --levels 2    the coarsest 2 levels only
  hdmesh decode cut.hdm -o out/part --partial         a truncated stream: keep its complete layers

DIR gets the same files as hdmesh mesh2d / mesh3d: levels.pvd and level_<k>.vtu
(level_00.vtu ...; meshio / ParaView; point data node_id, is_boundary,
coarsest_level; cell quality; field data), hierarchy.npz and summary.json.
Node ids are the stream's canonical ones (base nodes first, then each finer
level's new nodes, each group in lexicographic order of position).
A truncated stream is an error (exit 1) unless --partial is given; a damaged
one (CRC mismatch) always is.  A MOTN section (node motion from hdmesh track)
is decoded into per-frame files by hdmesh.video.motion_codec when available.
"""


def register(sub) -> None:
    from hdmesh.cli.options import add_force

    p = sub.add_parser("decode", help="decode an .hdm stream into level meshes (VTU) and hierarchy.npz",
                       description="Decode an .hdm stream: rebuild every level's mesh from the node positions.",
                       epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("input", metavar="FILE.hdm", help="the stream; '-' reads standard input")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="output folder (replaced atomically)")
    add_force(p)
    p.add_argument("--levels", type=int, default=None, metavar="K", help="decode only the coarsest K levels")
    p.add_argument("--partial", action="store_true",
                   help="accept a truncated stream: decode the complete layers it holds")
    p.add_argument("--max-nodes", type=int, default=None, metavar="N",
                   help="refuse a stream of more nodes (default 2**23 in 2D, 2**20 in 3D; docs/stream.md 3.1)")
    p.add_argument("--max-levels", type=int, default=None, metavar="L", help="refuse a stream of more levels "
                   "(default 4096)")
    p.add_argument("--max-frames", type=int, default=None, metavar="T", help="refuse a MOTN section of more "
                   "frames (default 65536)")
    p.add_argument("--json", action="store_true", help="print summary.json to stdout")
    p.add_argument("--progress", action="store_true", help="show progress on stderr even when not a TTY")
    p.set_defaults(func=run)


def run(args) -> int:
    from hdmesh.cli.info import read_stream_file
    from hdmesh.codec import decode_stream
    from hdmesh.errors import OptionError, StreamTruncatedError
    from hdmesh.io.outputs import atomic_output_dir, json_text, write_hierarchy_files

    if args.levels is not None and args.levels < 1:
        raise OptionError(f"--levels must be >= 1, got {args.levels}")
    for name in ("max_nodes", "max_levels", "max_frames"):
        v = getattr(args, name)
        if v is not None and v < 1:
            raise OptionError(f"--{name.replace('_', '-')} must be >= 1, got {v}")
    limits = {k: getattr(args, k) for k in ("max_nodes", "max_levels") if getattr(args, k) is not None}
    motion_limits = {} if args.max_frames is None else {"max_frames": args.max_frames}
    from hdmesh.cli.progress import Phases, mode

    data = read_stream_file(args.input)
    bar = Phases("hdmesh decode", mode=mode(args), units={"layers": "layers", "levels": "levels"})
    try:
        ds = decode_stream(data, levels=args.levels, partial=args.partial, progress=bar, **limits)
    except StreamTruncatedError as exc:
        got = exc.partial.levels_decoded if exc.partial is not None else 0
        raise StreamTruncatedError(f"{args.input}: {exc} [{got} level(s) could be rebuilt]",
                                   partial=exc.partial) from None
    bar.close()
    if ds.hierarchy is None:
        raise StreamTruncatedError(f"{args.input}: {ds.problem}; not even the base layer is complete, "
                                   "nothing to decode", partial=ds)
    h = ds.hierarchy
    summary = {"command": "decode", "input": "-" if args.input == "-" else os.path.basename(args.input), "kind": h.kind,
               "params": h.params, "meta": h.meta,
               "frame": {"origin": h.frame.origin.tolist(), "scale": h.frame.scale},
               "stream": {"bytes": len(data), "complete": ds.complete, "levels_in_stream": ds.n_levels,
                          "levels_decoded": ds.levels_decoded, "header_bytes": ds.header_bytes,
                          "layer_bytes": list(ds.layer_bytes),
                          "sections": {t.decode("ascii"): n for t, n in ds.section_bytes.items()}},
               "levels": h.level_table()}
    notes = []
    protect = () if args.input == "-" else (args.input,)
    with atomic_output_dir(args.output, protect=protect, force=args.force) as tmp:
        if b"MOTN" in ds.sections:
            if not ds.complete or ds.levels_decoded < ds.n_levels:
                notes.append("MOTN section skipped: it needs every level of the hierarchy")
            else:
                try:
                    from hdmesh.video.motion_codec import write_decoded_frames
                except ImportError:
                    notes.append("MOTN section skipped: hdmesh.video.motion_codec is not available")
                else:
                    summary["frames"] = write_decoded_frames(tmp, h, ds.sections[b"MOTN"], **motion_limits)
        others = sorted(t.decode("ascii") for t in ds.sections if t != b"MOTN")
        if others:
            notes.append(f"unknown section(s) skipped: {', '.join(others)}")
        summary["notes"] = notes
        write_hierarchy_files(tmp, h, summary)
    if args.json:
        print(json_text(summary))
    else:
        print(f"decoded {args.input}: {h.kind}, {ds.levels_decoded} of {ds.n_levels} levels, "
              f"{len(h.points)} nodes -> {args.output}/")
    for n in notes:
        print(f"hdmesh decode: note: {n}", file=sys.stderr)
    if not ds.complete:
        print(f"hdmesh decode: warning: {ds.problem}; rebuilt {ds.levels_decoded} of {ds.n_levels} levels "
              "(--partial)", file=sys.stderr)
    return 0
