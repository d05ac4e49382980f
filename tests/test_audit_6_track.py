"""Audit of issue 6 (``hdmesh track``): bad inputs the team's tests did not drive, and the
"no fold-over in any frame at any level" invariant on real frames (the team checks it on synthetic
motion only).

Bad inputs: --frames 0 / negative, --start past the end, a --start that leaves one frame, an empty
first-frame mask, a one-pixel mask, a folder of masks with an empty or a wrong-size one, --size 0xH,
--nodes and --levels out of range; an existing DIR left untouched.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from PIL import Image

import hdmesh
from hdmesh.cli import main

W, H, T = 64, 48, 3


@pytest.fixture()
def seq(tmp_path):
    d = tmp_path / "in"
    d.mkdir()
    rng = np.random.default_rng(3)
    (d / "v.yuv").write_bytes(rng.integers(0, 256, T * W * H * 3 // 2, dtype=np.uint8).tobytes())
    Image.fromarray(np.zeros((H, W), np.uint8)).save(d / "empty.png")
    one = np.zeros((H, W), np.uint8)
    one[20, 30] = 255
    Image.fromarray(one).save(d / "one.png")
    for name, sizes in (("masks_empty", [(H, W), None, (H, W)]), ("masks_size", [(H, W), (H, W - 6), (H, W)])):
        (d / name).mkdir()
        for t, s in enumerate(sizes):
            m = np.zeros((H, W), np.uint8) if s is None else np.full(s, 255, np.uint8)
            Image.fromarray(m).save(d / name / f"{t:03d}.png")
    return d


CASES = {
    "frames 0": (["--frames", "0"], "frames must be >= 1"),
    "frames negative": (["--frames", "-2"], "frames must be >= 1"),
    "start past the end": (["--start", "3"], "start 3 is past its last frame (3 frames)"),
    "start leaves one frame": (["--start", "2"], "tracking needs at least 2 frames, got 1"),
    "empty mask": (["--mask", "{d}/empty.png"], "mask is empty"),
    "one-pixel mask": (["--mask", "{d}/one.png"], "no 2x2 block"),
    "empty mask in folder": (["--masks", "{d}/masks_empty"], "001.png: mask is empty"),
    "wrong-size mask in folder": (["--masks", "{d}/masks_size"], f"001.png: mask is {W - 6}x{H}, the frames are {W}x{H}"),
    "nodes negative": (["--nodes", "-5"], "nodes must be >= 3"),
    "levels 0": (["--levels", "0"], "levels must be >= 1"),
}


#: the cases whose options are wrong whatever the input (exit 2); the rest are data errors (exit 1)
USAGE_CASES = {"frames 0", "frames negative", "nodes negative", "levels 0"}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_input_one_line_error_nothing_written(seq, tmp_path, capsys, case):
    extra, match = CASES[case]
    extra = [a.format(d=seq) for a in extra]
    out = tmp_path / "out"
    rc = main(["track", str(seq / "v.yuv"), "--size", f"{W}x{H}", "-o", str(out), "--no-gif", *extra])
    err = capsys.readouterr().err
    assert rc == (2 if case in USAGE_CASES else 1), (rc, err)
    assert err.startswith("hdmesh: error: ") and err.count("\n") == 1 and match in err, err
    assert "Traceback" not in err
    assert not out.exists()
    assert sorted(os.listdir(tmp_path)) == ["in"]


def test_zero_size_is_refused(seq, tmp_path, capsys):
    rc = main(["track", str(seq / "v.yuv"), "--size", f"0x{H}", "-o", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("hdmesh: error: ") and "size must be positive" in err, err  # usage
    assert not (tmp_path / "out").exists()


def test_bad_input_leaves_existing_dir_untouched(seq, tmp_path, capsys):
    out = tmp_path / "keep"
    out.mkdir()
    (out / "summary.json").write_text("old")
    rc = main(["track", str(seq / "v.yuv"), "--size", f"{W}x{H}", "-o", str(out), "--start", "2"])
    assert rc == 1 and "at least 2 frames" in capsys.readouterr().err  # too short a video: data
    assert os.listdir(out) == ["summary.json"] and (out / "summary.json").read_text() == "old"


def _orient(q, tris):
    a, b, c = q[tris[:, 0]], q[tris[:, 1]], q[tris[:, 2]]
    return (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])


@pytest.mark.shared_data
@pytest.mark.parametrize("which", ["foreman", "blackswan"])
def test_real_frames_no_fold_over_at_any_level(shared_data, which):
    d2 = shared_data / "2d"
    if which == "foreman":
        tr = hdmesh.track(d2 / "foreman_qcif" / "foreman_qcif_3f_176x144_i420.yuv", size="176x144", nodes=120,
                          levels=3, code=False)
    else:
        sw = d2 / "davis_blackswan"
        tr = hdmesh.track(sw / "images", masks=sw / "masks", frames=3, nodes=120, levels=3, code=False)
    h = tr.hierarchy
    assert tr.n_frames == 3 and h.n_levels == 3
    q = np.asarray(tr.qpositions, dtype=np.int64)  # quarter pixels: the orientation test is exact
    assert np.array_equal(q[0], 4 * h.points)
    for t in range(tr.n_frames):
        for lv in h.levels:
            # the topology is the first frame's (global ids) and every triangle stays counter-clockwise
            assert (_orient(q[t], lv.simplices) > 0).all(), (which, t, lv.level)
