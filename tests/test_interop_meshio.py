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
        assert m.info == {"level": lv.level, "kind": hier.kind}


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


def test_the_vtu_writer_uses_the_same_conversion(hier, tmp_path):
    """level_<k>.vtu is to_meshio(k) without coarsest_level (its bytes are as they were)."""
    k = hier.n_levels - 1
    write_level_vtu(tmp_path / "w.vtu", hier, k)
    r, m = meshio.read(tmp_path / "w.vtu"), hier.to_meshio(k)
    assert list(r.point_data) == ["node_id", "is_boundary"]
    assert np.array_equal(r.points, m.points) and np.array_equal(r.cells[0].data, m.cells[0].data)
    for name in r.point_data:
        assert np.array_equal(r.point_data[name], m.point_data[name])


def _old_write_level_vtu(path, hierarchy, k):
    """The VTU writer before to_meshio existed, kept verbatim: its files must not change."""
    lv = hierarchy.levels[k]
    pts = hierarchy.world_points()[lv.node_ids]
    if pts.shape[1] == 2:
        pts = np.column_stack([pts, np.zeros(len(pts))])
    cell_type = "triangle" if lv.simplices.shape[1] == 3 else "tetra"
    mesh = meshio.Mesh(pts, [(cell_type, lv.local_simplices().astype(np.int64))],
                       point_data={"node_id": lv.node_ids.astype(np.int64),
                                   "is_boundary": lv.is_boundary.astype(np.uint8)})
    meshio.vtu.write(path, mesh, binary=True, compression="zlib")


@pytest.mark.parametrize("make", [lambda: synthetic_2d(2, holes=True), lambda: synthetic_3d(4)])
def test_vtu_bytes_unchanged(make, tmp_path):
    h = make()
    h = Hierarchy(h.kind, h.points, h.levels, Frame(np.full(h.dim, 0.3), 0.7), h.params, h.meta)
    for k in range(h.n_levels):
        _old_write_level_vtu(tmp_path / "old.vtu", h, k)
        write_level_vtu(tmp_path / "new.vtu", h, k)
        assert (tmp_path / "old.vtu").read_bytes() == (tmp_path / "new.vtu").read_bytes()


def test_meshio_mesh_on_arrays():
    m = meshio_mesh(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]), [[0, 1, 2, 3]])
    assert m.cells[0].type == "tetra" and m.points.dtype == np.float64 and m.point_data == {}
    assert world_xyz([[1, 2]]).tolist() == [[1.0, 2.0, 0.0]]
    from hdmesh.errors import InvalidShapeError

    with pytest.raises(InvalidShapeError, match="points must have shape"):
        world_xyz(np.zeros((2, 4)))
    with pytest.raises(InvalidShapeError, match="simplices must have shape"):
        meshio_mesh(np.zeros((3, 2)), [[0, 1]])
