"""Audit of issue 3 (``hdmesh mesh2d`` bad input and the inputs that must give correct results).

The team's tests cover the issue's main list; these are the remaining cases found by trying the
CLI: raw .yuv frame/size errors, option ranges (--max-degree, --spacing, --boundary-tolerance,
negative or NaN --dmax), an existing DIR left untouched on a .yuv error, and the "must give
correct results" inputs driven through the CLI from files (a mask touching the image border,
16-bit and RGBA PNGs), checked with the full hierarchy invariants.
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from PIL import Image

import hdmesh
from hdmesh.cli import main
from hdmesh.errors import InputError
from tests.test_hierarchy2d_checks import check_hierarchy

W, H = 64, 48


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("audit3")
    rng = np.random.default_rng(7)
    from scipy import ndimage

    img = (ndimage.gaussian_filter(rng.random((H, W)), 2) * 255 / 0.6).clip(0, 255).astype(np.uint8)
    Image.fromarray(img).save(d / "img.png")
    Image.fromarray(img.astype(np.uint16) * 257).save(d / "img16.png")
    rgba = np.dstack([img, img, img, np.full_like(img, 255)])
    Image.fromarray(rgba, "RGBA").save(d / "rgba.png")
    border = np.zeros((H, W), np.uint8)
    border[:, :30] = 255  # touches the top, left and bottom borders
    border[10:20, 8:16] = 0  # and has a hole
    Image.fromarray(border).save(d / "border.png")
    fr = W * H * 3 // 2
    (d / "two.yuv").write_bytes(np.tile(np.arange(fr, dtype=np.uint8), 2).tobytes())
    return d


def _run(argv, capsys):
    rc = main(argv)
    out = capsys.readouterr()
    return rc, out.out, out.err


CASES = {
    "frame past the end": (["two.yuv", "--size", f"{W}x{H}", "--frame", "5"], "--frame 5 is out of range"),
    "negative frame": (["two.yuv", "--size", f"{W}x{H}", "--frame", "-1"], "--frame must be >= 0"),
    "zero size": (["two.yuv", "--size", f"0x{H}"], "size must be positive"),
    "size not WxH": (["two.yuv", "--size", "abc"], "size must be WIDTHxHEIGHT"),
    "size does not divide": (["two.yuv", "--size", f"{W - 1}x{H}"], "not a whole number of"),
    "max-degree 0": (["img.png", "--max-degree", "0"], "max_degree must be an integer >= 3"),
    "spacing 0": (["img.png", "--spacing", "0"], "spacing must be >= 1 pixel"),
    "negative boundary tolerance": (["img.png", "--boundary-tolerance", "-1"], "boundary_tolerance must be > 0"),
    "negative dmax": (["img.png", "--dmax=-1,2"], "dmax values must be positive and finite"),
    "nan dmax": (["img.png", "--dmax", "nan"], "dmax values must be positive and finite"),
    "empty dmax": (["img.png", "--dmax", ""], "--dmax is empty"),
    "zero nodes": (["img.png", "--nodes", "0"], "nodes must be >= 3"),
}


#: the cases whose options are wrong whatever the input (exit 2); the rest are data errors (exit 1)
USAGE_CASES = {"negative frame", "zero size", "size not WxH", "max-degree 0", "spacing 0",
               "negative boundary tolerance", "negative dmax", "nan dmax", "empty dmax", "zero nodes"}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_input_one_line_error_nothing_written(files, tmp_path, capsys, case):
    argv, msg = CASES[case]
    argv = [str(files / argv[0]), *argv[1:]]
    out = tmp_path / "out"
    rc, _, err = _run(["mesh2d", *argv, "-o", str(out)], capsys)
    assert rc == (2 if case in USAGE_CASES else 1), (rc, err)
    assert err.startswith("hdmesh: error: ") and err.count("\n") == 1 and msg in err, err
    assert "Traceback" not in err
    assert not out.exists()
    assert os.listdir(tmp_path) == []  # no temporary folder left either


def test_yuv_error_leaves_existing_dir_untouched(files, tmp_path, capsys):
    out = tmp_path / "keep"
    out.mkdir()
    (out / "summary.json").write_text("old")
    rc, _, err = _run(["mesh2d", str(files / "two.yuv"), "--size", f"{W}x{H}", "--frame", "9", "-o", str(out)],
                      capsys)
    assert rc == 1 and "out of range" in err  # the file holds fewer frames: a data error
    assert os.listdir(out) == ["summary.json"] and (out / "summary.json").read_text() == "old"


def _build(files, tmp_path, capsys, image, *extra):
    out = tmp_path / image.replace(".", "_")
    rc, _, err = _run(["mesh2d", str(files / image), "-o", str(out), "--nodes", "90", "--levels", "3", "--no-png",
                       *extra], capsys)
    assert rc == 0, err
    h = hdmesh.load(out)
    check_hierarchy(h)
    return h, json.loads((out / "summary.json").read_text())


def test_mask_touching_border_with_hole(files, tmp_path, capsys):
    h, doc = _build(files, tmp_path, capsys, "img.png", "--mask", str(files / "border.png"))
    lv = h.levels[0]
    assert len(lv.loops) == 2  # the outer contour and the hole
    b = h.points[np.concatenate(lv.loops)]
    assert b[:, 0].min() == 0 and b[:, 1].min() == 0 and b[:, 1].max() == H - 1
    mask = np.asarray(Image.open(files / "border.png")) > 0
    inner = h.points[~lv.is_boundary]
    assert mask[inner[:, 1], inner[:, 0]].all()  # interior nodes on object pixels, none in the hole
    assert [r["nodes"] for r in doc["levels"]] == [lv_.n_nodes for lv_ in h.levels]


@pytest.mark.parametrize("image", ["img16.png", "rgba.png"])
def test_16bit_and_rgba_files_give_the_8bit_hierarchy(files, tmp_path, capsys, image):
    ref, _ = _build(files, tmp_path, capsys, "img.png")
    h, _ = _build(files, tmp_path, capsys, image)
    assert np.array_equal(h.points, ref.points)
    for a, b in zip(h.levels, ref.levels):
        assert np.array_equal(a.simplices, b.simplices)


@pytest.mark.parametrize("image,match", [(np.array([[0.0, np.nan], [1.0, 2.0]] * 4), "NaN or infinite"),
                                         (np.zeros((1, 1)), "at least 2x2"),
                                         (np.zeros(40), "expected shape"),
                                         (np.zeros((4, 4), complex), "unsupported dtype")])
def test_library_bad_images_are_typed_errors(image, match):
    with pytest.raises(InputError, match=match):
        hdmesh.mesh2d(image, nodes=20)


def test_library_nan_mask_is_a_typed_error():
    with pytest.raises(InputError, match="mask: contains NaN"):
        hdmesh.mesh2d(np.zeros((20, 20)), mask=np.full((20, 20), np.nan), nodes=20)
