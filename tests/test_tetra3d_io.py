"""Readers of points, models and volumes; volume node selection."""

from __future__ import annotations

import numpy as np
import pytest

from hdmesh.errors import DegenerateInputError, ReadError
from hdmesh.io.models import read_input, read_points, read_volume
from hdmesh.tetra3d.volume import volume_nodes

PTS = np.array([[0, 0, 0], [1.5, 0, 0], [0, 2, 0], [0, 0, 3.25], [1, 1, 1]])
TRIS = np.array([[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]])


def _write(path, text):
    path.write_text(text)
    return path


def test_off_noff_coff(tmp_path):
    off = _write(tmp_path / "a.off", "OFF\n# comment\n5 4 0\n" + "\n".join(" ".join(map(str, p)) for p in PTS)
                 + "\n3 0 1 2\n3 0 1 3\n3 0 2 3\n3 1 2 3\n")
    np.testing.assert_array_equal(read_points(off), PTS)
    noff = _write(tmp_path / "b.off", "NOFF\n5 0 0\n" + "\n".join(" ".join(map(str, p)) + " 0 0 1" for p in PTS))
    np.testing.assert_array_equal(read_points(noff), PTS)
    coff = _write(tmp_path / "c.off", "COFF 5 0 0\n" + "\n".join(" ".join(map(str, p)) + " 255 0 0 255" for p in PTS))
    np.testing.assert_array_equal(read_points(coff), PTS)


def test_obj_plain_parser_with_texture_coordinates(tmp_path):
    obj = _write(tmp_path / "m.obj", "vt 0 0\n" + "".join(f"v {x} {y} {z}\n" for x, y, z in PTS)
                 + "vn 0 0 1\nf 1/1 2/1 3/1\n")
    np.testing.assert_array_equal(read_points(obj), PTS)


@pytest.mark.parametrize("ext", ["ply", "stl"])
def test_meshio_formats_round_trip(tmp_path, ext):
    import meshio

    path = tmp_path / f"m.{ext}"
    meshio.write(str(path), meshio.Mesh(PTS, [("triangle", TRIS)]), binary=False) if ext == "stl" else \
        meshio.write(str(path), meshio.Mesh(PTS, [("triangle", TRIS)]))
    got = read_points(path)
    if ext == "stl":  # STL stores triangle corners; every corner is one of the points
        assert {tuple(np.round(p, 5)) for p in got} <= {tuple(p) for p in PTS.astype(np.float32).astype(float)}
    else:
        np.testing.assert_allclose(got, PTS)


def test_text_formats(tmp_path):
    xyz = _write(tmp_path / "p.xyz", "\n".join(" ".join(map(str, p)) for p in PTS))
    np.testing.assert_array_equal(read_points(xyz), PTS)
    csv = _write(tmp_path / "p.csv", "x,y,z,intensity\n" + "\n".join(",".join(map(str, p)) + ",7" for p in PTS))
    np.testing.assert_array_equal(read_points(csv), PTS)
    bad = _write(tmp_path / "q.csv", "x,y,z\n1,2,3\n1,2,oops\n")
    with pytest.raises(ReadError, match="line 3 is not numeric"):
        read_points(bad)


def test_npy_points_and_volume(tmp_path):
    np.save(tmp_path / "p.npy", PTS)
    kind, data = read_input(tmp_path / "p.npy")
    assert kind == "points" and np.array_equal(data, PTS)
    np.save(tmp_path / "v.npy", np.zeros((4, 5, 6), np.uint8))
    kind, data = read_input(tmp_path / "v.npy")
    assert kind == "volume" and data.shape == (4, 5, 6)
    np.save(tmp_path / "w.npy", np.zeros((4, 2)))
    with pytest.raises(ReadError, match="expected an \\(n, 3\\)"):
        read_input(tmp_path / "w.npy")


def test_raw_volume_shape_dtype_and_mismatch(tmp_path):
    vol = np.arange(4 * 5 * 6, dtype=np.uint16).reshape(4, 5, 6)
    p = tmp_path / "thing_6x5x4_uint16.raw"
    vol.tofile(p)
    np.testing.assert_array_equal(read_volume(p), vol)                  # shape and dtype from the name
    np.testing.assert_array_equal(read_volume(p, shape="4x5x6", dtype="uint16"), vol)
    q = tmp_path / "plain.raw"
    vol.tofile(q)
    with pytest.raises(ReadError, match="needs a shape"):
        read_volume(q)
    with pytest.raises(ReadError, match=r"240 bytes, but shape 4x5x7 of uint16 needs 280"):
        read_volume(q, shape=(4, 5, 7), dtype="uint16")
    with pytest.raises(ReadError, match="unknown dtype"):
        read_volume(q, shape=(4, 5, 6), dtype="uint13")


