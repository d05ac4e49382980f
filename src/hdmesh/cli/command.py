"""The ``hdmesh`` command: a thin argparse layer over the library.

``main(argv=None) -> int`` is testable: it never calls ``sys.exit`` itself.
Each subcommand lives in ``hdmesh/cli/<name>.py`` with ``register(subparsers)``
adding its parser and setting ``func(args) -> int``.  Errors derived from
:class:`hdmesh.HdmeshError` print one line, ``hdmesh: error: ...``, and exit 2;
no traceback reaches the user.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from hdmesh.errors import HdmeshError

# subcommands in the order --help lists them
SUBCOMMANDS = ["mesh2d", "mesh3d", "encode", "decode", "info", "track", "batch", "demo", "warmup"]

EPILOG = """\
examples:
  hdmesh mesh2d frame.png --mask mask.png -o out/frame     2D hierarchy of a video object plane
  hdmesh mesh3d model.off -o out/model                     3D alpha-tetrahedral hierarchy
  hdmesh encode out/frame -o frame.hdm                     node-only progressive stream
  hdmesh decode frame.hdm -o out/decoded --levels 2        rebuild the coarsest 2 levels
  hdmesh info frame.hdm                                    layers, bytes, bits per node
  hdmesh track video.264 -o out/track --frames 10          mesh tracked through a sequence
  hdmesh batch frames/ -o out --workers 4                  many jobs at once on Dask (docs/batch.md)
  hdmesh demo -o out                                       everything, on built-in samples
  hdmesh -q mesh2d frame.png -o out/frame                  the same, silent on success
  hdmesh warmup                                            compile the kernels now (first runs in seconds)

Run 'hdmesh COMMAND --help' for the options of one command.
"""


def plain(text: str) -> str:
    """A docstring as ``--help`` shows it: reST markup (``code``, :mod:`name`, **bold**) made plain text."""
    import re

    text = re.sub(r":[a-z]+:`~?([^`]+)`", r"\1", text)
    text = text.replace("``", "").replace("**", "")
    return text


def build_parser() -> argparse.ArgumentParser:
    from hdmesh._version import __version__

    parser = argparse.ArgumentParser(
        prog="hdmesh",
        description="Hierarchical Delaunay meshes: 2D content-based meshes of video objects, 3D "
                    "tetrahedral meshes of point sets and volumes, fine to coarse, carried by a "
                    "progressive stream of node positions alone.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"hdmesh {__version__}")
    noise = parser.add_mutually_exclusive_group()
    noise.add_argument("-q", "--quiet", action="store_true",
                       help="print nothing on success (errors still go to stderr; --json output is kept)")
    noise.add_argument("-v", "--verbose", action="store_true",
                       help="progress on stderr even when not a terminal, and the command's time at the end")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in SUBCOMMANDS:
        try:
            module = importlib.import_module(f"hdmesh.cli.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"hdmesh.cli.{name}":
                raise
            continue  # a subcommand not built yet is simply absent
        module.register(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    if args.verbose and hasattr(args, "progress"):
        args.progress = True
    try:
        from hdmesh.cli import compile_notice

        compile_notice.install(args.command, show=not args.quiet and (bool(getattr(args, "progress", False))
                                                                      or sys.stderr.isatty()))
        return _run(args)
    except BrokenPipeError:
        # the reader went away (`hdmesh info f.hdm | head`): stop quietly, like other Unix tools
        _silence_stdout()
        return 141
    except HdmeshError as exc:
        print(f"hdmesh: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("hdmesh: interrupted", file=sys.stderr)
        return 130
    except MemoryError:
        print("hdmesh: error: out of memory", file=sys.stderr)
        return 2


def _run(args) -> int:
    """The subcommand, with -q (its report to stdout dropped, --json kept) and -v (its time on stderr)."""
    import contextlib
    import io
    import time

    t0 = time.perf_counter()
    if args.quiet and not getattr(args, "json", False):
        with contextlib.redirect_stdout(io.StringIO()):
            rc = int(args.func(args) or 0)
    else:
        rc = int(args.func(args) or 0)
    if args.verbose:
        print(f"hdmesh {args.command}: done in {time.perf_counter() - t0:.2f} s", file=sys.stderr)
    return rc


def _silence_stdout() -> None:
    """Point stdout at /dev/null so the interpreter's final flush does not fail again."""
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass
