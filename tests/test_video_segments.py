"""``hdmesh track --segment N``: boundaries, each segment equal to tracking its frame range alone, the
concatenated stream split and decoded back into every segment, bad values (exit 2, nothing written)."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from PIL import Image

from hdmesh.cli import main
from hdmesh.errors import OptionError, StreamError, StreamTruncatedError
from hdmesh.video.segments import read_segments, segment_ranges, split_streams
from tests._cli import USAGE, assert_one_line_error, run_cli
from tests._files import folder_bytes
from tests._video_util import affine_frames, rotation_affines, textured

pytest.importorskip("hdmesh.image2d.hierarchy")

ARGS = ["--nodes", "40", "--levels", "2", "--no-gif"]


@pytest.fixture(scope="module")
def seq(tmp_path_factory):
    """7 frames 80x64 (segments of 3: frames 0-2, 3-5, 6 joins the last; of 4: 0-3, 4-6)."""
    w, h = 80, 64
    frames = affine_frames(textured(w, h, seed=3), rotation_affines(7, w, h))
    d = tmp_path_factory.mktemp("segseq")
    for t, f in enumerate(frames):
        Image.fromarray(np.clip(np.rint(f), 0, 255).astype(np.uint8)).save(d / f"{t:03d}.png")
    return str(d)


def test_segment_ranges_boundaries():
    assert segment_ranges(12, 4) == [(0, 4), (4, 4), (8, 4)]
    assert segment_ranges(10, 4) == [(0, 4), (4, 4), (8, 2)]  # the last short segment
    assert segment_ranges(9, 4) == [(0, 4), (4, 5)]  # a one-frame rest joins the segment before
    assert segment_ranges(5, 10) == [(0, 5)]  # longer than the sequence: one segment
    assert segment_ranges(7, 3, start=5) == [(5, 3), (8, 4)]
    assert segment_ranges(2, 2) == [(0, 2)]
    for bad in (1, 0, -3, True, 2.5):
        with pytest.raises(OptionError):
            segment_ranges(10, bad)


@pytest.fixture(scope="module")
def segmented(seq, tmp_path_factory):
    out = tmp_path_factory.mktemp("segout") / "run"
    assert main(["track", seq, "-o", str(out), "--segment", "4", *ARGS]) == 0
    return out


def test_each_segment_equals_tracking_its_range_alone(seq, segmented, tmp_path):
    doc = json.loads((segmented / "summary.json").read_text())
    assert [(s["first_frame"], s["frames"]) for s in doc["segments"]] == [(0, 4), (4, 3)]
    assert sorted(p for p in os.listdir(segmented) if p.startswith("segment_")) == ["segment_0", "segment_1"]
    for k, (s, n) in enumerate([(0, 4), (4, 3)]):
        alone = tmp_path / f"alone{k}"
        assert main(["track", seq, "-o", str(alone), "--start", str(s), "--frames", str(n), *ARGS]) == 0
        assert folder_bytes(segmented / f"segment_{k}") == folder_bytes(alone), k
    # frame numbers of the combined summary in the input's numbering
    assert [r["frame"] for r in doc["frames"]] == [1, 2, 3, 5, 6]
    assert [r["segment"] for r in doc["frames"]] == [0, 0, 0, 1, 1]
    assert doc["totals"]["frames"] == 7 and doc["options"]["segment"] == 4


def test_concatenated_stream_decodes_into_every_segment(segmented):
    from hdmesh.codec import decode
    from hdmesh.mesh import load

    data = (segmented / "track.hdm").read_bytes()
    doc = json.loads((segmented / "summary.json").read_text())
    parts = split_streams(data)
    assert len(parts) == 2 and b"".join(parts) == data
    for k, part in enumerate(parts):
        seg = doc["segments"][k]
        assert part == (segmented / f"segment_{k}" / "track.hdm").read_bytes()
        assert (seg["stream_offset"], seg["stream_bytes"]) == (sum(len(p) for p in parts[:k]), len(part))
    segs = read_segments(segmented / "track.hdm")
    assert [s.frame_numbers for s in segs] == [[0, 1, 2, 3], [4, 5, 6]]
    for k, s in enumerate(segs):
        alone = decode(parts[k])
        assert np.array_equal(s.hierarchy.points, alone.points)
        h = load(str(segmented / f"segment_{k}" / "hierarchy.npz"))
        assert len(s.hierarchy.points) == len(h.points)
        assert s.qpositions.shape == (s.qpositions.shape[0], len(h.points), 2)
    # damaged concatenations: a cut last stream, garbage after a stream
    with pytest.raises(StreamTruncatedError):
        split_streams(data[:-3])
    with pytest.raises(StreamError):
        split_streams(data + b"garbage!garbage!")


def test_segment_longer_than_sequence_is_one_segment(seq, tmp_path):
    out = tmp_path / "one"
    assert main(["track", seq, "-o", str(out), "--segment", "50", "--frames", "3", *ARGS]) == 0
    doc = json.loads((out / "summary.json").read_text())
    assert [(s["first_frame"], s["frames"]) for s in doc["segments"]] == [(0, 3)]
    assert len(read_segments(out / "track.hdm")) == 1


@pytest.mark.parametrize("value", ["1", "0", "-2"])
def test_bad_segment_values(seq, tmp_path, capsys, value):
    out = tmp_path / "out"
    rc, _, err = run_cli(capsys, "track", seq, "-o", out, "--segment", value, *ARGS)
    assert_one_line_error(rc, err, "--segment must be a whole number of frames >= 2", code=USAGE)
    assert not out.exists() and not [p for p in os.listdir(tmp_path) if p.startswith(".out")]


def test_segments_of_a_start_and_frames_range(seq, tmp_path):
    out = tmp_path / "range"
    assert main(["track", seq, "-o", str(out), "--start", "1", "--frames", "5", "--segment", "2", *ARGS]) == 0
    doc = json.loads((out / "summary.json").read_text())
    assert [(s["first_frame"], s["frames"]) for s in doc["segments"]] == [(1, 2), (3, 3)]  # 5 = 2 + 3 (rest of 1)
    assert [r["frame"] for r in doc["frames"]] == [2, 4, 5]
    assert [s.frame_numbers for s in read_segments(out / "track.hdm")] == [[1, 2], [3, 4, 5]]
    sub = json.loads((out / "segment_1" / "summary.json").read_text())
    assert (sub["options"]["start"], sub["options"]["frames"]) == (3, 3)
