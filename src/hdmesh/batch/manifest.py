"""Batch manifests: the jobs of a batch, from a folder, a glob, a list of files, a CSV or JSON lines.

A job is one hdmesh command (``mesh2d``, ``mesh3d``, ``encode``, ``track``) on its own inputs with
its own options, exactly as on the command line; its result goes to ``ROOT/NAME`` (a folder) or
``ROOT/NAME`` ending in ``.hdm`` (``encode``).  :func:`read_manifest` turns manifest sources into a
tuple of :class:`Job`; the rules are written out in ``docs/batch.md``:

* a **folder**: every image (``mesh2d``; its mask beside it as ``NAME_mask.png``, or in a ``masks/``
  subfolder as ``masks/NAME.png``; a folder with ``images/`` and ``masks/`` subfolders pairs them by
  name), every model, point set or volume (``mesh3d``), every video (``track``), every earlier
  result folder holding a ``hierarchy.npz`` (``encode``); if some images have a mask, all must;
* a **glob** (``"frames/*.png"``, quoted) or a list of files: each file by the same rules;
* a **CSV** file (``.csv``, a header row naming the columns) or **JSON lines** (``.jsonl``,
  ``.ndjson``, or ``.json`` holding JSON lines or one array), one job a record with the fields
  ``command``, ``input``, ``mask``, ``masks``, ``args``, ``name``.

Paths in a CSV / JSON-lines manifest are relative to the manifest's folder.  ``input`` may be
``@NAME``: the output of the job named ``NAME`` in the same manifest (it runs first).  Every
problem is one :class:`hdmesh.ManifestError` naming the manifest and line.

>>> import json, os, tempfile
>>> d = tempfile.mkdtemp()
>>> open(os.path.join(d, "cat.off"), "w").close()
>>> with open(os.path.join(d, "jobs.jsonl"), "w") as fh:
...     _ = fh.write(json.dumps({"command": "mesh3d", "input": "cat.off", "args": ["--levels", "3"]}) + "\\n")
...     _ = fh.write(json.dumps({"command": "encode", "input": "@cat"}) + "\\n")
>>> [(j.name, j.command, j.args, j.after) for j in read_manifest(os.path.join(d, "jobs.jsonl"))]
[('cat', 'mesh3d', ('--levels', '3'), ()), ('cat.hdm', 'encode', (), ('cat',))]
"""

from __future__ import annotations

import csv
import glob
import hashlib
import json
import os
import re
import shlex
from dataclasses import dataclass

from hdmesh.batch.kinds import MASK_SUFFIXES as _MASK_SUFFIXES
from hdmesh.batch.kinds import (IMAGE_EXTENSIONS, LOG_NAME, MANIFEST_EXTENSIONS, MODEL_EXTENSIONS,
                                STREAM_SUFFIX, VIDEO_EXTENSIONS)
from hdmesh.batch.kinds import ignored as _ignored
from hdmesh.batch.kinds import is_mask as _is_mask
from hdmesh.batch.kinds import stem as _stem
from hdmesh.batch.remote import check_url, is_url
from hdmesh.errors import ManifestError

__all__ = ["Job", "read_manifest", "check_jobs", "COMMANDS", "FIELDS", "LOG_NAME", "MANIFEST_EXTENSIONS"]

#: command -> the mask options it takes; ``encode`` writes a file, the others a folder
COMMANDS = {"mesh2d": ("mask",), "mesh3d": (), "encode": (), "track": ("mask", "masks")}
#: the fields of a CSV / JSON-lines record
FIELDS = ("command", "input", "mask", "masks", "args", "name")
_NAME_OK = re.compile(r"[A-Za-z0-9][A-Za-z0-9._+-]*")


