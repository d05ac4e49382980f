"""Running the command line inside a test: exit code and captured output."""

from __future__ import annotations

from hdmesh.cli import main


def run_cli(capsys, *argv):
    """``(exit code, stdout, stderr)`` of ``hdmesh ARGV`` run in this process."""
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


#: the exit statuses of a failed command (hdmesh.cli.command: 1 data error, 2 usage error)
DATA, USAGE = 1, 2


def assert_one_line_error(rc, err, *want, code):
    """``hdmesh`` failed as documented: exit ``code`` (:data:`DATA` or :data:`USAGE`), one
    ``hdmesh: error:`` line holding each of ``want``."""
    assert code in (DATA, USAGE)
    assert rc == code, (rc, err)
    assert err.startswith("hdmesh: error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err
    for w in want:
        assert w in err, err
