"""Batch manifests (no cluster): folder and glob rules, CSV and JSON lines, names, and the one-line
errors (exit 2, nothing written) of a bad manifest, a missing input or a bad option."""

from __future__ import annotations

import json
import os

import pytest

from hdmesh.batch import Job, plan, read_manifest
from hdmesh.errors import ManifestError
from tests._cli import run_cli


def touch(path, data=b""):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)
    return path


def summary(jobs):
    return [(j.name, j.command, os.path.basename(j.input), j.mask and os.path.basename(j.mask)) for j in jobs]


def test_folder_images_with_masks_beside_and_other_kinds(tmp_path):
    for n in ("a.png", "a_mask.png", "b.jpg", "b_mask.png", "cat.off", "pts.xyz", "vol.npy", "clip.mp4",
              "README.txt", ".hidden.png", "notes.md", "batch.jsonl"):
        touch(tmp_path / n)
    touch(tmp_path / "res" / "hierarchy.npz")
    touch(tmp_path / "other" / "x.txt")
    jobs = read_manifest(tmp_path)
    assert summary(jobs) == [("a", "mesh2d", "a.png", "a_mask.png"), ("b", "mesh2d", "b.jpg", "b_mask.png"),
                             ("cat", "mesh3d", "cat.off", None), ("clip", "track", "clip.mp4", None),
                             ("pts", "mesh3d", "pts.xyz", None), ("res.hdm", "encode", "res", None),
                             ("vol", "mesh3d", "vol.npy", None)]
    assert all(os.path.isabs(j.input) for j in jobs)


def test_folder_masks_subfolder_and_davis_layout(tmp_path):
    for n in ("f1.png", "f2.png", "masks/f1.png", "masks/f2.png"):
        touch(tmp_path / "flat" / n)
    assert summary(read_manifest(tmp_path / "flat")) == [("f1", "mesh2d", "f1.png", "f1.png"),
                                                       ("f2", "mesh2d", "f2.png", "f2.png")]
    for n in ("images/00000.jpg", "images/00001.jpg", "masks/00000.png", "masks/00001.png"):
        touch(tmp_path / "davis" / n)
    jobs = read_manifest(tmp_path / "davis")
    assert [j.mask for j in jobs] == [str(tmp_path / "davis" / "masks" / f"0000{i}.png") for i in (0, 1)]


def test_folder_some_images_without_a_mask_is_refused(tmp_path):
    for n in ("a.png", "a_mask.png", "b.png"):
        touch(tmp_path / n)
    with pytest.raises(ManifestError, match=r"1 of 2 images have no mask \(e.g. .*b.png\)"):
        read_manifest(tmp_path)
    (tmp_path / "a_mask.png").unlink()
    assert [j.mask for j in read_manifest(tmp_path)] == [None, None]  # no masks at all: whole frames


def test_glob_and_files_and_options(tmp_path):
    for n in ("a.png", "a_mask.png", "b.png", "b_mask.png", "c.off"):
        touch(tmp_path / n)
    by_glob = read_manifest(str(tmp_path / "*.png"), options={"mesh2d": ["--nodes", "99"]})
    assert summary(by_glob) == [("a", "mesh2d", "a.png", "a_mask.png"), ("b", "mesh2d", "b.png", "b_mask.png")]
    assert by_glob[0].args == ("--nodes", "99")
    files = read_manifest([tmp_path / "a.png", tmp_path / "a_mask.png", tmp_path / "c.off"])
    assert summary(files) == [("a", "mesh2d", "a.png", "a_mask.png"), ("c", "mesh3d", "c.off", None)]
    with pytest.raises(ManifestError, match="matches nothing"):
        read_manifest(str(tmp_path / "*.tif"))