@dataclass(frozen=True)
class Job:
    """One hdmesh command of a batch.

    Attributes
    ----------
    command : {"mesh2d", "mesh3d", "encode", "track"}
    input : str
        The absolute input path, or ``"@NAME"``: the output of the job ``NAME`` of the same batch.
    name : str
        The output's name under ROOT (one path component; ``encode``'s ends in ``.hdm``).
    mask, masks : str or None
        Absolute paths given as ``--mask`` (mesh2d, track) / ``--masks`` (track).
    args : tuple of str
        The command's other options, as on its command line (no ``-o``: the batch sets it).
    source : str
        Where the job came from (``jobs.jsonl:3``, ``frames/``), for messages.
    segment : tuple
        ``(group, k, segments, length)`` for segment k of a ``track --segment LENGTH`` job named ``group``
        (its name is ``group/segment_<k>``; :mod:`hdmesh.batch.segments`), else ``()``.

    Examples
    --------
    >>> job = Job("mesh3d", "/data/cat.off", "cat", args=("--levels", "3"))
    >>> job.argv("/out")
    ['mesh3d', '/data/cat.off', '--levels', '3', '-o', '/out/cat']
    """

    command: str
    input: str
    name: str
    mask: str | None = None
    masks: str | None = None
    args: tuple = ()
    source: str = ""
    segment: tuple = ()

    @property
    def after(self) -> tuple:
        """Names of the jobs whose outputs this one reads (they run first)."""
        return (self.input[1:],) if self.input.startswith("@") else ()

    @property
    def key(self) -> str:
        """A digest of what the job computes (command, inputs, options): resume redoes a job whose key changed."""
        doc = json.dumps([self.command, self.input, self.mask, self.masks, list(self.args)])
        return hashlib.sha256(doc.encode("utf-8")).hexdigest()[:16]

    def output(self, root) -> str:
        """The absolute path of the job's result under ``root`` (``ROOT/NAME`` where ROOT is a URL)."""
        return _under(root, self.name)

    def input_path(self, root) -> str:
        """The absolute input path (an ``@NAME`` input resolved to that job's output under ``root``)."""
        return _under(root, self.input[1:]) if self.after else self.input

    def argv(self, root) -> list:
        """The command line of the job: ``hdmesh ARGV`` run alone gives the same result."""
        argv = [self.command, self.input_path(root)]
        if self.mask is not None:
            argv += ["--mask", self.mask]
        if self.masks is not None:
            argv += ["--masks", self.masks]
        return argv + list(self.args) + ["-o", self.output(root)]

    def inputs(self, root) -> dict:
        """``{"input": ..., "mask": ..., "masks": ...}`` (the ones given), absolute paths."""
        out = {"input": self.input_path(root)}
        if self.mask is not None:
            out["mask"] = self.mask
        if self.masks is not None:
            out["masks"] = self.masks
        return out


def _under(root, name) -> str:
    root = os.fspath(root)
    if is_url(root):  # an fsspec ROOT (hdmesh.batch.store): "/"-joined, never made absolute
        return root.rstrip("/") + "/" + name
    return os.path.join(os.path.abspath(root), name)


def read_manifest(sources, *, options=None, encode: bool = False) -> tuple:
    """The jobs of a manifest (see the module docstring and ``docs/batch.md``).

    Parameters
    ----------
    sources : path or glob, or a sequence of them
        Folders, globs, files (classified by extension), CSV or JSON-lines job lists; their jobs in order.
        Each may be an fsspec URL (``s3://bucket/davis/``, ``memory://x/jobs.jsonl``: :mod:`hdmesh.batch.urlsource`).
    options : dict, optional
        ``{command: [option, ...]}``: options put before every job's own ``args`` for that command
        (the job's own win where argparse keeps the last value).
    encode : bool
        Also encode every ``mesh2d`` / ``mesh3d`` result (a job ``NAME.hdm`` reading ``@NAME``).

    Returns
    -------
    tuple of :class:`Job`, names unique, every ``@NAME`` naming an earlier-or-later job of the tuple.

    Examples
    --------
    >>> import os, tempfile
    >>> folder = tempfile.mkdtemp()
    >>> for name in ("a.png", "a_mask.png", "b.off"):
    ...     open(os.path.join(folder, name), "wb").close()
    >>> [(j.command, j.name, os.path.basename(j.mask or "-")) for j in read_manifest(folder)]
    [('mesh2d', 'a', 'a_mask.png'), ('mesh3d', 'b', '-')]
    """
    if isinstance(sources, (str, os.PathLike)):
        sources = [sources]
    sources = [os.fspath(s) for s in sources]
    if not sources:
        raise ManifestError("no manifest given (a folder, a glob, files, or a CSV / JSON-lines job list)")
    options = {k: tuple(str(a) for a in v) for k, v in (options or {}).items()}
    for cmd in options:
        if cmd not in COMMANDS:
            raise ManifestError(f"options for unknown command {cmd!r} (commands: {', '.join(COMMANDS)})")
        _check_args(options[cmd], f"{cmd} options")
    drafts = []  # (command, input, mask, masks, args, explicit name or None, source)
    for src in sources:
        drafts.extend(_source_drafts(src))
    if not drafts:
        raise ManifestError(f"{', '.join(sources)}: no jobs (the manifest is empty)")
    drafts = [(c, i, m, ms, options.get(c, ()) + a, n, s) for c, i, m, ms, a, n, s in drafts]
    jobs = _named(drafts)
    if encode:
        have = {j.input for j in jobs if j.command == "encode"}
        extra = [Job("encode", "@" + j.name, j.name + STREAM_SUFFIX, args=options.get("encode", ()),
                     source=j.source + " (--encode)")
                 for j in jobs if j.command in ("mesh2d", "mesh3d") and "@" + j.name not in have]
        jobs = _unique(jobs + tuple(extra))
    _check_references(jobs)
    return _segmented(jobs)


