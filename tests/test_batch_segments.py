"""``hdmesh batch`` of a ``track --segment N`` job: one job a segment on a loopback LocalCluster, combined
into ROOT/NAME/ byte-identical to the serial ``hdmesh track --segment N``; resume; bad values."""

from __future__ import annotations

import json
import logging

import numpy as np
import pytest
from PIL import Image

distributed = pytest.importorskip("distributed")
pytest.importorskip("hdmesh.image2d.hierarchy")

from hdmesh.batch import read_manifest  # noqa: E402
from hdmesh.cli import main  # noqa: E402
from hdmesh.video.segments import read_segments  # noqa: E402
from tests._cli import DATA, assert_one_line_error, run_cli  # noqa: E402
from tests._files import folder_bytes  # noqa: E402
from tests._video_util import affine_frames, rotation_affines, textured  # noqa: E402

ARGS = ["--nodes", "40", "--levels", "2", "--no-gif", "--segment", "3"]


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    d = tmp_path_factory.mktemp("bseg")
    seq = d / "seq"
    seq.mkdir()
    w, h = 80, 64
    for t, f in enumerate(affine_frames(textured(w, h, seed=5), rotation_affines(7, w, h))):
        Image.fromarray(np.clip(np.rint(f), 0, 255).astype(np.uint8)).save(seq / f"{t:03d}.png")
    (d / "jobs.jsonl").write_text(json.dumps({"command": "track", "input": "seq", "args": ARGS}) + "\n")
    return d


def test_manifest_expands_one_job_a_segment(inputs):
    jobs = read_manifest(str(inputs / "jobs.jsonl"))
    assert [j.name for j in jobs] == ["seq/segment_0", "seq/segment_1"]  # frames 0-2, 3-6 (the rest of one joins)
    assert [j.args[-4:] for j in jobs] == [("--start", "0", "--frames", "3"), ("--start", "3", "--frames", "4")]
    assert all("--segment" not in j.args for j in jobs)
    assert [j.segment for j in jobs] == [("seq", 0, 2, 3), ("seq", 1, 2, 3)]


def test_batch_segments_equal_serial_and_resume(inputs, tmp_path, capsys):
    root = tmp_path / "root"
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address="127.0.0.1:0", silence_logs=logging.CRITICAL) as c:
        rc = main(["batch", str(inputs / "jobs.jsonl"), "-o", str(root), "--scheduler", c.scheduler_address])
        out = capsys.readouterr().out
        assert rc == 0, out
        recs = [json.loads(line) for line in (root / "batch.jsonl").read_text().splitlines()]
        assert [(r["name"], r["status"]) for r in recs] == [("seq/segment_0", "ok"), ("seq/segment_1", "ok")]
        serial = tmp_path / "serial"
        assert main(["track", str(inputs / "seq"), *ARGS, "-o", str(serial)]) == 0
        capsys.readouterr()
        assert folder_bytes(root / "seq") == folder_bytes(serial)  # segments, summary, stream, manifest
        assert [s.frame_numbers for s in read_segments(root / "seq" / "track.hdm")] == [[0, 1, 2], [3, 4, 5, 6]]
        # resume: both segments skipped, the combined folder unchanged
        before = folder_bytes(root / "seq")
        rc = main(["batch", str(inputs / "jobs.jsonl"), "-o", str(root), "--resume", "--scheduler",
                   c.scheduler_address])
        assert rc == 0
        assert "2 skipped" in capsys.readouterr().out
        assert folder_bytes(root / "seq") == before


def test_bad_segment_in_manifest_is_one_line_error(inputs, tmp_path, capsys):
    bad = tmp_path / "bad.jsonl"
    bad.write_text(json.dumps({"command": "track", "input": str(inputs / "seq"), "args": ["--segment", "1"]}) + "\n")
    rc, _, err = run_cli(capsys, "batch", bad, "-o", tmp_path / "out", "--dry-run")
    # a job's bad option is a bad manifest line: the manifest is the input (data error)
    assert_one_line_error(rc, err, "bad.jsonl:1", "--segment must be a whole number of frames >= 2", code=DATA)
    assert not (tmp_path / "out").exists()


def test_dry_run_lists_the_segments(inputs, tmp_path, capsys):
    rc, out, _ = run_cli(capsys, "batch", inputs / "jobs.jsonl", "-o", tmp_path / "r", "--dry-run")
    assert rc == 0
    assert "run  seq/segment_0\t" in out and "--start 3 --frames 4" in out and "2 jobs" in out
