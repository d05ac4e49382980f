"""Writing results without ever losing a user's data.

Every command that writes a folder (``mesh2d``, ``mesh3d``, ``decode``, ``track``, ``demo``)
builds it under a temporary sibling and renames it into place at the end, so a failure never
leaves a half-written ``DIR`` (docs/outputs.md).  The rules, checked before anything is written:

* ``DIR`` is replaced only where that loses nothing of the user's: it is new, empty, or an
  earlier result whose ``.hdmesh-manifest.json`` lists everything in it
  (:mod:`hdmesh.io.manifest`); anything else needs ``force`` (``--force``).
* never the current folder or one above it, never a folder that holds an input, never a file;
  a symbolic link is followed (the link stays, its folder is replaced), a dangling one refused.
* an ``OSError`` while writing (no space left, no permission) is one :class:`WriteError` naming
  the file and the reason, after the temporary folder has been removed.

The common files:

* ``level_<k>.vtu`` (``k`` zero-padded: ``level_00.vtu``, :mod:`hdmesh.io.vtkfiles`) and
  ``levels.pvd``: the level's simplices (meshio), coordinates in world units (2D: ``x = column,
  y = -row``), point data ``node_id``, ``is_boundary``, ``coarsest_level``, cell quality, field
  data (:mod:`hdmesh.mesh.levelfile`);
* ``summary.json``: whatever the command puts in it, ``levels`` included (valid JSON: a measure
  that is NaN or infinite is written as ``null``);
* ``hierarchy.npz``: :meth:`hdmesh.Hierarchy.save`;
* ``.hdmesh-manifest.json``: every other file's path and size.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile


from hdmesh.errors import HdmeshError, InputError, OptionError, OutputRefusedError, WriteError
from hdmesh.io.jsonsafe import finite_or_null, json_default
from hdmesh.io.manifest import ownership_problem, write_manifest
from hdmesh.io.vtkfiles import level_file_name, level_name_width, write_vtu
from hdmesh.kernel.quantization import frame_problem

__all__ = ["atomic_output_dir", "write_file_atomic", "checked_output_file", "write_level_vtu", "write_json",
           "json_text", "json_default", "same_json", "write_hierarchy_files", "write_pvd", "write_level_files",
           "level_file_names"]


@contextlib.contextmanager
def atomic_output_dir(path, *, protect=(), force: bool = False):
    """Yield a temporary folder that replaces ``path`` only if the block succeeds.

    An existing ``path`` is replaced whole (its old files do not linger), and only where that loses
    nothing of the user's: an empty folder, or an earlier result whose manifest lists every file in
    it; ``force=True`` (``--force``) replaces any folder.  The folder written gets its manifest.
    Refused (before anything is written) with :class:`hdmesh.errors.OptionError` for an empty path
    or ``-`` and with :class:`hdmesh.errors.OutputRefusedError` (CLI exit 1) for the rest: the current folder or one above it (``-o .`` would delete the files the user is working
    among), a path that exists and is not a folder, a dangling symbolic link, a folder that holds
    one of the paths in ``protect`` (the command's inputs: ``mesh2d img/a.png -o img`` would
    delete the image folder; even with ``force``), and a folder that is not ours (without
    ``force``; checked again just before replacing it).  An ``OSError`` in the block or while
    replacing becomes :class:`hdmesh.errors.WriteError`, the temporary folder removed.
    """
    raw, path = _checked_output_dir(path, protect, force)
    parent = os.path.dirname(path)
    try:
        os.makedirs(parent, exist_ok=True)
        tmp = tempfile.mkdtemp(prefix="." + os.path.basename(path) + ".tmp-", dir=parent)
    except OSError as exc:
        raise WriteError(f"-o {raw}: cannot write there ({exc.strerror or exc})", raw, exc.strerror) from None
    umask = os.umask(0)
    os.umask(umask)
    try:
        os.chmod(tmp, 0o777 & ~umask)  # mkdtemp's 0700 would hide the results from other users
        yield tmp
        write_manifest(tmp)
    except BaseException as exc:
        _remove_tree(tmp)
        if isinstance(exc, WriteError) or (isinstance(exc, OSError) and not isinstance(exc, HdmeshError)):
            raise _write_error(exc, tmp, raw) from None
        raise
    try:
        _checked_output_dir(raw, protect, force, real=path)  # the folder may have changed meanwhile
    except HdmeshError:
        _remove_tree(tmp)
        raise
    old = None
    try:
        if os.path.lexists(path):
            old = tempfile.mkdtemp(prefix="." + os.path.basename(path) + ".old-", dir=parent)
            os.rmdir(old)
            os.replace(path, old)
        os.replace(tmp, path)
    except OSError as exc:
        _remove_tree(tmp)
        if old is not None and os.path.lexists(old) and not os.path.lexists(path):
            os.replace(old, path)
        raise WriteError(f"-o {raw}: cannot replace it ({exc.strerror or exc})", raw, exc.strerror) from None
    if old is not None:
        _remove_tree(old)


def _remove_tree(path) -> None:
    """Remove a folder we made, also where a sub-folder lost its write permission."""
    shutil.rmtree(path, ignore_errors=True)
    if os.path.lexists(path) and not os.path.islink(path):
        for root, dirs, _ in os.walk(path):
            for d in [root, *(os.path.join(root, d) for d in dirs)]:
                with contextlib.suppress(OSError):
                    os.chmod(d, 0o700)
        shutil.rmtree(path, ignore_errors=True)


def _write_error(exc, tmp: str, raw: str) -> WriteError:
    """One line naming the file (as the user will know it: ``DIR/level_00.vtu``) and the OS reason."""
    if isinstance(exc, WriteError):
        name, reason = exc.path, exc.reason or str(exc)
    else:
        name, reason = exc.filename, exc.strerror or str(exc)
    shown = raw
    if isinstance(name, (str, bytes, os.PathLike)):
        name = os.fsdecode(name)
        full = os.path.abspath(name)
        try:
            inside = os.path.commonpath([full, tmp]) == tmp
        except ValueError:
            inside = False
        if inside:
            rel = os.path.relpath(full, tmp)
            shown = raw if rel == "." else os.path.join(raw, rel)
        else:
            return WriteError(f"-o {raw}: {name}: {reason}; nothing was written", name, reason)
    return WriteError(f"-o {raw}: cannot write {shown} ({reason}); nothing was written", shown, reason)


def checked_output_file(path, *, protect=(), replaces=None, force: bool = False) -> str:
    """The real absolute path that :func:`write_file_atomic` writes for ``-o path``, or a refusal.

    Refused: an empty path (:class:`hdmesh.errors.OptionError`); with
    :class:`hdmesh.errors.OutputRefusedError`: a folder, a dangling symbolic link (a link to a file is followed: the
    file is replaced, the link kept), one of the files in ``protect`` (the command's inputs,
    compared by real path and by ``samefile``: ``encode h.npz -o h.npz``; even with ``force``),
    and, where ``replaces = (magic, what)`` is given and not ``force``, an existing non-empty file
    that does not begin with ``magic`` (not one of ours: ``encode DIR -o notes.txt``).
    """
    raw = os.fspath(path)
    if raw == "":
        raise OptionError("-o: the output file is empty; name a file")
    path = _followed(raw)
    if os.path.isdir(path):
        raise OutputRefusedError(f"-o {raw}: is a folder; name a file")
    for item in protect:
        if item is not None and _same_file(path, item):
            raise OutputRefusedError(f"-o {raw}: is the input {os.fspath(item)}; it would be overwritten, "
                              f"name another file")
    if replaces is not None and not force and os.path.isfile(path):
        magic, what = replaces
        try:
            with open(path, "rb") as fh:
                head = fh.read(len(magic))
        except OSError:
            head = b""
        if head and head != magic:
            raise OutputRefusedError(f"-o {raw}: exists and is not {what}; give --force to replace it, "
                              f"or name another file")
    return path


def write_file_atomic(path, data: bytes, *, protect=(), replaces=None, force: bool = False) -> None:
    """Write ``data`` to a temporary file beside ``path``, then rename it into place.

    A failure leaves an existing ``path`` as it was and no temporary file behind.  Refused as
    :func:`checked_output_file` says; a place that cannot be
    written raises :class:`hdmesh.errors.WriteError`.  The file follows the umask (``mkstemp``
    alone would make it 0600).
    """
    raw = os.fspath(path)
    path = checked_output_file(raw, protect=protect, replaces=replaces, force=force)
    folder = os.path.dirname(path)
    try:
        os.makedirs(folder, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix="." + os.path.basename(path) + ".tmp-", dir=folder)
    except OSError as exc:
        raise WriteError(f"-o {raw}: cannot write there ({exc.strerror or exc})", raw, exc.strerror) from None
    try:
        _write_fd(fd, data)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise WriteError(f"-o {raw}: cannot write it ({exc.strerror or exc}); nothing was written",
                             raw, exc.strerror) from None
        raise


def _write_fd(fd: int, data: bytes) -> None:
    with os.fdopen(fd, "wb") as fh:
        fh.write(data)


def _followed(raw: str) -> str:
    """The absolute path that ``-o raw`` writes: a symbolic link followed (refused if dangling)."""
    path = os.path.abspath(raw)
    if os.path.islink(path):
        target = os.path.realpath(path)
        if not os.path.exists(target):
            raise OutputRefusedError(f"-o {raw}: is a symbolic link to {target}, which does not exist; "
                              f"name the target itself")
    return os.path.realpath(path)


def _variants(item) -> set:
    """The ways a path may name a place: as given, fully resolved, and resolved but for its last part
    (a link inside a folder is deleted with the folder)."""
    a = os.path.abspath(os.fspath(item))
    return {a, os.path.realpath(a), os.path.join(os.path.realpath(os.path.dirname(a)), os.path.basename(a))}


def _within(inner: str, outer: str) -> bool:
    try:
        return os.path.commonpath([inner, outer]) == outer
    except ValueError:  # another drive
        return False


def _same_file(path: str, item) -> bool:
    if any(v == path for v in _variants(item)):
        return True
    try:
        return os.path.samefile(path, os.fspath(item))
    except OSError:
        return False


def _checked_output_dir(path, protect=(), force: bool = False, *, real: str | None = None):
    """``(as given, real absolute path)`` of the output folder ``path``, refused where replacing it
    would destroy other files."""
    raw = os.fspath(path)
    if raw == "":
        raise OptionError("-o: the output folder is empty; name a folder")
    if raw == "-":
        raise OptionError("-o -: this command writes a folder of files; only a single stream goes to standard "
                          "output (hdmesh encode DIR -o -)")
    given = os.path.abspath(raw)
    path = real or _followed(raw)
    try:
        cwd = os.getcwd()
        above_cwd = any(_within(c, o) for c in _variants(cwd) for o in {given, path})
    except OSError:  # no current folder (deleted)
        above_cwd = False
    if above_cwd:
        raise OutputRefusedError(f"-o {raw}: is the current folder or one above it; it would be replaced whole, "
                          f"name a new or an output folder instead")
    if os.path.lexists(path) and not os.path.isdir(path):
        raise OutputRefusedError(f"-o {raw}: exists and is not a folder")
    for item in protect:
        if item is None:
            continue
        if any(_within(v, o) for v in _variants(item) for o in {given, path}):
            raise OutputRefusedError(f"-o {raw}: holds the input {os.fspath(item)}; it would be replaced whole, "
                              f"name another output folder")
    if not force and os.path.isdir(path):
        problem = ownership_problem(path)
        if problem:
            raise OutputRefusedError(f"-o {raw}: {problem}; give --force to replace it whole, or name another folder")
    return raw, path


def write_json(path, doc) -> None:
    """Write ``doc`` as stable, sorted, indented JSON (byte-identical for equal input).

    Always valid JSON: a NaN or infinite value (a PSNR over an empty mask, a measure of an empty
    level) is written as ``null``.
    """
    text = json_text(doc)
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(text + "\n")


def json_text(doc) -> str:
    """The text :func:`write_json` writes (without its final newline), for ``--json`` on stdout."""
    return json.dumps(finite_or_null(doc), indent=2, sort_keys=True, default=json_default, allow_nan=False)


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

    ``hierarchy.to_meshio(k, y_up=True)`` (:mod:`hdmesh.mesh.levelfile`): points in world units, 2D in
    the viewers' frame ``x = column, y = -row``; point data ``node_id``, ``is_boundary``,
    ``coarsest_level``; cell data ``radius_ratio`` and ``min_angle`` / ``min_dihedral_angle``; and its
    ``info["field_data"]`` as the file's VTK field data (:func:`hdmesh.io.vtkfiles.write_vtu`).
    """
    if len(hierarchy.points):
        problem = frame_problem(hierarchy.frame.origin, hierarchy.frame.scale, hierarchy.points.min(axis=0),
                                hierarchy.points.max(axis=0))
        if problem:
            raise InputError(f"{os.path.basename(os.fspath(path))}: {problem}")
    mesh = hierarchy.to_meshio(k, y_up=True)
    # binary + zlib: compact, and deterministic (no timestamps), so reruns are byte-identical
    write_vtu(path, mesh, mesh.info["field_data"], compression="zlib")


