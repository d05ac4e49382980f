"""Writing a hierarchy's output folder atomically.

Every command that writes a folder (``mesh2d``, ``mesh3d``, ``decode``,
``track``) builds it under a temporary sibling and renames it into place at
the end, so a failure never leaves a half-written ``DIR``.  The common files:

* ``level_<k>.vtu``: the level's simplices (meshio), point data ``node_id``
  (global id) and ``is_boundary`` (0/1), coordinates in world units;
* ``summary.json``: whatever the command puts in it, ``levels`` included;
* ``hierarchy.npz``: :meth:`hdmesh.Hierarchy.save`.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile

import numpy as np

from hdmesh.errors import OptionError
from hdmesh.io.interop import meshio_mesh

__all__ = ["atomic_output_dir", "write_file_atomic", "write_level_vtu", "write_json", "json_default",
           "same_json", "write_hierarchy_files"]


@contextlib.contextmanager
def atomic_output_dir(path, *, protect=()):
    """Yield a temporary folder that replaces ``path`` only if the block succeeds.

    An existing ``path`` is replaced whole (its old files do not linger); only an empty folder or
    an earlier hdmesh result (a folder with a ``summary.json``) is replaced.  Refused with
    :class:`hdmesh.errors.OptionError` (before anything is written): an empty path, the current
    folder or one above it (``-o .`` would delete the files the user is working among), a path
    that exists and is not a folder, a parent folder that cannot be created or written, and a
    folder that holds one of the paths in ``protect`` (the command's inputs: ``mesh2d img/a.png
    -o img`` would delete the image folder).
    """
    path = _checked_output_dir(path, protect)
    parent = os.path.dirname(path) or "."
    try:
        os.makedirs(parent, exist_ok=True)
        tmp = tempfile.mkdtemp(prefix="." + os.path.basename(path) + ".tmp-", dir=parent)
    except OSError as exc:
        raise OptionError(f"-o {path}: cannot write there ({exc.strerror or exc})") from None
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o777 & ~umask)  # mkdtemp's 0700 would hide the results from other users
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    old = None
    try:
        if os.path.exists(path):
            old = tempfile.mkdtemp(prefix="." + os.path.basename(path) + ".old-", dir=parent)
            os.rmdir(old)
            os.replace(path, old)
        os.replace(tmp, path)
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        if old is not None and os.path.exists(old) and not os.path.exists(path):
            os.replace(old, path)
        raise OptionError(f"-o {path}: cannot replace it ({exc.strerror or exc})") from None
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def write_file_atomic(path, data: bytes) -> None:
    """Write ``data`` to a temporary file beside ``path``, then rename it into place.

    A failure leaves an existing ``path`` as it was and no temporary file behind.  Refused with
    :class:`hdmesh.errors.OptionError`: an empty path, a path that is a folder, and a place that
    cannot be written.  The file follows the umask (``mkstemp`` alone would make it 0600).
    """
    raw = os.fspath(path)
    if raw == "":
        raise OptionError("-o: the output file is empty; name a file")
    path = os.path.abspath(raw)
    if os.path.isdir(path):
        raise OptionError(f"-o {raw}: is a folder; name a file")
    folder = os.path.dirname(path) or "."
    try:
        os.makedirs(folder, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix="." + os.path.basename(path) + ".tmp-", dir=folder)
    except OSError as exc:
        raise OptionError(f"-o {raw}: cannot write there ({exc.strerror or exc})") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise OptionError(f"-o {raw}: cannot write it ({exc.strerror or exc})") from None
        raise


def _checked_output_dir(path, protect=()) -> str:
    """The absolute output folder ``path``, refused where replacing it would destroy other files."""
    raw = os.fspath(path)
    if raw == "":
        raise OptionError("-o: the output folder is empty; name a folder")
    path = os.path.abspath(raw)
    try:
        above_cwd = os.path.commonpath([path, os.path.abspath(os.getcwd())]) == path
    except (OSError, ValueError):  # no current folder (deleted), or another drive
        above_cwd = False
    if above_cwd:
        raise OptionError(f"-o {raw}: is the current folder or one above it; it would be replaced whole, "
                          f"name a new or an output folder instead")
    if os.path.lexists(path) and not os.path.isdir(path):
        raise OptionError(f"-o {raw}: exists and is not a folder")
    for item in protect:
        if item is None:
            continue
        inp = os.path.abspath(os.fspath(item))
        if os.path.commonpath([path, inp]) == path:
            raise OptionError(f"-o {raw}: holds the input {os.fspath(item)}; it would be replaced whole, "
                              f"name another output folder")
    if os.path.isdir(path) and os.listdir(path) and not os.path.isfile(os.path.join(path, "summary.json")):
        # only an earlier hdmesh result (it has a summary.json) or an empty folder is replaced whole
        raise OptionError(f"-o {raw}: is a folder with other files in it (not an hdmesh output); "
                          f"name a new folder")
    return path


def write_json(path, doc) -> None:
    """Write ``doc`` as stable, sorted, indented JSON (byte-identical for equal input)."""
    with open(path, "w", encoding="utf-8") as fh:
        json.dump(doc, fh, indent=2, sort_keys=True, default=json_default)
        fh.write("\n")


def json_default(o):
    """``json.dump``'s ``default`` for numpy scalars and arrays (int, float, bool, list)."""
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.bool_):
        return bool(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def same_json(a, b) -> bool:
    """Whether ``a`` and ``b`` are the same JSON document (as :func:`write_json` writes them: a tuple
    is a list, a numpy scalar its Python value, NaN is NaN); Python's ``==`` for what JSON cannot hold.

    >>> same_json({"a": (1, 2), "b": float("nan")}, {"b": float("nan"), "a": [1, 2]})
    True
    """
    if a is b:
        return True
    try:
        return (json.dumps(a, sort_keys=True, default=json_default)
                == json.dumps(b, sort_keys=True, default=json_default))
    except (TypeError, ValueError):
        try:
            return bool(a == b)
        except (TypeError, ValueError):
            return False


def write_level_vtu(path, hierarchy, k: int) -> None:
    """Write level ``k`` of ``hierarchy`` as a VTU file readable by meshio and ParaView.

    The conversion of :func:`hdmesh.io.interop.meshio_mesh` (as ``Hierarchy.to_meshio``), with
    point data ``node_id`` and ``is_boundary`` only.
    """
    import meshio

    m = hierarchy.mesh(k)
    mesh = meshio_mesh(m.points, m.simplices, {"node_id": m.node_ids, "is_boundary": m.is_boundary})
    # binary + zlib: compact, and deterministic (no timestamps), so reruns are byte-identical
    meshio.vtu.write(path, mesh, binary=True, compression="zlib")


def write_hierarchy_files(folder, hierarchy, summary: dict) -> None:
    """Write ``level_<k>.vtu`` for every level, ``hierarchy.npz`` and ``summary.json`` into ``folder``."""
    for k in range(hierarchy.n_levels):
        write_level_vtu(os.path.join(folder, f"level_{hierarchy.levels[k].level}.vtu"), hierarchy, k)
    hierarchy.save(os.path.join(folder, "hierarchy.npz"))
    write_json(os.path.join(folder, "summary.json"), summary)