# ---------------------------------------------------------------------------------------------- sources
def _source_drafts(src):
    if is_url(src):  # a job list, folder or glob on an fsspec filesystem (hdmesh.batch.urlsource)
        from hdmesh.batch.urlsource import url_source

        found = url_source(src)
        if found[0] == "list":
            return _text_drafts(src, found[1], found[2])
        return _check_masks(found[1], src)
    path = os.path.expanduser(src)
    if os.path.isdir(path):
        return _folder_drafts(path)
    if os.path.isfile(path):
        if path.lower().endswith(MANIFEST_EXTENSIONS):
            return _list_drafts(path)
        d = _file_draft(path, src)
        if d is None and path.lower().endswith(IMAGE_EXTENSIONS) and _is_mask(path):
            return []  # a mask the shell's glob listed: the image beside it takes it
        if d is None:
            raise ManifestError(f"{src}: not an image, model, volume, video or job list (by its extension)")
        return [d]
    if glob.has_magic(path):
        matches = sorted(glob.glob(path, recursive=True))
        if not matches:
            raise ManifestError(f"{src}: the glob matches nothing")
        return _group_drafts(matches, src)
    raise ManifestError(f"{src}: no such file or folder (nor a glob: quote it, e.g. 'frames/*.png')")


def _folder_drafts(folder):
    images, masks = os.path.join(folder, "images"), os.path.join(folder, "masks")
    if os.path.isdir(images) and os.path.isdir(masks):
        paths = [os.path.join(images, n) for n in sorted(os.listdir(images))]
    else:
        paths = [os.path.join(folder, n) for n in sorted(os.listdir(folder))]
    drafts = _group_drafts(paths, folder.rstrip(os.sep) + os.sep)
    if not drafts:
        raise ManifestError(f"{folder}: no images, models, volumes, videos or hdmesh results in it "
                            "(docs/batch.md lists the rules)")
    return drafts


def _group_drafts(paths, src):
    """Drafts of the files and folders ``paths`` (one folder or one glob): every image with a mask or none."""
    drafts = []
    for p in paths:
        d = _file_draft(p, src) if os.path.isfile(p) else _dir_draft(p, src)
        if d is not None:
            drafts.append(d)
    return _check_masks(drafts, src)


def _check_masks(drafts, src):
    images = [d for d in drafts if d[0] == "mesh2d"]
    bare = [d[1] for d in images if d[2] is None]
    if bare and len(bare) < len(images):
        raise ManifestError(f"{src}: {len(bare)} of {len(images)} images have no mask (e.g. {bare[0]}); masks are "
                            "found as NAME_mask.png beside NAME.png or as masks/NAME.png: give every image one, or "
                            "none (whole frames)")
    return drafts


