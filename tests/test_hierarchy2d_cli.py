"""``hdmesh mesh2d``: outputs, their agreement, byte-identical reruns, and every bad input."""

from __future__ import annotations

import json
import os

import meshio
import numpy as np
import pytest
from PIL import Image

import hdmesh
from hdmesh.cli import main
from tests.test_hierarchy2d_checks import check_hierarchy


@pytest.fixture(scope="module")
def sample(tmp_path_factory):
    d = tmp_path_factory.mktemp("mesh2d_in")
    rng = np.random.default_rng(1)
    from scipy import ndimage

    img = (ndimage.gaussian_filter(rng.random((64, 80)), 2) * 255 / 0.6).clip(0, 255).astype(np.uint8)
    m = np.zeros((64, 80), np.uint8); m[6:58, 8:74] = 255; m[25:40, 30:50] = 0
    Image.fromarray(img).save(d / "img.png")
    Image.fromarray(m).save(d / "mask.png")
    return d


def _run(argv, capsys):
    rc = main(argv)
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_outputs_agree(sample, tmp_path, capsys):
    out = tmp_path / "o"
    rc, stdout, _ = _run([ "mesh2d", str(sample / "img.png"), "--mask", str(sample / "mask.png"), "-o", str(out),
                           "--nodes", "120", "--levels", "4"], capsys)
    assert rc == 0
    assert "rem. boundary" in stdout and "rem. interior" in stdout
    assert sorted(os.listdir(out)) == [".hdmesh-manifest.json", "hierarchy.npz", "layers.png", "level_00.vtu",
                                       "level_01.vtu", "level_02.vtu", "level_03.vtu", "levels.png", "levels.pvd", "summary.json"]
    doc = json.loads((out / "summary.json").read_text())
    h = hdmesh.load(out)
    check_hierarchy(h)
    assert doc["parameters"]["nodes"] == 120 and doc["parameters"]["levels"] == 4
    assert doc["input"]["image"] == "img.png" and doc["input"]["mask"] == "mask.png"
    rows = doc["levels"]
    assert [r["level"] for r in rows] == [0, 1, 2, 3]
    for r, lv in zip(rows, h.levels):
        assert r["nodes"] == lv.n_nodes and r["boundary_nodes"] == lv.n_boundary
        assert r["triangles"] == len(lv.simplices)
    for a, b in zip(rows[:-1], rows[1:]):
        assert b["nodes"] == a["nodes"] - b["removed_boundary"] - b["removed_interior"]
        assert b["boundary_nodes"] == a["boundary_nodes"] - b["removed_boundary"]
        assert b["dmax"] > 0
    assert "dmax" not in rows[0]
    # node_id: one global id per node, the same in every level
    for k, lv in enumerate(h.levels):
        m = meshio.read(out / f"level_{k:02d}.vtu")
        ids = m.point_data["node_id"]
        np.testing.assert_array_equal(ids, lv.node_ids)
        np.testing.assert_array_equal(m.points[:, :2], h.points[ids] * [1, -1])  # y up: x = column, y = -row
        np.testing.assert_array_equal(m.point_data["is_boundary"].astype(bool), lv.is_boundary)
        np.testing.assert_array_equal(ids[m.cells_dict["triangle"]], lv.simplices[:, [0, 2, 1]])


def test_byte_identical_reruns_and_json(sample, tmp_path, capsys):
    args = [str(sample / "img.png"), "--mask", str(sample / "mask.png"), "--nodes", "100", "--dmax", "0.9,1.6"]
    assert _run(["mesh2d", *args, "-o", str(tmp_path / "a")], capsys)[0] == 0
    rc, stdout, _ = _run(["mesh2d", *args, "-o", str(tmp_path / "b"), "--json"], capsys)
    assert rc == 0
    doc = json.loads(stdout)
    assert doc["parameters"]["dmax"] == [0.9, 1.6] and len(doc["levels"]) == 3
    for name in sorted(os.listdir(tmp_path / "a")):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name


