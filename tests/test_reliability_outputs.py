"""Reliability: outputs never lose a user's data, and no command writes over its inputs.

Found by trying the CLI: a folder holding a ``summary.json`` was taken for an earlier hdmesh
result and replaced whole, deleting the user's other files in it (``hdmesh mesh2d img.png -o
project`` where ``project`` held a ``summary.json`` of the user's own and their notes);
``-o LINK`` (a symbolic link to a folder) replaced the link by a folder and left the link behind
as a hidden ``.LINK.old-*``; ``hdmesh encode h.npz -o h.npz`` overwrote its own input, and
``encode DIR -o notes.txt`` any file.  Now every result folder carries ``.hdmesh-manifest.json``
(docs/outputs.md) and only a folder it fully describes is replaced without ``--force``.
"""

from __future__ import annotations

import json
import os

import pytest

from hdmesh.errors import OptionError
from hdmesh.io.manifest import MANIFEST_NAME, ownership_problem, write_manifest
from hdmesh.io.outputs import atomic_output_dir

from ._files import FOLDER_COMMANDS, user_folder
from ._cli import DATA, assert_one_line_error, run_cli


@pytest.fixture()
def work(tmp_path, monkeypatch):
    """A user's working folder (the current folder) holding inputs and unrelated files."""
    monkeypatch.chdir(tmp_path)
    return user_folder(tmp_path, 12)


COMMANDS = FOLDER_COMMANDS


def _tree(folder) -> dict:
    """Every entry below ``folder`` (links not followed): path -> bytes, '<dir>' or '-> target'."""
    out = {}
    for root, dirs, files in os.walk(folder):
        for name in dirs + files:
            p = os.path.join(root, name)
            rel = os.path.relpath(p, folder)
            if os.path.islink(p):
                out[rel] = "-> " + os.readlink(p)
            elif os.path.isdir(p):
                out[rel] = "<dir>"
            else:
                with open(p, "rb") as fh:
                    out[rel] = fh.read()
    return out


def _hidden_leftovers(folder) -> list:
    return [p for p in os.listdir(folder) if ".tmp-" in p or ".old-" in p]


# ---------------------------------------------------------------------------------------- manifests
@pytest.mark.parametrize("cmd", sorted(COMMANDS))
def test_every_result_folder_has_a_manifest_and_is_replaced_on_rerun(work, capsys, cmd):
    rc, _, err = run_cli(capsys, *COMMANDS[cmd], "-o", "res")
    assert rc == 0, err
    doc = json.loads((work / "res" / MANIFEST_NAME).read_text())
    listed = {p: n for p, n in doc["files"].items()}
    res = str(work / "res")
    on_disk = {os.path.relpath(os.path.join(r, f), res).replace(os.sep, "/"): os.path.getsize(os.path.join(r, f))
               for r, _, fs in os.walk(res) for f in fs if not (r == res and f == MANIFEST_NAME)}
    assert listed == on_disk and "summary.json" in listed
    assert ownership_problem(work / "res") is None
    first = _tree(work / "res")
    rc, _, err = run_cli(capsys, *COMMANDS[cmd], "-o", "res")  # ours: replaced, byte for byte the same
    assert rc == 0, err
    assert _tree(work / "res") == first
    assert not _hidden_leftovers(work)


def test_folder_with_a_summary_json_is_no_longer_taken_for_ours(work, capsys):
    """The bug: a user's folder that merely held a summary.json was replaced whole."""
    project = work / "project"
    project.mkdir()
    (project / "summary.json").write_text('{"mine": true}')
    (project / "thesis.tex").write_text("years of work")
    before = _tree(project)
    rc, _, err = run_cli(capsys, *COMMANDS["mesh2d"], "-o", project)
    assert_one_line_error(rc, err, "--force", "older hdmesh", MANIFEST_NAME, code=DATA)
    assert _tree(project) == before and not _hidden_leftovers(work)
    # an explicit --force still replaces it (the user said so)
    rc, _, err = run_cli(capsys, *COMMANDS["mesh2d"], "-o", project, "--force")
    assert rc == 0, err
    assert not (project / "thesis.tex").exists() and (project / MANIFEST_NAME).is_file()


@pytest.mark.parametrize("change", ["extra file", "edited file", "extra folder", "link inside", "bad manifest"])
def test_a_result_the_user_added_to_is_refused(work, capsys, change):
    assert run_cli(capsys, *COMMANDS["mesh2d"], "-o", "res")[0] == 0
    res = work / "res"
    if change == "extra file":
        (res / "my_notes.txt").write_text("mine")
        want = "my_notes.txt"
    elif change == "edited file":
        with open(res / "summary.json", "a") as fh:
            fh.write("\n// my remark\n")
        want = "changed since hdmesh wrote it"
    elif change == "extra folder":
        (res / "figures").mkdir()
        want = "figures"
    elif change == "link inside":
        os.symlink(work / "notes.txt", res / "notes-link")
        want = "notes-link"
    else:
        (res / MANIFEST_NAME).write_text("[" * 10000 + "]" * 10000)  # unreadable, and deep
        want = "cannot read"
    before = _tree(res)
    rc, _, err = run_cli(capsys, *COMMANDS["mesh2d"], "-o", "res")
    assert_one_line_error(rc, err, want, "--force", code=DATA)
    assert _tree(res) == before and not _hidden_leftovers(work)


