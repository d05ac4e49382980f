"""The CLI dispatcher: help, exit codes, one-line errors."""

import subprocess
import sys

import pytest

from hdmesh.cli import main


def test_help_lists_examples(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    assert "examples:" in out and "hdmesh mesh2d" in out


def test_no_command_prints_help_and_fails(capsys):
    assert main([]) == 2
    assert "usage: hdmesh" in capsys.readouterr().out


def test_python_m_hdmesh_version():
    r = subprocess.run([sys.executable, "-m", "hdmesh", "--version"], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.startswith("hdmesh ")
