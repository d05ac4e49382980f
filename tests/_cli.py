"""Running the command line inside a test: exit code and captured output."""

from __future__ import annotations

from hdmesh.cli import main


def run_cli(capsys, *argv):
    """``(exit code, stdout, stderr)`` of ``hdmesh ARGV`` run in this process."""
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def assert_one_line_error(rc, err, *want):
    """``hdmesh`` failed as documented: exit 2, one ``hdmesh: error:`` line holding each of ``want``."""
    assert rc == 2, err
    assert err.startswith("hdmesh: error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err
    for w in want:
        assert w in err, err
