"""Options several subcommands share: ``--force`` next to ``-o``."""

from __future__ import annotations

FORCE_FOLDER = ("replace DIR even if it holds files hdmesh did not write (without it, only a new or empty "
                "folder or an earlier hdmesh result is replaced; never an input's folder or the current one)")
FORCE_FILE = "replace FILE even if it is not an .hdm stream (never one of the inputs)"


def add_force(parser, *, folder: bool = True) -> None:
    """Add ``--force`` (see docs/outputs.md)."""
    parser.add_argument("--force", action="store_true", help=FORCE_FOLDER if folder else FORCE_FILE)
