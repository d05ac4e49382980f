"""Results on an fsspec ROOT (``-o s3://bucket/run``, ``-o file:///shared/run``): publishing a job's result.

A job of a batch whose ROOT is a URL writes its result into a worker-local folder
(``TMPDIR/hdmesh-out/<key>-<root digest>-<name>/``, atomically, as every command does), then :func:`publish`
copies it to ``ROOT/NAME``, and :func:`run_published` removes the local copy.  How the copy
becomes visible depends on what the filesystem can do:

* **a filesystem that renames** (``file://``, i.e. fsspec's ``LocalFileSystem``, also under a
  ``DirFileSystem``): the result is uploaded to the hidden sibling ``ROOT/.NAME.tmp-<id>`` and
  renamed into place (an earlier result first renamed aside to ``ROOT/.NAME.old-<id>``, then
  removed), exactly the local rule: ``ROOT/NAME`` is whole or absent; a killed upload leaves a
  hidden sibling that the next batch removes.
* **any other filesystem** (object stores: ``s3://``, ``gcs://``, ``az://``, ``memory://``, where a
  "move" is a copy and a delete, file by file): a stream (``encode``) is one object written by one
  ``put`` (whole or absent on an object store); a folder is written in place with its
  ``.hdmesh-manifest.json`` **last**, after an earlier result's manifest was deleted **first**.
  So the manifest marks a complete folder: ``--resume`` (:func:`remote_output_state`) accepts a
  folder only where the manifest parses and every file it lists is there with its size; a folder
  whose upload was cut short (no manifest, or files missing) is redone and overwritten.  Readers
  of a result on such a store should likewise wait for its manifest.

Needs ``fsspec`` (dask installs it).
"""

from __future__ import annotations

import json
import os
import posixpath
import uuid

__all__ = ["url_fs", "renames", "publish", "put_bytes", "remove", "download", "remote_output_state",
           "remote_figures", "run_published", "MANIFEST_NAME"]

MANIFEST_NAME = ".hdmesh-manifest.json"  # hdmesh.io.manifest.MANIFEST_NAME (the io stage is not imported here)


def url_fs(url):
    """``(filesystem, path)`` of an fsspec URL (``fsspec.core.url_to_fs``)."""
    import fsspec

    return fsspec.core.url_to_fs(url)


def renames(fs) -> bool:
    """Whether ``fs`` renames a file or folder in one step (so a result can appear whole)."""
    from fsspec.implementations.local import LocalFileSystem

    inner = getattr(fs, "fs", None)  # DirFileSystem wraps another filesystem
    return isinstance(fs, LocalFileSystem) or (type(fs).__name__ == "DirFileSystem"
                                               and isinstance(inner, LocalFileSystem))


def _parent(path: str) -> str:
    return posixpath.dirname(path.rstrip("/"))


def _sibling(path: str, kind: str) -> str:
    base = posixpath.basename(path.rstrip("/"))
    return posixpath.join(_parent(path), f".{base}.{kind}-{uuid.uuid4().hex[:10]}")


def _local_files(folder):
    """Every regular file below ``folder``: sorted ``/``-separated relative paths."""
    out = []
    for top, dirs, files in os.walk(folder):
        dirs.sort()
        rel = os.path.relpath(top, folder)
        for f in files:
            out.append(f if rel == "." else posixpath.join(*rel.split(os.sep), f))
    return sorted(out)


def _put_tree(fs, local, path, *, manifest_last: bool) -> None:
    files = _local_files(local)
    if manifest_last:
        files = [f for f in files if f != MANIFEST_NAME] + ([MANIFEST_NAME] if MANIFEST_NAME in files else [])
    fs.makedirs(path, exist_ok=True)
    made = {path}
    for rel in files:
        dest = posixpath.join(path, rel)
        parent = _parent(dest)
        if parent not in made:
            fs.makedirs(parent, exist_ok=True)
            made.add(parent)
        fs.put_file(os.path.join(local, *rel.split("/")), dest)


def remove(fs, path) -> None:
    """Remove the file or folder ``path`` if it is there (a folder's manifest first: from then on it is
    incomplete, whatever happens to the rest)."""
    try:
        if not fs.exists(path):
            return
        if fs.isdir(path):
            m = posixpath.join(path, MANIFEST_NAME)
            if fs.exists(m):
                fs.rm_file(m)
            fs.rm(path, recursive=True)
        else:
            fs.rm_file(path)
    except FileNotFoundError:
        pass


def publish(local, url) -> str:
    """Copy the result ``local`` (a folder or a file) to ``url``, replacing what is there (module docstring).

    Returns ``"renamed"`` or ``"manifest-last"`` (``"one-put"`` for a file on a non-renaming filesystem).
    """
    fs, path = url_fs(url)
    path = path.rstrip("/")
    parent = _parent(path)
    if parent:
        fs.makedirs(parent, exist_ok=True)
    is_dir = os.path.isdir(local)
    if not renames(fs):
        remove(fs, path)
        if is_dir:
            _put_tree(fs, local, path, manifest_last=True)
            return "manifest-last"
        fs.put_file(local, path)
        return "one-put"
    tmp = _sibling(path, "tmp")
    try:
        if is_dir:
            _put_tree(fs, local, tmp, manifest_last=False)
        else:
            fs.put_file(local, tmp)
        old = None
        if fs.exists(path):
            old = _sibling(path, "old")
            fs.mv(path, old, recursive=True)
        fs.mv(tmp, path, recursive=True)
    except BaseException:
        remove(fs, tmp)
        raise
    if old is not None:
        remove(fs, old)
    return "renamed"


