"""``hdmesh batch`` on a real Dask cluster: 2 worker processes on 127.0.0.1, one for the module.

A small batch of generated inputs (images with disk masks -> mesh2d, point clouds -> mesh3d, an
encode of a mesh2d result, a short track, and one damaged image): every result byte-identical to
the serial command with the argv the log records; the damaged input fails alone (exit status 1);
``--resume`` redoes exactly the removed result; a killed run's leftovers are cleaned.
"""

from __future__ import annotations

import collections
import contextlib
import io
import json
import logging
import os
import shutil
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

distributed = pytest.importorskip("distributed")

from hdmesh.batch import read_log, read_manifest, run_batch  # noqa: E402
from hdmesh.cli import main  # noqa: E402
from tests._cli import run_cli  # noqa: E402
from tests._files import folder_bytes  # noqa: E402
from tests._images import texture  # noqa: E402


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address="127.0.0.1:0", silence_logs=logging.CRITICAL) as c:
        yield c.scheduler_address


def _disk(h, w, r):
    yy, xx = np.mgrid[:h, :w]
    return (((yy - h / 2) ** 2 + (xx - w / 2) ** 2) < r * r).astype(np.uint8) * 255


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    d = tmp_path_factory.mktemp("batch_in")
    for i in range(3):
        Image.fromarray(texture(48, 56, seed=i)).save(d / f"img{i}.png")
        Image.fromarray(_disk(48, 56, 16 + 2 * i)).save(d / f"img{i}_mask.png")
    (d / "broken.png").write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(range(200)))
    Image.fromarray(_disk(48, 56, 16)).save(d / "broken_mask.png")
    rng = np.random.default_rng(7)
    for i in range(2):
        np.savetxt(d / f"cloud{i}.xyz", rng.normal(size=(120 + 30 * i, 3)), fmt="%.6f")
    seq = d / "seq"
    seq.mkdir()
    base = texture(48, 64, seed=5)
    for t in range(3):
        Image.fromarray(np.roll(base, (t, 2 * t), axis=(0, 1))).save(seq / f"{t:03d}.png")
    recs = [{"command": "mesh2d", "input": f"img{i}.png", "mask": f"img{i}_mask.png",
             "args": ["--nodes", str(60 + 10 * i)]} for i in range(3)]
    recs += [{"command": "mesh3d", "input": f"cloud{i}.xyz", "args": ["--levels", "3", "--no-pictures"]}
             for i in range(2)]
    recs += [{"command": "encode", "input": "@img0"},
             {"command": "track", "input": "seq", "args": ["--nodes", "40", "--levels", "2", "--no-gif"]},
             {"command": "mesh2d", "input": "broken.png", "mask": "broken_mask.png"}]
    (d / "jobs.jsonl").write_text("".join(json.dumps(r) + "\n" for r in recs))
    return d


@pytest.fixture(scope="module")
def first(inputs, cluster, tmp_path_factory):
    """The whole batch through the CLI, once: (exit code, stdout, stderr, ROOT)."""
    root = tmp_path_factory.mktemp("batch_out") / "root"
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(["batch", str(inputs / "jobs.jsonl"), "-o", str(root), "--scheduler", cluster])
    return rc, out.getvalue(), err.getvalue(), root


def _records(root):
    with open(root / "batch.jsonl") as fh:
        return [json.loads(line) for line in fh]


def _output_bytes(path):
    path = str(path)
    if os.path.isdir(path):
        return folder_bytes(path)
    with open(path, "rb") as fh:
        return fh.read()


def test_damaged_input_fails_alone_exit_1(first):
    rc, out, err, root = first
    recs = _records(root)
    assert rc == 1
    assert [r["name"] for r in recs] == ["img0", "img1", "img2", "cloud0", "cloud1", "img0.hdm", "seq", "broken"]
    status = {r["name"]: r["status"] for r in recs}
    assert status.pop("broken") == "failed" and set(status.values()) == {"ok"}
    bad = recs[-1]
    assert "broken.png: not a readable image" in bad["error"] and "\n" not in bad["error"]
    assert not (root / "broken").exists()
    assert out.strip().endswith("failed: broken") and "8 jobs: 7 ok, 1 failed, 0 skipped" in out
    assert "hdmesh batch: failed: broken: " in err


def test_results_byte_identical_to_serial_commands(first, tmp_path, capsys):
    _, _, _, root = first
    for rec in _records(root):
        if rec["status"] != "ok":
            continue
        argv = list(rec["argv"])
        assert argv[-2:] == ["-o", rec["output"]]
        argv[-1] = str(tmp_path / os.path.basename(rec["output"]))
        assert main(argv) == 0
        capsys.readouterr()
        assert _output_bytes(argv[-1]) == _output_bytes(rec["output"]), rec["name"]