def test_missing_files_of_a_result_are_no_reason_to_refuse(work, capsys):
    assert run_cli(capsys, *COMMANDS["mesh2d"], "-o", "res")[0] == 0
    os.unlink(work / "res" / "level_00.vtu")  # the user deleted a big file to save space
    rc, _, err = run_cli(capsys, *COMMANDS["mesh2d"], "-o", "res")
    assert rc == 0, err
    assert (work / "res" / "level_00.vtu").is_file()


def test_force_never_overrides_inputs_or_the_current_folder(work, capsys):
    data = work / "data"
    data.mkdir()
    os.replace(work / "img.png", data / "img.png")
    rc, _, err = run_cli(capsys, "mesh2d", data / "img.png", "--nodes", "40", "--no-png", "-o", data, "--force")
    assert_one_line_error(rc, err, "holds the input", code=DATA)
    assert (data / "img.png").is_file()
    rc, _, err = run_cli(capsys, "mesh2d", data / "img.png", "--nodes", "40", "--no-png", "-o", ".", "--force")
    assert_one_line_error(rc, err, "current folder", code=DATA)
    assert (work / "notes.txt").read_text() == "precious"


def test_library_context_manager(work):
    user = work / "user"
    user.mkdir()
    (user / "a.txt").write_text("mine")
    with pytest.raises(OptionError, match="force"):
        with atomic_output_dir(user):
            pytest.fail("must not be entered")
    assert (user / "a.txt").read_text() == "mine"
    with atomic_output_dir(user, force=True) as tmp:
        (open(os.path.join(tmp, "b.txt"), "w")).close()
    assert sorted(os.listdir(user)) == [MANIFEST_NAME, "b.txt"]


def test_a_folder_that_changes_during_the_run_is_not_replaced(work):
    res = work / "res"
    with pytest.raises(OptionError, match="late.txt"):
        with atomic_output_dir(res) as tmp:
            (open(os.path.join(tmp, "b.txt"), "w")).close()
            res.mkdir()
            (res / "late.txt").write_text("written by the user meanwhile")
    assert os.listdir(res) == ["late.txt"] and not _hidden_leftovers(work)


def test_manifest_is_strict_about_its_own_shape(tmp_path):
    (tmp_path / "f.txt").write_text("x")
    for bad in ('{"format": "hdmesh-output", "version": 1, "files": {"f.txt": -1}}', '{"files": {}}', "NaN",
                '{"format": "hdmesh-output", "version": 1, "files": {"f.txt": 1}, "folders": "x"}'):
        (tmp_path / MANIFEST_NAME).write_text(bad)
        assert "cannot read" in ownership_problem(tmp_path)
    write_manifest(tmp_path)
    assert ownership_problem(tmp_path) is None


def test_demo_writes_one_result_folder(work, capsys):
    skip = "mesh2d,mesh3d,stream,track"  # the samples only: quick
    rc, _, err = run_cli(capsys, "demo", "-o", "d", "--skip", skip)
    assert rc == 0, err
    assert (work / "d" / "samples" / "coins.png").is_file() and ownership_problem(work / "d") is None
    assert run_cli(capsys, "demo", "-o", "d", "--skip", skip)[0] == 0  # ours: replaced
    (work / "d" / "mine.txt").write_text("mine")
    rc, _, err = run_cli(capsys, "demo", "-o", "d", "--skip", skip)
    assert_one_line_error(rc, err, "mine.txt", "--force", code=DATA)
    assert (work / "d" / "mine.txt").read_text() == "mine"


# ------------------------------------------------------------------------------------------ links
def test_output_link_to_a_result_is_followed_and_kept(work, capsys):
    real = work / "results" / "r1"
    real.parent.mkdir()
    assert run_cli(capsys, *COMMANDS["mesh2d"], "-o", real)[0] == 0
    os.symlink(real, work / "latest")
    rc, _, err = run_cli(capsys, *COMMANDS["decode"], "-o", "latest")
    assert rc == 0, err
    assert os.path.islink(work / "latest") and os.readlink(work / "latest") == str(real)
    assert json.loads((real / "summary.json").read_text())["command"] == "decode"
    assert not _hidden_leftovers(work) and not _hidden_leftovers(real.parent)


def test_output_link_to_a_user_folder_is_refused(work, capsys):
    user = work / "user"
    user.mkdir()
    (user / "a.txt").write_text("mine")
    os.symlink(user, work / "link")
    rc, _, err = run_cli(capsys, *COMMANDS["decode"], "-o", "link")
    assert_one_line_error(rc, err, "--force", code=DATA)
    assert os.path.islink(work / "link") and (user / "a.txt").read_text() == "mine"
    assert not _hidden_leftovers(work)


