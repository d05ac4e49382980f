"""The ParaView collections: levels.pvd in every result folder, frames*.pvd beside tracked meshes."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from hdmesh.cli import main

from ._images import texture


def _steps(path):
    root = ET.parse(path).getroot()
    assert root.tag == "VTKFile" and root.get("type") == "Collection"
    return [(int(d.get("timestep")), d.get("file")) for d in root.iter("DataSet")]


def test_levels_pvd_lists_every_level_and_opens_in_pyvista(tmp_path):
    from PIL import Image

    Image.fromarray(texture(60, 70, 1)).save(tmp_path / "f.png")
    assert main(["mesh2d", str(tmp_path / "f.png"), "-o", str(tmp_path / "o"), "--nodes", "60", "--levels", "3",
                 "--no-png"]) == 0
    steps = _steps(tmp_path / "o" / "levels.pvd")
    assert steps == [(0, "level_00.vtu"), (1, "level_01.vtu"), (2, "level_02.vtu")]
    assert all((tmp_path / "o" / f).is_file() for _, f in steps)
    pv = pytest.importorskip("pyvista")
    import meshio

    reader = pv.get_reader(str(tmp_path / "o" / "levels.pvd"))  # a time series: one level per step
    assert list(reader.time_values) == [0, 1, 2]
    for t, f in steps:
        reader.set_active_time_value(t)
        grid = reader.read()[0]
        assert np.array_equal(np.asarray(grid.points), meshio.read(tmp_path / "o" / f).points)
