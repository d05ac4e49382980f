"""``hdmesh mesh2d --poly``: the files it writes agree with the library, reruns are byte-identical, and
bad input is one line, exit 2, nothing written."""

from __future__ import annotations

import json

import meshio
import numpy as np
import pytest

from hdmesh.io.poly import read_poly

from ._cli import DATA, USAGE, assert_one_line_error, run_cli

# two regions sharing the segment 2-5 (1-based), a hole in the right one, vertex markers
TWO_REGIONS = """\
10 2 0 1
1  0  0 1
2 10  0 1
3 20  0 1
4 20 10 1
5 10 10 1
6  0 10 1
7 14  4 2
8 16  4 2
9 16  6 2
10 14 6 2
11 0
1 1 2
2 2 3
3 3 4
4 4 5
5 5 6
6 6 1
7 2 5
8 7 8
9 8 9
10 9 10
11 10 7
1
1 15 5
2
1  5 5 7.0
2 12 5 9.0 0.5
"""


@pytest.fixture()
def poly_file(tmp_path):
    p = tmp_path / "two.poly"
    p.write_text(TWO_REGIONS)
    return p


def test_outputs_agree_with_the_library(poly_file, tmp_path, capsys):
    out = tmp_path / "o"
    rc, stdout, err = run_cli(capsys, "mesh2d", "--poly", poly_file, "-o", out)
    assert rc == 0, err
    assert "10 vertices, 11 segments, 1 holes, 2 regions" in stdout
    mesh = read_poly(poly_file).triangulate()
    m = meshio.read(out / "mesh.vtu")
    assert np.array_equal(m.points[:, :2], mesh.points) and not m.points[:, 2].any()
    assert np.array_equal(m.cells_dict["triangle"], mesh.simplices)
    assert np.array_equal(m.cell_data["region"][0], mesh.attributes)
    assert m.point_data["marker"].tolist() == [1] * 6 + [2] * 4
    doc = json.loads((out / "summary.json").read_text())
    assert doc["triangles"] == len(mesh.simplices) and doc["area"] == 200 - 4
    assert {r["attribute"]: r["area"] for r in doc["regions"]} == {7.0: 100.0, 9.0: 96.0}
    assert doc["parameters"]["coordinates"] == "integer"


def test_rerun_is_byte_identical_and_json(poly_file, tmp_path, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    assert run_cli(capsys, "mesh2d", "--poly", poly_file, "-o", a)[0] == 0
    rc, stdout, _ = run_cli(capsys, "mesh2d", "--poly", poly_file, "-o", b, "--json")
    assert rc == 0 and json.loads(stdout)["command"] == "mesh2d --poly"
    for name in ("mesh.vtu", "summary.json"):
        assert (a / name).read_bytes() == (b / name).read_bytes()


def test_convex_hull_and_node_file(tmp_path, capsys):
    (tmp_path / "u.node").write_text("5 2 0 0\n0 0 0\n1 8 0\n2 8 8\n3 4 2\n4 0 8\n")
    p = tmp_path / "u.poly"
    p.write_text("0 2 0 0\n5 0\n0 0 1\n1 1 2\n2 2 3\n3 3 4\n4 4 0\n0\n")  # a notch at the top
    rc, stdout, err = run_cli(capsys, "mesh2d", "--poly", p, "-o", tmp_path / "o", "--json")
    assert rc == 0, err
    assert json.loads(stdout)["area"] == 64 - 24
    rc, stdout, err = run_cli(capsys, "mesh2d", "--poly", p, "-o", tmp_path / "c", "--json", "--convex-hull")
    assert rc == 0, err
    doc = json.loads(stdout)
    assert doc["area"] == 64 and doc["input"]["node"] == "u.node"


@pytest.mark.parametrize("edit, want", [
    (lambda t: t.replace("7 2 5", "7 2 15"), "two.poly:19: segment 7 names vertex 15"),
    (lambda t: t[: t.index("1\n1 15 5")], "two.poly:23: the file ends before the hole count"),
    (lambda t: t.replace("1 15 5", "1 25 5"), "holes row 0 (25.0, 5.0) lies outside the convex hull"),
    (lambda t: t.replace("2 12 5 9.0 0.5", "2 15 5 9.0"), "regions row 1 (15.0, 5.0) lies in a hole"),
    (lambda t: t.replace("8 7 8", "8 1 7"), "crosses segments row"),
    (lambda t: t.replace("10 2 0 1", "11 2 0 1").replace("10 14 6 2", "10 14 6 2\n11 15 0 0"),
     ("two.poly: point 10 lies in the interior of segments row 1 = [1, 2]; split the segment at that point "
      "(0-based rows: the file's vertex and segment numbers are one more)")),
])
def test_bad_files_one_line_nothing_written(poly_file, tmp_path, capsys, edit, want):
    poly_file.write_text(edit(TWO_REGIONS))
    out = tmp_path / "o"
    rc, _, err = run_cli(capsys, "mesh2d", "--poly", poly_file, "-o", out)
    assert_one_line_error(rc, err, want, code=DATA)  # a bad .poly file
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".o")]


def test_bad_input_leaves_an_existing_result_untouched(poly_file, tmp_path, capsys):
    out = tmp_path / "o"
    assert run_cli(capsys, "mesh2d", "--poly", poly_file, "-o", out)[0] == 0
    before = (out / "mesh.vtu").read_bytes()
    poly_file.write_text(TWO_REGIONS.replace("1 15 5", "1 16 6"))  # the hole seed on a vertex
    rc, _, err = run_cli(capsys, "mesh2d", "--poly", poly_file, "-o", out)
    assert_one_line_error(rc, err, "exactly on point 8", code=DATA)
    assert (out / "mesh.vtu").read_bytes() == before


@pytest.mark.parametrize("extra, want", [
    (["img.png"], "takes no image options (an image given)"),
    (["--mask", "m.png"], "takes no image options (--mask given)"),
    (["--levels", "3"], "--levels given"),
])
def test_image_options_are_refused_with_poly(poly_file, tmp_path, capsys, extra, want):
    rc, _, err = run_cli(capsys, "mesh2d", "--poly", poly_file, "-o", tmp_path / "o", *extra)
    assert_one_line_error(rc, err, want, code=USAGE)  # options that contradict each other


def test_no_image_and_no_poly(tmp_path, capsys):
    rc, _, err = run_cli(capsys, "mesh2d", "-o", tmp_path / "o")
    assert_one_line_error(rc, err, "mesh2d needs an image (or --poly FILE.poly", code=USAGE)  # a missing argument


def test_missing_poly_file(tmp_path, capsys):
    rc, _, err = run_cli(capsys, "mesh2d", "--poly", tmp_path / "none.poly", "-o", tmp_path / "o")
    assert_one_line_error(rc, err, "none.poly: no such file", code=DATA)
