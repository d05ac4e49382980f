"""``hdmesh batch -o URL``: the output ROOT on an fsspec filesystem (``hdmesh.batch.store``, ``.upload``).

* ``file://`` ROOT (a filesystem that renames) on a cluster of worker processes: every result
  byte-identical to the same batch into a local ROOT, the damaged input failing alone, the log at
  ``ROOT/batch.jsonl``, ``--resume`` after a partial ROOT (a result removed, a killed upload's hidden
  sibling left) redoing exactly that result;
* ``memory://`` ROOT (an object-store-like filesystem: no rename, no plain path API) on in-process
  workers: the same bytes, folders published with their manifest last; ``--resume`` after an upload
  cut short (a folder without its manifest, a listed file missing) redoes exactly those;
* a segmented ``track`` job combined on the URL ROOT; a dashboard link printed and in ``--json``.
"""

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

from fsspec.implementations.memory import MemoryFileSystem  # noqa: E402

from hdmesh.batch import read_manifest, run_batch  # noqa: E402
from hdmesh.batch.upload import MANIFEST_NAME, publish  # noqa: E402
from hdmesh.cli import main  # noqa: E402
from tests._cli import run_cli  # noqa: E402
from tests._files import folder_bytes  # noqa: E402
from tests._images import texture  # noqa: E402

NAMES = ["img0", "img1", "cloud0", "img0.hdm", "seq/segment_0", "seq/segment_1", "broken"]


def _disk(h, w, r):
    yy, xx = np.mgrid[:h, :w]
    return (((yy - h / 2) ** 2 + (xx - w / 2) ** 2) < r * r).astype(np.uint8) * 255


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    d = tmp_path_factory.mktemp("rroot_in")
    for i in range(2):
        Image.fromarray(texture(48, 56, seed=i)).save(d / f"img{i}.png")
        Image.fromarray(_disk(48, 56, 16 + 2 * i)).save(d / f"img{i}_mask.png")
    (d / "broken.png").write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(range(200)))
    np.savetxt(d / "cloud0.xyz", np.random.default_rng(7).normal(size=(120, 3)), fmt="%.6f")
    seq = d / "seq"
    seq.mkdir()
    base = texture(48, 64, seed=5)
    for t in range(4):
        Image.fromarray(np.roll(base, (t, 2 * t), axis=(0, 1))).save(seq / f"{t:03d}.png")
    recs = [{"command": "mesh2d", "input": f"img{i}.png", "mask": f"img{i}_mask.png",
             "args": ["--nodes", str(60 + 10 * i)]} for i in range(2)]
    recs += [{"command": "mesh3d", "input": "cloud0.xyz", "args": ["--levels", "3", "--no-pictures"]},
             {"command": "encode", "input": "@img0"},
             {"command": "track", "input": "seq", "args": ["--nodes", "30", "--levels", "2", "--no-gif",
                                                             "--segment", "2"]},
             {"command": "mesh2d", "input": "broken.png"}]
    (d / "jobs.jsonl").write_text("".join(json.dumps(r) + "\n" for r in recs))
    return d


@pytest.fixture(scope="module")
def procs():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address="127.0.0.1:0", silence_logs=logging.CRITICAL) as c:
        yield c.scheduler_address


@pytest.fixture(scope="module")
def local_root(inputs, procs, tmp_path_factory):
    """The batch into a local ROOT: the reference bytes."""
    root = tmp_path_factory.mktemp("rroot_local") / "root"
    res = run_batch(read_manifest(inputs / "jobs.jsonl"), root, main=main, scheduler=procs)
    assert res.failed == ["broken"] and not any(res.combined.values())
    return root


def _results(tree: dict) -> dict:
    """A ROOT's files less the log and the lock (the log names its ROOT and times)."""
    return {k: v for k, v in tree.items() if k not in ("batch.jsonl", ".batch.lock")}


def _memory_tree(fs, path) -> dict:
    return {os.path.relpath(p, path): fs.cat_file(p) for p in fs.find(path)}


def _log(text) -> list:
    return [json.loads(line) for line in text.splitlines()]


