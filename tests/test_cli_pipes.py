"""`-` for standard input and output where a single stream goes in or out."""

from __future__ import annotations

import subprocess
import sys

import numpy as np

from ._cli import USAGE, assert_one_line_error, run_cli
from ._codec_synth import synthetic_2d


def test_encode_to_stdout_and_decode_from_stdin(tmp_path):
    synthetic_2d(4, size=30, n_interior=30, n_levels=3).save(tmp_path / "h.npz")
    py = [sys.executable, "-m", "hdmesh"]
    enc = subprocess.run(py + ["encode", str(tmp_path / "h.npz"), "-o", "-"], capture_output=True, check=True)
    assert enc.stdout[:8] == b"\x89HDM\r\n\x1a\n" and b"standard output" in enc.stderr
    ref = subprocess.run(py + ["encode", str(tmp_path / "h.npz"), "-o", str(tmp_path / "a.hdm")], check=True,
                         capture_output=True)
    assert ref.returncode == 0 and (tmp_path / "a.hdm").read_bytes() == enc.stdout
    dec = subprocess.run(py + ["decode", "-", "-o", str(tmp_path / "d")], input=enc.stdout, capture_output=True)
    assert dec.returncode == 0, dec.stderr
    info = subprocess.run(py + ["info", "-", "--json"], input=enc.stdout, capture_output=True, check=True)
    assert b'"n_levels": 3' in info.stdout
    import hdmesh

    a, b = hdmesh.read(tmp_path / "d"), hdmesh.decode(tmp_path / "a.hdm")
    assert np.array_equal(a.points, b.points)


def test_a_folder_command_refuses_dash(tmp_path, capsys):
    synthetic_2d(4, size=30, n_interior=30, n_levels=2).save(tmp_path / "h.npz")
    rc, _, err = run_cli(capsys, "encode", tmp_path / "h.npz", "-o", tmp_path / "a.hdm")
    assert rc == 0
    rc, _, err = run_cli(capsys, "decode", tmp_path / "a.hdm", "-o", "-")
    assert_one_line_error(rc, err, "standard output", code=USAGE)  # -o - where a folder goes
    assert not (tmp_path / "-").exists()
