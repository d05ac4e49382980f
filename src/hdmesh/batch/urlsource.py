"""Manifests on fsspec URLs: a job list, a folder or a glob given as ``PROTOCOL://...``.

:func:`url_source` reads what the manifest reader (:mod:`hdmesh.batch.manifest`) needs from a URL,
by the rules of local manifests (:mod:`hdmesh.batch.kinds`, ``docs/batch.md``), listing folders
instead of testing paths one by one (one ``ls`` a folder, cached: an object store answers each call
over the network):

* a **job list** (``.csv``, ``.jsonl``, ``.ndjson``, ``.json``): ``("list", text, base)``, its text
  and the URL its relative paths are relative to (its folder);
* a **folder** (its files, not its sub-folders; ``images/`` of a DAVIS layout with ``images/`` and
  ``masks/``), a **glob** (``s3://bucket/frames/*.png``) or one file: ``("drafts", [...])``, one job
  draft a file, every input a URL (copied to the worker when its job runs:
  :func:`hdmesh.batch.worker.run_staged`).  The mask of ``NAME.png`` is ``NAME_mask.*`` (``-mask``,
  ``.mask``) beside it, else ``masks/NAME.*``, else (in ``images/``) ``../masks/NAME.*``; a video's
  ``NAME_mask.*`` / ``NAME_masks/``; a sub-folder holding ``hierarchy.npz`` is an ``encode`` job.
"""

from __future__ import annotations

import posixpath
import re

from hdmesh.batch.kinds import IMAGE_EXTENSIONS, MANIFEST_EXTENSIONS, MASK_SUFFIXES, ignored, is_mask, kind_of, stem
from hdmesh.errors import ManifestError

__all__ = ["url_source"]

_MAGIC = re.compile(r"[*?\[]")


class _Tree:
    """The entries of the folders of one filesystem, listed once each: ``{name: "file" | "directory"}``."""

    def __init__(self, fs):
        self.fs = fs
        self.cache = {}

    def entries(self, path) -> dict:
        path = path.rstrip("/")
        if path not in self.cache:
            try:
                listing = self.fs.ls(path, detail=True)
            except (FileNotFoundError, NotADirectoryError):
                listing = []
            self.cache[path] = {posixpath.basename(e["name"].rstrip("/")): e.get("type", "file") for e in listing
                                if e["name"].rstrip("/") != path}
        return self.cache[path]

    def has(self, path, kind="file") -> bool:
        parent, name = posixpath.split(path.rstrip("/"))
        return self.entries(parent).get(name) == kind


def _fs(url, where):
    try:
        import fsspec
    except ImportError:
        raise ManifestError(f"{where}: a URL manifest needs fsspec (pip install fsspec)") from None
    try:
        return fsspec.core.url_to_fs(url)
    except (ValueError, OSError, ImportError) as exc:  # ImportError: the protocol's package (s3fs, gcsfs)
        raise ManifestError(f"{where}: fsspec cannot open it ({exc})") from None