def put_bytes(url, data: bytes) -> None:
    """Write one small file (the log) whole: a renamed sibling where the filesystem renames, else one put."""
    fs, path = url_fs(url)
    parent = _parent(path)
    if parent:
        fs.makedirs(parent, exist_ok=True)
    if not renames(fs):
        fs.pipe_file(path, data)
        return
    tmp = _sibling(path, "tmp")
    try:
        fs.pipe_file(tmp, data)
        fs.mv(tmp, path)
    except BaseException:
        remove(fs, tmp)
        raise


def download(url, local) -> None:
    """Copy the folder ``url`` (every file below it) into the new local folder ``local``."""
    fs, path = url_fs(url)
    path = path.rstrip("/")
    os.makedirs(local)
    for item in sorted(fs.find(path)):
        rel = posixpath.relpath(item, path)
        dest = os.path.join(local, *rel.split("/"))
        os.makedirs(os.path.dirname(dest), exist_ok=True)
        fs.get_file(item, dest)


def _cat(fs, path):
    try:
        return fs.cat_file(path)
    except FileNotFoundError:
        return None


def remote_output_state(command, url, summary_problem) -> str | None:
    """None when the result at ``url`` is complete and valid, else why not (the rule of
    :func:`hdmesh.batch.records.output_state`, read through fsspec).

    A folder also needs its ``.hdmesh-manifest.json`` to parse and every file it lists to be there with
    its size (an upload cut short is incomplete).  ``summary_problem(doc, command, has_hierarchy)`` is
    the local rule for the summary.
    """
    fs, path = url_fs(url)
    path = path.rstrip("/")
    if command == "encode":
        from hdmesh.codec import read_info
        from hdmesh.errors import HdmeshError

        data = _cat(fs, path)
        if data is None:
            return "no stream"
        try:
            info = read_info(data)
        except (HdmeshError, ValueError) as exc:
            return f"the stream does not parse ({exc})"
        return None if info.get("complete") else "the stream is incomplete"
    raw = _cat(fs, posixpath.join(path, MANIFEST_NAME))
    if raw is None:
        return "no result folder" if not fs.exists(path) else f"no {MANIFEST_NAME} (an upload that did not finish)"
    try:
        doc = json.loads(raw)
    except ValueError:
        doc = None
    listed = doc.get("files") if isinstance(doc, dict) and doc.get("format") == "hdmesh-output" else None
    if not isinstance(listed, dict):
        return f"{MANIFEST_NAME} does not parse"
    have = {posixpath.relpath(p, path): (info.get("size") if isinstance(info, dict) else None)
            for p, info in fs.find(path, detail=True).items()}
    for rel, size in sorted(listed.items()):
        if rel not in have:
            return f"{rel} is missing (an upload that did not finish)"
        if have[rel] is not None and have[rel] != size:
            return f"{rel} has {have[rel]} bytes, its manifest says {size}"
    summary = _cat(fs, posixpath.join(path, "summary.json"))
    if summary is None:
        return "no summary.json"
    try:
        sdoc = json.loads(summary)
    except ValueError as exc:
        return f"summary.json does not parse ({exc})"
    if not isinstance(sdoc, dict):
        return "summary.json is not an object"
    return summary_problem(sdoc, command, "hierarchy.npz" in have)


def remote_figures(command, url, figures_of) -> dict:
    """The figures of the result at ``url``: ``figures_of(command, summary doc or stream bytes)``."""
    try:
        fs, path = url_fs(url)
        path = path.rstrip("/")
        if command == "encode":
            data = _cat(fs, path)
            return {} if data is None else figures_of(command, data)
        raw = _cat(fs, posixpath.join(path, "summary.json"))
        return {} if raw is None else figures_of(command, json.loads(raw))
    except Exception:  # noqa: BLE001 - figures are a courtesy: the status says what happened
        return {}


def run_published(spec: dict, main) -> dict:
    """Run the job into a worker-local folder, then :func:`publish` it to its URL ``spec["output"]``.

    The record's ``output`` stays the URL; ``argv`` is the command line that ran (its ``-o`` the local
    folder, ``staged_output``, removed afterwards).  A failed upload fails the job (its error line).
    """
    import hashlib
    import re
    import shutil
    import tempfile

    from hdmesh.batch.remote import needs_staging
    from hdmesh.batch.worker import run_job, run_staged

    url = spec["output"]
    safe = re.sub(r"[^A-Za-z0-9._+-]", "_", spec["name"])
    # named by the job and its ROOT: the same job of two batches into two ROOTs on one machine never meet
    where = hashlib.sha256(url.encode("utf-8")).hexdigest()[:8]
    work = os.path.join(tempfile.gettempdir(), "hdmesh-out", f"{spec['key']}-{where}-{safe}")
    shutil.rmtree(work, ignore_errors=True)  # a dead worker's copy of this job
    local = os.path.join(work, posixpath.basename(spec["name"]))
    argv = list(spec["argv"])
    argv[-1] = local  # the batch puts "-o OUTPUT" last (hdmesh.batch.Job.argv)
    there = dict(spec, argv=argv, output=local)
    try:
        os.makedirs(work)
        rec = run_staged(there, main) if needs_staging(there) else run_job(there, main)
        rec["output"] = url
        rec["staged_output"] = local
        if rec["status"] == "ok":
            try:
                rec["upload"] = publish(local, url)
            except Exception as exc:  # noqa: BLE001 - any filesystem's error: the job fails, the batch goes on
                rec.update(status="failed", error=f"cannot write {url} ({type(exc).__name__}: {exc})".rstrip())
                rec.pop("upload", None)
        return rec
    finally:
        shutil.rmtree(work, ignore_errors=True)