def test_log_records_figures_memory_and_preload(first):
    _, _, _, root = first
    recs = {r["name"]: r for r in _records(root)}
    m2 = recs["img1"]
    assert m2["figures"]["nodes"][0] > m2["figures"]["nodes"][-1] > 0
    assert len(m2["figures"]["triangles"]) == m2["figures"]["levels"]
    assert recs["cloud0"]["figures"]["levels"] == 3 and recs["cloud0"]["figures"]["nodes"][0] == 120
    assert recs["img0.hdm"]["figures"]["bits_per_node"] > 0
    assert recs["img0.hdm"]["figures"]["nodes"] == recs["img0"]["figures"]["nodes"]
    assert recs["seq"]["figures"]["frames"] == 3 and set(recs["seq"]["figures"]["mean_psnr"]) == {"0", "1"}
    for r in recs.values():
        assert r["seconds"] > 0 and r["peak_rss_mb"] > 20 and r["worker"].startswith("tcp://127.0.0.1:")
        assert r["preload_s"] is not None  # the worker plugin imported the stages before the first job
        assert r["inputs"]["input"] == r["argv"][1] and os.path.isabs(r["output"])
    pids = collections.Counter(r["pid"] for r in recs.values())
    assert len(pids) == 2 and max(r["worker_jobs_before"] for r in recs.values()) >= 1  # workers are reused


def test_resume_redoes_only_the_removed_result(first, inputs, cluster, tmp_path, capsys):
    root = tmp_path / "root"
    shutil.copytree(first[3], root)
    before = _output_bytes(root / "img2")
    shutil.rmtree(root / "img2")
    rc, out, _ = run_cli(capsys, "batch", inputs / "jobs.jsonl", "-o", root, "--scheduler", cluster, "--resume")
    recs = _records(root)
    assert rc == 1  # broken.png fails again: a failed job is redone
    assert len(recs) == 8 and len({r["name"] for r in recs}) == 8
    status = {r["name"]: r["status"] for r in recs}
    assert status == {"img0": "skipped", "img1": "skipped", "img2": "ok", "cloud0": "skipped",
                      "cloud1": "skipped", "img0.hdm": "skipped", "seq": "skipped", "broken": "failed"}
    assert _output_bytes(root / "img2") == before
    assert "1 ok, 1 failed, 6 skipped" in out
    # everything complete: nothing runs, no cluster starts, still one record per job
    jobs = [j for j in read_manifest(inputs / "jobs.jsonl") if j.name != "broken"]
    res = run_batch(jobs, root, main=main, resume=True)
    assert res.exit_code == 0 and res.workers == 0 and len(res.skipped) == 7
    assert len(_records(root)) == 8


def test_resume_after_a_kill_cleans_leftovers(first, inputs, cluster, tmp_path, capsys):
    root = tmp_path / "root"
    shutil.copytree(first[3], root)
    shutil.rmtree(root / "cloud1")
    (root / ".cloud1.tmp-x1y2").mkdir()  # what a killed command leaves: a hidden half-written sibling
    (root / ".cloud1.tmp-x1y2" / "level_0.vtu").write_bytes(b"half")
    with open(root / "batch.jsonl", "a") as fh:
        fh.write('{"name": "cloud1", "status": "ok", "comm')  # a torn last line
    jobs = [j for j in read_manifest(inputs / "jobs.jsonl") if j.name != "broken"]
    res = run_batch(jobs, root, main=main, scheduler=cluster, resume=True)
    assert res.exit_code == 0 and res.ok == ["cloud1"] and str(root / ".cloud1.tmp-x1y2") in res.removed_stale
    assert not [n for n in os.listdir(root) if ".tmp-" in n]
    recs = _records(root)
    assert [r["name"] for r in recs] == [j.name for j in jobs] + ["broken"]  # the earlier record kept, last
    assert _output_bytes(root / "cloud1") == _output_bytes(first[3] / "cloud1")
    assert read_log(root)["cloud1"]["status"] == "ok"


def test_options_changed_are_redone(first, inputs, cluster, tmp_path):
    root = tmp_path / "root"
    shutil.copytree(first[3], root)
    jobs = [j for j in read_manifest(inputs / "jobs.jsonl", options={"mesh3d": ["--bits", "12"]})
            if j.command == "mesh3d"]
    events = []
    res = run_batch(jobs, root, main=main, scheduler=cluster, resume=True, progress=events.append)
    assert res.ok == ["cloud0", "cloud1"] and res.skipped == []
    assert events[0].record is None and events[0].workers == 2 and events[0].total == 2
    assert [e.done for e in events] == [0, 1, 2] and events[-1].eta_s == 0.0


