"""VTK files for ParaView: level file names, the 2D y-up frame, VTU files with field data.

* **Names**: ``level_<k>.vtu`` with ``k`` zero-padded to ``max(2, digits of the level count)``
  (:func:`level_file_name`), so a folder listing, a shell glob and ParaView's file dialog sort the
  levels in order (``level_02`` before ``level_10``).  The count is the largest level number plus
  one, so a partial decode (the coarse levels only) names its files as the full result does.
* **y up** (2D only; :func:`y_up`): hdmesh's 2D points are image coordinates, ``x`` the column and
  ``y`` the row, which grows downwards.  Files written for viewers flip it: ``x = column``,
  ``y = -row`` (row 0 at ``y = 0``, the image below it), and swap the last two corners of every
  triangle so that triangles stay counter-clockwise (normals along ``+z``).  The rule needs no
  image height, so ``mesh2d``, ``decode`` of a lean stream and ``track`` write the same
  coordinates; the files say so in their field data (``y_up = 1``).
* **Field data** (:func:`write_vtu`): meshio's VTU writer drops ``field_data`` (for meshio it means
  gmsh physical groups), so the arrays are added to the file as a VTK ``<FieldData>`` block, one
  ASCII ``DataArray`` each, numbers written with Python's ``repr`` (they read back exactly).  Only
  numeric arrays: meshio's VTU reader knows no string arrays.
"""

from __future__ import annotations

import os

import numpy as np

from hdmesh.errors import HdmeshError, InvalidShapeError

__all__ = ["level_name_width", "level_file_name", "y_up", "write_vtu", "Y_UP_RULE"]

#: the 2D rule, as the documentation and the files' field data state it
Y_UP_RULE = "x = column, y = -row"


def level_name_width(level_numbers) -> int:
    """Digits of the level number in file names: ``max(2, digits of (largest level number + 1))``.

    >>> level_name_width([0, 1, 2, 3]), level_name_width(range(100)), level_name_width([])
    (2, 3, 2)
    """
    nums = [int(v) for v in level_numbers]
    return max(2, len(str(max(nums) + 1))) if nums else 2


def level_file_name(level: int, width: int = 2, ext: str = "vtu", *, prefix: str = "level_") -> str:
    """``level_<k>.<ext>`` with ``k`` zero-padded to ``width`` digits.

    >>> level_file_name(3), level_file_name(3, 3, "png")
    ('level_03.vtu', 'level_003.png')
    """
    return f"{prefix}{int(level):0{int(width)}d}.{ext}"


def y_up(points, simplices):
    """2D ``(points, simplices)`` in the viewers' frame: ``y -> -y``, triangles' last two corners swapped.

    ``points`` (n, 2) or (n, 3) (a third column is kept), ``simplices`` (m, 3); new arrays.

    >>> p, s = y_up([[0.0, 0.0], [2.0, 0.0], [0.0, 3.0]], [[0, 1, 2]])
    >>> p.tolist(), s.tolist()
    ([[0.0, -0.0], [2.0, -0.0], [0.0, -3.0]], [[0, 2, 1]])
    """
    p = np.array(points, dtype=np.float64)
    s = np.array(simplices, dtype=np.int64)
    if p.ndim != 2 or p.shape[1] not in (2, 3) or s.ndim != 2 or s.shape[1] != 3:
        raise InvalidShapeError(f"y_up needs 2D points (n, 2) and triangles (m, 3), got {p.shape} and {s.shape}")
    p[:, 1] = -p[:, 1]
    return p, s[:, [0, 2, 1]]


def _ascii(values: np.ndarray) -> str:
    if values.dtype.kind == "f":
        return " ".join(repr(float(v)) for v in values)
    return " ".join(str(int(v)) for v in values)


def _field_block(field_data: dict) -> bytes:
    rows = ["<FieldData>"]
    for name, arr in field_data.items():
        a = np.asarray(arr).ravel()
        if a.dtype.kind == "f":
            if not np.isfinite(a).all():  # VTK's ASCII parser reads no inf / nan
                raise InvalidShapeError(f"field data {name!r} must be finite, got {a.tolist()}")
            vtype, a = "Float64", a.astype(np.float64)
        elif a.dtype.kind in "iub":
            vtype, a = "Int64", a.astype(np.int64)
        else:
            raise InvalidShapeError(f"field data {name!r} must be numeric, got {a.dtype}")
        rows.append(f'<DataArray type="{vtype}" Name="{name}" NumberOfTuples="{len(a)}" format="ascii">')
        rows += [_ascii(a), "</DataArray>"]
    rows.append("</FieldData>")
    return ("\n".join(rows) + "\n").encode("ascii")


def write_vtu(path, mesh, field_data=None, *, compression="zlib") -> None:
    """Write ``mesh`` (a :class:`meshio.Mesh`) as binary VTU, with ``field_data`` (name -> numeric array)
    as the file's VTK field data.  Byte-stable: meshio writes no timestamp, and neither does this."""
    import meshio.vtu

    meshio.vtu.write(path, mesh, binary=True, compression=compression)
    if not field_data:
        return
    with open(path, "rb") as fh:
        text = fh.read()
    tag = b"<UnstructuredGrid>\n"
    at = text.find(tag)
    if at < 0:  # meshio's layout changed: better no file than a file without the field data
        os.unlink(path)
        raise HdmeshError(f"internal: {os.fspath(path)}: meshio wrote no <UnstructuredGrid> element")
    at += len(tag)
    with open(path, "wb") as fh:
        fh.write(text[:at] + _field_block(field_data) + text[at:])
