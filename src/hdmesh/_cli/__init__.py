"""Subcommands of the ``hdmesh`` CLI, one module each (see :mod:`hdmesh.cli`)."""
