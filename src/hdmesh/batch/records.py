"""The batch log ``ROOT/batch.jsonl`` and what is read back from a job's outputs.

The log holds one JSON object a line, one per job: ``name``, ``command``, ``status`` (``ok``,
``failed``, ``skipped``), ``inputs``, ``output``, ``argv``, ``error`` (the job's one error line, or
null), ``seconds``, ``peak_rss_mb``, ``figures`` (key numbers read from the job's ``summary.json``, or
from the stream's header for ``encode``), ``key`` (a digest of the job: resume redoes a job whose key
changed), ``source``, ``worker``, ``pid``, ``hdmesh_version``.  During a run each finished job's record
is appended (and flushed to disk) at once, so a killed batch loses nothing it finished; at the end the
log is rewritten (atomically) with one record per job, the last one of each name, in manifest order.

* :func:`read_log` reads it back (a torn last line of a killed run is skipped);
* :func:`output_state` says whether a job's output is complete and valid (``--resume``);
* :func:`figures` reads a finished job's key numbers.
"""

from __future__ import annotations

import json
import os
import tempfile

from hdmesh.batch.manifest import LOG_NAME

__all__ = ["read_log", "append_record", "write_log", "output_state", "figures", "LOG_NAME", "clean_stale",
           "summary_problem", "figures_of", "parse_log", "log_text"]


def read_log(root) -> dict:
    """``{name: last record}`` of ``ROOT/batch.jsonl`` (empty when there is none); bad lines are skipped.

    Examples
    --------
    >>> import json, os, tempfile
    >>> root = tempfile.mkdtemp()
    >>> with open(os.path.join(root, "batch.jsonl"), "w") as fh:
    ...     for rec in ({"name": "a", "status": "failed"}, {"name": "a", "status": "ok"}):
    ...         _ = fh.write(json.dumps(rec) + "\\n")
    ...     _ = fh.write("not json\\n")
    >>> read_log(root)
    {'a': {'name': 'a', 'status': 'ok'}}
    """
    path = os.path.join(os.fspath(root), LOG_NAME)
    try:
        with open(path, encoding="utf-8") as fh:
            return parse_log(fh)
    except FileNotFoundError:
        return {}


def parse_log(lines) -> dict:
    """``{name: last record}`` of the log's ``lines`` (a torn or foreign line is skipped)."""
    out = {}
    for line in lines:
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            continue  # the torn last line of a killed run
        if isinstance(rec, dict) and isinstance(rec.get("name"), str):
            out.pop(rec["name"], None)
            out[rec["name"]] = rec
    return out


def log_text(records) -> str:
    """The log holding ``records``, one line each (sorted keys)."""
    return "".join(_line(rec) for rec in records)


def _line(rec) -> str:
    return json.dumps(rec, sort_keys=True, allow_nan=False, default=str) + "\n"


def append_record(root, rec) -> None:
    """Append one record to the log and flush it to disk (a kill after this loses nothing)."""
    path = os.path.join(os.fspath(root), LOG_NAME)
    with open(path, "a", encoding="utf-8") as fh:
        fh.write(_line(rec))
        fh.flush()
        os.fsync(fh.fileno())


def write_log(root, records) -> None:
    """Replace the log with ``records`` (one line each), atomically: a kill leaves the old or the new one."""
    root = os.fspath(root)
    fd, tmp = tempfile.mkstemp(prefix="." + LOG_NAME + ".tmp-", dir=root)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            for rec in records:
                fh.write(_line(rec))
            fh.flush()
            os.fsync(fh.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, os.path.join(root, LOG_NAME))
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def segment_groups(names):
    """``(plain, inner)``: the job names without a ``/``, and ``{group: [tail, ...]}`` of the segment
    jobs ``NAME/segment_<k>``, which write inside ``ROOT/NAME/``."""
    inner = {}
    for n in names:
        if "/" in n:
            group, _, tail = n.rpartition("/")
            inner.setdefault(group, []).append(tail)
    return [n for n in names if "/" not in n], inner


