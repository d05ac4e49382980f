"""Reading the inputs of :func:`hdmesh.mesh3d`: point sets, surface meshes, volumes.

Point sets and models (the vertices of a surface mesh are its nodes; its
faces, read by :func:`read_faces`, bound the solid :func:`hdmesh.mesh3d` meshes):

========================  ===================================================
``.off``                  OFF, NOFF (with normals), COFF, CNOFF: own parser
                          (the first three numbers of each vertex line)
``.ply``, ``.stl``        meshio
``.obj``                  a plain ``v x y z`` line parser (meshio refuses
                          files whose ``vt`` count differs from the ``v``
                          count, e.g. ``spot.obj``)
``.xyz``, ``.csv``,       text, one point a line, the first three columns
``.txt``, ``.pts``        (comma or white space separated, ``#`` comments,
                          one header line allowed)
``.npy``                  (n, >=3) array: points; 3-D array: a volume
any other meshio format   ``.vtu``, ``.vtk``, ``.msh``, ``.mesh``, ``.xdmf``,
                          ``.med``, ``.inp``, ... through meshio
                          (:mod:`hdmesh.io.meshmodels`; hdmesh's own
                          ``level_00.vtu`` included)
========================  ===================================================

Volumes: ``.raw`` / ``.bin`` / ``.vol`` headerless voxels, with
``shape=(Z, Y, X)`` (x fastest) and a numpy ``dtype``; when ``shape`` is not
given it is taken from a name like ``tooth_103x94x161_uint8.raw`` (Open SciVis
naming: X x Y x Z, then the dtype).  ``.npy`` with ``ndim == 3``.  A byte count
that does not match the shape is an error.  NIfTI-1/2 (``.nii``, ``.nii.gz``)
through nibabel (the optional extra ``hdmesh[nifti]``): the voxels (scaled by
the header's slope and intercept) and the voxel-to-world affine, so that the
nodes of :func:`hdmesh.mesh3d` lie in the scanner's world coordinates
(millimetres), anisotropic voxels included; a 4-D file must hold one volume.

Every failure is a :class:`hdmesh.errors.ReadError` naming the file.
"""

from __future__ import annotations

import contextlib
import itertools
import os
import re

import numpy as np

from hdmesh.errors import ReadError
from hdmesh.io.meshmodels import meshio_suffix, read_meshio_model

__all__ = ["read_input", "read_points", "read_faces", "one_read", "FACE_FORMATS", "read_volume", "read_nifti", "is_nifti", "POINT_FORMATS",
           "VOLUME_FORMATS"]

POINT_FORMATS = (".off", ".ply", ".stl", ".obj", ".xyz", ".csv", ".txt", ".pts", ".npy")
#: formats whose faces :func:`read_faces` reads
FACE_FORMATS = (".off", ".ply", ".stl", ".obj")
VOLUME_FORMATS = (".raw", ".bin", ".vol", ".npy", ".nii", ".nii.gz")


def _ext(path) -> str:
    return os.path.splitext(os.fspath(path))[1].lower()


def is_nifti(path) -> bool:
    name = os.fspath(path).lower()
    return name.endswith(".nii") or name.endswith(".nii.gz")


def read_nifti(path):
    """A NIfTI volume as ``(volume (Z, Y, X) ndarray, affine (4, 4) float64)``.

    ``affine`` maps voxel indices ``(x, y, z, 1)`` (x = the file's first axis) to world coordinates
    (the header's sform, else qform, as nibabel chooses).  Needs nibabel (``pip install
    'hdmesh[nifti]'``).
    """
    path = os.fspath(path)
    try:
        import nibabel
    except ImportError:
        raise ReadError(f"{path}: reading NIfTI needs nibabel (pip install 'hdmesh[nifti]')") from None
    try:
        img = nibabel.load(path)
        data = np.asanyarray(img.dataobj)
        affine = np.asarray(img.affine, dtype=np.float64)
    except Exception as exc:  # noqa: BLE001 - nibabel raises many kinds for a damaged file
        raise ReadError(f"{path}: not a readable NIfTI file ({type(exc).__name__}: {exc})") from None
    while data.ndim > 3 and data.shape[-1] == 1:
        data = data[..., 0]
    if data.ndim != 3:
        raise ReadError(f"{path}: NIfTI data of shape {data.shape}: one 3-D volume is needed "
                        "(a 4-D series must hold a single volume)")
    if affine.shape != (4, 4) or not np.all(np.isfinite(affine)) or abs(np.linalg.det(affine[:3, :3])) == 0:
        raise ReadError(f"{path}: the NIfTI header's voxel-to-world affine is not invertible")
    return np.ascontiguousarray(np.transpose(data, (2, 1, 0))), affine


