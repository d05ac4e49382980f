"""Running the command line inside a test: exit code and captured output."""

from __future__ import annotations

from hdmesh.cli import main


def run_cli(capsys, *argv):
    """``(exit code, stdout, stderr)`` of ``hdmesh ARGV`` run in this process."""
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err
