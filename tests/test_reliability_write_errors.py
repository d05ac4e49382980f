"""Reliability: a full disk or a folder without write permission is one line, and nothing is left.

Found by trying the CLI on a read-only folder and on a full file system: the ``OSError`` of the
VTU writer (meshio), of the npz or of a PNG reached the user as a traceback, and
``Hierarchy.save`` left its ``hierarchy.npz.tmp`` behind.  Now every ``OSError`` while writing is
one :class:`hdmesh.WriteError` naming the file and the operating system's reason, raised after the
temporary folder or file is removed; an existing result stays as it was.

Tests run as root here, and root writes into a 0o500 folder anyway: where the read-only folder
does not stop a write, the writer is made to fail with ``ENOSPC`` instead (the same code path).  A
real full file system (a 16 KiB tmpfs) is tried where ``mount`` is permitted, and skipped, saying
why, elsewhere.
"""

from __future__ import annotations

import errno
import os
import shutil
import stat
import subprocess

import numpy as np
import pytest
from PIL import Image

import hdmesh
from hdmesh.errors import HdmeshError, WriteError
from hdmesh.io.manifest import MANIFEST_NAME

from ._codec_synth import synthetic_2d
from ._cli import DATA, assert_one_line_error, run_cli

ENOSPC = os.strerror(errno.ENOSPC)


@pytest.fixture()
def work(tmp_path, monkeypatch):
    rng = np.random.default_rng(3)
    inputs = tmp_path / "in"
    inputs.mkdir()
    Image.fromarray((rng.random((40, 48)) * 255).astype(np.uint8)).save(inputs / "img.png")
    h = synthetic_2d(4, size=30, n_interior=20, n_levels=2)
    h.save(inputs / "h.npz")
    (inputs / "s.hdm").write_bytes(hdmesh.encode(h))
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _leftovers(folder) -> list:
    return sorted(p for p in os.listdir(folder) if p.startswith("."))


def _enospc(*args, **kwargs):
    raise OSError(errno.ENOSPC, ENOSPC)


def _read_only_stops_writes(folder) -> bool:
    """Whether a 0o500 folder really refuses a new file here (not for root)."""
    probe = os.path.join(folder, "probe")
    try:
        with open(probe, "w"):
            pass
    except OSError:
        return True
    os.unlink(probe)
    return False


@pytest.mark.parametrize("cmd", ["mesh2d", "decode", "encode"])
def test_read_only_folder_is_one_line(work, capsys, monkeypatch, cmd):
    ro = work / "ro"
    ro.mkdir()
    os.chmod(ro, 0o500)
    try:
        if not _read_only_stops_writes(ro):
            # running as root: make the writers fail as a full disk would
            import meshio

            import hdmesh.io.outputs

            monkeypatch.setattr(meshio.vtu, "write", _enospc)
            monkeypatch.setattr(hdmesh.io.outputs, "_write_fd", _enospc)
            want = ENOSPC
        else:
            want = os.strerror(errno.EACCES)
        argv = {"mesh2d": ["mesh2d", "in/img.png", "--nodes", "40", "--no-png", "-o", ro / "out"],
                "decode": ["decode", "in/s.hdm", "-o", ro / "out"],
                "encode": ["encode", "in/h.npz", "-o", ro / "out.hdm"]}[cmd]
        rc, _, err = run_cli(capsys, *argv)
        assert_one_line_error(rc, err, want, str(ro), code=DATA)
        assert os.listdir(ro) == []  # no temporary folder or file left
    finally:
        os.chmod(ro, 0o700)