def read_input(path, *, shape=None, dtype=None):
    """Read ``path`` into ``("points", (n, 3) float64)`` or ``("volume", 3-D ndarray)``."""
    path = os.fspath(path)
    ext = _ext(path)
    if not os.path.exists(path):
        raise ReadError(f"{path}: no such file")
    if ext in (".raw", ".bin", ".vol"):
        return "volume", read_volume(path, shape=shape, dtype=dtype)
    if is_nifti(path):
        return "volume", read_nifti(path)[0]
    if ext == ".npy":
        arr = _load_npy(path)
        if arr.ndim == 3:
            return "volume", arr
        return "points", _points_from_array(arr, path)
    return "points", read_points(path)


def _load_npy(path):
    try:
        return np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError) as exc:
        raise ReadError(f"{path}: not a readable .npy file ({exc})") from None


def _points_from_array(arr, path) -> np.ndarray:
    if arr.ndim != 2 or arr.shape[1] < 3 or not np.issubdtype(arr.dtype, np.number):
        raise ReadError(f"{path}: expected an (n, 3) numeric array of points or a 3-D volume, got shape "
                        f"{arr.shape} of {arr.dtype}")
    return np.ascontiguousarray(arr[:, :3], dtype=np.float64)


def read_points(path) -> np.ndarray:
    """The points of a point-set or mesh file, (n, 3) float64 (see the module docstring for formats)."""
    path = os.fspath(path)
    ext = _ext(path)
    if not os.path.exists(path):
        raise ReadError(f"{path}: no such file")
    try:
        if ext == ".off":
            pts = _read_off(path)
        elif ext == ".obj":
            pts = _read_obj(path)
        elif ext in (".ply", ".stl"):
            pts = _read_meshio(path)
        elif ext in (".xyz", ".csv", ".txt", ".pts"):
            pts = _read_text(path)
        elif ext == ".npy":
            pts = _points_from_array(_load_npy(path), path)
        elif meshio_suffix(path):
            pts = read_meshio_model(path)[0]
        else:
            raise ReadError(f"{path}: unknown format {ext or '(no extension)'!r}; known: "
                            f"{', '.join(POINT_FORMATS + VOLUME_FORMATS[:-1])} and meshio's (.vtu, .vtk, .msh, ...)")
    except ReadError:
        raise
    except (ValueError, OSError, UnicodeDecodeError, IndexError, KeyError) as exc:
        raise ReadError(f"{path}: not a readable {ext[1:].upper()} file ({exc})") from None
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) == 0:
        raise ReadError(f"{path}: no points found")
    return pts


def read_faces(path, n_vertices: int) -> np.ndarray:
    """The triangles of a surface file, (m, 3) int64 vertex rows (0-based), m = 0 for a point set.

    Polygons are split into fans from their first corner (the corner order and so the orientation are
    kept); OBJ ``v/vt/vn`` corners and negative (relative) indices are understood.  A face that names a
    vertex outside ``0 .. n_vertices - 1``, or an index that is not an integer (NaN, 1.5), is a
    :class:`~hdmesh.errors.ReadError` naming the face.  Formats other than :data:`FACE_FORMATS` have none.
    """
    path = os.fspath(path)
    ext = _ext(path)
    if ext not in FACE_FORMATS:
        return np.zeros((0, 3), np.int64)
    try:
        if ext == ".off":
            polys = _off_faces(path)
        elif ext == ".obj":
            polys = _obj_faces(path, n_vertices)
        else:
            polys = _meshio_faces(path)
    except ReadError:
        raise
    except (ValueError, OSError, UnicodeDecodeError, IndexError, KeyError) as exc:
        raise ReadError(f"{path}: its faces are not readable ({exc})") from None
    if isinstance(polys, np.ndarray):  # the common case, all triangles: checked at once
        bad = np.flatnonzero(((polys < 0) | (polys >= n_vertices)).any(axis=1))
        if len(bad):
            row = polys[bad[0]]
            v = int(row[(row < 0) | (row >= n_vertices)][0])
            raise ReadError(f"{path}: face {int(bad[0])} names vertex {v}, but the file has {n_vertices} "
                            f"vertices (0..{n_vertices - 1})")
        return np.ascontiguousarray(polys, dtype=np.int64).reshape(-1, 3)
    tris = []
    for k, poly in enumerate(polys):
        if len(poly) < 3:
            raise ReadError(f"{path}: face {k} has {len(poly)} corners (a face needs 3 or more)")
        bad = [v for v in poly if not 0 <= v < n_vertices]
        if bad:
            raise ReadError(f"{path}: face {k} names vertex {bad[0]}, but the file has {n_vertices} vertices "
                            f"(0..{n_vertices - 1})")
        tris.extend((poly[0], poly[i], poly[i + 1]) for i in range(1, len(poly) - 1))
    return np.array(tris, dtype=np.int64).reshape(-1, 3)


