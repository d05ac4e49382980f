"""Batch manifests on fsspec URLs (``hdmesh.batch.urlsource``): a job list, a folder, a DAVIS layout, a glob,
one file, on ``memory://``; the same rules as local manifests; errors one line; a whole batch from a URL
folder into a URL ROOT on in-process workers."""

from __future__ import annotations

import io
import json
import logging

import numpy as np
import pytest
from PIL import Image

fsspec = pytest.importorskip("fsspec")

from hdmesh.batch import read_manifest  # noqa: E402
from hdmesh.cli import main  # noqa: E402
from tests._cli import DATA, USAGE, assert_one_line_error, run_cli  # noqa: E402
from tests._images import texture  # noqa: E402

BASE = "/hdmesh-urlm"


def _png(fs, path, a):
    buf = io.BytesIO()
    Image.fromarray(a).save(buf, format="PNG")
    fs.pipe_file(path, buf.getvalue())


@pytest.fixture(scope="module")
def tree():
    fs = fsspec.filesystem("memory")
    if fs.exists(BASE):
        fs.rm(BASE, recursive=True)
    mask = np.zeros((48, 56), np.uint8)
    mask[10:30, 10:40] = 255
    for i in range(2):
        _png(fs, f"{BASE}/frames/f{i}.png", texture(48, 56, seed=i))
        _png(fs, f"{BASE}/frames/f{i}_mask.png", mask)
        _png(fs, f"{BASE}/davis/images/{i:05d}.png", texture(48, 56, seed=i))
        _png(fs, f"{BASE}/davis/masks/{i:05d}.png", mask)
    _png(fs, f"{BASE}/mixed/a.png", texture(48, 56, seed=3))
    _png(fs, f"{BASE}/mixed/b.png", texture(48, 56, seed=4))
    _png(fs, f"{BASE}/mixed/b_mask.png", mask)
    fs.pipe_file(f"{BASE}/models/cat.xyz", b"0 0 0\n1 0 0\n0 1 0\n0 0 1\n1 1 1\n")
    fs.pipe_file(f"{BASE}/models/README.txt", b"not a job")
    fs.pipe_file(f"{BASE}/docs/README.md", b"not a job")
    fs.pipe_file(f"{BASE}/lists/jobs.jsonl", (json.dumps(
        {"command": "mesh2d", "input": "../frames/f0.png", "mask": "../frames/f0_mask.png",
         "args": ["--nodes", "40", "--no-png"]}) + "\n").encode())
    fs.pipe_file(f"{BASE}/lists/jobs.csv", b"command,input,args\nmesh3d,../models/cat.xyz,--levels 2\n")
    fs.pipe_file(f"{BASE}/lists/bad.jsonl", (json.dumps({"command": "mesh2d", "input": "gone.png"}) + "\n").encode())
    yield fs
    fs.rm(BASE, recursive=True)


def _jobs(src):
    return [(j.name, j.command, j.input, j.mask) for j in read_manifest(src)]


def test_url_folder_glob_and_davis_follow_the_local_rules(tree):
    u = "memory:/" + BASE
    want = [("f0", "mesh2d", f"{u}/frames/f0.png", f"{u}/frames/f0_mask.png"),
            ("f1", "mesh2d", f"{u}/frames/f1.png", f"{u}/frames/f1_mask.png")]
    assert _jobs(f"{u}/frames") == want and _jobs(f"{u}/frames/") == want
    assert _jobs(f"{u}/frames/*.png") == want  # the masks the glob lists are masks, not jobs
    assert _jobs(f"{u}/frames/f1.png") == want[1:]
    assert _jobs(f"{u}/davis") == [(f"{i:05d}", "mesh2d", f"{u}/davis/images/{i:05d}.png",
                                    f"{u}/davis/masks/{i:05d}.png") for i in range(2)]
    assert _jobs(f"{u}/models") == [("cat", "mesh3d", f"{u}/models/cat.xyz", None)]  # README ignored


def test_url_job_lists_resolve_relative_paths_against_their_folder(tree):
    u = "memory:/" + BASE
    jobs = read_manifest(f"{u}/lists/jobs.jsonl")
    assert [(j.input, j.mask, j.args) for j in jobs] == [(f"{u}/frames/f0.png", f"{u}/frames/f0_mask.png",
                                                          ("--nodes", "40", "--no-png"))]
    assert [(j.command, j.input, j.args) for j in read_manifest(f"{u}/lists/jobs.csv")] == \
        [("mesh3d", f"{u}/models/cat.xyz", ("--levels", "2"))]