@pytest.mark.parametrize("writer", ["vtu", "npz", "json", "png", "manifest"])
def test_disk_full_in_each_writer_names_the_file(work, capsys, monkeypatch, writer):
    import meshio

    import hdmesh.io.outputs
    import hdmesh.mesh.model
    import hdmesh.viz.levels2d

    # an earlier result that must survive the failed run unchanged
    assert run_cli(capsys, "mesh2d", "in/img.png", "--nodes", "40", "-o", "res")[0] == 0
    before = {p: (work / "res" / p).read_bytes() for p in os.listdir(work / "res")}

    def fail_open(path, *a, **k):
        raise OSError(errno.ENOSPC, ENOSPC, path)

    target, name = {
        "vtu": ((meshio.vtu, "write"), "level_00.vtu"),
        "npz": ((hdmesh.mesh.model, "_write_npz_stable"), "hierarchy.npz"),
        "json": ((hdmesh.io.outputs, "write_json"), "res"),
        "png": ((hdmesh.viz.levels2d, "levels_png"), "res"),
        "manifest": ((hdmesh.io.outputs, "write_manifest"), "res"),
    }[writer]
    monkeypatch.setattr(*target, fail_open if writer in ("vtu", "npz") else _enospc)
    rc, _, err = run_cli(capsys, "mesh2d", "in/img.png", "--nodes", "40", "-o", "res")
    assert_one_line_error(rc, err, ENOSPC, name, "nothing was written", code=DATA)
    assert {p: (work / "res" / p).read_bytes() for p in os.listdir(work / "res")} == before
    assert _leftovers(work) == []


def test_save_removes_its_temporary_file(work, monkeypatch):
    import hdmesh.mesh.model

    h = hdmesh.load(work / "in" / "h.npz")

    def half_then_full(path, arrays):
        with open(path, "wb") as fh:
            fh.write(b"PK half")
        raise OSError(errno.ENOSPC, ENOSPC)

    monkeypatch.setattr(hdmesh.mesh.model, "_write_npz_stable", half_then_full)
    with pytest.raises(WriteError, match="No space left") as info:
        h.save(work / "out.npz")
    assert isinstance(info.value, HdmeshError) and isinstance(info.value, OSError)
    assert info.value.reason == ENOSPC
    assert sorted(os.listdir(work)) == ["in"]


def test_encode_disk_full_keeps_the_old_stream(work, capsys, monkeypatch):
    assert run_cli(capsys, "encode", "in/h.npz", "-o", "a.hdm")[0] == 0
    old = (work / "a.hdm").read_bytes()
    import hdmesh.io.outputs

    monkeypatch.setattr(hdmesh.io.outputs, "_write_fd", _enospc)
    rc, _, err = run_cli(capsys, "encode", "in/h.npz", "-o", "a.hdm", "--no-metadata")
    assert_one_line_error(rc, err, ENOSPC, "a.hdm", code=DATA)
    assert (work / "a.hdm").read_bytes() == old and sorted(os.listdir(work)) == ["a.hdm", "in"]


@pytest.fixture()
def tiny_tmpfs(tmp_path):
    """A 16 KiB tmpfs mounted for the test (root and a permitted ``mount`` only)."""
    mnt = tmp_path / "full"
    mnt.mkdir()
    if os.geteuid() != 0 or not shutil.which("mount") or not shutil.which("umount"):
        pytest.skip("mounting a small tmpfs needs root and mount(8)")
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=16k,mode=0777", "tmpfs", str(mnt)],
                       capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"mount is not permitted here ({(r.stderr or r.stdout).strip()})")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", str(mnt)], capture_output=True)
        if os.path.ismount(mnt):
            subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


def test_a_really_full_file_system(work, capsys, tiny_tmpfs):
    rc, _, err = run_cli(capsys, "mesh2d", "in/img.png", "--nodes", "40", "-o", tiny_tmpfs / "out")
    assert_one_line_error(rc, err, ENOSPC, str(tiny_tmpfs / "out"), code=DATA)
    assert os.listdir(tiny_tmpfs) == []
    # fill it, then a stream cannot be written either
    with open(tiny_tmpfs / "filler", "wb", buffering=0) as fh:
        with pytest.raises(OSError):
            while True:
                fh.write(b"\0" * 4096)
    rc, _, err = run_cli(capsys, "encode", "in/h.npz", "-o", tiny_tmpfs / "s.hdm")
    assert_one_line_error(rc, err, ENOSPC, "s.hdm", code=DATA)
    assert os.listdir(tiny_tmpfs) == ["filler"]


def test_result_folder_mode_and_manifest_after_a_normal_run(work, capsys):
    """The ordinary path still works after all this: mode follows the umask, manifest present."""
    old = os.umask(0o022)
    try:
        assert run_cli(capsys, "decode", "in/s.hdm", "-o", "ok")[0] == 0
    finally:
        os.umask(old)
    assert stat.S_IMODE(os.stat(work / "ok").st_mode) == 0o755
    assert (work / "ok" / MANIFEST_NAME).is_file()
