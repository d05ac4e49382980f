"""Hierarchy.to_meshio(k): one level as a meshio.Mesh, the conversion level_<k>.vtu is written with."""

from __future__ import annotations

import numpy as np
import pytest

import meshio

from hdmesh.io.interop import meshio_mesh, world_xyz
from hdmesh.io.outputs import write_level_vtu
from hdmesh.mesh import Frame, Hierarchy
from tests._codec_synth import synthetic_2d, synthetic_3d
from tests._interop import small_mesh2d, small_mesh3d


@pytest.fixture(scope="module", params=["2d", "3d"])
def hier(request):
    if request.param == "2d":
        return small_mesh2d()
    h = small_mesh3d()
    assert not np.allclose(h.frame.origin, 0) and h.frame.scale != 1  # world != integer frame
    return h


def test_arrays_and_conventions(hier):
    for k, lv in enumerate(hier.levels):
        m = hier.to_meshio(k)
        assert isinstance(m, meshio.Mesh)
        assert m.points.shape == (lv.n_nodes, 3) and m.points.dtype == np.float64
        assert np.array_equal(m.points[:, :hier.dim], hier.world_points(k))
        if hier.dim == 2:
            assert not m.points[:, 2].any()
        assert len(m.cells) == 1 and m.cells[0].type == ("triangle" if hier.dim == 2 else "tetra")
        assert np.array_equal(m.cells[0].data, lv.local_simplices()) and m.cells[0].data.dtype == np.int64
        assert list(m.point_data) == ["node_id", "is_boundary", "coarsest_level"]
        assert np.array_equal(m.point_data["node_id"], lv.node_ids)
        assert m.point_data["is_boundary"].dtype == np.uint8
        assert np.array_equal(m.point_data["is_boundary"], lv.is_boundary)
        assert np.array_equal(m.point_data["coarsest_level"], hier.mesh(k).coarsest_level)
        assert m.info["level"] == lv.level and m.info["kind"] == hier.kind and m.field_data == {}
        assert m.info["field_data"]["level"].tolist() == [lv.level]
        quality = ["radius_ratio", "min_angle"] if hier.dim == 2 else ["radius_ratio", "min_dihedral_angle"]
        assert list(m.cell_data) == quality
        assert all(len(m.cell_data[q]) == 1 and m.cell_data[q][0].shape == (len(lv.simplices),) for q in quality)


def test_the_mesh_is_writable_and_independent(hier):
    m = hier.to_meshio(0)
    m.points[:] = 0
    m.point_data["node_id"][:] = -1
    assert hier.to_meshio(0).points.any() and (hier.to_meshio(0).point_data["node_id"] >= 0).all()


def test_vtu_round_trip(hier, tmp_path):
    for k in range(hier.n_levels):
        m = hier.to_meshio(k)
        path = tmp_path / f"level_{k}.vtu"
        meshio.write(path, m, binary=True, compression="zlib")
        r = meshio.read(path)
        assert np.array_equal(r.points, m.points) and r.points.dtype == np.float64
        assert [c.type for c in r.cells] == [m.cells[0].type]
        assert np.array_equal(r.cells[0].data, m.cells[0].data)
        assert set(r.point_data) == set(m.point_data)
        for name, a in m.point_data.items():
            assert np.array_equal(r.point_data[name], a) and r.point_data[name].dtype == a.dtype, name
        for name, a in m.cell_data.items():
            assert np.array_equal(r.cell_data[name][0], a[0]) and r.cell_data[name][0].dtype == np.float32, name


def test_the_vtu_writer_uses_the_same_conversion(hier, tmp_path):
    """level_<k>.vtu is to_meshio(k, y_up=True) with its info["field_data"] as the file's field data."""
    k = hier.n_levels - 1
    write_level_vtu(tmp_path / "w.vtu", hier, k)
    r, m = meshio.read(tmp_path / "w.vtu"), hier.to_meshio(k, y_up=True)
    assert list(r.point_data) == ["node_id", "is_boundary", "coarsest_level"]
    assert np.array_equal(r.points, m.points) and np.array_equal(r.cells[0].data, m.cells[0].data)
    for name in r.point_data:
        assert np.array_equal(r.point_data[name], m.point_data[name])
    for name in m.cell_data:
        assert np.array_equal(r.cell_data[name][0], m.cell_data[name][0])
    assert set(r.field_data) == set(m.info["field_data"])
    for name, a in m.info["field_data"].items():
        assert np.array_equal(r.field_data[name], a), name


