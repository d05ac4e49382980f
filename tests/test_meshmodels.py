"""``hdmesh mesh3d`` reads what meshio reads (issue 13, item 3): VTU, VTK, MSH, ... and its own level files."""

from __future__ import annotations

import numpy as np
import pytest

import meshio

from hdmesh.cli import main
from hdmesh.errors import ReadError
from hdmesh.io.meshmodels import meshio_suffix, read_meshio_model
from hdmesh.io.models import read_input, read_points
from hdmesh.mesh import load


def _cube_tets():
    """The unit cube as 6 positive tetrahedra around the diagonal 0-6: 12 boundary triangles."""
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], float)
    tets = np.array([[0, 1, 2, 6], [0, 2, 3, 6], [0, 3, 7, 6], [0, 7, 4, 6], [0, 4, 5, 6], [0, 5, 1, 6]])
    return pts, tets


@pytest.mark.parametrize("ext", [".vtu", ".vtk", ".msh", ".mesh", ".inp"])
def test_a_volume_mesh_gives_its_points_and_boundary_faces(tmp_path, ext):
    pts, tets = _cube_tets()
    path = tmp_path / f"cube{ext}"
    meshio.write(path, meshio.Mesh(pts, [("tetra", tets)]))
    got, faces = read_meshio_model(path)
    assert np.array_equal(got, pts) and got.dtype == np.float64
    assert faces.shape == (12, 3)
    # each boundary face lies on a cube side and every side holds two of them
    on_side = [(np.ptp(pts[f], axis=0) == 0).sum() for f in faces]
    assert on_side == [1] * 12
    assert np.array_equal(read_points(path), pts)
    assert read_input(path)[0] == "points"


def test_a_surface_gives_its_triangles(tmp_path):
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    tri = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    meshio.write(tmp_path / "s.vtk", meshio.Mesh(pts, [("triangle", tri)]))
    got, faces = read_meshio_model(tmp_path / "s.vtk")
    assert np.array_equal(got, pts) and np.array_equal(faces, tri)
    meshio.write(tmp_path / "p.vtu", meshio.Mesh(pts, [("vertex", np.arange(4)[:, None])]))
    got, faces = read_meshio_model(tmp_path / "p.vtu")
    assert np.array_equal(got, pts) and faces is None


def test_suffixes_ours_first():
    assert meshio_suffix("a/level_00.VTU") == ".vtu" and meshio_suffix("m.vol.gz") == ".vol.gz"
    assert [meshio_suffix(n) for n in ("a.off", "a.obj", "a.ply", "a.stl", "t.vol", "a.xyz", "a")] == [None] * 7


def test_bad_files_are_one_line_errors(tmp_path):
    (tmp_path / "junk.vtu").write_text("not xml at all")
    (tmp_path / "empty.vtk").write_text("# vtk DataFile Version 4.2\nempty\nASCII\nDATASET UNSTRUCTURED_GRID\n"
                                        "POINTS 0 double\nCELLS 0 0\nCELL_TYPES 0\n")
    for name, what in (("junk.vtu", "meshio cannot read it"), ("empty.vtk", "no points"),
                       ("missing.msh", "no such file")):
        with pytest.raises(ReadError, match=what) as exc:
            read_points(tmp_path / name)
        assert "\n" not in str(exc.value) and name in str(exc.value)
    with pytest.raises(ReadError, match="unknown format"):
        (tmp_path / "a.foo").write_text("1 2 3\n")
        read_points(tmp_path / "a.foo")


def test_mesh3d_reads_its_own_level_file(tmp_path, capsys):
    rng = np.random.default_rng(4)
    pts = rng.random((250, 3)) * [2.0, 1.0, 1.5]
    (tmp_path / "p.xyz").write_text("\n".join(" ".join(repr(float(v)) for v in p) for p in pts) + "\n")
    assert main(["mesh3d", str(tmp_path / "p.xyz"), "-o", str(tmp_path / "a"), "--levels", "3", "--no-pictures"]) == 0
    first = load(tmp_path / "a")
    assert main(["mesh3d", str(tmp_path / "a" / "level_00.vtu"), "-o", str(tmp_path / "b"), "--levels", "2",
                 "--no-pictures"]) == 0
    again = load(tmp_path / "b")
    # the same point set, quantized again in the same bounding box: the same integer nodes
    assert np.array_equal(np.unique(again.points, axis=0), np.unique(first.points, axis=0))
    capsys.readouterr()
    (tmp_path / "bad.vtu").write_text("<VTKFile")
    assert main(["mesh3d", str(tmp_path / "bad.vtu"), "-o", str(tmp_path / "c")]) != 0
    err = capsys.readouterr().err
    assert err.startswith("hdmesh: error: ") and len(err.strip().splitlines()) == 1 and "bad.vtu" in err
    assert not (tmp_path / "c").exists()