def _file_draft(path, src):
    name = os.path.basename(path)
    low = name.lower()
    if _ignored(name):
        return None
    path = os.path.abspath(path)
    if low.endswith(IMAGE_EXTENSIONS):
        if _is_mask(path):
            return None
        return ("mesh2d", path, _mask_of(path), None, (), None, path)
    if low.endswith(VIDEO_EXTENSIONS):
        stem = _stem(path)
        masks = os.path.join(os.path.dirname(path), stem + "_masks")
        return ("track", path, _beside(path, stem, ("_mask",)), masks if os.path.isdir(masks) else None, (), None,
                path)
    if low.endswith(MODEL_EXTENSIONS):
        return ("mesh3d", path, None, None, (), None, path)
    return None


def _dir_draft(path, src):
    if _ignored(os.path.basename(path)) or not os.path.isfile(os.path.join(path, "hierarchy.npz")):
        return None
    return ("encode", os.path.abspath(path), None, None, (), None, os.path.abspath(path))


def _beside(path, stem, suffixes):
    folder = os.path.dirname(path)
    for suf in suffixes:
        for ext in IMAGE_EXTENSIONS:
            for e in (ext, ext.upper()):
                cand = os.path.join(folder, stem + suf + e)
                if os.path.isfile(cand):
                    return cand
    return None


def _mask_of(path):
    """The mask of image ``path``: NAME_mask.* (or -mask, .mask) beside it, else masks/NAME.* (or ../masks/)."""
    stem = _stem(path)
    found = _beside(path, stem, _MASK_SUFFIXES)
    if found:
        return found
    folder = os.path.dirname(path)
    places = [os.path.join(folder, "masks")]
    if os.path.basename(folder) == "images":
        places.append(os.path.join(os.path.dirname(folder), "masks"))
    for place in places:
        for ext in IMAGE_EXTENSIONS:
            for e in (ext, ext.upper()):
                cand = os.path.join(place, stem + e)
                if os.path.isfile(cand):
                    return cand
    return None


# ----------------------------------------------------------------------------------------- job lists
def _list_drafts(path):
    base = os.path.dirname(os.path.abspath(path))
    try:
        with open(path, encoding="utf-8", newline="") as fh:
            text = fh.read()
    except (OSError, UnicodeDecodeError) as exc:
        raise ManifestError(f"{path}: cannot read it ({getattr(exc, 'strerror', None) or exc})") from None
    return _text_drafts(path, text, base)


def _text_drafts(path, text, base):
    """The drafts of a job list's ``text`` (its paths relative to ``base``, a folder or a URL)."""
    records = _csv_records(path, text) if path.lower().endswith(".csv") else _json_records(path, text)
    return [_draft_from_record(rec, base, where) for where, rec in records]


def _csv_records(path, text):
    lines = text.splitlines()
    rows = list(csv.reader(lines))
    start = next((i for i, r in enumerate(rows) if r and any(c.strip() for c in r)
                  and not r[0].lstrip().startswith("#")), None)
    if start is None:
        return []
    header = [c.strip().lower() for c in rows[start]]
    if "command" not in header or "input" not in header:
        raise ManifestError(f"{path}:{start + 1}: the first row must name the columns, with command and input "
                            f"(columns: {', '.join(FIELDS)}), got {', '.join(header)}")
    bad = [h for h in header if h not in FIELDS]
    if bad:
        raise ManifestError(f"{path}:{start + 1}: unknown column {bad[0]!r} (columns: {', '.join(FIELDS)})")
    if len(set(header)) != len(header):
        raise ManifestError(f"{path}:{start + 1}: a column is named twice")
    out = []
    for i in range(start + 1, len(rows)):
        row = rows[i]
        if not row or not any(c.strip() for c in row) or row[0].lstrip().startswith("#"):
            continue
        where = f"{path}:{i + 1}"
        if len(row) > len(header):
            raise ManifestError(f"{where}: {len(row)} cells, the header has {len(header)} columns")
        rec = {h: c.strip() for h, c in zip(header, row) if c.strip()}
        out.append((where, rec))
    return out


def _json_records(path, text):
    stripped = text.strip()
    if path.lower().endswith(".json") and stripped.startswith("["):
        try:
            doc = json.loads(stripped)
        except json.JSONDecodeError as exc:
            raise ManifestError(f"{path}:{exc.lineno}: not valid JSON ({exc.msg})") from None
        return [(f"{path}[{i}]", rec) for i, rec in enumerate(doc)]
    out = []
    for i, line in enumerate(text.splitlines()):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError as exc:
            raise ManifestError(f"{path}:{i + 1}: not a JSON object ({exc.msg} at column {exc.colno})") from None
        out.append((f"{path}:{i + 1}", rec))
    return out


