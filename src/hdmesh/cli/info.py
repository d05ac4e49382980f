"""``hdmesh info``: header, layers, sections and bits per node of an .hdm stream."""

from __future__ import annotations

import argparse
import sys

EPILOG = """\
examples:
  hdmesh info frame.hdm            a table: one row per layer (finest first)
  hdmesh info frame.hdm --json     the same as JSON

bits/new node: the layer's bytes * 8 / the nodes it adds; cumulative bits/node:
header + layers up to this level * 8 / the level's nodes.  A truncated stream is
listed up to its last complete layer (and the command exits with status 1).
"""


def register(sub) -> None:
    p = sub.add_parser("info", help="describe an .hdm stream (header, layers, sections, bits per node)",
                       description="Describe an .hdm stream without decoding it.", epilog=EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("input", metavar="FILE.hdm", help="the stream; '-' reads standard input")
    p.add_argument("--json", action="store_true", help="print JSON instead of the table")
    p.set_defaults(func=run)


def read_stream_file(path) -> bytes:
    """The bytes of the stream at ``path``; ``-`` reads standard input (``cat a.hdm | hdmesh info -``)."""
    from hdmesh.errors import ReadError

    if path == "-":
        return sys.stdin.buffer.read()
    try:
        with open(path, "rb") as fh:
            return fh.read()
    except FileNotFoundError:
        raise ReadError(f"{path}: no such file") from None
    except OSError as exc:
        raise ReadError(f"{path}: cannot read ({exc.strerror})") from None


def table(info) -> str:
    lines = [f"hdm {info['version']}  {info['kind']}  rebuild={info['rebuild']}  levels={info['n_levels']}  "
             f"nodes={info['nodes']}  boundary flags: {info['boundary_flags']}",
             f"frame origin={info['frame']['origin']} scale={info['frame']['scale']}  "
             f"box {info['bbox']['min']}..{info['bbox']['max']}",
             f"header: {info['header_bytes']} bytes (metadata {info['metadata_bytes']}"
             + (f", provenance {info['provenance']!r})" if info.get("provenance") else ")"),
             f"{'level':>5} {'nodes':>9} {'new':>9} {'bytes':>9} {'bits/new node':>14} {'cum. bits/node':>15} "
             f"{'coder':>10}"]
    for r in info["layers"]:
        if r["complete"]:
            lines.append(f"{r['level']:>5} {r['nodes']:>9} {r['new_nodes']:>9} {r['layer_bytes']:>9} "
                         f"{r['bits_per_new_node'] if r['bits_per_new_node'] is not None else '-':>14} "
                         f"{r['cumulative_bits_per_node']:>15} {r['coder']:>10}")
        else:
            lines.append(f"{r['level']:>5} {r['nodes']:>9} {r['new_nodes']:>9} {'missing':>9}")
    for tag, n in info["sections"].items():
        lines.append(f"section {tag}: {n} bytes")
    lines.append(f"total: {info['total_bytes']} bytes, {info['bits_per_node']} bits per node"
                 + ("" if info["complete"] else f"  INCOMPLETE: {info['problem']}"))
    return "\n".join(lines)


def run(args) -> int:
    from hdmesh.codec import read_info
    from hdmesh.io.outputs import json_text

    info = read_info(read_stream_file(args.input))
    print(json_text(info) if args.json else table(info))
    return 0 if info["complete"] else 1
