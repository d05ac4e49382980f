"""``hdmesh batch`` with inputs on fsspec URLs (``memory://``, ``file://``), copied to the worker first,
on a loopback LocalCluster (in-process workers: ``memory://`` is one process's filesystem)."""

from __future__ import annotations

import json
import logging
import os

import numpy as np
import pytest
from PIL import Image

distributed = pytest.importorskip("distributed")
fsspec = pytest.importorskip("fsspec")
pytest.importorskip("hdmesh.image2d.hierarchy")

from hdmesh.cli import main  # noqa: E402
from tests._cli import DATA, assert_one_line_error, run_cli  # noqa: E402
from tests._images import texture  # noqa: E402


def _disk(h, w, r):
    yy, xx = np.mgrid[:h, :w]
    return (((yy - h / 2) ** 2 + (xx - w / 2) ** 2) < r * r).astype(np.uint8) * 255


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    d = tmp_path_factory.mktemp("remote_in")
    Image.fromarray(texture(48, 56, seed=1)).save(d / "img.png")
    Image.fromarray(_disk(48, 56, 18)).save(d / "img_mask.png")
    seq = d / "seq"
    seq.mkdir()
    base = texture(48, 64, seed=5)
    for t in range(3):
        Image.fromarray(np.roll(base, (t, 2 * t), axis=(0, 1))).save(seq / f"{t:03d}.png")
    mem = fsspec.filesystem("memory")
    for name in ("img.png", "img_mask.png"):
        mem.pipe_file(f"/hdmesh-test/{name}", (d / name).read_bytes())
    recs = [{"command": "mesh2d", "input": "memory://hdmesh-test/img.png", "mask": "memory://hdmesh-test/img_mask.png",
             "args": ["--nodes", "50", "--no-png"]},
            {"command": "track", "input": (d / "seq").as_uri(), "args": ["--nodes", "30", "--levels", "2", "--no-gif"]}]
    (d / "jobs.jsonl").write_text("".join(json.dumps(r) + "\n" for r in recs))
    return d


def test_url_inputs_copied_to_the_worker(inputs, tmp_path, capsys):
    root = tmp_path / "root"
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False, protocol="tcp://",
                                  host="127.0.0.1", dashboard_address=None, silence_logs=logging.CRITICAL) as c:
        rc = main(["batch", str(inputs / "jobs.jsonl"), "-o", str(root), "--scheduler", c.scheduler_address])
    out = capsys.readouterr()
    assert rc == 0, out
    recs = {r["name"]: r for r in map(json.loads, (root / "batch.jsonl").read_text().splitlines())}
    assert recs["img"]["inputs"] == {"input": "memory://hdmesh-test/img.png", "mask": "memory://hdmesh-test/img_mask.png"}
    assert recs["seq"]["inputs"]["input"] == (inputs / "seq").as_uri()
    assert not any(os.path.exists(p) for r in recs.values() for p in r["staged_inputs"].values())  # removed after
    # the same meshes as the command on local files
    for name, argv in (("img", ["mesh2d", str(inputs / "img.png"), "--mask", str(inputs / "img_mask.png"),
                                "--nodes", "50", "--no-png"]),
                       ("seq", ["track", str(inputs / "seq"), "--nodes", "30", "--levels", "2", "--no-gif"])):
        local = tmp_path / f"local_{name}"
        assert main(argv + ["-o", str(local)]) == 0
        assert (root / name / "level_00.vtu").read_bytes() == (local / "level_00.vtu").read_bytes(), name
        a, b = (json.loads((p / "summary.json").read_text()) for p in (root / name, local))
        assert a["levels"] == b["levels"], name
    capsys.readouterr()


def test_missing_url_input_is_a_manifest_error(tmp_path, capsys):
    bad = tmp_path / "bad.jsonl"
    bad.write_text(json.dumps({"command": "mesh2d", "input": "memory://hdmesh-test/nothing.png"}) + "\n")
    rc, _, err = run_cli(capsys, "batch", bad, "-o", tmp_path / "out", "--dry-run")
    assert_one_line_error(rc, err, "bad.jsonl:1", "memory://hdmesh-test/nothing.png: no such file or folder",
                          code=DATA)  # the manifest is the input
