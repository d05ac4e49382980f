"""``hdmesh track``: outputs, determinism, and every bad input of the issue (error, exit 2, nothing written)."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from PIL import Image

from hdmesh.cli import main
from hdmesh.errors import InputError, InvalidShapeError, OptionError, ReadError
from hdmesh.video import read_frames, read_masks, track
from tests._video_util import affine_frames, rotation_affines, textured

from ._files import folder_bytes
from ._video_util import write_mp4


def _write_seq(folder, frames, masks=None):
    os.makedirs(folder, exist_ok=True)
    for t, f in enumerate(frames):
        Image.fromarray(np.clip(np.rint(f), 0, 255).astype(np.uint8)).save(os.path.join(folder, f"{t:05d}.png"))
    if masks is not None:
        os.makedirs(os.path.join(folder, "masks"), exist_ok=True)
        for t, m in enumerate(masks):
            Image.fromarray((m * 255).astype(np.uint8)).save(os.path.join(folder, "masks", f"{t:05d}.png"))


@pytest.fixture(scope="module")
def seq_dir(tmp_path_factory):
    w, h = 128, 96
    frames = affine_frames(textured(w, h, seed=4), rotation_affines(4, w, h))
    yy, xx = np.mgrid[0:h, 0:w]
    masks = np.stack([((xx - 64 - 1.2 * t) ** 2 / 40.0**2 + (yy - 48 + 0.7 * t) ** 2 / 30.0**2) < 1 for t in range(4)])
    d = tmp_path_factory.mktemp("seq")
    _write_seq(str(d), frames, masks)
    return str(d)


def test_track_cli_outputs_and_determinism(seq_dir, tmp_path, capsys):
    pytest.importorskip("hdmesh.image2d.hierarchy")
    outs = []
    for name in ("a", "b"):
        out = tmp_path / name
        rc = main(["track", seq_dir, "--masks", os.path.join(seq_dir, "masks"), "-o", str(out), "--nodes", "80",
                   "--levels", "3"])
        assert rc == 0
        outs.append(folder_bytes(str(out)))
    assert outs[0] == outs[1]  # byte-identical
    files = outs[0]
    for f in ("summary.json", "hierarchy.npz", "level_00.vtu", "track.gif", "psnr_frames.png", "psnr_bits.png"):
        assert f in files, f
    assert "track.hdm" in files or "motion.motn" in files
    assert not any(f.startswith("meshes/") for f in files)  # per-frame meshes only on request (--frame-meshes)
    doc = json.loads(files["summary.json"])
    assert [r["frame"] for r in doc["frames"]] == [1, 2, 3]
    row = doc["frames"][0]
    for key in ("psnr", "psnr_zero_motion", "psnr_global_affine", "bits", "fold_overs"):
        assert key in row
    assert set(row["psnr"]) == set(row["bits"]) == {"0", "1", "2"}
    assert all(r["psnr"]["0"] > r["psnr_zero_motion"] for r in doc["frames"])
    # --frame-meshes adds meshes/ and changes nothing else, summary.json included
    rc = main(["track", seq_dir, "--masks", os.path.join(seq_dir, "masks"), "-o", str(tmp_path / "m"), "--nodes", "80",
               "--levels", "3", "--frame-meshes"])
    assert rc == 0
    with_meshes = folder_bytes(str(tmp_path / "m"))
    extra = sorted(set(with_meshes) - set(files))
    same = [f for f in files if f != ".hdmesh-manifest.json"]  # the manifest lists the extra files
    assert same and all(with_meshes[f] == files[f] for f in same)
    assert extra and all(f.startswith("meshes/") for f in extra)
    assert {"meshes/frames.pvd", "meshes/frame_0003_level_02.vtu"} <= set(extra)
    assert any(f.startswith("meshes/frames_level_") and f.endswith(".pvd") for f in extra)
    capsys.readouterr()
    assert main(["track", seq_dir, "--masks", os.path.join(seq_dir, "masks"), "-o", str(tmp_path / "j"),
                 "--nodes", "80", "--levels", "2", "--json", "--no-gif"]) == 0
    assert json.loads(capsys.readouterr().out)["totals"]["fold_overs"] >= 0


def _bad(tmp_path, capsys, argv, pattern, code=1):
    """One error line, nothing written; exit ``code``: 1 a data error (the default), 2 a usage error."""
    out = tmp_path / "out"
    rc = main(["track", *argv, "-o", str(out)])
    err = capsys.readouterr().err
    assert rc == code, (rc, err)
    assert err.startswith("hdmesh: error: ") and err.count("\n") == 1, err
    assert pattern in err, err
    assert not out.exists()
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".out")]  # no temporary left behind


def test_bad_frames_of_different_sizes(tmp_path, capsys):
    d = tmp_path / "seq"
    d.mkdir()
    Image.fromarray(np.zeros((40, 50), np.uint8)).save(d / "0.png")
    Image.fromarray(np.zeros((40, 52), np.uint8)).save(d / "1.png")
    _bad(tmp_path, capsys, [str(d)], "different sizes")
    with pytest.raises(InvalidShapeError):
        read_frames([np.zeros((20, 20)), np.zeros((20, 22))])


def test_bad_single_frame(tmp_path, capsys):
    d = tmp_path / "seq"
    d.mkdir()
    Image.fromarray(np.zeros((40, 50), np.uint8)).save(d / "0.png")
    _bad(tmp_path, capsys, [str(d)], "at least 2 frames")
    _bad(tmp_path, capsys, [str(d / "0.png")], "not a sequence")
    yuv = tmp_path / "one.yuv"
    yuv.write_bytes(bytes(16 * 8 * 3 // 2))
    _bad(tmp_path, capsys, [str(yuv), "--size", "16x8"], "at least 2 frames")


def test_bad_mask_of_wrong_size(tmp_path, capsys, seq_dir):
    m = tmp_path / "m.png"
    Image.fromarray(np.full((10, 10), 255, np.uint8)).save(m)
    _bad(tmp_path, capsys, [seq_dir, "--mask", str(m)], "mask is 10x10, the frames are 128x96")
    md = tmp_path / "masks"
    md.mkdir()
    Image.fromarray(np.full((10, 10), 255, np.uint8)).save(md / "0.png")
    _bad(tmp_path, capsys, [seq_dir, "--masks", str(md)], "1 masks")
    with pytest.raises(InvalidShapeError):
        read_masks(mask=np.ones((5, 5)), shape=(6, 6), n_frames=2)
    with pytest.raises(InputError, match="empty"):
        read_masks(mask=np.zeros((6, 6)), shape=(6, 6), n_frames=2)


def test_bad_unreadable_or_empty_video(tmp_path, capsys):
    junk = tmp_path / "junk.mp4"
    junk.write_bytes(b"this is not a video at all" * 20)
    _bad(tmp_path, capsys, [str(junk)], "not a readable video")
    empty = tmp_path / "empty.264"
    empty.write_bytes(b"")
    _bad(tmp_path, capsys, [str(empty)], "empty file")
    _bad(tmp_path, capsys, [str(tmp_path / "missing.mp4")], "no such file")
    folder = tmp_path / "nothing"
    folder.mkdir()
    _bad(tmp_path, capsys, [str(folder)], "holds no images")


def test_bad_yuv_size(tmp_path, capsys):
    yuv = tmp_path / "v.yuv"
    yuv.write_bytes(bytes(3 * 16 * 8 * 3 // 2 + 7))
    _bad(tmp_path, capsys, [str(yuv), "--size", "16x8"], "not a whole number of 16x8 I420 frames")
    _bad(tmp_path, capsys, [str(yuv)], "needs its frame size", code=2)  # a missing option
    _bad(tmp_path, capsys, [str(yuv), "--size", "16by8"], "size must be WxH", code=2)


def test_bad_options():
    frames = np.zeros((3, 16, 16))
    with pytest.raises(OptionError):
        track(frames, estimator="magic")
    with pytest.raises(OptionError):
        read_frames(frames, start=-1)
    with pytest.raises(InputError, match="start 5"):
        read_frames(frames, start=5)
    with pytest.raises(ReadError):
        read_frames("/nonexistent/video.mp4")
    from tests._video_util import kernel_hierarchy

    small = kernel_hierarchy(40, 30, step=8, margin=4, levels=2)
    with pytest.raises(InputError, match="outside"):
        track(np.zeros((2, 20, 20)), hierarchy=small)
    with pytest.raises(OptionError, match="temporal_saliency"):
        track(np.zeros((2, 30, 40)), hierarchy=small, temporal_saliency=True)


@pytest.mark.shared_data
def test_read_yuv_and_h264_agree(shared_data):
    d = shared_data / "2d" / "akiyo_cif"
    a, info = read_frames(str(d / "akiyo_cif.264"), frames=2, start=1)
    b, _ = read_frames(str(d / "akiyo_cif_f000-009_352x288_i420.yuv"), size="352x288", frames=2, start=1)
    assert a.shape == (2, 288, 352) and info["first_frame"] == 1
    assert np.array_equal(a, b)  # the .yuv was decoded from the .264: the same luma


def test_hdmesh_decode_rebuilds_every_frame_mesh(seq_dir, tmp_path):
    """track -> track.hdm -> hdmesh decode: each frame's mesh at each level equals the tracker's (as triangles of
    points: the stream decoder numbers nodes its own way)."""
    pytest.importorskip("hdmesh.image2d.hierarchy")
    pytest.importorskip("hdmesh.cli.decode")
    import meshio

    out, dec = tmp_path / "t", tmp_path / "d"
    assert main(["track", seq_dir, "--masks", os.path.join(seq_dir, "masks"), "-o", str(out), "--nodes", "80",
                 "--levels", "3", "--no-gif", "--frame-meshes"]) == 0
    if not (out / "track.hdm").exists():
        pytest.skip("the stream codec does not take extension sections here")
    assert main(["decode", str(out / "track.hdm"), "-o", str(dec)]) == 0
    n = 0
    pvds = sorted(p for p in os.listdir(out / "meshes") if p.endswith(".pvd"))
    assert pvds == ["frames.pvd", "frames_level_00.pvd", "frames_level_01.pvd", "frames_level_02.pvd"]
    assert all((out / "meshes" / p).read_bytes() == (dec / p).read_bytes() for p in pvds)
    for name in sorted(p for p in os.listdir(out / "meshes") if p.endswith(".vtu")):
        a, b = meshio.read(out / "meshes" / name), meshio.read(dec / name)
        tri_a = {frozenset(map(tuple, a.points[c][:, :2].tolist())) for c in a.cells_dict["triangle"]}
        tri_b = {frozenset(map(tuple, b.points[c][:, :2].tolist())) for c in b.cells_dict["triangle"]}
        assert tri_a == tri_b, name
        n += 1
    assert n == 4 * 3


def test_read_y4m_and_mp4(tmp_path):
    pytest.importorskip("av")
    w, h = 32, 24
    rng = np.random.default_rng(0)
    luma = [rng.integers(0, 255, (h, w), dtype=np.uint8) for _ in range(3)]
    y4m = tmp_path / "v.y4m"
    with open(y4m, "wb") as f:
        f.write(f"YUV4MPEG2 W{w} H{h} F25:1 Ip A1:1 C420jpeg\n".encode())
        for y in luma:
            f.write(b"FRAME\n" + y.tobytes() + bytes(w * h // 2))
    a, info = read_frames(str(y4m), start=1)
    assert info["kind"] == "video" and np.array_equal(a, np.stack(luma[1:]))  # the Y plane, unchanged
    mp4 = tmp_path / "v.mp4"
    write_mp4(mp4, luma)
    b, _ = read_frames(str(mp4), frames=2)
    assert b.shape == (2, h, w)