def clean_stale(root, names) -> list:
    """Remove what a killed run left of ``names`` under ``root``: the hidden ``.NAME.tmp-*`` / ``.NAME.old-*``.

    Those are the temporary siblings that the commands write into and rename into place (an output
    appears whole or not at all), and a stale temporary log.  Returns the removed paths.
    """
    import shutil

    root = os.fspath(root)
    removed = []
    names, inner = segment_groups(names)
    for group, tails in inner.items():
        removed += clean_stale(os.path.join(root, group), tails + ["summary.json", "track.hdm"])
    wanted = {"." + n + ".tmp-" for n in names} | {"." + n + ".old-" for n in names} | {"." + LOG_NAME + ".tmp-"}
    try:
        entries = os.listdir(root)
    except FileNotFoundError:
        return removed
    for e in entries:
        if not e.startswith("."):
            continue
        if any(e.startswith(w) for w in wanted):
            p = os.path.join(root, e)
            if os.path.isdir(p) and not os.path.islink(p):
                shutil.rmtree(p, ignore_errors=True)
            else:
                try:
                    os.unlink(p)
                except FileNotFoundError:
                    pass
            removed.append(p)
    return removed


def output_state(command: str, path) -> str | None:
    """None when the output at ``path`` is complete and valid, else why not (one line).

    A folder: it exists and its ``summary.json`` parses, names the same command and has its levels
    (the commands write the folder whole or not at all, so that is a finished run).  A stream: its
    header and every layer parse (:func:`hdmesh.codec.read_info`), and it is complete.
    """
    path = os.fspath(path)
    if command == "encode":
        from hdmesh.codec import read_info
        from hdmesh.errors import HdmeshError

        try:
            with open(path, "rb") as fh:
                info = read_info(fh.read())
        except FileNotFoundError:
            return "no stream"
        except (OSError, HdmeshError, ValueError) as exc:
            return f"the stream does not parse ({exc})"
        return None if info.get("complete") else "the stream is incomplete"
    doc = _summary(path)
    if isinstance(doc, str):
        return doc
    return summary_problem(doc, command, os.path.isfile(os.path.join(path, "hierarchy.npz")))


def summary_problem(doc: dict, command: str, has_hierarchy: bool) -> str | None:
    """None when a result folder's ``summary.json`` (``doc``) is that of a finished ``command``, else why not."""
    if doc.get("command") != command:
        return f"summary.json is of {doc.get('command')!r}, not {command}"
    if not isinstance(doc.get("levels"), list) or not doc["levels"]:
        return "summary.json has no levels"
    if not has_hierarchy:
        return "no hierarchy.npz"
    return None


def _summary(folder):
    try:
        with open(os.path.join(folder, "summary.json"), encoding="utf-8") as fh:
            doc = json.load(fh)
    except FileNotFoundError:
        return "no result folder" if not os.path.isdir(folder) else "no summary.json"
    except (OSError, ValueError) as exc:
        return f"summary.json does not parse ({exc})"
    return doc if isinstance(doc, dict) else "summary.json is not an object"


def figures(command: str, path) -> dict:
    """Key numbers of a finished job (empty where its output cannot be read).

    mesh2d / mesh3d / track: ``levels``, ``nodes`` (per level, finest first), ``triangles`` or
    ``tetrahedra``, ``boundary_nodes``; track adds ``frames``, ``mean_psnr`` (dB per level),
    ``motion_bits`` (total per level) and ``payload_bytes``; encode: ``levels``, ``nodes`` (per
    level), ``bytes``, ``bits_per_node`` and ``cumulative_bits_per_node`` (per level).
    """
    path = os.fspath(path)
    try:
        if command == "encode":
            with open(path, "rb") as fh:
                return figures_of(command, fh.read())
    except OSError:
        return {}
    doc = _summary(path)
    return {} if isinstance(doc, str) else figures_of(command, doc)


def figures_of(command: str, source) -> dict:
    """:func:`figures` from what was read: the stream's bytes (``encode``) or the ``summary.json`` object."""
    if command == "encode":
        from hdmesh.codec import read_info

        try:
            info = read_info(source)
        except Exception:  # noqa: BLE001 - figures are a courtesy: the status says what happened
            return {}
        layers = info.get("layers", [])
        return {"levels": info.get("n_levels"), "nodes": [r["nodes"] for r in layers], "bytes": len(source),
                "bits_per_node": info.get("bits_per_node"),
                "cumulative_bits_per_node": [r["cumulative_bits_per_node"] for r in layers]}
    doc = source
    rows = [r for r in doc.get("levels", []) if isinstance(r, dict)]
    out = {"levels": len(rows), "nodes": [r.get("nodes") for r in rows],
           "boundary_nodes": [r.get("boundary_nodes") for r in rows]}
    cells = "tetrahedra" if command == "mesh3d" else "triangles"
    out[cells] = [r.get(cells) for r in rows]
    if command == "track":
        totals = doc.get("totals", {})
        out.update(frames=len(doc.get("frames", [])) + 1, mean_psnr=totals.get("mean_psnr"),
                   motion_bits=totals.get("bits"), payload_bytes=totals.get("payload_bytes"))
    return out
