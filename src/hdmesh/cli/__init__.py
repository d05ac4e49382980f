"""The ``hdmesh`` command line: :func:`main` (``main(argv=None) -> int``).

The parser and the error handling live in :mod:`hdmesh.cli.command`; each subcommand
in a module of its own here (``mesh2d``, ``mesh3d``, ``encode``, ``decode``,
``info``, ``track``, ``demo``) with ``register(subparsers)``.
"""

from hdmesh.cli.command import main

__all__ = ["main"]