def _draft_from_record(rec, base, where):
    if not isinstance(rec, dict):
        raise ManifestError(f"{where}: a job is a JSON object like "
                            '{"command": "mesh2d", "input": "f.png"}, got ' + type(rec).__name__)
    bad = [k for k in rec if k not in FIELDS]
    if bad:
        raise ManifestError(f"{where}: unknown field {bad[0]!r} (fields: {', '.join(FIELDS)})")
    cmd = rec.get("command")
    if cmd not in COMMANDS:
        raise ManifestError(f"{where}: command must be one of {', '.join(COMMANDS)}, got {cmd!r}")
    for k in ("input", "mask", "masks", "name"):
        if k in rec and rec[k] is not None and not (isinstance(rec[k], str) and rec[k].strip()):
            raise ManifestError(f"{where}: {k} must be a non-empty string, got {rec[k]!r}")
    if not rec.get("input"):
        raise ManifestError(f"{where}: input is missing (the {cmd} input file or folder)")
    for k in ("mask", "masks"):
        if rec.get(k) is not None and k not in COMMANDS[cmd]:
            raise ManifestError(f"{where}: {k} does not apply to {cmd} (only to "
                                f"{', '.join(c for c, m in COMMANDS.items() if k in m)})")
    if rec.get("mask") is not None and rec.get("masks") is not None:
        raise ManifestError(f"{where}: give mask (first frame) or masks (one per frame), not both")
    args = _args(rec.get("args"), where)
    _check_args(args, where)
    inp = rec["input"].strip()
    inp = inp if inp.startswith("@") else _resolve(inp, base)
    mask = _resolve(rec["mask"], base) if rec.get("mask") else None
    masks = _resolve(rec["masks"], base) if rec.get("masks") else None
    name = rec.get("name").strip() if rec.get("name") else None
    if name is not None:
        if cmd == "encode" and not name.endswith(STREAM_SUFFIX):
            name += STREAM_SUFFIX
        _check_name(name, where)
    for label, p, kind in (("input", inp, None), ("mask", mask, "file"), ("masks", masks, "folder")):
        if p is None or p.startswith("@"):
            continue
        if is_url(p):  # fsspec: copied to the worker (hdmesh.batch.remote)
            check_url(p, label, kind, where)
            continue
        if not os.path.exists(p):
            raise ManifestError(f"{where}: {label} {p}: no such file or folder")
        if kind == "file" and not os.path.isfile(p) or kind == "folder" and not os.path.isdir(p):
            raise ManifestError(f"{where}: {label} {p}: must be a {kind}")
    return (cmd, inp, mask, masks, args, name, where)


def _args(value, where):
    if value is None:
        return ()
    if isinstance(value, str):
        try:
            return tuple(shlex.split(value))
        except ValueError as exc:
            raise ManifestError(f"{where}: args {value!r}: {exc}") from None
    if isinstance(value, list) and all(isinstance(a, (str, int, float)) and not isinstance(a, bool) for a in value):
        return tuple(str(a) for a in value)
    raise ManifestError(f"{where}: args must be a list of strings (as on the command line) or one string, "
                        f"got {value!r}")


def _check_args(args, where):
    for a in args:
        if a in ("-o", "--output") or a.startswith("--output=") or (a.startswith("-o") and not a.startswith("--")):
            raise ManifestError(f"{where}: args: {a} is set by the batch (ROOT/NAME); remove it")


def _resolve(p, base) -> str:
    if is_url(p.strip()):
        return p.strip()
    if is_url(base) and not os.path.isabs(p.strip()):  # a job list on a URL: its relative paths too
        import posixpath

        proto, rest = base.split("://", 1)
        return f"{proto}://{posixpath.normpath(rest + '/' + p.strip())}"
    p = os.path.expanduser(p.strip())
    return os.path.normpath(p if os.path.isabs(p) else os.path.join(base, p))


