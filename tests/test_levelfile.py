"""The level files for ParaView (issue 13, item 3): zero-padded names, 2D y up, field data, cell quality.

Every level file is read back with meshio (and pyvista where installed): integers exact, floats
allclose; the 2D orientation is checked on an asymmetric (L-shaped) object.
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import meshio

from hdmesh.errors import InvalidShapeError
from hdmesh.io.outputs import level_file_names, write_hierarchy_files
from hdmesh.io.vtkfiles import level_file_name, level_name_width, write_vtu, y_up
from hdmesh.mesh.levelfile import ALPHA_MODES, alpha_world
from tests._images import texture
from tests._interop import small_mesh2d, small_mesh3d


@pytest.fixture(scope="module", params=["2d", "3d"])
def hier(request):
    return small_mesh2d() if request.param == "2d" else small_mesh3d()


@pytest.fixture(scope="module")
def folder(hier, tmp_path_factory):
    out = tmp_path_factory.mktemp("levels")
    command = "mesh2d" if hier.dim == 2 else "mesh3d"
    write_hierarchy_files(out, hier, {"command": command, "levels": hier.level_table()})
    return out


def _pvd_files(path):
    return [(int(d.get("timestep")), d.get("file")) for d in ET.parse(path).getroot().iter("DataSet")]


def test_names_are_zero_padded_and_levels_pvd_points_at_them(hier, folder):
    names = sorted(p.name for p in folder.glob("level_*.vtu"))
    assert names == [f"level_{lv.level:02d}.vtu" for lv in hier.levels] == level_file_names(hier)
    assert _pvd_files(folder / "levels.pvd") == [(lv.level, n) for lv, n in zip(hier.levels, names)]
    assert level_name_width(range(9)) == 2 and level_name_width(range(100)) == 3
    assert level_file_name(7, 3) == "level_007.vtu" and sorted(["level_10.vtu", "level_02.vtu"])[0] == "level_02.vtu"


def test_readers_accept_the_folder(hier, folder):
    import hdmesh
    from hdmesh.batch.records import output_state

    assert hdmesh.read(folder) == hier
    assert output_state("mesh2d" if hier.dim == 2 else "mesh3d", folder) is None  # batch --resume: complete


def test_every_level_file_round_trips(hier, folder):
    from hdmesh.tetra3d.alpha import alpha_values_world

    for k, lv in enumerate(hier.levels):
        r = meshio.read(folder / f"level_{lv.level:02d}.vtu")
        m = hier.to_meshio(k, y_up=True)
        assert np.array_equal(r.points, m.points) and r.points.dtype == np.float64
        assert np.array_equal(r.cells[0].data, m.cells[0].data)
        assert list(r.point_data) == ["node_id", "is_boundary", "coarsest_level"]
        for name, a in m.point_data.items():
            assert np.array_equal(r.point_data[name], a) and r.point_data[name].dtype == a.dtype, name
        assert np.array_equal(r.point_data["coarsest_level"], hier.mesh(k).coarsest_level)
        for name, a in m.cell_data.items():
            assert r.cell_data[name][0].dtype == np.float32
            assert np.array_equal(r.cell_data[name][0], a[0]), name
        fd = r.field_data
        assert set(fd) == set(m.info["field_data"])
        for name, a in m.info["field_data"].items():
            if a.dtype.kind == "f":
                assert np.allclose(fd[name], a, rtol=1e-15, atol=0), name
            else:
                assert np.array_equal(fd[name], a), name
        assert fd["level"].tolist() == [lv.level] and fd["levels"].tolist() == [hier.n_levels]
        assert fd["dimension"].tolist() == [hier.dim] and fd["nodes"].tolist() == [lv.n_nodes]
        assert fd["boundary_nodes"].tolist() == [lv.n_boundary] and fd["simplices"].tolist() == [len(lv.simplices)]
        assert ("dmax" in fd) == ("dmax" in lv.info)
        if "dmax" in lv.info:
            assert fd["dmax"].tolist() == [lv.info["dmax"]]
        if hier.dim == 3:
            want = alpha_values_world(lv.info["alpha"], hier.frame.scale)
            want = [] if want is None else np.atleast_1d(want).tolist()
            assert fd.get("alpha", np.zeros(0)).tolist() == pytest.approx(want, rel=1e-15)
            assert fd["alpha_mode"].tolist() == [ALPHA_MODES[lv.info["alpha"]["mode"]]]
        else:
            assert fd["y_up"].tolist() == [1] and "alpha" not in fd


def test_alpha_world_is_tetra3d_s_rule():
    from hdmesh.tetra3d.alpha import alpha_values_world

    local = {"mode": "local", "grid": 2, "values": [3, 5, 7, 9], "counts": [1, 0, 2, 4]}
    for desc in ({"mode": "global", "value": 12}, {"mode": "fixed", "value": 2.5}, local,
                 {"mode": "local", "grid": 1, "values": [4]}):
        want = alpha_values_world(desc, 0.125)
        assert alpha_world(desc, 0.125) == (want if isinstance(want, list) else [want])
    for desc in ({"mode": "hull"}, {"mode": "mask", "keep": "x"}):
        assert alpha_values_world(desc, 2.0) is None and alpha_world(desc, 2.0) == []


def _brute_dihedral(p, t):
    """Smallest dihedral angle of tetrahedron t by projecting the two other corners off each edge."""
    best = 180.0
    for i in range(4):
        for j in range(i + 1, 4):
            a, b = p[t[i]], p[t[j]]
            c, d = (p[t[x]] for x in range(4) if x not in (i, j))
            u = (b - a) / np.linalg.norm(b - a)
            vc, vd = (c - a) - np.dot(c - a, u) * u, (d - a) - np.dot(d - a, u) * u
            cos = np.dot(vc, vd) / (np.linalg.norm(vc) * np.linalg.norm(vd))
            best = min(best, np.degrees(np.arccos(np.clip(cos, -1, 1))))
    return best


def test_cell_quality_against_independent_formulas(hier):
    from hdmesh.quality import radius_ratio, triangle_angles

    from hdmesh.quality import cell_quality

    m = hier.to_meshio(0)
    p, s = m.points, m.cells[0].data
    q = cell_quality(p, s)
    for name, a in q.items():  # the files hold the float64 measures rounded to float32
        assert a.dtype == np.float64 and np.array_equal(m.cell_data[name][0], a.astype(np.float32)), name
    rr = q["radius_ratio"]
    assert rr.shape == (len(s),) and (rr > 0).all() and (rr <= 1).all()
    if hier.dim == 2:
        a, b, c = (np.linalg.norm(p[s[:, (j + 1) % 3]] - p[s[:, (j + 2) % 3]], axis=1) for j in range(3))
        area = 0.5 * np.abs(np.cross(p[s[:, 1]] - p[s[:, 0]], p[s[:, 2]] - p[s[:, 0]])[:, 2])
        inr, circ = 2 * area / (a + b + c), a * b * c / (4 * area)
        assert np.allclose(rr, 2 * inr / circ, rtol=1e-12)
        assert np.allclose(q["min_angle"], triangle_angles(p, s).min(axis=1), rtol=1e-12)
    else:
        assert np.allclose(rr, radius_ratio(p, s), rtol=1e-12)
        brute = [_brute_dihedral(p, t) for t in s[:200]]
        assert np.allclose(q["min_dihedral_angle"][:200], brute, rtol=1e-9, atol=1e-9)
    # the reflection of y_up changes no shape
    up = hier.to_meshio(0, y_up=True)
    for name, a in m.cell_data.items():
        assert np.allclose(up.cell_data[name][0], a[0], rtol=1e-6, atol=1e-6), name


def test_quality_of_named_shapes():
    from hdmesh.quality import cell_quality, min_dihedral_angle

    eq = np.array([[0.0, 0.0], [2.0, 0.0], [1.0, 3 ** 0.5]])
    q = cell_quality(eq, [[0, 1, 2]])
    assert q["radius_ratio"][0] == pytest.approx(1, abs=1e-12) and q["min_angle"][0] == pytest.approx(60, abs=1e-9)
    flat = cell_quality([[0, 0], [1, 0], [2, 0]], [[0, 1, 2]])
    assert flat["radius_ratio"].tolist() == [0.0] and flat["min_angle"][0] == pytest.approx(0, abs=1e-12)
    reg = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], dtype=float)
    assert min_dihedral_angle(reg, [[0, 1, 2, 3]])[0] == pytest.approx(np.degrees(np.arccos(1 / 3)), abs=1e-9)
    sliver = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 1e-9]])
    q3 = cell_quality(sliver, [[0, 1, 2, 3]])
    assert q3["radius_ratio"][0] < 1e-6 and q3["min_dihedral_angle"][0] < 1e-5


def _l_mask(h=64, w=64):
    """An L: a tall bar on the left (rows 4..59) and a foot along the bottom (rows 44..59) to the right.
    Only the bar reaches the top of the object."""
    m = np.zeros((h, w), np.uint8)
    m[4:60, 4:20] = 1
    m[44:60, 4:60] = 1
    return m


def test_2d_level_files_open_upright(tmp_path):
    from hdmesh import mesh2d

    mask = _l_mask()
    h = mesh2d(texture(*mask.shape, seed=5), mask=mask, nodes=120, levels=3)
    write_hierarchy_files(tmp_path, h, {})
    for k, lv in enumerate(h.levels):
        r = meshio.read(tmp_path / f"level_{lv.level:02d}.vtu")
        x, y = r.points[:, 0], r.points[:, 1]
        top = np.argmax(y)
        assert x[top] < 21, "the topmost point must lie in the bar, the part at the top of the image"
        assert -y[top] == h.points[r.point_data["node_id"]][:, 1].min()  # y = -row: the smallest row
        foot = x > 30
        assert foot.any() and y[foot].max() < y[top] - 20  # the foot is low, as in the image
        assert np.array_equal(x, h.points[r.point_data["node_id"], 0])  # x = column
        t = r.cells[0].data
        e1, e2 = r.points[t[:, 1]] - r.points[t[:, 0]], r.points[t[:, 2]] - r.points[t[:, 0]]
        assert (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0] > 0).all()  # counter-clockwise seen from +z
        assert r.field_data["y_up"].tolist() == [1]
    # the API keeps image coordinates unless asked: y is the row, as scipy and scikit-image index
    m = h.to_meshio(0)
    assert np.array_equal(m.points[:, :2], h.world_points(0)) and m.info["field_data"]["y_up"].tolist() == [0]


def test_y_up_and_write_vtu_checks(tmp_path):
    with pytest.raises(InvalidShapeError, match="y_up needs 2D"):
        y_up(np.zeros((3, 3)), [[0, 1, 2, 0]])
    mesh = meshio.Mesh(np.zeros((3, 3)), [("triangle", np.array([[0, 1, 2]]))])
    with pytest.raises(InvalidShapeError, match="finite"):
        write_vtu(tmp_path / "a.vtu", mesh, {"alpha": np.array([np.inf])})
    write_vtu(tmp_path / "b.vtu", mesh, {"x": np.array([0.1, 1e-300, -2.5]), "n": np.array([3, -4])})
    r = meshio.read(tmp_path / "b.vtu")
    assert r.field_data["x"].tolist() == [0.1, 1e-300, -2.5] and r.field_data["n"].tolist() == [3, -4]


def test_pyvista_reads_the_level_files(hier, folder):
    pv = pytest.importorskip("pyvista")
    for k, lv in enumerate(hier.levels):
        g = pv.read(folder / f"level_{lv.level:02d}.vtu")
        m = hier.to_meshio(k, y_up=True)
        assert np.array_equal(np.asarray(g.points), m.points)
        assert np.asarray(g.field_data["level"]).tolist() == [lv.level]
        assert np.array_equal(np.asarray(g.point_data["coarsest_level"]), m.point_data["coarsest_level"])
        assert np.allclose(np.asarray(g.cell_data["radius_ratio"]), m.cell_data["radius_ratio"][0])
        grid = hier.to_pyvista(k, y_up=True)
        assert np.array_equal(np.asarray(grid.points), m.points)
        assert set(grid.field_data.keys()) == set(m.info["field_data"])
    summary = json.loads((folder / "summary.json").read_text())
    assert len(summary["levels"]) == hier.n_levels


def test_field_data_of_a_mask_alpha_level():
    from hdmesh.mesh import Hierarchy, Level

    h = small_mesh3d()
    lv = h.levels[0]
    masked = Level(lv.level, lv.node_ids, lv.simplices, lv.is_boundary, (), {"alpha": {"mode": "mask", "keep": "-"}})
    fd = Hierarchy(h.kind, h.points, [masked], h.frame).to_meshio(0).info["field_data"]
    assert fd["alpha_mode"].tolist() == [ALPHA_MODES["mask"]] and "alpha" not in fd and "dmax" not in fd