def _uniform_rows(lines, width=None):
    """The numbers of ``lines`` as an (n, k) float64 array when every line has the same count k of
    numbers (``width``: that count is required), else None: one C parse of the joined text instead of
    a float() per token (a 10^5-vertex OFF in 0.05 s instead of 0.5 s).

    Each line gets a ``nan`` after its numbers: the lines all have k numbers exactly when the parse
    gives n rows of k + 1 whose last column, and only it, is NaN (a line of k - 1 next to one of k + 1
    would move a ``nan`` into another column; a NaN in the data itself falls back to the caller's
    line-by-line reading and its messages)."""
    import warnings

    if not lines:
        return None
    k = len(lines[0].split())
    if width is not None and k != width:
        return None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # older numpy warns and stops early at a token not a number
            arr = np.fromstring(" nan\n".join(lines) + " nan", sep=" ")
    except ValueError:  # numpy >= 2.x raises there instead
        return None
    if len(arr) != (k + 1) * len(lines):
        return None
    arr = arr.reshape(len(lines), k + 1)
    if not np.isnan(arr[:, k]).all() or np.isnan(arr[:, :k]).any():
        return None
    return np.ascontiguousarray(arr[:, :k])


def _index(token: str, path: str, k: int) -> int:
    try:
        v = float(token)
    except ValueError:
        raise ReadError(f"{path}: face {k} has a vertex index {token!r} that is not a number") from None
    if not np.isfinite(v) or v != int(v):
        raise ReadError(f"{path}: face {k} has a vertex index {token!r} that is not an integer")
    return int(v)


def _off_faces(path):
    it = _lines(path)
    tokens = next(it).split()
    counts = tokens[1:] or next(it, "").split()
    nv = int(counts[0])
    nf = int(counts[1]) if len(counts) > 1 else 0
    for _ in itertools.islice(it, max(nv, 0)):
        pass
    polys = []
    rest = list(itertools.islice(it, max(nf, 0)))  # a forged count stops at the file's end
    if len(rest) < nf:
        raise ReadError(f"{path}: header says {nf} faces, file ends after {len(rest)}")
    if nf:
        # the common case, all triangles: one numpy parse (a NaN or 1.5 falls to the checks below)
        arr = _uniform_rows(rest, 4)
        if arr is not None and (arr[:, 0] == 3).all() and np.isfinite(arr).all() and (arr == np.rint(arr)).all():
            return arr[:, 1:].astype(np.int64)
    it = iter(rest)
    for k in range(nf):
        line = next(it, None)
        if line is None:
            raise ReadError(f"{path}: header says {nf} faces, file ends after {k}")
        parts = line.split()
        n = _index(parts[0], path, k)
        if len(parts) < n + 1:
            raise ReadError(f"{path}: face {k} says {n} corners but lists {len(parts) - 1}")
        polys.append([_index(t, path, k) for t in parts[1:n + 1]])
    return polys


def _obj_faces(path, n_vertices):
    lines = [line[2:] for line in _lines(path) if line.startswith("f ") or line.startswith("f\t")]
    # the common case, all triangles: the corners' vertex numbers (before any /vt/vn) in one numpy parse;
    # anything else (polygons, a bad index) falls to the per-corner reading and its messages
    plain = [re.sub(r"/\S*", "", line) for line in lines] if lines and "/" in lines[0] else lines
    arr = _uniform_rows(plain, 3)
    if arr is not None and np.isfinite(arr).all() and (arr == np.rint(arr)).all():
        idx = arr.astype(np.int64)
        return np.where(idx > 0, idx - 1, np.where(idx < 0, n_vertices + idx, -1))
    polys = []
    for k, line in enumerate(lines):
        idx = [_index(t.split("/")[0], path, k) for t in line.split()]
        # OBJ is 1-based; negative indices count back from the end (the vertices read so far; the files
        # here list every vertex first)
        polys.append([v - 1 if v > 0 else (n_vertices + v if v < 0 else -1) for v in idx])
    return polys


