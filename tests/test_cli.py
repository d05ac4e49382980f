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


def test_broken_pipe_is_quiet(tmp_path):
    """`hdmesh ... | head -1`: no BrokenPipeError traceback when the reader goes away."""
    script = (
        "import sys, hdmesh.cli.command as c\n"
        "class P:\n"
        "    def register(self, sub):\n"
        "        p = sub.add_parser('spam'); p.set_defaults(func=self.run)\n"
        "    def run(self, args):\n"
        "        for i in range(200000): print('line', i)\n"
        "c.SUBCOMMANDS[:] = []\n"
        "parser = c.build_parser\n"
        "def build():\n"
        "    ap = parser(); sub = [a for a in ap._actions if a.dest == 'command'][0]\n"
        "    P().register(sub); return ap\n"
        "c.build_parser = build\n"
        "sys.exit(c.main(['spam']))\n"
    )
    r = subprocess.run(f"{sys.executable} -c \"{script}\" | head -1", shell=True, capture_output=True, text=True)
    assert r.stdout == "line 0\n"
    assert "Traceback" not in r.stderr and "BrokenPipe" not in r.stderr


def test_help_texts_have_no_markup(capsys):
    import pytest

    for cmd in ("track", "demo", "mesh2d", "mesh3d", "encode", "decode", "info", "warmup"):
        with pytest.raises(SystemExit):
            main([cmd, "--help"])
        out = capsys.readouterr().out
        assert "``" not in out and ":mod:" not in out and ":func:" not in out, cmd


def test_quiet_and_verbose(tmp_path, capsys):
    from tests._codec_synth import synthetic_2d

    synthetic_2d(2, size=30, n_interior=20, n_levels=2).save(tmp_path / "h.npz")
    assert main(["-q", "encode", str(tmp_path / "h.npz"), "-o", str(tmp_path / "a.hdm")]) == 0
    out, err = capsys.readouterr()
    assert out == "" and err == "" and (tmp_path / "a.hdm").is_file()
    assert main(["-v", "info", str(tmp_path / "a.hdm")]) == 0
    out, err = capsys.readouterr()
    assert "levels=2" in out and err.startswith("hdmesh info: done in ")
    assert main(["-q", "info", str(tmp_path / "a.hdm"), "--json"]) == 0
    assert '"n_levels": 2' in capsys.readouterr().out  # machine-read output is kept
    assert main(["-q", "info", str(tmp_path / "missing.hdm")]) == 1  # a missing input: a data error
    assert capsys.readouterr().err.startswith("hdmesh: error: ")  # errors are never silenced


def test_exit_status_rule_by_class(capsys):
    """0 ok, 1 data error, 2 usage (issue 13): by the error's class, documented in --help."""
    from hdmesh import errors as E
    from hdmesh.cli.command import exit_status

    for cls in (E.OptionError,):
        assert exit_status(cls("x")) == 2
    for cls in (E.OutputRefusedError, E.ReadError, E.WriteError, E.StreamError, E.StreamTruncatedError,
                E.StreamCorruptError, E.StreamLimitError, E.StreamSourceError, E.InputError, E.InvalidShapeError,
                E.DegenerateInputError, E.DuplicatePointsError, E.ManifestError, E.MissingDependencyError,
                E.HdmeshError):
        assert exit_status(cls("x")) == 1, cls
    with pytest.raises(SystemExit) as e:  # argparse's own usage errors
        main(["mesh2d", "--no-such-option"])
    assert e.value.code == 2
    capsys.readouterr()
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    assert "exit status:" in out and "1  data error" in out and "2  usage error" in out
