"""The atomic output folder and the common writers."""

import json
import os

import meshio
import numpy as np
import pytest

from hdmesh.mesh import Frame, Hierarchy, Level
from hdmesh.io.manifest import MANIFEST_NAME, write_manifest
from hdmesh.io.outputs import atomic_output_dir, write_hierarchy_files, write_json


def _tiny3d():
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]])
    lv = Level(0, np.arange(5), [[0, 1, 2, 3], [1, 2, 3, 4]][:1], [1, 1, 1, 1, 0], info={"alpha": 1.0})
    return Hierarchy("3d", pts, [lv], Frame(np.array([1.0, 2.0, 3.0]), 0.5))


def test_failure_leaves_nothing_and_keeps_old(tmp_path):
    target = tmp_path / "out"
    target.mkdir()
    (target / "summary.json").write_text("{}")  # an earlier hdmesh result (its manifest lists its files)
    (target / "old.txt").write_text("keep me")
    write_manifest(target)
    with pytest.raises(RuntimeError):
        with atomic_output_dir(target) as tmp:
            (open(os.path.join(tmp, "half.txt"), "w")).close()
            raise RuntimeError("boom")
    assert sorted(os.listdir(tmp_path)) == ["out"]
    assert sorted(os.listdir(target)) == [MANIFEST_NAME, "old.txt", "summary.json"]


def test_success_replaces_whole_folder(tmp_path):
    target = tmp_path / "out"
    target.mkdir()
    (target / "summary.json").write_text("{}")  # an earlier hdmesh result (its manifest lists its files)
    (target / "stale.txt").write_text("x")
    write_manifest(target)
    with atomic_output_dir(target) as tmp:
        write_json(os.path.join(tmp, "summary.json"), {"b": np.int64(2), "a": np.float32(0.5)})
    assert sorted(os.listdir(target)) == [MANIFEST_NAME, "summary.json"]
    assert json.loads((target / "summary.json").read_text()) == {"a": 0.5, "b": 2}
    assert sorted(os.listdir(tmp_path)) == ["out"]


def test_vtu_has_world_coordinates_and_point_data(tmp_path):
    h = _tiny3d()
    write_hierarchy_files(tmp_path, h, {"levels": h.level_table()})
    m = meshio.read(tmp_path / "level_00.vtu")
    assert np.allclose(m.points, h.frame.to_world(h.points))
    assert m.point_data["node_id"].tolist() == [0, 1, 2, 3, 4]
    assert m.point_data["is_boundary"].tolist() == [1, 1, 1, 1, 0]
    assert m.cells_dict["tetra"].tolist() == [[0, 1, 2, 3]]
    first = (tmp_path / "level_00.vtu").read_bytes()
    write_hierarchy_files(tmp_path, h, {"levels": h.level_table()})
    assert (tmp_path / "level_00.vtu").read_bytes() == first


def test_folder_with_other_files_is_refused(tmp_path):
    from hdmesh.errors import OptionError

    target = tmp_path / "photos"
    target.mkdir()
    (target / "holiday.jpg").write_text("precious")
    with pytest.raises(OptionError, match="not an hdmesh output"):
        with atomic_output_dir(target):
            pass
    assert os.listdir(target) == ["holiday.jpg"]
