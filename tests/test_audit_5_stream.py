"""Audit of issue 5 (the stream CLI): what the team's tests did not drive.

* a damaged or truncated stream decoded over an existing DIR leaves it untouched;
* a failed encode leaves an existing FILE.hdm untouched (not just "no file created");
* encode of a file that is not a hierarchy, and of a folder without one: one-line errors;
* layer damage (not header damage) through the CLI: decode and info both refuse;
* an unknown major version through the CLI;
* determinism of the decoder's outputs: two decodes give byte-identical files, and the decoded
  summary agrees with the encoder's hierarchy level by level.
"""

from __future__ import annotations

import json
import os

import pytest

from hdmesh.codec import encode
from hdmesh.mesh import load

from ._codec_synth import synthetic_2d
from ._cli import run_cli


@pytest.fixture(scope="module")
def src(tmp_path_factory):
    d = tmp_path_factory.mktemp("a5")
    synthetic_2d(5, size=40, n_interior=40, n_levels=3).save(d / "hierarchy.npz")
    (d / "s.hdm").write_bytes(encode(load(d)))
    return d


def _one_line_error(rc, err, want):
    assert rc == 1, err  # a damaged stream or input file: a data error
    assert err.startswith("hdmesh: error: ") and len(err.strip().splitlines()) == 1 and want in err, err
    assert "Traceback" not in err


def _layer_flip(data: bytes) -> bytes:
    b = bytearray(data)
    b[len(b) - 10] ^= 0x04  # inside the last layer / trailer, after the header
    return bytes(b)


@pytest.mark.parametrize("damage", ["truncated", "layer flip", "trailing"])
def test_damaged_stream_leaves_existing_dir_untouched(src, tmp_path, capsys, damage):
    data = (src / "s.hdm").read_bytes()
    bad = {"truncated": data[: len(data) - 20], "layer flip": _layer_flip(data), "trailing": data + b"xy"}[damage]
    f = tmp_path / "bad.hdm"
    f.write_bytes(bad)
    out = tmp_path / "keep"
    out.mkdir()
    (out / "level_0.vtu").write_text("old")
    rc, _, err = run_cli(capsys, "decode", f, "-o", out)
    _one_line_error(rc, err, {"truncated": "truncated", "layer flip": "damaged", "trailing": "trailing garbage"}[damage])
    assert os.listdir(out) == ["level_0.vtu"] and (out / "level_0.vtu").read_text() == "old"
    assert sorted(os.listdir(tmp_path)) == ["bad.hdm", "keep"]
    if damage != "truncated":  # info lists a truncated stream (exit 1); damage is an error
        rc, _, err = run_cli(capsys, "info", f)
        _one_line_error(rc, err, {"layer flip": "damaged", "trailing": "trailing garbage"}[damage])


def test_failed_encode_leaves_existing_file_untouched(src, tmp_path, capsys):
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip file")
    keep = tmp_path / "keep.hdm"
    keep.write_bytes(b"old")
    rc, _, err = run_cli(capsys, "encode", junk, "-o", keep)
    _one_line_error(rc, err, "not a readable hierarchy file")
    assert keep.read_bytes() == b"old"
    assert sorted(os.listdir(tmp_path)) == ["junk.npz", "keep.hdm"]


def test_encode_of_a_folder_without_hierarchy(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    rc, _, err = run_cli(capsys, "encode", tmp_path / "empty", "-o", tmp_path / "a.hdm")
    _one_line_error(rc, err, "hierarchy.npz: no such file")
    assert not (tmp_path / "a.hdm").exists()


def test_unknown_major_version_through_the_cli(src, tmp_path, capsys):
    data = bytearray((src / "s.hdm").read_bytes())
    data[8] = 9  # the major version byte follows the 8 magic bytes (docs/stream.md, section 2)
    f = tmp_path / "v9.hdm"
    f.write_bytes(bytes(data))
    rc, _, err = run_cli(capsys, "decode", f, "-o", tmp_path / "o")
    _one_line_error(rc, err, "unsupported stream format version")
    assert not (tmp_path / "o").exists()


def test_decode_is_deterministic_and_agrees_with_the_encoder(src, tmp_path, capsys):
    outs = []
    for name in ("a", "b"):
        rc, _, err = run_cli(capsys, "decode", src / "s.hdm", "-o", tmp_path / name)
        assert rc == 0, err
        outs.append({p: (tmp_path / name / p).read_bytes() for p in sorted(os.listdir(tmp_path / name))})
    assert outs[0] == outs[1]
    h = load(src)
    doc = json.loads(outs[0]["summary.json"])
    assert [(r["nodes"], r["triangles"]) for r in doc["levels"]] == [(lv.n_nodes, len(lv.simplices))
                                                                     for lv in h.levels]
    # and the re-encoded decoded hierarchy is the same stream
    rc, _, err = run_cli(capsys, "encode", tmp_path / "a", "-o", tmp_path / "again.hdm", "--metadata", "full")
    assert rc == 0, err
    assert (tmp_path / "again.hdm").read_bytes() == (src / "s.hdm").read_bytes()
