"""What one level file holds: the arrays behind ``Hierarchy.to_meshio`` / ``to_pyvista`` and ``level_<k>.vtu``.

One composition, so the files, the meshio object and the pyvista grid never disagree:

* points: the level's world coordinates (:meth:`Hierarchy.mesh`), 2D ones in image coordinates
  (``x`` column, ``y`` row) or, with ``y_up``, in the viewers' frame of
  :func:`hdmesh.io.vtkfiles.y_up` (``x = column, y = -row``, triangles kept counter-clockwise);
* point data ``node_id`` (int64), ``is_boundary`` (uint8 0/1), ``coarsest_level`` (int64);
* cell data (:func:`hdmesh.geometry.cellquality.cell_quality`, as float32): ``radius_ratio`` (2r/R
  for triangles, 3r/R for tetrahedra) and ``min_angle`` (2D) or ``min_dihedral_angle`` (3D), degrees;
* field data (:func:`level_field_data`).
"""

from __future__ import annotations

import numpy as np

from hdmesh.geometry.cellquality import cell_quality
from hdmesh.io.vtkfiles import y_up as _y_up

__all__ = ["level_arrays", "level_field_data", "alpha_world", "ALPHA_MODES"]

#: ``alpha_mode`` field data codes (VTU field data holds numbers only)
ALPHA_MODES = {"hull": 0, "global": 1, "fixed": 2, "local": 3, "mask": 4}


def alpha_world(desc, scale: float):
    """The alpha of a level in world units: a list of floats (one value, or one per non-empty region in
    ``local`` mode), empty for the convex hull (``hull``: no radius bound) and for a ``mask`` (kept
    tetrahedra listed one by one, no radius).

    The rule of :func:`hdmesh.tetra3d.alpha.alpha_values_world`, which the layout keeps above the data
    model; ``tests/test_levelfile.py`` checks that the two agree.

    >>> alpha_world({"mode": "global", "value": 4}, 0.25), alpha_world({"mode": "hull"}, 2.0)
    ([1.0], [])
    """
    mode = desc.get("mode")
    if mode in ("hull", "mask"):
        return []
    if mode == "local":
        counts = desc.get("counts") or [1] * len(desc["values"])
        return [float(v) * scale for v, c in zip(desc["values"], counts) if c > 0]
    return [float(desc["value"]) * scale]


def level_field_data(hierarchy, k: int, *, y_up: bool = False) -> dict:
    """The field data of level ``levels[k]``: name -> 1-D numeric array.

    ``level`` (the level number), ``levels`` (how many the hierarchy has), ``dimension`` (2 or 3: the
    hierarchy's kind), ``nodes``, ``boundary_nodes``, ``simplices`` (triangles or tetrahedra),
    ``dmax`` (world units; levels made by a removal step), 3D: ``alpha`` (world units; absent for the
    hull and a mask, one value per region for local alpha) and ``alpha_mode`` (:data:`ALPHA_MODES`), 2D:
    ``y_up`` (1 where the points are in the viewers' frame ``x = column, y = -row``, 0 in image
    coordinates).
    """
    lv = hierarchy.levels[k]
    out = {"level": [lv.level], "levels": [hierarchy.n_levels], "dimension": [hierarchy.dim],
           "nodes": [lv.n_nodes], "boundary_nodes": [lv.n_boundary], "simplices": [len(lv.simplices)]}
    out = {name: np.array(v, dtype=np.int64) for name, v in out.items()}
    if isinstance(lv.info.get("dmax"), (int, float)) and np.isfinite(lv.info["dmax"]):
        out["dmax"] = np.array([float(lv.info["dmax"])])
    alpha = lv.info.get("alpha")
    if isinstance(alpha, dict) and alpha.get("mode") in ALPHA_MODES:
        values = alpha_world(alpha, hierarchy.frame.scale)
        if values:
            out["alpha"] = np.array(values, dtype=np.float64)
        out["alpha_mode"] = np.array([ALPHA_MODES[alpha["mode"]]], dtype=np.int64)
    if hierarchy.dim == 2:
        out["y_up"] = np.array([int(bool(y_up))], dtype=np.int64)
    return out


def level_arrays(hierarchy, k: int, *, y_up: bool = False):
    """``(points, simplices, point_data, cell_data, field_data)`` of level ``levels[k]`` (new arrays).

    ``y_up`` applies to 2D only (3D points are world coordinates already).
    """
    m = hierarchy.mesh(k)
    points, simplices = np.array(m.points), np.array(m.simplices)
    if y_up and hierarchy.dim == 2:
        points, simplices = _y_up(points, simplices)
    point_data = {"node_id": m.node_ids, "is_boundary": m.is_boundary, "coarsest_level": m.coarsest_level}
    # float32 in the files: 7 digits are plenty to colour and histogram by, and per-cell float64 (which
    # compresses badly) more than doubled a 3D level file
    cells = {name: a.astype(np.float32) for name, a in cell_quality(points, simplices).items()}
    return points, simplices, point_data, cells, level_field_data(hierarchy, k, y_up=y_up)