def test_jsonl_and_csv_give_the_same_jobs(tmp_path):
    for n in ("in/f.png", "in/m.png", "in/cat.off", "in/v.264", "in/masks/0.png"):
        touch(tmp_path / n)
    recs = [{"command": "mesh2d", "input": "in/f.png", "mask": "in/m.png", "args": ["--nodes", "300"]},
            {"command": "mesh3d", "input": "in/cat.off", "args": ["--levels", 3], "name": "cat3"},
            {"command": "encode", "input": "@cat3"},
            {"command": "track", "input": "in/v.264", "masks": "in/masks", "args": "--frames 4 --no-gif"}]
    (tmp_path / "jobs.jsonl").write_text("# a comment\n\n" + "\n".join(json.dumps(r) for r in recs) + "\n")
    (tmp_path / "jobs.csv").write_text("command,input,mask,masks,args,name\n"
                                       "mesh2d,in/f.png,in/m.png,,--nodes 300,\n"
                                       "mesh3d,in/cat.off,,,--levels 3,cat3\n"
                                       "encode,@cat3,,,,\n"
                                       "track,in/v.264,,in/masks,--frames 4 --no-gif,\n")
    (tmp_path / "jobs.json").write_text(json.dumps(recs))
    a, b, c = (read_manifest(tmp_path / n) for n in ("jobs.jsonl", "jobs.csv", "jobs.json"))
    strip = lambda jobs: [Job(j.command, j.input, j.name, j.mask, j.masks, j.args) for j in jobs]  # noqa: E731
    assert strip(a) == strip(b) == strip(c)
    assert [j.name for j in a] == ["f", "cat3", "cat3.hdm", "v"]
    assert a[0].mask == str(tmp_path / "in" / "m.png") and a[3].masks == str(tmp_path / "in" / "masks")
    assert a[2].after == ("cat3",) and a[2].argv("/r") == ["encode", "/r/cat3", "-o", "/r/cat3.hdm"]
    assert a[3].argv("/r") == ["track", str(tmp_path / "in" / "v.264"), "--masks", str(tmp_path / "in" / "masks"),
                               "--frames", "4", "--no-gif", "-o", "/r/v"]
    assert a[0].source == f"{tmp_path / 'jobs.jsonl'}:3"


def test_names_are_deterministic_and_unique(tmp_path):
    for n in ("cat.off", "cat.png", "x/f.png", "y/f.png"):
        touch(tmp_path / n)
    recs = [{"command": "mesh3d", "input": "cat.off"}, {"command": "mesh2d", "input": "cat.png"},
            {"command": "mesh2d", "input": "x/f.png"}, {"command": "mesh2d", "input": "y/f.png"},
            {"command": "mesh2d", "input": "x/f.png", "args": ["--nodes", "80"], "name": "f80"}]
    (tmp_path / "j.jsonl").write_text("\n".join(json.dumps(r) for r in recs))
    names = [j.name for j in read_manifest(tmp_path / "j.jsonl")]
    assert names[:2] == ["cat-mesh3d", "cat-mesh2d"] and names[4] == "f80"
    assert names[2].startswith("f-mesh2d-") and names[3].startswith("f-mesh2d-") and names[2] != names[3]
    assert names == [j.name for j in read_manifest(tmp_path / "j.jsonl")]


def test_encode_flag_adds_a_stream_per_mesh(tmp_path):
    touch(tmp_path / "a.png")
    touch(tmp_path / "c.off")
    jobs = read_manifest(tmp_path, encode=True, options={"encode": ["--verify"]})
    assert [(j.name, j.command, j.input, j.args) for j in jobs[2:]] == [
        ("a.hdm", "encode", "@a", ("--verify",)), ("c.hdm", "encode", "@c", ("--verify",))]


def test_plan_resume_skips_complete_results(tmp_path):
    touch(tmp_path / "c.off")
    jobs = read_manifest(tmp_path / "c.off", encode=True)
    root = tmp_path / "out"
    touch(root / "c" / "hierarchy.npz")
    (root / "c" / "summary.json").write_text(json.dumps({"command": "mesh3d", "levels": [{"nodes": 5}]}))
    run, skipped = plan(jobs, root, resume=True)
    assert [j.name for j in run] == ["c.hdm"] and list(skipped) == ["c"]
    (root / "c" / "summary.json").write_text("{not json")
    assert [j.name for j in plan(jobs, root, resume=True)[0]] == ["c", "c.hdm"]
    assert [j.name for j in plan(jobs, root, resume=False)[0]] == ["c", "c.hdm"]


