"""Triangle .poly files: every section read as Triangle reads it, meshed exactly, and every malformed file
refused with one line naming the file and the line."""

from __future__ import annotations

import numpy as np
import pytest

from hdmesh.errors import ReadError
from hdmesh.io.poly import read_poly

from . import _pslg_oracle as po

# a square with a square hole and a dangling segment; 1-based, comments everywhere, markers and one attribute
SQUARE_HOLE = """\
# square_hole.poly: 9 vertices, 2 dimensions, 1 attribute, 1 boundary marker
9 2 1 1
1   0  0   0.5   1   # outer
2  10  0   0.5   1
3  10 10   0.5   1
4   0 10   0.5   1

5   3  3   -1    2   # hole
6   7  3   -1    2
7   7  7   -1    2
8   3  7   -1    2
9   1  8    0    0   # end of the dangling segment
# segments, with markers
9 1
1 1 2 1
2 2 3 1
3 3 4 1
4 4 1 1
5 5 6 2
6 6 7 2
7 7 8 2
8 8 5 2
9 4 9 0
1
1 5.5 4.25   # the hole seed
"""


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_every_section_one_based(tmp_path):
    poly = read_poly(write(tmp_path, "square_hole.poly", SQUARE_HOLE))
    assert poly.first_number == 1 and poly.node_file is None
    assert poly.vertices.shape == (9, 2) and poly.vertices[2].tolist() == [10.0, 10.0]
    assert poly.vertex_attributes[:, 0].tolist() == [0.5] * 4 + [-1.0] * 4 + [0.0]
    assert poly.vertex_markers.tolist() == [1] * 4 + [2] * 4 + [0]
    assert poly.segments.tolist() == [[0, 1], [1, 2], [2, 3], [3, 0], [4, 5], [5, 6], [6, 7], [7, 4], [3, 8]]
    assert poly.segment_markers.tolist() == [1] * 4 + [2] * 4 + [0]
    assert poly.holes.tolist() == [[5.5, 4.25]]
    assert poly.regions.shape == (0, 3) and poly.region_areas.shape == (0,)
    assert not poly.vertices.flags.writeable
    mesh = poly.triangulate()
    tri = mesh.simplices
    assert po.twice_area(mesh.points.astype(np.int64), tri.tolist()) == 200 - 32  # by hand
    po.assert_segments_are_edges(tri, poly.segments.tolist())
    assert mesh.attributes is None and mesh.scale == 1.0


def test_zero_based_regions_and_defaults(tmp_path):
    # header fields left out (Triangle's defaults), 0-based, two regions sharing the segment 1-4, one
    # region line with a maximum area and one without
    text = """6 2
0 0 0
1 10 0
2 20 0
3 20 10
4 10 10
5 0 10
7
0 0 1
1 1 2
2 2 3
3 3 4
4 4 5
5 5 0
6 1 4
0
2
0  5 5  1.5  0.25
1 15 5  2.5
"""
    poly = read_poly(write(tmp_path, "two.poly", text))
    assert poly.first_number == 0 and poly.vertex_markers is None and poly.segment_markers is None
    assert poly.vertex_attributes.shape == (6, 0)
    assert poly.segments[-1].tolist() == [1, 4]
    assert poly.regions.tolist() == [[5.0, 5.0, 1.5], [15.0, 5.0, 2.5]]
    assert poly.region_areas[0] == 0.25 and np.isnan(poly.region_areas[1])
    mesh = poly.triangulate()
    P = mesh.points.astype(np.int64)
    area = {}
    for t, a in zip(mesh.simplices.tolist(), mesh.attributes.tolist()):
        area[a] = area.get(a, 0) + po.orient_q(*(tuple(P[i]) for i in t))
    assert area == {1.5: 200, 2.5: 200}