@pytest.mark.parametrize("name, text, match", [
    ("x.unknown", "1 2 3", "unknown format"),
    ("x.off", "PLY\n", "not an OFF file"),
    ("x.off", "OFF\n10 0 0\n1 2 3\n", "header says 10 vertices"),
    ("x.obj", "# nothing\n", "no 'v' vertex lines"),
    ("x.ply", "garbage", "not a PLY file"),
    ("x.ply", "ply\nformat nonsense 9\nend_header\n", "meshio cannot read"),
    ("x.stl", "solid x\nfacet oops\n", "meshio cannot read"),
    ("x.npy", "not numpy", "not a readable .npy"),
])
def test_unreadable_files(tmp_path, name, text, match):
    with pytest.raises(ReadError, match=match):
        read_input(_write(tmp_path / name, text))


def test_binary_garbage_off(tmp_path):
    p = tmp_path / "bin.off"
    p.write_bytes(b"\xff\xfe\x00\x81" * 20)
    with pytest.raises(ReadError):
        read_input(p)


@pytest.mark.shared_data
def test_shared_data_readers(shared_data):
    d = shared_data / "3d"
    assert read_points(d / "point_clouds" / "cat.off").shape == (366, 3)
    assert read_points(d / "meshes" / "spot.obj").shape == (2930, 3)            # meshio refuses this one
    assert read_points(d / "meshes" / "casting.off").shape == (5096, 3)
    assert read_volume(d / "volumes" / "tooth_103x94x161_uint8.raw").shape == (161, 94, 103)


def _ball(n=24, r2=80):
    z, y, x = np.mgrid[:n, :n, :n]
    inner = ((x - 11.5) ** 2 + (y - 11.5) ** 2 + (z - 11.5) ** 2) < 20
    ball = (((x - 11.5) ** 2 + (y - 11.5) ** 2 + (z - 11.5) ** 2) < r2).astype(np.float64) * 100
    return ball + inner * 100


def test_volume_nodes_surface_and_interior():
    vol = _ball()
    pts, info = volume_nodes(vol, target=300, iso=50)
    assert 200 <= len(pts) <= 400
    assert info["surface_nodes"] > 0 and info["interior_nodes"] > 0
    r = np.linalg.norm(pts - 11.5, axis=1)
    assert np.all(r < np.sqrt(80) + 1e-9)                                     # inside the object
    pts2, _ = volume_nodes(vol, target=300, iso=50)
    assert np.array_equal(pts, pts2)                                          # deterministic
    assert len(np.unique(pts, axis=0)) == len(pts)


def test_volume_nodes_bad_volumes():
    with pytest.raises(DegenerateInputError, match="constant"):
        volume_nodes(np.zeros((5, 5, 5)))
    from hdmesh.errors import OptionError

    with pytest.raises(OptionError, match="3-D"):
        volume_nodes(np.zeros((5, 5)))
    with pytest.raises(DegenerateInputError, match="NaN"):
        volume_nodes(np.full((3, 3, 3), np.nan))


@pytest.mark.parametrize("ext", [".off", ".obj"])
def test_one_read_parses_a_surface_once_with_the_same_result(tmp_path, monkeypatch, ext):
    """Inside ``one_read`` the vertex and face readers share one reading of the text; outside it each
    reads the file again; the arrays are the same either way."""
    import hdmesh.io.models as models

    if ext == ".off":
        text = "OFF\n5 4 0\n" + "\n".join(" ".join(map(str, p)) for p in PTS) + "\n" + \
            "\n".join("3 " + " ".join(map(str, t)) for t in TRIS) + "\n"
    else:
        text = "\n".join("v " + " ".join(map(str, p)) for p in PTS) + "\n" + \
            "\n".join("f " + " ".join(str(i + 1) for i in t) for t in TRIS) + "\n"
    path = _write(tmp_path / f"s{ext}", text)
    reads = []
    real = models._line_list
    monkeypatch.setattr(models, "_line_list", lambda p: reads.append(p) or real(p))
    apart = read_points(path), models.read_faces(path, len(PTS))
    assert len(reads) == 2
    with models.one_read(path):
        together = read_points(path), models.read_faces(path, len(PTS))
    assert len(reads) == 3 and not models._ONE_READ
    for a, b in zip(apart, together):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(together[1], TRIS)