@pytest.mark.parametrize("src, want", [
    ("lists/bad.jsonl", "bad.jsonl:1: input memory://hdmesh-urlm/lists/gone.png: no such file or folder"),
    ("nothing", "memory://hdmesh-urlm/nothing: no such file or folder"),
    ("frames/*.tif", "the glob matches nothing"),
    ("docs", "no images, models, volumes, videos or hdmesh results in it"),
    ("mixed", "1 of 2 images have no mask"),
    ("models/README.txt", "not an image, model, volume, video or job list"),
])
def test_url_manifest_errors_are_one_line(tree, tmp_path, capsys, src, want):
    rc, _, err = run_cli(capsys, "batch", f"memory:/{BASE}/{src}", "-o", tmp_path / "out", "--dry-run")
    assert_one_line_error(rc, err, want, code=DATA)  # a bad manifest: the input


def test_batch_from_a_url_folder_into_a_url_root(tree, tmp_path, capsys):
    distributed = pytest.importorskip("distributed")
    root = "memory://hdmesh-urlm-out/run"
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tcp://",
                                  host="127.0.0.1", dashboard_address="127.0.0.1:0",
                                  silence_logs=logging.CRITICAL) as c:
        rc, out, err = run_cli(capsys, "batch", f"memory:/{BASE}/frames", "-o", root,
                               "--mesh2d-args=--nodes 40 --no-png", "--scheduler", c.scheduler_address)
    assert rc == 0 and "2 jobs: 2 ok" in out, out + err
    recs = [json.loads(x) for x in tree.cat_file("/hdmesh-urlm-out/run/batch.jsonl").decode().splitlines()]
    assert [(r["name"], r["inputs"]["input"], r["output"]) for r in recs] == \
        [(f"f{i}", f"memory://hdmesh-urlm/frames/f{i}.png", f"{root}/f{i}") for i in range(2)]
    # the mesh of the command on local copies of the same files
    local = tmp_path / "in"
    local.mkdir()
    for n in ("f1.png", "f1_mask.png"):
        (local / n).write_bytes(tree.cat_file(f"{BASE}/frames/{n}"))
    assert main(["mesh2d", str(local / "f1.png"), "--mask", str(local / "f1_mask.png"), "--nodes", "40", "--no-png",
                 "-o", str(tmp_path / "serial")]) == 0
    capsys.readouterr()
    vtus = sorted(p.name for p in (tmp_path / "serial").glob("*.vtu"))
    assert vtus and all(tree.cat_file(f"/hdmesh-urlm-out/run/f1/{n}") == (tmp_path / "serial" / n).read_bytes()
                        for n in vtus)
    tree.rm("/hdmesh-urlm-out", recursive=True)


def test_unknown_protocols_are_one_line_errors(tmp_path, capsys):
    rc, _, err = run_cli(capsys, "batch", "nosuchproto://x/jobs.jsonl", "-o", tmp_path / "out", "--dry-run")
    assert_one_line_error(rc, err, "nosuchproto://x/jobs.jsonl: fsspec cannot open it", code=DATA)
    f = tmp_path / "f.xyz"
    f.write_text("0 0 0\n1 0 0\n0 1 0\n0 0 1\n")
    rc, _, err = run_cli(capsys, "batch", f, "-o", "nosuchproto://x/run")
    assert_one_line_error(rc, err, "-o nosuchproto://x/run: fsspec cannot open it", code=USAGE)  # no such -o
    rc, _, err = run_cli(capsys, "batch", f, "-o", f.as_uri())
    assert_one_line_error(rc, err, f"-o {f.as_uri()}: exists and is not a folder", code=DATA)  # refused


@pytest.mark.shared_data
def test_a_file_url_folder_gives_the_local_folders_jobs(shared_data):
    folder = shared_data / "2d" / "davis_blackswan"
    local = read_manifest(folder)
    url = read_manifest(folder.as_uri())
    assert len(url) == len(local) == 10
    for a, b in zip(local, url):
        assert (b.name, b.command, b.input, b.mask) == (a.name, a.command, "file://" + a.input, "file://" + a.mask)