def test_vertices_in_a_separate_node_file(tmp_path):
    node = "# the vertices\n4 2 0 1\n1 0 0 5\n2 4 0 5\n3 4 4 5\n4 0 4 6\n"
    write(tmp_path, "sq.node", node)
    poly = read_poly(write(tmp_path, "sq.poly", "0 2 0 0\n4 0\n1 1 2\n2 2 3\n3 3 4\n4 4 1\n0\n"))
    assert poly.node_file == str(tmp_path / "sq.node")
    assert poly.vertices.tolist() == [[0, 0], [4, 0], [4, 4], [0, 4]] and poly.vertex_markers.tolist() == [5, 5, 5, 6]
    assert len(poly.triangulate().simplices) == 2


def test_float_coordinates_are_quantized_and_the_seeds_follow(tmp_path):
    # a unit square with a hole, float coordinates (Triangle's own style: 0.418893E+02, -.5)
    text = """8 2 0 0
1 0.0 0.0
2 .1E+01 0.0
3 1.0 1.0
4 0.0 1.0
5 0.25 0.25
6 0.75 0.25
7 0.75 0.75
8 0.25 0.75
8 0
1 1 2
2 2 3
3 3 4
4 4 1
5 5 6
6 6 7
7 7 8
8 8 5
1
1 0.5 0.3
"""
    mesh = read_poly(write(tmp_path, "unit.poly", text)).triangulate()
    assert mesh.scale < 1e-7 and len(mesh.simplices) == 8
    a, b, c = (mesh.points[mesh.simplices[:, k]] for k in range(3))
    area = 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))
    assert (area > 0).all() and abs(area.sum() - 0.75) < 1e-12


@pytest.mark.parametrize("text, where, match", [
    ("", 0, "ends before the vertex header"),
    ("# only a comment\n", 1, "ends before the vertex header"),
    ("3 2 0 0\n1 0 0\n2 1 0\n", 3, "ends before vertex 3 of 3"),
    ("3 2 0 0\n1 0 0\n2 1 0\n3 0 1\n", 4, "ends before the segment header"),
    ("3 2 0 0\n1 0 0\n2 1 0\n3 0 1\n3 0\n1 1 2\n", 6, "ends before segment 2 of 3"),
    ("3 2 0 0\n1 0 0\n2 1 0\n3 0 1\n1 0\n1 1 2\n", 6, "ends before the hole count"),
    ("3 2 0 0\n1 0 0\n2 1 0\n3 0 1\n1 0\n1 1 2\n2\n1 0.2 0.2\n", 8, "ends before hole 2 of 2"),
    ("3 2 0 0\n1 0 0\n2 1 0\n3 0 1\n1 0\n1 1 2\n0\n1\n", 8, "ends before region 1 of 1"),
    ("3 2 0 0\n1 0 0\n2 1 0\n3 0 1\n1 0\n1 1 4\n0\n", 6, "segment 1 names vertex 4, but the vertices are numbered 1..3"),
    ("3 2 0 0\n0 0 0\n1 1 0\n2 0 1\n1 0\n0 0 3\n0\n", 6, "names vertex 3, but the vertices are numbered 0..2"),
    ("3 2 0 0\n1 0 0\n2 1 0\n3 0 1\n1 0\n1 0 2\n0\n", 6, "names vertex 0"),
    ("3 3 0 0\n", 1, "dimension must be 2"),
    ("3 2 0 2\n", 1, "boundary-marker count must be 0 or 1"),
    ("-3 2 0 0\n", 1, "vertex count must be >= 0"),
    ("x 2 0 0\n", 1, "vertex count must be an integer"),
    ("3 2 0 1\n1 0 0\n2 1 0 1\n", 2, "a vertex line needs 4 fields"),
    ("3 2 0 0\n1 0 0\n2 1 zero\n", 3, "vertex 2's y must be a number"),
    ("3 2 0 0\n1 0 0\n2 1 nan\n", 3, "vertex 2's y is not finite"),
    ("3 2 0 0\n2 0 0\n", 2, "first vertex must be numbered 0 or 1"),
    ("3 2 0 0\n1 0 0\n3 1 0\n", 3, "expected 2, got 3"),
    ("3 2 0 0\n1 0 0\n2 1 0\n3 0 1\n1 1\n1 1 2\n", 6, "a segment line needs 4 fields"),
    ("3 2 0 0\n1 0 0\n2 1 0\n3 0 1\n1 0\n1 1 2.5\n", 6, "a segment end point must be an integer"),
    ("3 2 0 0\n1 0 0\n2 1 0\n3 0 1\n1 0\n1 1 2\n1\n1 0.2\n", 8, "a hole line needs 3 fields"),
    ("3 2 0 0\n1 0 0\n2 1 0\n3 0 1\n1 0\n1 1 2\n0\n1\n1 0.2 0.2\n", 9, "a region line needs 4 or 5 fields"),
    ("3 2 0 0\n1 0 0\n2 1 0\n3 0 1\n1 0\n1 1 2\n0\n0\n7 7\n", 9, "unexpected data after the last section"),
    ("0 2 0 0\n1 0\n1 1 2\n0\n", None, "the vertices are in bad.node, which does not exist"),
])
def test_malformed_files_name_the_line(tmp_path, text, where, match):
    p = write(tmp_path, "bad.poly", text)
    with pytest.raises(ReadError, match=match) as info:
        read_poly(p)
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith("bad.poly:" if where is not None else "bad.poly: ")
    if where:
        assert msg.startswith(f"bad.poly:{where}: ")