def url_source(src):
    """``("list", text, base URL)`` or ``("drafts", drafts)`` for the URL ``src`` (module docstring)."""
    if _MAGIC.search(src.split("://", 1)[1]):
        return "drafts", _glob_drafts(src)
    fs, path = _fs(src, src)
    try:
        is_dir = fs.isdir(path)
        is_file = not is_dir and fs.isfile(path)
    except Exception as exc:  # noqa: BLE001 - any filesystem's error: one line
        raise ManifestError(f"{src}: cannot reach it ({type(exc).__name__}: {exc})") from None
    tree = _Tree(fs)
    url = src.rstrip("/")
    if is_dir:
        ents = tree.entries(path)
        if ents.get("images") == "directory" and ents.get("masks") == "directory":
            url, path = url + "/images", path.rstrip("/") + "/images"
            ents = tree.entries(path)
        drafts = [_draft(tree, f"{url}/{n}", f"{path.rstrip('/')}/{n}", kind, src) for n, kind in sorted(ents.items())]
        drafts = [d for d in drafts if d is not None]
        if not drafts:
            raise ManifestError(f"{src}: no images, models, volumes, videos or hdmesh results in it "
                                "(docs/batch.md lists the rules)")
        return "drafts", drafts
    if not is_file:
        raise ManifestError(f"{src}: no such file or folder")
    if path.lower().endswith(MANIFEST_EXTENSIONS):
        try:
            text = fs.cat_file(path).decode("utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise ManifestError(f"{src}: cannot read it ({exc})") from None
        return "list", text, url.rsplit("/", 1)[0]
    d = _draft(tree, url, path, "file", src)
    if d is None:
        if kind_of(path) == "mesh2d" and is_mask(path):
            return "drafts", []
        raise ManifestError(f"{src}: not an image, model, volume, video or job list (by its extension)")
    return "drafts", [d]


def _glob_drafts(src):
    magic = _MAGIC.search(src).start()
    cut = src.rfind("/", 0, magic)
    base_url = src[:cut]
    fs, base = _fs(base_url, src)
    _, pattern = _fs(src, src)
    try:
        matches = sorted(fs.glob(pattern, detail=True).items())
    except Exception as exc:  # noqa: BLE001 - any filesystem's error: one line
        raise ManifestError(f"{src}: cannot list it ({type(exc).__name__}: {exc})") from None
    if not matches:
        raise ManifestError(f"{src}: the glob matches nothing")
    tree = _Tree(fs)
    drafts = []
    for p, info in matches:
        rel = posixpath.relpath(p.rstrip("/"), base.rstrip("/"))
        d = _draft(tree, f"{base_url}/{rel}", p, info.get("type", "file"), src)
        if d is not None:
            drafts.append(d)
    return drafts


def _draft(tree, url, path, kind, src):
    """The job draft ``(cmd, input, mask, masks, args, name, where)`` of the entry ``path`` (its URL ``url``)."""
    name = posixpath.basename(path.rstrip("/"))
    if ignored(name):
        return None
    if kind == "directory":
        if tree.has(f"{path}/hierarchy.npz"):
            return ("encode", url, None, None, (), None, url)
        return None
    cmd = kind_of(name)
    parent, parent_url = posixpath.dirname(path), url.rsplit("/", 1)[0]
    if cmd == "mesh2d":
        if is_mask(url):
            return None
        return ("mesh2d", url, _mask_of(tree, parent, parent_url, stem(name)), None, (), None, url)
    if cmd == "track":
        s = stem(name)
        mask = _beside(tree, parent, parent_url, s, ("_mask",))
        masks = f"{parent_url}/{s}_masks" if tree.has(f"{parent}/{s}_masks", "directory") else None
        return ("track", url, mask, masks, (), None, url)
    if cmd == "mesh3d":
        return ("mesh3d", url, None, None, (), None, url)
    return None


def _find(tree, folder, folder_url, names):
    ents = tree.entries(folder)
    for n in names:
        if ents.get(n) == "file":
            return f"{folder_url}/{n}"
    return None


def _exts():
    return [e for ext in IMAGE_EXTENSIONS for e in (ext, ext.upper())]


def _beside(tree, parent, parent_url, s, suffixes):
    return _find(tree, parent, parent_url, [s + suf + e for suf in suffixes for e in _exts()])


def _mask_of(tree, parent, parent_url, s):
    found = _beside(tree, parent, parent_url, s, MASK_SUFFIXES)
    if found:
        return found
    places = [(f"{parent}/masks", f"{parent_url}/masks")]
    if posixpath.basename(parent) == "images":
        places.append((f"{posixpath.dirname(parent)}/masks", f"{parent_url.rsplit('/', 1)[0]}/masks"))
    for folder, folder_url in places:
        found = _find(tree, folder, folder_url, [s + e for e in _exts()])
        if found:
            return found
    return None
