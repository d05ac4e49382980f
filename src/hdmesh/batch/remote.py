"""Inputs on fsspec URLs: a job's ``input``, ``mask`` or ``masks`` given as ``PROTOCOL://...``.

A CSV / JSON-lines record may name its input files or folders by any URL that `fsspec
<https://filesystem-spec.readthedocs.io>`_ opens and the workers can reach (``file://``, ``s3://``,
``gcs://``, ``memory://`` for an in-process cluster, ...).  The manifest checks each exists (and is a
file or a folder, as the field needs) before anything runs.  In the worker,
:func:`hdmesh.batch.worker.run_staged` copies them into a worker-local folder
(``TMPDIR/hdmesh-stage/<job key>-<output digest>-<name>/``, removed after the job), runs the job on the copies and records the URLs as its ``inputs`` (its ``argv`` is the local command line
that ran).  ROOT may be a URL too (:mod:`hdmesh.batch.store`), and so may the manifest itself
(:mod:`hdmesh.batch.urlsource`).  Needs ``fsspec``
(``pip install fsspec``; dask installs it).
"""

from __future__ import annotations

import os
import re

from hdmesh.errors import ManifestError

__all__ = ["is_url", "check_url", "needs_staging", "fetch"]

_URL = re.compile(r"[A-Za-z][A-Za-z0-9+.-]+://")


def is_url(path) -> bool:
    """Whether ``path`` is a URL (``PROTOCOL://...``, the protocol at least two letters: not ``C:\\``)."""
    return isinstance(path, str) and _URL.match(path) is not None


def _fs(url):
    try:
        import fsspec
    except ImportError:
        raise ManifestError(f"{url}: a URL input needs fsspec (pip install fsspec)") from None
    try:
        return fsspec.core.url_to_fs(url)
    except (ValueError, ImportError) as exc:
        raise ManifestError(f"{url}: fsspec cannot open it ({exc})") from None


def check_url(url, label, kind, where) -> None:
    """A one-line :class:`ManifestError` unless ``url`` exists (and is a ``kind``: "file", "folder" or None)."""
    fs, path = _fs(url)
    try:
        ok = fs.exists(path)
        is_dir = ok and fs.isdir(path)
    except Exception as exc:  # noqa: BLE001 - any filesystem's error: one line
        raise ManifestError(f"{where}: {label} {url}: cannot reach it ({type(exc).__name__}: {exc})") from None
    if not ok:
        raise ManifestError(f"{where}: {label} {url}: no such file or folder")
    if kind == "file" and is_dir or kind == "folder" and not is_dir:
        raise ManifestError(f"{where}: {label} {url}: must be a {kind}")


def needs_staging(spec) -> bool:
    return any(is_url(p) for p in spec["inputs"].values())


def fetch(url, dest) -> str:
    """Copy the file or folder at ``url`` into folder ``dest``; its local path."""
    fs, path = _fs(url)
    local = os.path.join(dest, os.path.basename(path.rstrip("/")) or "input")
    if fs.isdir(path):
        os.makedirs(local)
        for item in sorted(fs.find(path)):  # every file below it, its relative path kept
            rel = os.path.relpath(item, path)
            os.makedirs(os.path.dirname(os.path.join(local, rel)), exist_ok=True)
            fs.get_file(item, os.path.join(local, rel))
    else:
        fs.get_file(path, local)
    return local