def test_bad_node_file_is_named(tmp_path):
    write(tmp_path, "sq.node", "4 2 0 0\n1 0 0\n2 4 0\n")
    with pytest.raises(ReadError, match=r"^sq\.node:3: the file ends before vertex 3 of 4"):
        read_poly(write(tmp_path, "sq.poly", "0 2 0 0\n0 0\n0\n"))


def test_missing_and_binary_files(tmp_path):
    with pytest.raises(ReadError, match="no such file"):
        read_poly(tmp_path / "none.poly")
    p = tmp_path / "bin.poly"
    p.write_bytes(b"\xff\xfe\x00\x01")
    with pytest.raises(ReadError, match="not a text file"):
        read_poly(p)


# ---------------------------------------------------------------- Triangle's own example files


def _triangle_data(name):
    tr = pytest.importorskip("triangle", reason="the triangle package (its example .poly files and Triangle) "
                                                "is not installed")
    import os

    path = os.path.join(os.path.dirname(tr.__file__), "data", name)
    if not os.path.exists(path):
        pytest.skip(f"{name} is not among the triangle package's data files")
    return tr, path


@pytest.mark.parametrize("name, switches", [("face.poly", "p"), ("la.poly", "pA"), ("double_hex3.poly", "p"),
                                            ("A.poly", "p"), ("box.poly", "pc"), ("box.1.poly", "pc")])
def test_triangle_example_files_give_triangles_domain(name, switches):
    """Triangle's example PSLGs (face: dangling nostril segments; la: regions sharing boundaries; box:
    a dangling hull segment, kept with -c): the same domain and attributes as Triangle, and the same
    triangles except where cocircular points let the two tie-breaks differ (box is a lattice)."""
    tr, path = _triangle_data(name)
    poly = read_poly(path)
    mesh = poly.triangulate(convex_hull="c" in switches)
    data = {"vertices": np.array(poly.vertices), "segments": np.array(poly.segments)}
    if len(poly.holes):
        data["holes"] = np.array(poly.holes)
    if len(poly.regions):
        data["regions"] = np.column_stack([poly.regions, np.zeros(len(poly.regions))])
    ref = tr.triangulate(data, switches)
    assert len(ref["vertices"]) == len(poly.vertices)

    def areas(P, T):
        a, b, c = (P[T[:, k]] for k in range(3))
        return 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))

    ours, theirs = areas(mesh.points, mesh.simplices), areas(ref["vertices"], ref["triangles"])
    assert abs(ours.sum() - theirs.sum()) <= 1e-9 * abs(theirs.sum())
    if name.startswith("box"):
        assert len(mesh.simplices) == len(ref["triangles"])
    else:
        assert set(map(frozenset, mesh.simplices.tolist())) == set(map(frozenset, ref["triangles"].tolist()))
    if len(poly.regions):
        ra = ref["triangle_attributes"][:, 0]
        for v in np.unique(ra):
            assert abs(ours[mesh.attributes == v].sum() - theirs[ra == v].sum()) <= 1e-9 * abs(theirs.sum())
