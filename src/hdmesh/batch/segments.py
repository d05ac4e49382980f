"""``track --segment N`` in a batch: one job a segment, and the segments combined at the end.

A ``track`` job whose options hold ``--segment N`` (its own ``args`` or ``--track-args``) becomes, when
the manifest is read, one ``track`` job a segment (:func:`hdmesh.video.segments.segment_ranges` of the
frames it would use): job ``NAME/segment_<k>`` with the same input, masks and options, ``--segment``
removed and ``--start S --frames n`` of its segment set, writing ``ROOT/NAME/segment_<k>/``.  Each is
exactly ``hdmesh track INPUT --start S --frames n``, so the segments run in parallel, resume and fail
one by one.  When every segment of ``NAME`` is complete (ok or skipped), :func:`combine` writes
``ROOT/NAME/summary.json`` and ``ROOT/NAME/track.hdm`` (:func:`hdmesh.video.segments.combine_segments`)
and the folder's manifest: ``ROOT/NAME/`` is then byte-identical to ``hdmesh track INPUT --segment N
-o DIR``.  Where a segment failed, the combined files are removed (never a summary of part of them).
"""

from __future__ import annotations

import dataclasses
import os

from hdmesh.errors import HdmeshError, ManifestError

__all__ = ["expand_segments", "combine", "groups"]

_VALUED = ("--segment", "--start", "--frames", "--size")


def _split_args(args):
    """``({option: value}, other args)`` for the options of ``_VALUED`` (the last one given wins)."""
    found, rest, i = {}, [], 0
    args = list(args)
    while i < len(args):
        a = args[i]
        opt, eq, val = a.partition("=")
        if opt in _VALUED and eq:
            found[opt] = val
        elif a in _VALUED and i + 1 < len(args):
            found[a] = args[i + 1]
            i += 1
        else:
            rest.append(a)
        i += 1
    return found, rest


def _int(value, option, where):
    try:
        return int(value)
    except (TypeError, ValueError):
        raise ManifestError(f"{where}: track: argument {option}: invalid int value: {value!r}") from None


def expand_segments(jobs) -> tuple:
    """``jobs`` with every ``track --segment N`` job replaced by its segment jobs (the module docstring)."""
    from hdmesh.video.segments import SEGMENT_FOLDER, check_segment, count_frames, segment_ranges

    out = []
    names = {j.name for j in jobs}
    for job in jobs:
        if job.command != "track" or job.segment or not any(a.partition("=")[0] == "--segment" for a in job.args):
            out.append(job)
            continue
        where = job.source or job.name
        found, rest = _split_args(job.args)
        if "--segment" not in found:
            raise ManifestError(f"{where}: track: argument --segment: expected one argument")
        try:
            length = check_segment(_int(found["--segment"], "--segment", where))
            start = _int(found.get("--start", 0), "--start", where)
            frames = None if "--frames" not in found else _int(found["--frames"], "--frames", where)
            count = count_frames(job.input, size=found.get("--size"), frames=frames, start=start)
            ranges = segment_ranges(count, length, start=start)
        except ManifestError:
            raise
        except HdmeshError as exc:
            raise ManifestError(f"{where}: track: {exc}") from None
        clash = [n for n in names if n.startswith(job.name + "/") and n != job.name]
        if clash:
            raise ManifestError(f"{where}: its segments write {job.name}/, which job {clash[0]} writes into too")
        size = ["--size", found["--size"]] if "--size" in found else []
        for k, (s, n) in enumerate(ranges):
            out.append(dataclasses.replace(job, name=f"{job.name}/{SEGMENT_FOLDER.format(k=k)}",
                                           args=tuple(rest + size + ["--start", str(s), "--frames", str(n)]),
                                           source=f"{where} (segment {k})", segment=(job.name, k, len(ranges), length)))
    return tuple(out)


def groups(jobs) -> dict:
    """``{group name: (segments, length)}`` of the segment jobs among ``jobs``."""
    return {j.segment[0]: (j.segment[2], j.segment[3]) for j in jobs if j.segment}


def combine(root, jobs, records) -> dict:
    """Combine every segmented group whose segments are all complete; ``{group: error line or None}``.

    ``records``: ``{job name: log record}``.  A group with a failed or missing segment gets its error
    and its combined files removed.
    """
    from hdmesh.io.manifest import write_manifest
    from hdmesh.video.segments import STREAM_NAME, combine_segments

    out = {}
    for name, (n, length) in groups(jobs).items():
        folder = os.path.join(os.fspath(root), name)
        seg_names = [j.name for j in jobs if j.segment and j.segment[0] == name]
        bad = [s for s in seg_names if records.get(s, {}).get("status") not in ("ok", "skipped")]
        if bad:
            for f in ("summary.json", STREAM_NAME):
                p = os.path.join(folder, f)
                if os.path.isfile(p):
                    os.unlink(p)
            out[name] = f"segment {bad[0]} did not finish: not combined"
            continue
        try:
            combine_segments(folder, n, segment_length=length)
            write_manifest(folder)
            out[name] = None
        except (HdmeshError, OSError, ValueError, KeyError) as exc:
            out[name] = f"combining the segments failed: {type(exc).__name__}: {exc}"
    return out