def test_file_url_root_equals_local_and_resumes(inputs, procs, local_root, tmp_path, capsys):
    root = tmp_path / "remote"
    url = root.as_uri()
    rc, out, err = run_cli(capsys, "batch", inputs / "jobs.jsonl", "-o", url, "--scheduler", procs)
    assert rc == 1 and "7 jobs: 6 ok, 1 failed, 0 skipped" in out, out + err
    assert "hdmesh batch: failed: broken: " in err and "not a readable image" in err  # the damaged input alone
    assert _results(folder_bytes(root)) == _results(folder_bytes(local_root))  # byte for byte
    recs = _log((root / "batch.jsonl").read_text())
    assert [r["name"] for r in recs] == NAMES
    by = {r["name"]: r for r in recs}
    assert by["img1"]["output"] == f"{url}/img1" and by["img1"]["upload"] == "renamed"
    assert by["img0.hdm"]["inputs"]["input"] == f"{url}/img0"  # read back from the URL ROOT
    assert by["img1"]["figures"]["nodes"][0] > 0 and not os.path.exists(by["img1"]["staged_output"])
    assert not [n for n in os.listdir(root) if ".tmp-" in n or ".old-" in n]
    # a partial ROOT: one result gone, a killed upload's hidden sibling left behind
    import shutil

    shutil.rmtree(root / "img1")
    (root / ".img1.tmp-0123456789").mkdir()
    (root / ".img1.tmp-0123456789" / "half").write_bytes(b"half")
    rc, out, _ = run_cli(capsys, "batch", inputs / "jobs.jsonl", "-o", url, "--scheduler", procs, "--resume")
    assert rc == 1 and "1 ok, 1 failed, 5 skipped" in out, out
    status = {r["name"]: r["status"] for r in _log((root / "batch.jsonl").read_text())}
    assert status == {**{n: "skipped" for n in NAMES}, "img1": "ok", "broken": "failed"}
    assert not (root / ".img1.tmp-0123456789").exists()
    assert _results(folder_bytes(root)) == _results(folder_bytes(local_root))


def test_memory_root_manifest_last_and_resume_after_cut_upload(inputs, local_root, tmp_path, capsys):
    fs = fsspec.filesystem("memory")
    fs.rm("/hdmesh-rroot", recursive=True) if fs.exists("/hdmesh-rroot") else None
    url = "memory://hdmesh-rroot/run"
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tcp://",
                                  host="127.0.0.1", dashboard_address="127.0.0.1:0",
                                  silence_logs=logging.CRITICAL) as c:
        rc, out, _ = run_cli(capsys, "batch", inputs / "jobs.jsonl", "-o", url, "--scheduler", c.scheduler_address)
        assert rc == 1 and "6 ok, 1 failed" in out, out
        tree = _memory_tree(fs, "/hdmesh-rroot/run")
        assert _results(tree) == _results(folder_bytes(local_root))
        recs = {r["name"]: r for r in _log(tree["batch.jsonl"].decode())}
        assert recs["img0"]["upload"] == "manifest-last" and recs["img0.hdm"]["upload"] == "one-put"
        # uploads cut short: img0 lost its manifest (so it is incomplete), cloud0 a file its manifest lists
        fs.rm_file("/hdmesh-rroot/run/img0/" + MANIFEST_NAME)
        victim = sorted(p for p in fs.find("/hdmesh-rroot/run/cloud0") if not p.endswith(MANIFEST_NAME))[0]
        fs.rm_file(victim)
        rc, out, _ = run_cli(capsys, "batch", inputs / "jobs.jsonl", "-o", url, "--scheduler", c.scheduler_address,
                             "--resume")
    assert rc == 1, out
    recs = _log(fs.cat_file("/hdmesh-rroot/run/batch.jsonl").decode())
    status = {r["name"]: r["status"] for r in recs}
    # img0 is redone, so is the stream that reads it; nothing else
    assert status == {**{n: "skipped" for n in NAMES}, "img0": "ok", "cloud0": "ok", "img0.hdm": "ok",
                      "broken": "failed"}, status
    assert len(recs) == len(NAMES)
    assert _results(_memory_tree(fs, "/hdmesh-rroot/run")) == _results(folder_bytes(local_root))
    fs.rm("/hdmesh-rroot", recursive=True)


class _Recording(MemoryFileSystem):
    """memory:// that remembers the order of its writes and deletes."""

    protocol = ("hdmrec",)
    events: list = []

    @classmethod
    def _strip_protocol(cls, path):
        return super()._strip_protocol("memory://" + path[len("hdmrec://"):] if path.startswith("hdmrec://") else path)

    def put_file(self, lpath, rpath, *a, **kw):
        self.events.append(("put", rpath))
        return super().put_file(lpath, rpath, *a, **kw)

    def rm_file(self, path):
        self.events.append(("rm", path))
        return super().rm_file(path)