def _expected_vtu_bytes(path, hierarchy, k):
    """The level file written by hand from meshio and the quality functions, to pin the writer's bytes.

    Changed on purpose (issue 13, item 3): the file was the level's world points, the simplices and point
    data node_id / is_boundary only (the writer kept verbatim here before).  It now holds 2D points in
    the y-up frame (x = column, y = -row, triangles' last two corners swapped), point data
    coarsest_level, cell data radius_ratio and min_angle / min_dihedral_angle (float32), and a <FieldData> block
    (ASCII, repr'd numbers) right after <UnstructuredGrid>.
    """
    from hdmesh.mesh import coarsest_levels
    from hdmesh.quality import cell_quality

    lv = hierarchy.levels[k]
    pts = hierarchy.world_points()[lv.node_ids]
    simp = lv.local_simplices().astype(np.int64)
    if pts.shape[1] == 2:
        pts = np.column_stack([pts[:, 0], -pts[:, 1], np.zeros(len(pts))])
        simp = simp[:, [0, 2, 1]]
    cell_type = "triangle" if simp.shape[1] == 3 else "tetra"
    quality = cell_quality(pts, simp)
    mesh = meshio.Mesh(pts, [(cell_type, simp)],
                       point_data={"node_id": lv.node_ids.astype(np.int64),
                                   "is_boundary": lv.is_boundary.astype(np.uint8),
                                   "coarsest_level": coarsest_levels(hierarchy)[lv.node_ids]},
                       cell_data={name: [a.astype(np.float32)] for name, a in quality.items()})
    meshio.vtu.write(path, mesh, binary=True, compression="zlib")
    field = [("level", [lv.level]), ("levels", [hierarchy.n_levels]), ("dimension", [hierarchy.dim]),
             ("nodes", [lv.n_nodes]), ("boundary_nodes", [int(lv.is_boundary.sum())]),
             ("simplices", [len(lv.simplices)])]
    if "dmax" in lv.info:
        field.append(("dmax", [float(lv.info["dmax"])]))
    if isinstance(lv.info.get("alpha"), dict):  # synthetic_3d stores a bare number: no alpha field data
        assert lv.info["alpha"]["mode"] in ("global", "fixed")
        field += [("alpha", [float(lv.info["alpha"]["value"]) * hierarchy.frame.scale]),
                  ("alpha_mode", [1 if lv.info["alpha"]["mode"] == "global" else 2])]
    if hierarchy.dim == 2:
        field.append(("y_up", [1]))
    block = "<FieldData>\n"
    for name, values in field:
        kind = "Float64" if isinstance(values[0], float) else "Int64"
        text = " ".join(repr(v) for v in values)
        block += (f'<DataArray type="{kind}" Name="{name}" NumberOfTuples="{len(values)}" format="ascii">\n'
                  f'{text}\n</DataArray>\n')
    block += "</FieldData>\n"
    data = path.read_bytes()
    at = data.index(b"<UnstructuredGrid>\n") + len(b"<UnstructuredGrid>\n")
    return data[:at] + block.encode() + data[at:]


@pytest.mark.parametrize("make", [lambda: synthetic_2d(2, holes=True), lambda: synthetic_3d(4)])
def test_vtu_bytes_pinned(make, tmp_path):
    """The bytes of level_<k>.vtu (expectation changed on purpose for issue 13, see _expected_vtu_bytes)."""
    h = make()
    h = Hierarchy(h.kind, h.points, h.levels, Frame(np.full(h.dim, 0.3), 0.7), h.params, h.meta)
    for k in range(h.n_levels):
        want = _expected_vtu_bytes(tmp_path / "by_hand.vtu", h, k)
        write_level_vtu(tmp_path / "new.vtu", h, k)
        assert (tmp_path / "new.vtu").read_bytes() == want
        write_level_vtu(tmp_path / "again.vtu", h, k)
        assert (tmp_path / "again.vtu").read_bytes() == want  # reruns are byte-identical


def test_meshio_mesh_on_arrays():
    m = meshio_mesh(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]), [[0, 1, 2, 3]])
    assert m.cells[0].type == "tetra" and m.points.dtype == np.float64 and m.point_data == {}
    assert world_xyz([[1, 2]]).tolist() == [[1.0, 2.0, 0.0]]
    from hdmesh.errors import InvalidShapeError

    with pytest.raises(InvalidShapeError, match="points must have shape"):
        world_xyz(np.zeros((2, 4)))
    with pytest.raises(InvalidShapeError, match="simplices must have shape"):
        meshio_mesh(np.zeros((3, 2)), [[0, 1]])
