"""The ``hdmesh`` command: a thin argparse layer over the library.

``main(argv=None) -> int`` is testable: it never calls ``sys.exit`` itself.
Each subcommand lives in ``hdmesh/cli/<name>.py`` with ``register(subparsers)``
adding its parser and setting ``func(args) -> int``.  Errors derived from
:class:`hdmesh.HdmeshError` print one line, ``hdmesh: error: ...``; no traceback reaches the user.

Exit status (:func:`exit_status`, the ``--help`` epilog and docs/guide.md say the same): 0 done;
1 a data error, i.e. any hdmesh error met while doing the work (an input that cannot be read or
is invalid, a damaged or truncated stream, a stream over a decoding limit, an output place refused,
a failed write, a missing optional package, a batch job that failed); 2 a usage error: argparse's
own (an unknown option, a missing argument, a value of the wrong type, no command) and
:class:`hdmesh.errors.OptionError` (a value out of range or options that contradict each other,
which the commands check before they read their inputs where they can) but not its subclass
:class:`hdmesh.errors.OutputRefusedError` (the options are well formed, what is on disk refuses
them: 1).  The rule goes by the error's class, not by when it is raised, so a bad ``--nodes``
exits 2 whether the command line or the library finds it.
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

exit status:
  0  done
  1  data error: an input that cannot be read or is invalid, a damaged or truncated stream,
     an output place refused (an input, a folder hdmesh did not write), a failed write,
     a missing optional package, a failed batch job
  2  usage error: an unknown option, a missing or malformed argument, a value out of range,
     options that contradict each other
  130 interrupted; 141 the reader of standard output went away

Progress (a bar with an ETA) goes to stderr when it is a terminal; -v or --progress write
plain lines instead where it is not; -q shows none.

Run 'hdmesh COMMAND --help' for the options of one command.
"""

#: exit statuses (see the epilog)
EXIT_OK, EXIT_DATA, EXIT_USAGE = 0, 1, 2


def exit_status(exc: BaseException) -> int:
    """The exit status of a command that raised ``exc``: 2 for a usage error, else 1 (see the module docstring)."""
    from hdmesh.errors import OptionError, OutputRefusedError

    if isinstance(exc, OptionError) and not isinstance(exc, OutputRefusedError):
        return EXIT_USAGE
    return EXIT_DATA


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
                       help="print nothing on success, no progress (errors still go to stderr; --json output "
                            "is kept)")
    noise.add_argument("-v", "--verbose", action="store_true",
                       help="progress on stderr even when not a terminal (plain lines), and the command's time "
                            "at the end")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in SUBCOMMANDS:
        try:
            module = importlib.import_module(f"hdmesh.cli.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"hdmesh.cli.{name}":
                raise
            continue  # a subcommand not built yet is simply absent
        module.register(sub)
    for cmd in sub.choices.values():  # `hdmesh decode s.hdm -o d -q` as well as `hdmesh -q decode ...`
        have = {s for a in cmd._actions for s in a.option_strings}
        if not {"-q", "--quiet", "-v", "--verbose"} & have:
            after = cmd.add_mutually_exclusive_group()
            after.add_argument("-q", "--quiet", action="store_true", default=argparse.SUPPRESS,
                               help="as hdmesh -q (before the command)")
            after.add_argument("-v", "--verbose", action="store_true", default=argparse.SUPPRESS,
                               help="as hdmesh -v")
    return parser


def main(argv=None) -> int:
    """Run the ``hdmesh`` command line on ``argv`` (default ``sys.argv[1:]``) and return its exit status.

    Never calls ``sys.exit`` itself (argparse does, for ``--help``, ``--version`` and its own usage
    errors: ``SystemExit(0)`` and ``SystemExit(2)``), so a program or a test can run commands in-process.

    Parameters
    ----------
    argv : list of str, optional
        The arguments after ``hdmesh``.

    Returns
    -------
    int
        0 done, 1 a data error, 2 a usage error (the rule: :func:`exit_status`), 130 interrupted,
        141 the reader of standard output went away.

    Examples
    --------
    >>> import contextlib, io
    >>> with contextlib.redirect_stderr(io.StringIO()) as err:
    ...     rc = main(["info", "no-such-stream.hdm"])
    >>> rc, err.getvalue().startswith("hdmesh: error: ")
    (1, True)
    >>> with contextlib.redirect_stderr(io.StringIO()) as err:
    ...     rc = main(["decode", "no-such-stream.hdm", "-o", "out", "--levels", "0"])   # checked first
    >>> rc
    2
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_USAGE
    if args.quiet and args.verbose:  # one before the command, the other after it
        parser.error("argument -v/--verbose: not allowed with argument -q/--quiet")
    if args.verbose and hasattr(args, "progress"):
        args.progress = True
    try:
        from hdmesh.cli import compile_notice

        from hdmesh.cli.progress import mode

        compile_notice.install(args.command, show=mode(args) is not None)
        return _run(args)
    except BrokenPipeError:
        # the reader went away (`hdmesh info f.hdm | head`): stop quietly, like other Unix tools
        _silence_stdout()
        return 141
    except HdmeshError as exc:
        print(f"hdmesh: error: {exc}", file=sys.stderr)
        return exit_status(exc)
    except KeyboardInterrupt:
        print("hdmesh: interrupted", file=sys.stderr)
        return 130
    except MemoryError:
        print("hdmesh: error: out of memory", file=sys.stderr)
        return EXIT_DATA


def _run(args) -> int:
    """The subcommand, with -q (its report to stdout dropped, --json kept) and -v (its time on stderr)."""
    import contextlib
    import io
    import time

    from hdmesh.cli.progress import close_all

    t0 = time.perf_counter()
    try:
        if args.quiet and not getattr(args, "json", False):
            with contextlib.redirect_stdout(io.StringIO()):
                rc = int(args.func(args) or 0)
        else:
            rc = int(args.func(args) or 0)
    finally:
        close_all()  # a bar left open by an error is cleared before the error line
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