BAD = {
    "unknown command": ({"command": "decode", "input": "f.png"}, "command must be one of mesh2d, mesh3d"),
    "unknown field": ({"command": "mesh2d", "input": "f.png", "maks": "m.png"}, "unknown field 'maks'"),
    "no input": ({"command": "mesh2d"}, "input is missing"),
    "missing input file": ({"command": "mesh2d", "input": "nope.png"}, "input .*nope.png: no such file"),
    "missing mask file": ({"command": "mesh2d", "input": "f.png", "mask": "nope.png"}, "mask .*nope.png: no such"),
    "mask for mesh3d": ({"command": "mesh3d", "input": "f.png", "mask": "f.png"}, "mask does not apply to mesh3d"),
    "output in args": ({"command": "mesh2d", "input": "f.png", "args": ["-o", "x"]}, "-o is set by the batch"),
    "args not strings": ({"command": "mesh2d", "input": "f.png", "args": [["x"]]}, "args must be a list of strings"),
    "bad name": ({"command": "mesh2d", "input": "f.png", "name": "../up"}, "name '../up' must be one file name"),
    "unknown reference": ({"command": "encode", "input": "@ghost"}, "no job of this batch is named 'ghost'"),
    "not an object": ([1, 2], "a job is a JSON object"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_record_is_one_line_naming_the_line(tmp_path, case):
    rec, match = BAD[case]
    touch(tmp_path / "f.png")
    (tmp_path / "j.jsonl").write_text(json.dumps({"command": "mesh2d", "input": "f.png", "name": "ok"}) + "\n"
                                      + json.dumps(rec) + "\n")
    with pytest.raises(ManifestError, match=match) as e:
        read_manifest(tmp_path / "j.jsonl")
    assert str(e.value).startswith(f"{tmp_path / 'j.jsonl'}:2: ") and "\n" not in str(e.value)


def test_bad_json_and_csv_lines(tmp_path):
    (tmp_path / "j.jsonl").write_text('{"command": "mesh2d", "input": \n')
    with pytest.raises(ManifestError, match=r"j.jsonl:1: not a JSON object"):
        read_manifest(tmp_path / "j.jsonl")
    (tmp_path / "j.csv").write_text("cmd,input\nmesh2d,f.png\n")
    with pytest.raises(ManifestError, match=r"j.csv:1: the first row must name the columns"):
        read_manifest(tmp_path / "j.csv")
    (tmp_path / "e.jsonl").write_text("# nothing\n")
    with pytest.raises(ManifestError, match="no jobs"):
        read_manifest(tmp_path / "e.jsonl")
    with pytest.raises(ManifestError, match="no such file or folder"):
        read_manifest(tmp_path / "absent")


def test_cli_errors_one_line_nothing_written(tmp_path, capsys):
    touch(tmp_path / "f.png")
    out = tmp_path / "out"
    cases = [
        ('{"command": "mesh2d", "input": "f.png", "args": ["--nodes", "many"]}',
         "j.jsonl:1: mesh2d: argument --nodes: invalid int value: 'many'"),
        ('{"command": "mesh2d", "input": "f.png", "args": ["--bogus"]}', "unrecognized arguments: --bogus"),
        ('{"command": "mesh2d", "input": "f.png", "args": ["--help"]}', "--help is not a job option"),
        ('{"command": "mesh2d", "input": "missing.png"}', "missing.png: no such file"),
    ]
    for line, match in cases:
        (tmp_path / "j.jsonl").write_text(line + "\n")
        rc, stdout, err = run_cli(capsys, "batch", tmp_path / "j.jsonl", "-o", out)
        assert rc == 1 and stdout == ""  # a bad manifest line (a job's options too): the input is bad
        assert err.startswith("hdmesh: error: ") and match in err and err.count("\n") == 1, err
        assert not out.exists()
    (tmp_path / "j.jsonl").write_text('{"command": "mesh2d", "input": "f.png"}\n')
    for extra, match in ((["--workers", "0"], "--workers must be a whole number >= 1"),
                         (["--memory-limit", "lots"], "--memory-limit must be a size"),
                         (["--memory-limit", "1GiB", "--scheduler", "tcp://127.0.0.1:1"], "applies to the local"),
                         (["--mesh2d-args", "'--nodes"], "--mesh2d-args")):
        rc, _, err = run_cli(capsys, "batch", tmp_path / "j.jsonl", "-o", out, *extra)
        assert rc == 2 and match in err and err.count("\n") == 1, err
        assert not out.exists()


def test_cli_dry_run_lists_jobs_and_runs_nothing(tmp_path, capsys):
    touch(tmp_path / "in" / "a.png")
    touch(tmp_path / "in" / "c.off")
    rc, out, _ = run_cli(capsys, "batch", tmp_path / "in", "-o", tmp_path / "out", "--encode", "--dry-run",
                         "--mesh3d-args=--levels 3")
    assert rc == 0
    lines = out.splitlines()
    assert lines[0] == f"run  a\thdmesh mesh2d {tmp_path / 'in' / 'a.png'} -o {tmp_path / 'out' / 'a'}"
    assert lines[1] == f"run  c\thdmesh mesh3d {tmp_path / 'in' / 'c.off'} --levels 3 -o {tmp_path / 'out' / 'c'}"
    assert lines[-1] == "hdmesh batch: 4 jobs, 4 to run, 0 to skip (--dry-run: nothing ran)"
    assert not (tmp_path / "out").exists()


def test_progress_of_a_batch_in_a_log(capsys, monkeypatch):
    """--progress off a terminal: the dashboard line, then whole lines with the counts (no carriage return)."""
    from hdmesh.batch import Progress
    from hdmesh.cli import progress
    from hdmesh.cli.batch import _Display

    monkeypatch.setattr(progress, "LINE_INTERVAL_S", 0.0)
    show = _Display("lines")
    show(Progress(3, 0, 0, 0, 0.0, None, 2, "http://127.0.0.1:8787/status"))
    show(Progress(3, 1, 0, 0, 2.0, 4.0, 2, None, {"name": "a", "status": "ok"}))
    show(Progress(3, 1, 1, 1, 3.0, 0.0, 2, None, {"name": "b", "status": "failed"}))
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert "\r" not in err and lines[0] == "hdmesh batch: dashboard: http://127.0.0.1:8787/status", err
    assert lines[1].startswith("hdmesh batch: 1/3 jobs, ") and lines[1].endswith("1 ok, 0 failed, 0 skipped")
    assert lines[-1].startswith("hdmesh batch: 3/3 jobs, ") and lines[-1].endswith("1 ok, 1 failed, 1 skipped")
    quiet = _Display("lines", quiet=True)  # -q: neither the link nor the progress
    quiet(Progress(3, 0, 0, 0, 0.0, None, 2, "http://127.0.0.1:8787/status"))
    quiet(Progress(3, 1, 0, 0, 2.0, 4.0, 2, None, {"name": "a", "status": "ok"}))
    assert capsys.readouterr().err == ""


def test_hand_made_jobs_are_checked(tmp_path):
    from hdmesh.batch import run_batch
    from hdmesh.cli import main

    a = Job("mesh3d", str(tmp_path / "c.off"), "c")
    for jobs, match in (([a, a], "two jobs write c"), ([Job("encode", "@x", "x.hdm")], "no job of this batch"),
                        ([Job("decode", "f", "f")], "command must be one of"),
                        ([Job("mesh3d", "f", "../f")], "must be one file name")):
        with pytest.raises(ManifestError, match=match):
            run_batch(jobs, tmp_path / "out", main=main)
    assert not (tmp_path / "out").exists()
    touch(tmp_path / "_odd name!.off")
    assert [j.name for j in read_manifest(tmp_path / "_odd name!.off")] == ["odd_name_"]