def test_default_local_cluster_is_loopback(inputs, tmp_path):
    jobs = [j for j in read_manifest(inputs / "jobs.jsonl") if j.name in ("img0", "cloud0")]
    res = run_batch(jobs, tmp_path / "root", main=main, workers=2, memory_limit="2GiB")
    assert res.exit_code == 0 and res.workers == 2
    assert res.scheduler.startswith("tcp://127.0.0.1:")
    assert {r["worker"].rsplit(":", 1)[0] for r in res.records} == {"tcp://127.0.0.1"}


@pytest.mark.shared_data
def test_shared_data_folders(shared_data, cluster, tmp_path, capsys):
    jobs = read_manifest(shared_data / "2d" / "davis_blackswan")
    assert len(jobs) == 10 and all(j.command == "mesh2d" and j.mask.endswith(f"masks/{j.name}.png") for j in jobs)
    pattern = str(shared_data / "3d" / "point_clouds" / "bunny-*.off")
    rc, out, _ = run_cli(capsys, "batch", pattern, "-o", tmp_path / "root", "--scheduler", cluster,
                         "--mesh3d-args=--no-pictures", "--encode")
    assert rc == 0 and "4 jobs: 4 ok" in out
    recs = _records(tmp_path / "root")
    assert [r["name"] for r in recs] == ["bunny-1000", "bunny-500", "bunny-1000.hdm", "bunny-500.hdm"]
    rec = recs[1]
    argv = rec["argv"][:-1] + [str(tmp_path / "serial")]
    assert main(argv) == 0
    capsys.readouterr()
    assert folder_bytes(tmp_path / "serial") == folder_bytes(rec["output"])


def test_memory_limit_fails_only_the_job_over_it(tmp_path):
    big = texture(1500, 1500, seed=3)
    Image.fromarray(big).save(tmp_path / "huge.png")  # ~500 MB to mesh with 20000 nodes
    Image.fromarray(big[:48, :56]).save(tmp_path / "small.png")
    jobs = read_manifest(tmp_path, options={"mesh2d": ["--nodes", "20000", "--no-png"]})
    res = run_batch(jobs, tmp_path / "root", main=main, workers=1, memory_limit="400MB")
    recs = {r["name"]: r for r in res.records}
    assert res.failed == ["huge"] and res.ok == ["small"]
    assert "the worker running it died" in recs["huge"]["error"] and not (tmp_path / "root" / "huge").exists()


@pytest.mark.slow
def test_killed_batch_resumes_losing_and_duplicating_nothing(inputs, tmp_path):
    import signal
    import subprocess
    import sys
    import time

    psutil = pytest.importorskip("psutil")
    manifest = inputs / "sound.jsonl"  # the batch without the damaged image
    manifest.write_text("".join(ln + "\n" for ln in (inputs / "jobs.jsonl").read_text().splitlines()
                                if "broken" not in ln))
    root = tmp_path / "root"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(Path(__file__).resolve().parents[1] / "src"),
                                                       os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.Popen([sys.executable, "-m", "hdmesh", "batch", str(manifest), "-o", str(root),
                             "--workers", "2"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    log = root / "batch.jsonl"
    deadline = time.time() + 120
    while time.time() < deadline and not (log.exists() and log.read_text().count("\n") >= 2):
        time.sleep(0.1)
    children = psutil.Process(proc.pid).children(recursive=True)
    proc.send_signal(signal.SIGKILL)  # no clean-up of any kind
    proc.wait()
    psutil.wait_procs(children, timeout=60)
    finished = [json.loads(x)["name"] for x in log.read_text().splitlines() if x.strip()]
    assert 2 <= len(finished) < 7
    res = run_batch(read_manifest(manifest), root, main=main, workers=2, resume=True)
    recs = _records(root)
    assert res.exit_code == 0 and len(recs) == 7 and len({r["name"] for r in recs}) == 7
    # every job logged before the kill is skipped; a worker may still finish (atomically) a job after the
    # kill, before its log line: that result is complete, so it is skipped too; none is done twice
    assert set(finished) <= set(res.skipped) and not set(res.skipped) & set(res.ok)
    assert len(res.ok) + len(res.skipped) == 7
    assert not [n for n in os.listdir(root) if ".tmp-" in n or ".old-" in n]
    for r in recs:  # every result whole and byte-identical to the command run alone
        argv = r["argv"][:-1] + [str(tmp_path / "serial" / r["name"])]
        with contextlib.redirect_stdout(io.StringIO()):
            assert main(argv) == 0
        assert _output_bytes(argv[-1]) == _output_bytes(r["output"]), r["name"]