def _meshio_faces(path):
    import contextlib
    import io as _io
    import warnings

    import meshio

    with warnings.catch_warnings(), contextlib.redirect_stderr(_io.StringIO()), \
            contextlib.redirect_stdout(_io.StringIO()):
        warnings.simplefilter("ignore")
        try:
            mesh = meshio.read(path)
        except SystemExit:
            raise ReadError(f"{path}: meshio cannot read it") from None
        except Exception as exc:  # noqa: BLE001 - meshio raises many types
            raise ReadError(f"{path}: meshio cannot read it ({type(exc).__name__}: {exc})") from None
    polys = []
    for block in mesh.cells:
        if block.type in ("triangle", "quad") or block.type.startswith("polygon"):
            data = np.asarray(block.data)
            if np.issubdtype(data.dtype, np.floating) and not np.isfinite(data).all():
                raise ReadError(f"{path}: a face has a NaN vertex index")
            if block.type == "triangle" and len(mesh.cells) == 1:
                return data.astype(np.int64)  # one triangle block: the array as it is
            polys.extend([[int(v) for v in row] for row in data.tolist()])
    return polys


def _lines(path):
    """The file's non-empty lines, ``#`` comments and outer white space stripped (an iterator); inside
    :func:`one_read` of ``path``, the text is read and split once for all readers."""
    key = os.fspath(path)
    if key in _ONE_READ:
        if _ONE_READ[key] is None:
            _ONE_READ[key] = _line_list(path)
        return iter(_ONE_READ[key])
    return iter(_line_list(path))


def _line_list(path):
    with open(path, encoding="utf-8", errors="strict") as fh:
        text = fh.read()
    raw = text.splitlines()
    if "#" in text:
        raw = [line.split("#", 1)[0] for line in raw]
    return [line for line in map(str.strip, raw) if line]


#: the paths inside :func:`one_read` -> their lines (None until first read)
_ONE_READ: dict = {}


@contextlib.contextmanager
def one_read(path):
    """A block in which :func:`read_points` / :func:`read_input` and :func:`read_faces` of the text file
    ``path`` share one reading of it (an OFF or OBJ surface is otherwise read and split twice)."""
    key = os.fspath(path)
    _ONE_READ.setdefault(key, None)
    try:
        yield
    finally:
        _ONE_READ.pop(key, None)