def test_dangling_output_link_is_refused(work, capsys):
    os.symlink(work / "nowhere", work / "link")
    rc, _, err = run_cli(capsys, *COMMANDS["decode"], "-o", "link")
    assert_one_line_error(rc, err, "symbolic link", "does not exist", code=DATA)
    assert os.path.islink(work / "link") and not (work / "nowhere").exists()
    rc, _, err = run_cli(capsys, "encode", "h.npz", "-o", "link")
    assert_one_line_error(rc, err, "symbolic link", code=DATA)
    assert os.path.islink(work / "link") and not (work / "nowhere").exists()


def test_link_to_the_current_folder_is_refused(work, capsys):
    os.symlink(work, work / "here")
    rc, _, err = run_cli(capsys, *COMMANDS["decode"], "-o", "here", "--force")
    assert_one_line_error(rc, err, "current folder", code=DATA)
    assert (work / "notes.txt").read_text() == "precious"


# ----------------------------------------------------------------------------- inputs never overwritten
def test_encode_onto_its_own_input_is_refused(work, capsys):
    before = (work / "h.npz").read_bytes()
    for target in ("h.npz", "./sub/../h.npz"):
        rc, _, err = run_cli(capsys, "encode", "h.npz", "-o", target, "--force")
        assert_one_line_error(rc, err, "is the input", code=DATA)
    os.symlink(work / "h.npz", work / "h-link.hdm")
    rc, _, err = run_cli(capsys, "encode", "h.npz", "-o", "h-link.hdm", "--force")
    assert_one_line_error(rc, err, "is the input", code=DATA)
    os.link(work / "h.npz", work / "hard.hdm")
    rc, _, err = run_cli(capsys, "encode", "h.npz", "-o", "hard.hdm", "--force")
    assert_one_line_error(rc, err, "is the input", code=DATA)
    # a result folder as input: its hierarchy.npz is the input
    assert run_cli(capsys, "decode", "s.hdm", "-o", "dec")[0] == 0
    rc, _, err = run_cli(capsys, "encode", "dec", "-o", "dec/hierarchy.npz", "--force")
    assert_one_line_error(rc, err, "is the input", code=DATA)
    assert (work / "h.npz").read_bytes() == before and os.path.islink(work / "h-link.hdm")


def test_encode_never_replaces_a_file_that_is_not_a_stream(work, capsys):
    rc, _, err = run_cli(capsys, "encode", "h.npz", "-o", "notes.txt")
    assert_one_line_error(rc, err, "not an .hdm stream", "--force", code=DATA)
    assert (work / "notes.txt").read_text() == "precious"
    assert run_cli(capsys, "encode", "h.npz", "-o", "a.hdm")[0] == 0
    assert run_cli(capsys, "encode", "h.npz", "-o", "a.hdm")[0] == 0  # an earlier stream: replaced
    (work / "empty.hdm").write_bytes(b"")
    assert run_cli(capsys, "encode", "h.npz", "-o", "empty.hdm")[0] == 0
    assert run_cli(capsys, "encode", "h.npz", "-o", "notes.txt", "--force")[0] == 0
    assert (work / "notes.txt").read_bytes() == (work / "a.hdm").read_bytes()


def test_decode_into_the_folder_of_its_stream_is_refused(work, capsys):
    assert run_cli(capsys, *COMMANDS["decode"], "-o", "res")[0] == 0
    os.replace(work / "s.hdm", work / "res" / "s.hdm")  # a result folder that now holds the stream
    write_manifest(work / "res")  # even one hdmesh would otherwise replace
    os.symlink(work / "res", work / "res-link")
    for out in ("res", "res-link", str(work / "res")):
        rc, _, err = run_cli(capsys, "decode", "res/s.hdm", "-o", out, "--force")
        assert_one_line_error(rc, err, "holds the input", code=DATA)
        assert (work / "res" / "s.hdm").is_file()
    # the stream named through a link that lives in the folder: the link would be deleted with it
    os.symlink(work / "res" / "s.hdm", work / "s-link.hdm")
    os.replace(work / "s-link.hdm", work / "res" / "s-link.hdm")
    rc, _, err = run_cli(capsys, "decode", "res-link/s-link.hdm", "-o", "res", "--force")
    assert_one_line_error(rc, err, "holds the input", code=DATA)


def test_mesh2d_into_the_folder_of_its_image_through_a_link_is_refused(work, capsys):
    data = work / "data"
    data.mkdir()
    os.replace(work / "img.png", data / "img.png")
    os.symlink(data, work / "alias")
    rc, _, err = run_cli(capsys, "mesh2d", "data/img.png", "--nodes", "40", "--no-png", "-o", "alias", "--force")
    assert_one_line_error(rc, err, "holds the input", code=DATA)
    assert os.listdir(data) == ["img.png"]
