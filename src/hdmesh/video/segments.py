"""A long sequence tracked in independent segments: ``hdmesh track --segment N``.

The sequence (input frames ``start .. start + frames - 1``) is cut into segments of ``N`` frames;
each is re-meshed from its own first frame (a fresh hierarchy designed on it) and tracked through the
segment alone, exactly as ``hdmesh track INPUT --start S --frames n`` would, so the segments are
independent and ``hdmesh batch`` runs them in parallel.  The rules (``docs/video.md``,
``docs/stream_motion.md``):

* :func:`segment_ranges`: segment k holds frames ``start + k N .. start + (k + 1) N - 1``; the last
  one is shorter (what is left); a last segment of one frame (nothing to track) joins the one before;
* a segmented result folder ``DIR`` holds ``DIR/segment_<k>/`` (each the folder of the one-segment
  run), the combined ``DIR/summary.json`` and ``DIR/track.hdm``: the segments' streams back to back
  (:func:`combine_segments`, built from the segment folders alone, so serial and batch agree);
* :func:`split_streams` cuts such a concatenation at the lengths the streams' headers state;
  :func:`read_segments` decodes every segment's hierarchy and motion.

>>> segment_ranges(10, 4), segment_ranges(9, 4, start=2), segment_ranges(3, 8)
([(0, 4), (4, 4), (8, 2)], [(2, 4), (6, 5)], [(0, 3)])
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass

from hdmesh.errors import OptionError, StreamError, StreamTruncatedError

__all__ = ["segment_ranges", "count_frames", "split_streams", "read_segments", "combine_segments", "Segment",
           "SEGMENT_FOLDER", "STREAM_NAME"]

#: the folder of segment k inside a segmented result
SEGMENT_FOLDER = "segment_{k}"
#: the concatenated stream of a segmented result (and of each segment)
STREAM_NAME = "track.hdm"


def check_segment(length) -> int:
    """``length`` as a segment length (an int >= 2), else a one-line :class:`OptionError`."""
    if isinstance(length, bool) or not isinstance(length, int) or length < 2:
        raise OptionError(f"--segment must be a whole number of frames >= 2 (a segment is tracked from its "
                          f"first frame), got {length!r}")
    return length


def segment_ranges(count: int, length: int, *, start: int = 0) -> list:
    """``[(first frame, frames), ...]`` of the segments of ``count`` frames from input frame ``start``.

    Segments of ``length`` frames; the last holds what is left, and a last segment of a single frame
    (which cannot be tracked) joins the segment before.  ``length`` >= ``count``: one segment.
    """
    check_segment(length)
    out = [[start + s, min(length, count - s)] for s in range(0, count, length)]
    if len(out) > 1 and out[-1][1] == 1:
        out[-2][1] += 1
        out.pop()
    return [tuple(r) for r in out]


def count_frames(source, *, size=None, frames=None, start: int = 0) -> int:
    """How many frames ``track`` would use of ``source`` (a video whose length is not stated is decoded once)."""
    from hdmesh.io.video import open_frames

    seq = open_frames(source, size=size, frames=frames, start=start)
    if seq.count is not None:
        return int(seq.count)
    return sum(1 for _ in seq)


# ------------------------------------------------------------------------------------------- streams
def split_streams(data) -> list:
    """The complete ``.hdm`` streams of ``data`` (streams written back to back), in order.

    Each stream's header states its total length (``stream_length``, docs/stream.md), which is where the
    next one starts.  Raises :class:`hdmesh.StreamError` where no stream header starts at an offset, and
    :class:`hdmesh.StreamTruncatedError` where the last stream is cut short.

    >>> split_streams(b"")
    []
    """
    from hdmesh.codec.format import stated_length

    data = bytes(data)
    out, pos = [], 0
    while pos < len(data):
        n = stated_length(data, pos)
        if pos + n > len(data):
            raise StreamTruncatedError(f"stream {len(out)} (at byte {pos}) states {n} bytes, "
                                       f"{len(data) - pos} are left", partial=None)
        out.append(data[pos:pos + n])
        pos += n
    return out


@dataclass(frozen=True)
class Segment:
    """One decoded segment of a concatenated stream.

    ``hierarchy`` (designed on the segment's first frame), ``qpositions`` (T, N, 2) int64 quarter
    pixels, ``first_frame`` (its first frame in the input's numbering, from the MOTN header),
    ``bits`` (T - 1, L), ``stream`` (its bytes).
    """

    hierarchy: object
    qpositions: object
    first_frame: int
    bits: object
    stream: bytes

    @property
    def frame_numbers(self) -> list:
        return list(range(self.first_frame, self.first_frame + len(self.qpositions)))


def read_segments(data) -> list:
    """Every segment of a concatenated ``track.hdm`` (bytes or a path): a list of :class:`Segment`.

    A single stream reads as one segment.  Each stream must hold a ``MOTN`` section.
    """
    from hdmesh.codec import decode_stream
    from hdmesh.video.motion_codec import TAG, decode_motion

    if isinstance(data, (str, os.PathLike)):
        with open(data, "rb") as fh:
            data = fh.read()
    out = []
    for k, chunk in enumerate(split_streams(data)):
        ds = decode_stream(chunk)
        if TAG not in ds.sections:
            raise StreamError(f"stream {k}: no {TAG.decode('ascii')} section (not a tracked segment)")
        ms = decode_motion(ds.sections[TAG], ds.hierarchy)
        out.append(Segment(ds.hierarchy, ms.qpositions, int(ms.first_frame), ms.bits, chunk))
    return out


# ------------------------------------------------------------------------------------------- combine
def _write_atomic(path, data: bytes) -> None:
    folder = os.path.dirname(path)
    fd, tmp = tempfile.mkstemp(prefix="." + os.path.basename(path) + ".tmp-", dir=folder)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _mean(values):
    """The mean of the numbers among ``values`` (a PSNR over an empty region is null), rounded; None if none."""
    vals = [v for v in values if isinstance(v, (int, float))]
    return round(sum(vals) / len(vals), 4) if vals else None


def combine_segments(folder, n_segments: int, *, segment_length: int) -> dict:
    """Write ``folder/summary.json`` and ``folder/track.hdm`` from ``folder/segment_<k>/``, k < ``n_segments``.

    The summary (built from the segment folders alone): ``segments`` (one row per segment: its
    folder, first frame, frames, nodes, levels, totals, and where its stream lies in ``track.hdm``),
    ``frames`` (every predicted frame of every segment, ``frame`` in the input's numbering,
    ``segment`` and ``segment_frame`` the segment and the frame's index in it), ``totals``.
    Each file is written atomically; returns the summary.
    """
    from hdmesh.io.outputs import json_text

    folder = os.fspath(folder)
    segs, rows, streams = [], [], []
    docs = []
    offset = 0
    for k in range(n_segments):
        sub = os.path.join(folder, SEGMENT_FOLDER.format(k=k))
        with open(os.path.join(sub, "summary.json"), encoding="utf-8") as fh:
            doc = json.load(fh)
        docs.append(doc)
        stream = doc.get("stream", {}).get("file")
        data = b""
        if stream == STREAM_NAME:
            with open(os.path.join(sub, STREAM_NAME), "rb") as fh:
                data = fh.read()
        streams.append(data)
        first = int(doc["options"]["start"] or 0)
        n = len(doc["frames"]) + 1
        segs.append({"segment": k, "folder": SEGMENT_FOLDER.format(k=k), "first_frame": first, "frames": n,
                     "levels": len(doc["levels"]), "nodes": doc["levels"][0].get("nodes"),
                     "totals": doc["totals"], "stream_offset": offset, "stream_bytes": len(data)})
        offset += len(data)
        for r in doc["frames"]:
            row = dict(r)
            row["segment"], row["segment_frame"], row["frame"] = k, r["frame"], r["source_frame"]
            rows.append(row)
    options = {k: v for k, v in docs[0]["options"].items() if k not in ("start", "frames")}
    options["segment"] = int(segment_length)
    labels = sorted({lab for r in rows for lab in r["psnr"]}, key=int)
    totals = {
        "segments": n_segments,
        "frames": sum(s["frames"] for s in segs),
        "predicted_frames": len(rows),
        "mean_psnr": {lab: _mean(r["psnr"].get(lab) for r in rows) for lab in labels},
        "mean_psnr_zero_motion": _mean(r["psnr_zero_motion"] for r in rows),
        "bits": round(sum(sum(r.get("bits", {}).values()) for r in rows), 3),
        "payload_bytes": sum(d["totals"].get("payload_bytes", 0) for d in docs),
    }
    all_streams = all(streams)
    summary = {"command": "track", "segmented": True, "input": docs[0]["input"], "options": options,
               "first_frame": segs[0]["first_frame"], "segments": segs, "frames": rows, "totals": totals,
               "stream": ({"file": STREAM_NAME, "bytes": offset, "layout": "the segments' streams back to back "
                           "(docs/stream_motion.md)"} if all_streams else
                          {"file": None, "note": "a segment has no track.hdm: no concatenated stream"})}
    if all_streams:
        _write_atomic(os.path.join(folder, STREAM_NAME), b"".join(streams))
    _write_atomic(os.path.join(folder, "summary.json"), (json_text(summary) + "\n").encode("utf-8"))
    return summary
