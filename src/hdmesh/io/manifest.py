"""The manifest of a result folder: which files hdmesh wrote, so that only those are ever replaced.

Every folder a command writes (``-o DIR``) holds ``.hdmesh-manifest.json``: the relative path
(``/``-separated) and size in bytes of every other file in it, and its sub-folders.  A later run
replaces an existing ``DIR`` whole only where that is safe (:func:`ownership_problem` returns
None): the folder is empty, or its manifest is readable and the folder holds nothing that the
manifest does not list (files the manifest lists may be missing; a listed file whose size changed
was edited, and counts as the user's).  Anything else — another file, a link, an old result that
has no manifest — is the user's, and ``-o`` refuses unless ``--force`` is given.

The manifest is written with sorted keys and no time stamp, so equal results give equal bytes.
"""

from __future__ import annotations

import json
import os

from hdmesh._version import __version__
from hdmesh.io.jsonsafe import loads_bounded

__all__ = ["MANIFEST_NAME", "write_manifest", "ownership_problem", "scan_folder"]

MANIFEST_NAME = ".hdmesh-manifest.json"
FORMAT = "hdmesh-output"
VERSION = 1
#: a manifest larger than this is not ours (a track of 10^4 frames lists about 1 MiB)
MAX_MANIFEST_BYTES = 64 * 2**20


def scan_folder(folder) -> tuple[dict, list, list]:
    """``(files, folders, others)`` below ``folder``: ``{relative path: size}`` of the regular files
    (the top-level manifest left out), the sub-folders, and every link or special file (not followed)."""
    files, folders, others = {}, [], []
    todo = [""]
    while todo:
        rel = todo.pop()
        with os.scandir(os.path.join(folder, rel) if rel else folder) as it:
            for e in it:
                r = f"{rel}/{e.name}" if rel else e.name
                if e.is_symlink():
                    others.append(r)
                elif e.is_dir(follow_symlinks=False):
                    folders.append(r)
                    todo.append(r)
                elif e.is_file(follow_symlinks=False):
                    files[r] = e.stat(follow_symlinks=False).st_size
                else:
                    others.append(r)
    files.pop(MANIFEST_NAME, None)
    return files, sorted(folders), sorted(others)


def write_manifest(folder) -> None:
    """Write ``folder/.hdmesh-manifest.json`` listing everything now in ``folder``."""
    files, folders, _ = scan_folder(folder)
    doc = {"format": FORMAT, "version": VERSION, "written_by": f"hdmesh {__version__}",
           "files": dict(sorted(files.items())), "folders": folders}
    with open(os.path.join(folder, MANIFEST_NAME), "w", encoding="utf-8") as fh:
        json.dump(doc, fh, indent=1, sort_keys=True)
        fh.write("\n")


def _read_manifest(path):
    """The manifest's ``(files, folders)``, or None where it is not a manifest hdmesh wrote."""
    try:
        if os.path.getsize(path) > MAX_MANIFEST_BYTES:
            return None
        with open(path, "rb") as fh:
            doc = loads_bounded(fh.read(), max_depth=4)
    except (OSError, ValueError):
        return None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT or not isinstance(doc.get("version"), int):
        return None
    files, folders = doc.get("files"), doc.get("folders", [])
    if (not isinstance(files, dict) or not isinstance(folders, list)
            or not all(isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in files.values())
            or not all(isinstance(f, str) for f in folders)):
        return None
    return files, set(folders)


def _some(names) -> str:
    names = sorted(names)
    return names[0] + (f" (and {len(names) - 1} more)" if len(names) > 1 else "")


def ownership_problem(folder) -> str | None:
    """None where replacing the existing folder ``folder`` loses nothing of the user's, else why not.

    The reason completes a sentence that begins with the folder's name.
    """
    try:
        entries = os.listdir(folder)
    except OSError as exc:
        return f"cannot be read ({exc.strerror or exc})"
    if not entries:
        return None
    mpath = os.path.join(folder, MANIFEST_NAME)
    if MANIFEST_NAME not in entries or os.path.islink(mpath) or not os.path.isfile(mpath):
        if "summary.json" in entries or "hierarchy.npz" in entries:
            return (f"looks like the result of an older hdmesh (it has no {MANIFEST_NAME} listing the files "
                    "hdmesh wrote), so its files cannot be told from yours")
        return f"is a folder with other files in it ({_some(entries)}; not an hdmesh output)"
    listed = _read_manifest(mpath)
    if listed is None:
        return f"has a {MANIFEST_NAME} that hdmesh cannot read"
    mfiles, mfolders = listed
    try:
        files, folders, others = scan_folder(folder)
    except OSError as exc:
        return f"cannot be read ({exc.strerror or exc})"
    if others:
        return f"holds {_some(others)}, a link or special file hdmesh did not write"
    extra = [f for f in files if f not in mfiles]
    if extra:
        return f"holds {_some(extra)}, which hdmesh did not write"
    changed = [f for f in files if files[f] != mfiles[f]]
    if changed:
        return f"holds {_some(changed)}, changed since hdmesh wrote it"
    extra = [d for d in folders if d not in mfolders]
    if extra:
        return f"holds the folder {_some(extra)}, which hdmesh did not write"
    return None
