"""Models in meshio's formats (VTU, VTK, MSH, MEDIT, XDMF, ...): the input of ``hdmesh mesh3d``.

:func:`read_meshio_model` reads any file meshio reads whose suffix no reader of
:mod:`hdmesh.io.models` claims (those keep their own parsers: ``.off``, ``.obj``, ``.ply``,
``.stl``, and ``.vol``, which is a raw volume here, not netgen's mesh).  hdmesh's own level files
(``level_00.vtu`` ...) are such models: ``mesh3d`` reads its output back.

* the points: every point of the file, (n, 3) float64 (2D points get ``z = 0``);
* the faces: the triangles of a surface, else the boundary faces of its tetrahedra (the faces held
  by one tetrahedron), else none; other cell types are read for their points only.

``mesh3d`` builds its hierarchy from the points (the faces are for callers that want a surface).
Every failure is one :class:`hdmesh.errors.ReadError` line naming the file.
"""

from __future__ import annotations

import contextlib
import io as _io
import os
import warnings

import numpy as np

from hdmesh.errors import ReadError

__all__ = ["read_meshio_model", "meshio_suffix", "OWN_SUFFIXES"]

#: suffixes meshio knows that hdmesh.io.models reads itself (or, ``.vol``, reads as something else)
OWN_SUFFIXES = (".off", ".obj", ".ply", ".stl", ".vol")


def meshio_suffix(path) -> str | None:
    """The meshio format suffix ``path`` ends with (the longest, ``.vol.gz`` before ``.gz``), or None
    where it has none or one that :data:`OWN_SUFFIXES` claims.

    >>> meshio_suffix("out/level_00.vtu"), meshio_suffix("a.MSH"), meshio_suffix("cat.off"), meshio_suffix("x.png")
    ('.vtu', '.msh', None, None)
    """
    import meshio

    name = os.fspath(path).lower()
    for ext in sorted(meshio.extension_to_filetypes, key=lambda e: (-len(e), e)):
        if name.endswith(ext):
            return None if ext in OWN_SUFFIXES else ext
    return None


def _boundary_faces(tets: np.ndarray) -> np.ndarray:
    """Faces held by one tetrahedron, each as it appears in it (sorted rows, for a stable order)."""
    faces = np.concatenate([tets[:, [1, 2, 3]], tets[:, [0, 3, 2]], tets[:, [0, 1, 3]], tets[:, [0, 2, 1]]])
    keys = np.sort(faces, axis=1)
    _, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    once = counts[inverse.ravel()] == 1
    out = faces[once]
    return out[np.lexsort(np.sort(out, axis=1).T[::-1])]


def read_meshio_model(path):
    """``(points, faces)`` of a model meshio reads (see the module docstring).

    Returns
    -------
    points : ndarray of shape (n, 3), float64
    faces : ndarray of shape (f, 3), int64, or None
        Triangles (of the surface, or the tetrahedra's boundary), indices into ``points``.

    Raises
    ------
    ReadError
        No such file, a file meshio cannot read, or a mesh without points.
    """
    import meshio

    path = os.fspath(path)
    if not os.path.isfile(path):
        raise ReadError(f"{path}: no such file")
    try:
        # meshio warns and prints on some files, and sys.exit()s on a few broken ones: not ours to show
        with warnings.catch_warnings(), contextlib.redirect_stderr(_io.StringIO()), \
                contextlib.redirect_stdout(_io.StringIO()):
            warnings.simplefilter("ignore")
            mesh = meshio.read(path)
    except SystemExit:
        raise ReadError(f"{path}: meshio cannot read it (a malformed file)") from None
    except Exception as exc:  # noqa: BLE001 - meshio raises many types (ReadError, KeyError, struct.error, ...)
        reason = " ".join(str(exc).split())[:200] or type(exc).__name__
        raise ReadError(f"{path}: meshio cannot read it ({type(exc).__name__}: {reason})") from None
    pts = np.asarray(mesh.points, dtype=np.float64)
    if pts.ndim != 2 or len(pts) == 0 or pts.shape[1] not in (2, 3):
        raise ReadError(f"{path}: the mesh has no points" if pts.size == 0 else
                        f"{path}: the mesh's points have shape {pts.shape}; expected (n, 2) or (n, 3)")
    if pts.shape[1] == 2:
        pts = np.column_stack([pts, np.zeros(len(pts))])
    blocks = {}
    for block in mesh.cells:
        blocks.setdefault(block.type, []).append(np.asarray(block.data, dtype=np.int64))
    faces = None
    if "triangle" in blocks:
        faces = np.concatenate(blocks["triangle"])
    elif "tetra" in blocks:
        faces = _boundary_faces(np.concatenate(blocks["tetra"]))
    if faces is not None and len(faces) and (faces.min() < 0 or faces.max() >= len(pts)):
        raise ReadError(f"{path}: a cell refers to a point the file does not have")
    return np.ascontiguousarray(pts), faces