def level_file_names(hierarchy, ext: str = "vtu") -> list:
    """The level files' names, finest first: ``level_00.vtu`` ... (:func:`hdmesh.io.vtkfiles.level_file_name`)."""
    width = level_name_width(lv.level for lv in hierarchy.levels)
    return [level_file_name(lv.level, width, ext) for lv in hierarchy.levels]


def write_level_files(folder, hierarchy) -> list:
    """Write every level's VTU (:func:`write_level_vtu`) and ``levels.pvd`` (the collection ParaView
    opens as one series, a level per time step, level 0 the finest first) into ``folder``; returns the
    VTU names."""
    names = level_file_names(hierarchy)
    for k, name in enumerate(names):
        write_level_vtu(os.path.join(folder, name), hierarchy, k)
    write_pvd(os.path.join(folder, "levels.pvd"), [(lv.level, name) for lv, name in zip(hierarchy.levels, names)])
    return names


def write_hierarchy_files(folder, hierarchy, summary: dict) -> None:
    """Write the level files (:func:`write_level_files`: ``level_<k>.vtu``, ``levels.pvd``),
    ``hierarchy.npz`` and ``summary.json`` into ``folder``."""
    write_level_files(folder, hierarchy)
    hierarchy.save(os.path.join(folder, "hierarchy.npz"))
    write_json(os.path.join(folder, "summary.json"), summary)


def write_pvd(path, steps) -> None:
    """A ParaView collection file: ``steps`` is ``[(time step, relative file name), ...]``; ParaView (and
    ``pyvista.read``) open it as one series, here the levels in order (level 0, the finest, first)."""
    rows = "".join(f'    <DataSet timestep="{int(t)}" part="0" file="{name}"/>\n' for t, name in steps)
    text = ('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
            f"  <Collection>\n{rows}  </Collection>\n</VTKFile>\n")
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(text)