def test_publish_on_a_store_without_rename_writes_the_manifest_last(tmp_path):
    fsspec.register_implementation("hdmrec", _Recording, clobber=True)
    local = tmp_path / "res"
    (local / "sub").mkdir(parents=True)
    for name, data in (("a.vtu", b"a"), ("z.json", b"z"), (MANIFEST_NAME, b"{}"), ("sub/b.bin", b"b")):
        (local / name).write_bytes(data)
    assert publish(str(local), "hdmrec://pub/res") == "manifest-last"
    puts = [p for k, p in _Recording.events if k == "put"]
    assert puts[-1].endswith("/res/" + MANIFEST_NAME) and len(puts) == 4
    _Recording.events.clear()
    (local / "a.vtu").write_bytes(b"new")
    publish(str(local), "hdmrec://pub/res")  # replacing: the old manifest goes first, the new one comes last
    kind, path = _Recording.events[0]
    assert kind == "rm" and path.endswith("pub/res/" + MANIFEST_NAME)
    assert [p for k, p in _Recording.events if k == "put"][-1].endswith(MANIFEST_NAME)
    fs = fsspec.filesystem("hdmrec")
    assert fs.cat_file("/pub/res/a.vtu") == b"new" and fs.cat_file("/pub/res/sub/b.bin") == b"b"
    fs.rm("/pub", recursive=True)


def test_dashboard_link_printed_and_in_json(inputs, tmp_path, capsys, monkeypatch):
    link = "http://127.0.0.1:8787/status"
    monkeypatch.setattr(distributed.Client, "dashboard_link", property(lambda self: link))
    one = tmp_path / "one.jsonl"
    one.write_text((inputs / "jobs.jsonl").read_text().splitlines()[2].replace("cloud0.xyz", str(inputs / "cloud0.xyz"))
                   + "\n")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tcp://",
                                  host="127.0.0.1", dashboard_address="127.0.0.1:0",
                                  silence_logs=logging.CRITICAL) as c:
        rc, out, err = run_cli(capsys, "batch", one, "-o", tmp_path / "r1", "--scheduler", c.scheduler_address,
                               "--json")
        assert rc == 0 and f"hdmesh batch: dashboard: {link}\n" in err, err
        summary = json.loads(out.splitlines()[-1])["batch"]
        assert summary["dashboard"] == link and summary["ok"] == 1 and summary["jobs"] == 1
        assert [json.loads(line)["name"] for line in out.splitlines()[:-1]] == ["cloud0"]
        rc, out, err = run_cli(capsys, "-q", "batch", one, "-o", tmp_path / "r2", "--scheduler", c.scheduler_address)
        assert rc == 0 and "dashboard" not in err and out == ""


def test_which_filesystems_rename():
    from fsspec.implementations.dirfs import DirFileSystem
    from fsspec.implementations.local import LocalFileSystem

    from hdmesh.batch.upload import renames

    assert renames(LocalFileSystem()) and renames(DirFileSystem(path="/tmp", fs=LocalFileSystem()))
    assert not renames(MemoryFileSystem()) and not renames(DirFileSystem(path="/x", fs=MemoryFileSystem()))


def test_url_log_is_written_whole_at_most_every_flush_interval(monkeypatch):
    from hdmesh.batch import store as store_mod

    clock = [100.0]
    monkeypatch.setattr(store_mod.time, "monotonic", lambda: clock[0])
    fs = fsspec.filesystem("memory")
    st = store_mod.open_store("memory://hdmesh-logtest/run")
    st.check()
    st.append({"name": "a", "status": "ok"})  # the first record: written at once
    lines = lambda: fs.cat_file("/hdmesh-logtest/run/batch.jsonl").decode().splitlines()  # noqa: E731
    assert [json.loads(x)["name"] for x in lines()] == ["a"]
    clock[0] += store_mod.FLUSH_S / 2
    st.append({"name": "b", "status": "ok"})  # within the interval: kept here
    assert len(lines()) == 1
    clock[0] += store_mod.FLUSH_S
    st.append({"name": "c", "status": "ok"})
    assert [json.loads(x)["name"] for x in lines()] == ["a", "b", "c"]
    assert list(st.read_log()) == ["a", "b", "c"]
    fs.rm("/hdmesh-logtest", recursive=True)
