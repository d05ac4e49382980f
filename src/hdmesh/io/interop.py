"""One mesh level as other libraries' objects: meshio (a dependency) and pyvista (optional).

Arrays in, objects out: these functions know nothing of :class:`hdmesh.Hierarchy`; its
``to_meshio`` / ``to_pyvista`` and the VTU writer (:mod:`hdmesh.io.outputs`) hand them a level's
arrays, so there is one conversion.  The conventions, shared by every file hdmesh writes:

* points are float64 world coordinates with three columns; 2D points get ``z = 0`` (VTK, ParaView
  and meshio's writers expect 3D points);
* cells are ``"triangle"`` (3 ids a row) or ``"tetra"`` (4), int64 indices into the points;
* a boolean point array is written as uint8 (VTK has no boolean arrays).
"""

from __future__ import annotations

import importlib

import numpy as np

from hdmesh.errors import InvalidShapeError, MissingDependencyError

__all__ = ["meshio_mesh", "pyvista_grid", "optional_import", "world_xyz"]

CELL_TYPES = {3: "triangle", 4: "tetra"}


def optional_import(module: str, *, extra: str, purpose: str):
    """Import ``module`` or raise :class:`~hdmesh.errors.MissingDependencyError` saying how to install it.

    Examples
    --------
    >>> optional_import("json", extra="none", purpose="reading JSON").__name__
    'json'
    >>> optional_import("no_such_module_here", extra="demo", purpose="the demo")
    Traceback (most recent call last):
    ...
    hdmesh.errors.MissingDependencyError: the demo needs no_such_module_here, ...: pip install 'hdmesh[demo]' ...
    """
    try:
        return importlib.import_module(module)
    except ImportError:
        raise MissingDependencyError(f"{purpose} needs {module}, which is not installed: "
                                     f"pip install 'hdmesh[{extra}]' (or pip install {module})") from None


def world_xyz(points) -> np.ndarray:
    """``points`` (n, 2) or (n, 3) as a new float64 (n, 3) array, 2D points at ``z = 0``."""
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] not in (2, 3):
        raise InvalidShapeError(f"points must have shape (n, 2) or (n, 3), got {pts.shape}")
    if pts.shape[1] == 2:
        return np.column_stack([pts, np.zeros(len(pts))])
    return pts.copy()


def _cells(simplices) -> tuple[str, np.ndarray]:
    s = np.asarray(simplices, dtype=np.int64)
    if s.ndim != 2 or s.shape[1] not in CELL_TYPES:
        raise InvalidShapeError(f"simplices must have shape (m, 3) or (m, 4), got {s.shape}")
    return CELL_TYPES[s.shape[1]], s.copy()


def _point_arrays(point_data) -> dict:
    out = {}
    for name, a in (point_data or {}).items():
        a = np.asarray(a)
        out[name] = a.astype(np.uint8) if a.dtype == bool else a.copy()
    return out


def meshio_mesh(points, simplices, point_data=None, *, cell_data=None, info=None):
    """A :class:`meshio.Mesh` of one simplex block (new, writable arrays).

    Parameters
    ----------
    points : array_like of shape (n, 2) or (n, 3)
        World coordinates (2D ones get ``z = 0``).
    simplices : array_like of shape (m, 3) or (m, 4), int
        Indices into ``points``: ``"triangle"`` or ``"tetra"`` cells.
    point_data : dict of str to array_like of shape (n,), optional
        Point arrays, written in this order (boolean ones as uint8).
    cell_data : dict of str to array_like of shape (m,), optional
        Per-simplex arrays (meshio's ``cell_data[name] = [array]`` of the one block).
    info : optional
        Stored as ``mesh.info`` (meshio keeps it in memory; no writer stores it).

    Examples
    --------
    >>> m = meshio_mesh([[0, 0], [1, 0], [0, 1]], [[0, 1, 2]], {"is_boundary": [True, True, False]})
    >>> m.points.tolist(), m.cells[0].type, m.point_data["is_boundary"].dtype.name
    ([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], 'triangle', 'uint8')
    """
    import meshio

    cells = {name: [a] for name, a in _point_arrays(cell_data).items()}
    return meshio.Mesh(world_xyz(points), [_cells(simplices)], point_data=_point_arrays(point_data),
                       cell_data=cells, info=info)


def pyvista_grid(points, simplices, point_data=None, field_data=None, *, cell_data=None):
    """A :class:`pyvista.UnstructuredGrid` of one simplex block (needs pyvista: ``pip install 'hdmesh[pyvista]'``).

    The same conventions as :func:`meshio_mesh`; ``cell_data`` (name -> (m,) array) goes into the
    grid's cell data, ``field_data`` (name -> array) into its field data, which VTK keeps in its files.

    Examples
    --------
    >>> g = pyvista_grid([[0, 0], [1, 0], [0, 1]], [[0, 1, 2]], field_data={"level": [0]})  # doctest: +SKIP
    >>> g.n_points, g.n_cells, g.field_data["level"].tolist()  # doctest: +SKIP
    (3, 1, [0])
    """
    pv = optional_import("pyvista", extra="pyvista", purpose="to_pyvista")
    kind, cells = _cells(simplices)
    cell_type = pv.CellType.TRIANGLE if kind == "triangle" else pv.CellType.TETRA
    grid = pv.UnstructuredGrid({cell_type: cells}, world_xyz(points))
    for name, a in _point_arrays(point_data).items():
        grid.point_data[name] = a
    for name, a in _point_arrays(cell_data).items():
        grid.cell_data[name] = a
    for name, a in (field_data or {}).items():
        grid.field_data[name] = np.asarray(a)
    return grid