def test_yuv_input_and_progress(tmp_path, capsys):
    w, h = 48, 40
    y = np.tile((np.arange(w) * 5 % 256).astype(np.uint8), (h, 1))
    frame = np.concatenate([y.ravel(), np.full(2 * (w // 2) * (h // 2), 128, np.uint8)])
    np.concatenate([frame, frame]).tofile(tmp_path / "v.yuv")
    rc, _, err = _run(["mesh2d", str(tmp_path / "v.yuv"), "--size", f"{w}x{h}", "--frame", "1", "-o",
                       str(tmp_path / "o"), "--nodes", "60", "--progress", "--no-png"], capsys)
    assert rc == 0 and "\r" not in err and err.splitlines()[-1].startswith("hdmesh mesh2d: "), err
    assert " nodes removed, " in err and "level " in err  # a log line: counts, ETA, the level
    doc = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert doc["input"]["frame"] == 1 and doc["input"]["size"] == f"{w}x{h}"
    assert not (tmp_path / "o" / "levels.png").exists()


def _bad_inputs(sample, tmp_path):
    one = np.zeros((64, 80), np.uint8); one[30, 40] = 255
    Image.fromarray(one).save(tmp_path / "one.png")
    Image.fromarray(np.zeros((64, 80), np.uint8)).save(tmp_path / "empty.png")
    Image.fromarray(np.full((10, 10), 255, np.uint8)).save(tmp_path / "small.png")
    (tmp_path / "junk.png").write_bytes(b"not an image at all")
    img, mask = str(sample / "img.png"), str(sample / "mask.png")
    return {
        "missing image": ([str(tmp_path / "nope.png")], "no such file"),
        "unreadable image": ([str(tmp_path / "junk.png")], "not a readable image"),
        "missing mask": ([img, "--mask", str(tmp_path / "nope.png")], "no such file"),
        "mask size": ([img, "--mask", str(tmp_path / "small.png")], "differs from the image"),
        "empty mask": ([img, "--mask", str(tmp_path / "empty.png")], "mask is empty"),
        "one-pixel object": ([img, "--mask", str(tmp_path / "one.png")], "no 2x2 block"),
        "dmax short": ([img, "--mask", mask, "--levels", "5", "--dmax", "0.9,1.6"], "dmax gives 2 value"),
        "negative nodes": ([img, "--nodes", "-5"], "nodes must be >= 3"),
        "bad dmax": ([img, "--dmax", "1,x"], "comma-separated numbers"),
        "zero levels": ([img, "--levels", "0"], "levels must be an integer >= 1"),
        "yuv without size": ([str(tmp_path / "nope.yuv")], "needs --size"),
        "frame on png": ([img, "--frame", "2"], "--frame applies to raw .yuv"),
    }


@pytest.mark.parametrize("case", ["missing image", "unreadable image", "missing mask", "mask size", "empty mask",
                                  "one-pixel object", "dmax short", "negative nodes", "bad dmax", "zero levels",
                                  "yuv without size", "frame on png"])
def test_bad_input_one_line_error_nothing_written(sample, tmp_path, capsys, case):
    argv, msg = _bad_inputs(sample, tmp_path)[case]
    out = tmp_path / "out"
    rc, stdout, err = _run(["mesh2d", *argv, "-o", str(out)], capsys)
    usage = {"dmax short", "negative nodes", "bad dmax", "zero levels", "yuv without size", "frame on png"}
    assert rc == (2 if case in usage else 1), (rc, err)  # options wrong whatever the input: 2; the data: 1
    assert err.startswith("hdmesh: error: ") and msg in err and err.count("\n") == 1, err
    assert "Traceback" not in err
    assert not out.exists()
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".out")]


def test_bad_input_leaves_existing_dir_untouched(sample, tmp_path, capsys):
    out = tmp_path / "keep"
    out.mkdir()
    (out / "old.txt").write_text("old")
    rc, _, err = _run(["mesh2d", str(sample / "img.png"), "--nodes", "-1", "-o", str(out)], capsys)
    assert rc == 2 and os.listdir(out) == ["old.txt"]  # --nodes -1: usage


def test_help_teaches(capsys):
    with pytest.raises(SystemExit):
        main(["mesh2d", "--help"])
    text = capsys.readouterr().out
    assert "examples:" in text and "--dmax" in text and "--size" in text