def _check_name(name, where):
    group, sep, tail = name.partition("/")
    if sep and re.fullmatch(r"segment_[0-9]+", tail):  # segment k of a track --segment job
        name = group
    if not _NAME_OK.fullmatch(name) or name == LOG_NAME or name in (".", ".."):
        raise ManifestError(f"{where}: name {name!r} must be one file name of letters, digits and . _ + - "
                            f"(not starting with . or -, not {LOG_NAME})")


# ------------------------------------------------------------------------------------------- naming
def _auto_name(cmd, inp) -> str:
    if inp.startswith("@"):
        stem = inp[1:]
    else:
        stem = os.path.basename(os.path.dirname(inp)) if os.path.basename(inp) == "hierarchy.npz" else _stem(inp)
    stem = re.sub(r"[^A-Za-z0-9._+-]", "_", stem).lstrip("._+-") or "job"
    return stem


def _named(drafts) -> tuple:
    """Jobs with unique names: the input's stem, else stem-command, else stem-command-key (explicit names kept)."""
    explicit = {}
    for d in drafts:
        if d[5] is not None:
            if d[5] in explicit:
                raise ManifestError(f"{d[6]}: name {d[5]!r} is used by {explicit[d[5]]} too")
            explicit[d[5]] = d[6]
    jobs = [Job(c, i, n or "", m, ms, tuple(a), s) for c, i, m, ms, a, n, s in drafts]
    stems = [_auto_name(j.command, j.input) for j in jobs]
    suffix = [STREAM_SUFFIX if j.command == "encode" else "" for j in jobs]
    tries = [lambda k: stems[k], lambda k: f"{stems[k]}-{jobs[k].command}",
             lambda k: f"{stems[k]}-{jobs[k].command}-{jobs[k].key[:8]}"]
    names = {k: tries[0](k) + suffix[k] for k, j in enumerate(jobs) if not j.name}
    for t in tries[1:]:
        taken = {}
        for k, n in names.items():
            taken.setdefault(n, []).append(k)
        clash = [k for k, n in names.items() if len(taken[n]) > 1 or n in explicit]
        for k in clash:
            names[k] = t(k) + suffix[k]
    out = []
    for k, j in enumerate(jobs):
        out.append(j if j.name else Job(j.command, j.input, names[k], j.mask, j.masks, j.args, j.source))
    return _unique(tuple(out))


def check_jobs(jobs) -> tuple:
    """``jobs`` (a sequence of :class:`Job` made by hand) checked as :func:`read_manifest` checks its own:
    known commands, unique valid names, every ``@NAME`` naming a job of the sequence."""
    jobs = tuple(jobs)
    for j in jobs:
        if j.command not in COMMANDS:
            raise ManifestError(f"{j.source or j.name}: command must be one of {', '.join(COMMANDS)}, got {j.command!r}")
        _check_name(j.name, j.source or j.name)
        _check_args(j.args, j.source or j.name)
    jobs = _unique(jobs)
    _check_references(jobs)
    return _segmented(jobs)


def _segmented(jobs) -> tuple:
    """``track --segment N`` jobs expanded into one job a segment (:mod:`hdmesh.batch.segments`)."""
    from hdmesh.batch.segments import expand_segments

    return _unique(expand_segments(jobs))


def _unique(jobs) -> tuple:
    seen = {}
    for j in jobs:
        if j.name in seen:
            raise ManifestError(f"{j.source}: two jobs write {j.name} ({seen[j.name]} and this one); give one a name")
        seen[j.name] = j.source
    return tuple(jobs)


def _check_references(jobs) -> None:
    by_name = {j.name: j for j in jobs}
    for j in jobs:
        for ref in j.after:
            dep = by_name.get(ref)
            if dep is None:
                raise ManifestError(f"{j.source}: input @{ref}: no job of this batch is named {ref!r} "
                                    f"(names: {', '.join(sorted(by_name)[:6])}{', ...' if len(by_name) > 6 else ''})")
            if dep.command == "encode":
                raise ManifestError(f"{j.source}: input @{ref}: that job writes a stream, not a result folder")
    # a cycle needs a job to read its own chain: @-inputs only point at folder-writing jobs, which read files
    for j in jobs:
        if j.after and by_name[j.after[0]].after:
            raise ManifestError(f"{j.source}: input @{j.after[0]}: that job reads another job's output itself "
                                "(one step of @-inputs only)")
