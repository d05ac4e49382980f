"""Audit of "nothing half-written" (issues 3-6): where ``-o`` points.

Found by trying the CLI: ``hdmesh mesh2d IMG -o ""`` (and ``-o .``) replaced the *current folder*
whole, deleting every file in it; ``mesh3d``/``decode``/``track`` silently replaced an existing
*file* named by ``-o`` with a folder; an unwritable ``-o`` gave a raw traceback; result folders
were created mode 0700 (mkdtemp's); ``mesh2d data/img.png -o data`` deleted the input folder.  Fixed in :func:`hdmesh.io.outputs.atomic_output_dir`; these
tests guard it, and the same for ``encode``'s file (:func:`hdmesh.io.outputs.write_file_atomic`) and
``decode`` into the folder that holds its stream.
"""

from __future__ import annotations

import os
import stat

import numpy as np
import pytest
from PIL import Image

from hdmesh.cli import main
from hdmesh.errors import OptionError
from hdmesh.io.outputs import atomic_output_dir

from ._files import FOLDER_COMMANDS, user_folder


@pytest.fixture()
def work(tmp_path, monkeypatch):
    """A user's working folder (the current folder) holding inputs and unrelated files."""
    monkeypatch.chdir(tmp_path)
    return user_folder(tmp_path, 9)


COMMANDS = FOLDER_COMMANDS


def _listing(folder):
    return {p: (folder / p).read_bytes() for p in sorted(os.listdir(folder)) if (folder / p).is_file()}


def _one_line(err, want):
    assert err.startswith("hdmesh: error: ") and err.count("\n") == 1 and want in err, err
    assert "Traceback" not in err


@pytest.mark.parametrize("cmd", sorted(COMMANDS))
@pytest.mark.parametrize("target", ["", ".", ".."])
def test_current_folder_or_above_is_refused(work, capsys, cmd, target):
    before = _listing(work)
    rc = main([*COMMANDS[cmd], "-o", target])
    err = capsys.readouterr().err
    assert rc == (1 if target else 2), err  # a refused place is a data error; an empty -o is usage
    _one_line(err, "is the current folder or one above it" if target else "-o")
    assert "current folder" in err or "output folder is empty" in err, err
    assert _listing(work) == before and sorted(os.listdir(work)) == sorted(before)


@pytest.mark.parametrize("cmd", sorted(COMMANDS))
def test_existing_file_is_not_replaced_by_a_folder(work, capsys, cmd):
    rc = main([*COMMANDS[cmd], "-o", "notes.txt"])
    err = capsys.readouterr().err
    assert rc == 1, err  # refused output
    _one_line(err, "exists and is not a folder")
    assert (work / "notes.txt").read_text() == "precious"


@pytest.mark.parametrize("cmd", sorted(COMMANDS))
def test_unwritable_location_is_a_one_line_error(work, capsys, cmd):
    rc = main([*COMMANDS[cmd], "-o", "notes.txt/sub/out"])  # a parent that is a file: cannot be created
    err = capsys.readouterr().err
    assert rc == 1, err  # a failed write
    _one_line(err, "cannot write there")
    assert (work / "notes.txt").read_text() == "precious"


def test_result_folder_follows_the_umask(work, capsys):
    old = os.umask(0o022)
    try:
        assert main([*COMMANDS["mesh2d"], "-o", "res"]) == 0
    finally:
        os.umask(old)
    assert stat.S_IMODE(os.stat(work / "res").st_mode) == 0o755


def test_library_context_manager_refuses_before_yielding(work):
    with pytest.raises(OptionError, match="empty"):
        with atomic_output_dir(""):
            pytest.fail("must not be entered")
    with pytest.raises(OptionError, match="current folder"):
        with atomic_output_dir(work):
            pytest.fail("must not be entered")
    assert (work / "notes.txt").read_text() == "precious"


def test_encode_to_an_existing_folder(work, capsys):
    (work / "dir.hdm").mkdir()
    main(["decode", "s.hdm", "-o", "dec"])
    capsys.readouterr()
    rc = main(["encode", "dec", "-o", "dir.hdm"])
    err = capsys.readouterr().err
    assert rc == 1, err
    _one_line(err, "dir.hdm")


def test_encode_to_an_unwritable_place(work, capsys):
    main(["decode", "s.hdm", "-o", "dec"])
    capsys.readouterr()
    rc = main(["encode", "dec", "-o", "notes.txt/x.hdm"])
    err = capsys.readouterr().err
    assert rc == 1, err
    _one_line(err, "x.hdm")


@pytest.mark.parametrize("cmd", ["mesh2d", "mesh3d", "track"])
def test_folder_holding_the_input_is_refused(work, capsys, cmd):
    """``mesh2d data/img.png -o data`` used to succeed and delete the input folder with the image."""
    data = work / "data"
    data.mkdir()
    argv = list(COMMANDS[cmd])
    os.replace(work / argv[1], data / argv[1])
    (data / "other.txt").write_text("keep")
    argv[1] = str(data / argv[1])
    before = _listing(data)
    rc = main([*argv, "-o", str(data)])
    err = capsys.readouterr().err
    assert rc == 1, err
    _one_line(err, "holds the input")
    assert _listing(data) == before
    # an output folder inside the input's folder is fine
    assert main([*argv, "-o", str(data / "out")]) == 0
    assert (data / "out" / "summary.json").is_file() and _listing(data) == before


def test_track_mask_folder_is_protected(work, capsys):
    masks = work / "masks"
    masks.mkdir()
    for t in range(2):
        Image.fromarray(np.full((24, 32), 255, np.uint8)).save(masks / f"{t}.png")
    rc = main([*COMMANDS["track"], "--masks", str(masks), "-o", str(masks)])
    assert rc == 1 and "holds the input" in capsys.readouterr().err
    assert sorted(os.listdir(masks)) == ["0.png", "1.png"]


def test_decode_folder_holding_the_stream_is_refused(work, capsys):
    data = work / "data"
    data.mkdir()
    (data / "summary.json").write_text("{}")  # an earlier result folder, so only `protect` can save the stream
    os.replace(work / "s.hdm", data / "s.hdm")
    rc = main(["decode", str(data / "s.hdm"), "-o", str(data)])
    capsys.readouterr()
    assert rc == 1 and (data / "s.hdm").is_file()