def _read_off(path) -> np.ndarray:
    it = _lines(path)
    head = next(it, None)
    if head is None:
        raise ReadError(f"{path}: empty file")
    tokens = head.split()
    if not tokens[0].upper().endswith("OFF"):
        raise ReadError(f"{path}: not an OFF file (first word {tokens[0]!r})")
    if tokens[0].upper().startswith("4") or tokens[0].upper().startswith("N") and "4" in tokens[0]:
        raise ReadError(f"{path}: 4-D OFF is not supported")
    counts = tokens[1:]
    if not counts:
        counts = next(it, "").split()
    if len(counts) < 1:
        raise ReadError(f"{path}: OFF header without vertex count")
    nv = int(counts[0])
    block = list(itertools.islice(it, max(nv, 0)))  # a forged count stops at the file's end
    if len(block) < nv:
        raise ReadError(f"{path}: header says {nv} vertices, file ends after {len(block)}")
    arr = _uniform_rows(block)
    if arr is not None and arr.shape[1] >= 3:
        return np.ascontiguousarray(arr[:, :3])
    rows = [[float(v) for v in line.split()[:3]] for line in block]
    _check_three(rows, path, "vertex")
    arr = np.array(rows, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ReadError(f"{path}: a vertex line has fewer than 3 coordinates")
    return arr


def _check_three(rows, path, what) -> None:
    """A one-line error naming the first row with fewer than 3 coordinates."""
    short = next((k for k, r in enumerate(rows) if len(r) < 3), None)
    if short is not None:
        raise ReadError(f"{path}: {what} {short} has {len(rows[short])} coordinates (3 needed)")


def _read_obj(path) -> np.ndarray:
    lines = [line[2:] for line in _lines(path) if line.startswith("v ") or line.startswith("v\t")]
    if not lines:
        raise ReadError(f"{path}: no 'v' vertex lines")
    arr = _uniform_rows(lines)  # one numpy parse when every 'v' line has the same count of numbers
    if arr is not None and arr.shape[1] >= 3:
        return np.ascontiguousarray(arr[:, :3])
    rows = [[float(v) for v in line.split()[:3]] for line in lines]
    _check_three(rows, path, "'v' line")
    arr = np.array(rows, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ReadError(f"{path}: a 'v' line has fewer than 3 coordinates")
    return arr


def _read_meshio(path) -> np.ndarray:
    import warnings

    import meshio

    if _ext(path) == ".ply":
        with open(path, "rb") as fh:
            if fh.read(3) != b"ply":
                raise ReadError(f"{path}: not a PLY file (no 'ply' magic)")
    import contextlib
    import io as _io

    try:
        # meshio probes binary STL first and warns on ASCII files, and prints its own messages before a
        # sys.exit() on some broken PLY files: none of that is ours to show
        with warnings.catch_warnings(), contextlib.redirect_stderr(_io.StringIO()), \
                contextlib.redirect_stdout(_io.StringIO()):
            warnings.simplefilter("ignore")
            mesh = meshio.read(path)
    except SystemExit:  # meshio sys.exit()s on some malformed PLY files
        raise ReadError(f"{path}: meshio cannot read it (malformed {_ext(path)[1:].upper()} file)") from None
    except Exception as exc:  # meshio raises many types (ReadError, struct.error, ...)
        raise ReadError(f"{path}: meshio cannot read it ({type(exc).__name__}: {exc})") from None
    pts = np.asarray(mesh.points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] < 3:
        raise ReadError(f"{path}: the mesh has no 3-D points")
    return np.ascontiguousarray(pts[:, :3])


def _read_text(path) -> np.ndarray:
    rows = []
    for k, line in enumerate(_lines(path)):
        parts = re.split(r"[,;\s]+", line.strip(",; \t"))
        try:
            vals = [float(v) for v in parts[:3]]
        except ValueError:
            if k == 0:
                continue  # one header line
            raise ReadError(f"{path}: line {k + 1} is not numeric: {line[:40]!r}") from None
        if len(vals) < 3:
            raise ReadError(f"{path}: line {k + 1} has fewer than 3 columns")
        rows.append(vals)
    if not rows:
        raise ReadError(f"{path}: no points found")
    return np.array(rows, dtype=np.float64)


_NAME_SHAPE = re.compile(r"(\d+)x(\d+)x(\d+)")
_NAME_DTYPE = re.compile(r"(uint8|uint16|int8|int16|uint32|int32|float32|float64)")


def read_volume(path, *, shape=None, dtype=None) -> np.ndarray:
    """A headerless raw volume as an array of shape ``(Z, Y, X)``.

    ``shape``: ``(Z, Y, X)`` (a ``"ZxYxX"`` string is accepted); when None it
    is read from the file name (``..._XxYxZ_dtype.raw``).  ``dtype``: numpy
    dtype name (default from the name, else ``uint8``).
    """
    path = os.fspath(path)
    name = os.path.basename(path)
    if shape is None:
        m = _NAME_SHAPE.search(name)
        if not m:
            raise ReadError(f"{path}: raw volume needs a shape (--shape ZxYxX), none given and none in the name")
        x, y, z = (int(v) for v in m.groups())
        shape = (z, y, x)
    elif isinstance(shape, str):
        shape = parse_shape(shape)
    shape = tuple(int(v) for v in shape)
    if len(shape) != 3 or min(shape) < 1:
        raise ReadError(f"{path}: volume shape must be 3 positive sizes, got {shape}")
    if dtype is None:
        m = _NAME_DTYPE.search(name)
        dtype = m.group(1) if m else "uint8"
    try:
        dt = np.dtype(dtype)
    except TypeError:
        raise ReadError(f"{path}: unknown dtype {dtype!r}") from None
    size = os.path.getsize(path)
    need = int(np.prod(shape)) * dt.itemsize
    if size != need:
        raise ReadError(f"{path}: {size} bytes, but shape {'x'.join(map(str, shape))} of {dt.name} needs {need}")
    return np.fromfile(path, dtype=dt).reshape(shape)


def parse_shape(text: str) -> tuple:
    """``"161x94x103"`` -> ``(161, 94, 103)`` (Z, Y, X)."""
    try:
        vals = tuple(int(v) for v in re.split(r"[x,X ]", text.strip()) if v)
    except ValueError:
        raise ReadError(f"shape {text!r}: expected ZxYxX, e.g. 161x94x103") from None
    if len(vals) != 3:
        raise ReadError(f"shape {text!r}: expected three sizes ZxYxX")
    return vals
