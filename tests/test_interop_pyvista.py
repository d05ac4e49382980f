"""Hierarchy.to_pyvista(k) where pyvista is installed, and the install hint where it is not."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from hdmesh.errors import HdmeshError, MissingDependencyError
from tests._codec_synth import synthetic_2d, synthetic_3d


@pytest.mark.parametrize("make", [lambda: synthetic_2d(1), lambda: synthetic_3d(4)])
def test_grid(make):
    pv = pytest.importorskip("pyvista")
    h = make()
    for k in (0, -1):
        g, m = h.to_pyvista(k), h.to_meshio(k)
        assert isinstance(g, pv.UnstructuredGrid)
        assert g.n_points == len(m.points) and g.n_cells == len(m.cells[0].data)
        assert np.array_equal(np.asarray(g.points, dtype=np.float64), m.points)
        cell = pv.CellType.TRIANGLE if h.dim == 2 else pv.CellType.TETRA
        assert set(np.asarray(g.celltypes).tolist()) == {int(cell)}
        assert np.array_equal(g.cells_dict[cell], m.cells[0].data)
        for name in ("node_id", "is_boundary", "coarsest_level"):
            assert np.array_equal(g.point_data[name], m.point_data[name]), name
        assert g.field_data["level"].tolist() == [h.levels[k].level]


def test_grid_survives_a_vtk_file(tmp_path):
    pv = pytest.importorskip("pyvista")
    h = synthetic_3d(4)
    h.to_pyvista(-1).save(tmp_path / "base.vtu")
    r = pv.read(tmp_path / "base.vtu")
    assert r.field_data["level"].tolist() == [h.levels[-1].level]
    assert np.array_equal(r.point_data["node_id"], h.levels[-1].node_ids)


def test_missing_pyvista_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "pyvista", None)  # ``import pyvista`` now raises ImportError
    h = synthetic_2d(1)
    with pytest.raises(MissingDependencyError, match=r"pip install 'hdmesh\[pyvista\]'") as info:
        h.to_pyvista(0)
    assert isinstance(info.value, ImportError) and isinstance(info.value, HdmeshError)
    assert "\n" not in str(info.value)
    assert h.to_meshio(0) is not None  # the rest works without it
