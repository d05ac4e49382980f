"""Audit of issue 4 (``hdmesh mesh3d`` bad input): the cases the team's tests did not drive.

Unreadable files of each text format (OFF with a forged vertex count, OBJ and CSV with a
non-number), a raw volume without a shape or with the wrong dtype, an unknown dtype, empty
inputs, a constant volume, option ranges (--bits, --levels, --dmax, --alpha, --nodes, --iso), an
existing DIR left untouched; and 1e12 / 1e-12 coordinate scales through the CLI giving the same
per-level counts as the unit scale.
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from hdmesh.cli import main

RNG = np.random.default_rng(11)
PTS = RNG.random((50, 3))


def _write(d, name, content):
    p = d / name
    if isinstance(content, bytes):
        p.write_bytes(content)
    else:
        p.write_text(content)
    return p


@pytest.fixture()
def inputs(tmp_path):
    d = tmp_path / "in"
    d.mkdir()
    np.savetxt(d / "ok.xyz", PTS)
    _write(d, "forged.off", "OFF\n99999999999 0 0\n0 0 0\n")
    _write(d, "short.off", "OFF\n100 0 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n")
    _write(d, "junk.off", "garbage here\n1 2\n")
    _write(d, "bad.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 abc\n")
    _write(d, "bad.csv", "0,0,0\n1,0,0\n0,1,0\n0,0,1\n1,1,x\n")
    _write(d, "empty.xyz", "")
    _write(d, "empty.stl", "solid x\nendsolid x\n")
    _write(d, "vol.raw", bytes(1000))
    np.save(d / "flat2.npy", PTS[:, :2])
    np.save(d / "const.npy", np.zeros((8, 8, 8), np.uint8))
    np.save(d / "vol.npy", (np.arange(512).reshape(8, 8, 8) % 7).astype(np.float32))
    return d


CASES = {
    "forged OFF count": ("forged.off", [], "header says 99999999999 vertices, file ends after 1"),
    "short OFF": ("short.off", [], "header says 100 vertices, file ends after 4"),
    "not OFF": ("junk.off", [], "not an OFF file"),
    "bad OBJ": ("bad.obj", [], "not a readable OBJ file"),
    "bad CSV": ("bad.csv", [], "line 5 is not numeric"),
    "empty XYZ": ("empty.xyz", [], "no points found"),
    "empty STL": ("empty.stl", [], "no 3-D points"),
    "raw without shape": ("vol.raw", [], "raw volume needs a shape"),
    "raw wrong dtype": ("vol.raw", ["--shape", "10x10x10", "--dtype", "uint16"], "needs 2000"),
    "raw unknown dtype": ("vol.raw", ["--shape", "10x10x10", "--dtype", "foo"], "unknown dtype 'foo'"),
    "2-column npy": ("flat2.npy", [], "expected an (n, 3) numeric array"),
    "constant volume": ("const.npy", [], "volume is constant"),
    "volume nodes 3": ("vol.npy", ["--nodes", "3"], "at least 4 nodes"),
    "iso outside": ("vol.npy", ["--iso", "1e9"], "no voxel is above the iso value"),
    "bits 0": ("ok.xyz", ["--bits", "0"], "bits must be an integer in 1..20"),
    "bits 99": ("ok.xyz", ["--bits", "99"], "bits must be an integer in 1..20"),
    "levels 0": ("ok.xyz", ["--levels", "0"], "--levels must be >= 1"),
    "negative dmax": ("ok.xyz", ["--dmax=-1"], "dmax must be a finite number >= 0"),
    "negative alpha": ("ok.xyz", ["--alpha=-1"], "alpha must be 'global', 'local' or a finite number >= 0"),
    "nan alpha": ("ok.xyz", ["--alpha", "nan"], "alpha must be 'global', 'local' or a finite number >= 0"),
}


#: the cases whose options are wrong whatever the input (exit 2); the rest are data errors (exit 1; "raw
#: unknown dtype" too: the dtype may come from the file's name, so io.models reads it as a ReadError)
USAGE_CASES = {"bits 0", "bits 99", "levels 0", "negative dmax", "negative alpha", "nan alpha", "volume nodes 3"}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_input_one_line_error_nothing_written(inputs, tmp_path, capsys, case):
    name, extra, match = CASES[case]
    out = tmp_path / "result"
    rc = main(["mesh3d", str(inputs / name), "-o", str(out), "--no-pictures", *extra])
    err = capsys.readouterr().err
    assert rc == (2 if case in USAGE_CASES else 1), (rc, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hdmesh: error: ") and match in lines[0], err
    assert "Traceback" not in err
    assert not out.exists()
    assert sorted(os.listdir(tmp_path)) == ["in"]  # no temporary folder left


def test_bad_input_leaves_existing_dir_untouched(inputs, tmp_path, capsys):
    out = tmp_path / "keep"
    out.mkdir()
    (out / "level_0.vtu").write_text("old")
    rc = main(["mesh3d", str(inputs / "ok.xyz"), "-o", str(out), "--alpha", "1e-9", "--no-pictures"])
    assert rc == 1 and "keeps no tetrahedron" in capsys.readouterr().err
    assert os.listdir(out) == ["level_0.vtu"] and (out / "level_0.vtu").read_text() == "old"


def test_scales_1e12_and_1e_minus_12_through_the_cli(tmp_path, capsys):
    rows = {}
    for scale in (1.0, 1e12, 1e-12):
        src = tmp_path / f"p{scale:g}.xyz"
        np.savetxt(src, PTS * scale, fmt="%.17g")
        rc = main(["mesh3d", str(src), "-o", str(tmp_path / f"o{scale:g}"), "--no-pictures", "--json"])
        out = capsys.readouterr().out
        assert rc == 0
        rows[scale] = [(r["nodes"], r["boundary_nodes"], r["tetrahedra"], r["removed_boundary"] if r["level"] else 0)
                       for r in json.loads(out)["levels"]]
    assert rows[1e12] == rows[1.0] == rows[1e-12]
    assert len(rows[1.0]) >= 2
