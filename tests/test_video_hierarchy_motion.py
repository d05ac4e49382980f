"""Coarse-to-fine against single-level motion estimation (``motion=`` of hdmesh.track, issue 15 item 5).

A synthetic pair with a known global translation and a different local translation of one square (whole pixels on
a random texture; half pixels on a smooth analytic one): every node whose LK window lies wholly on one side of the
square's edge has a determined displacement, and the tracker must find it exactly in quarter pixels.  The coded
motion must decode to the tracked positions (encoder = decoder), and bad options are one-line errors.
"""

from __future__ import annotations

import numpy as np
import pytest

from hdmesh.errors import OptionError
from hdmesh.video import track
from hdmesh.video.motion_codec import decode_motion
from hdmesh.video.tracking import MOTIONS, orientations
from tests._video_util import kernel_hierarchy, textured

W, H = 160, 128
#: (global, local) translations in pixels, frame 0 -> 1: the frame but the square, the square's content
CASES = {"integer": ((2, -1), (-1, 1)), "half-pel": ((1.5, -0.5), (-0.5, 1.0))}
SQUARE = (56, 104, 40, 88)  # x0, x1, y0, y1 (frame-1 coordinates, half-open)
MARGIN = 12  # a node this far from the square's edge (and the frame's) sees one motion only


def _shift(img, dx, dy):
    """``img`` moved by whole pixels (dx, dy): out[y, x] = img[y - dy, x - dx] (edges repeated)."""
    ys = np.clip(np.arange(img.shape[0]) - dy, 0, img.shape[0] - 1)
    xs = np.clip(np.arange(img.shape[1]) - dx, 0, img.shape[1] - 1)
    return img[np.ix_(ys, xs)]


def _smooth(x, y):
    """A smooth analytic texture: a sub-pixel translation of it is exact, not interpolated."""
    return (128 + 40 * np.sin(x / 4.1 + 0.3) * np.cos(y / 5.3) + 30 * np.sin((x + y) / 6.7 + 1.0)
            + 25 * np.cos((x - 2 * y) / 7.9) + 20 * np.sin(y / 3.7 - 0.5))


@pytest.fixture(scope="module", params=sorted(CASES))
def case(request):
    glob, loc = CASES[request.param]
    x0, x1, y0, y1 = SQUARE
    if request.param == "integer":  # a random texture moved by whole pixels
        f0 = textured(W, H, seed=3)
        f1 = _shift(f0, *glob)
        f1[y0:y1, x0:x1] = _shift(f0, *loc)[y0:y1, x0:x1]
    else:
        yy, xx = np.mgrid[0:H, 0:W].astype(np.float64)
        f0 = _smooth(xx, yy)
        f1 = _smooth(xx - glob[0], yy - glob[1])
        f1[y0:y1, x0:x1] = _smooth(xx - loc[0], yy - loc[1])[y0:y1, x0:x1]
    h = kernel_hierarchy(W, H, step=10, margin=14, levels=3, seed=2)
    runs = {m: track(np.stack([f0, f1]), hierarchy=h, motion=m) for m in MOTIONS}
    return h, runs, glob, loc


def _in_square(p, grow):
    x0, x1, y0, y1 = SQUARE
    return ((p[:, 0] >= x0 - grow) & (p[:, 0] < x1 + grow) & (p[:, 1] >= y0 - grow) & (p[:, 1] < y1 + grow))


def _determined(points, glob, loc):
    """Per node (frame-0 position): 0 its displacement must be ``glob``, 1 ``loc``, -1 not determined.

    Frame 1 shows the frame-0 content at ``p`` at ``p + loc`` inside the square, at ``p + glob`` outside.
    Local: ``p + loc`` at least MARGIN inside the square.  Global: neither ``p + glob`` nor ``p + loc``
    within MARGIN of the square, and ``p`` at least MARGIN inside the frame.
    """
    p = points.astype(np.float64)
    g, lo = np.asarray(glob, dtype=np.float64), np.asarray(loc, dtype=np.float64)
    out = np.full(len(p), -1)
    inframe = (p[:, 0] >= MARGIN) & (p[:, 0] < W - MARGIN) & (p[:, 1] >= MARGIN) & (p[:, 1] < H - MARGIN)
    out[inframe & ~_in_square(p + g, MARGIN) & ~_in_square(p + lo, MARGIN)] = 0
    out[_in_square(p + lo, -MARGIN)] = 1
    return out


def _expect(d, which, g, lo):
    """The determined nodes' displacements are exactly 4 * the translation (quarter pixels; all are whole
    quarter pixels here)."""
    glob, loc = which == 0, which == 1
    assert glob.sum() >= 20 and loc.sum() >= 4, (glob.sum(), loc.sum())
    assert np.array_equal(d[glob], np.tile(np.rint(4 * np.array(g)).astype(np.int64), (glob.sum(), 1))), d[glob]
    assert np.array_equal(d[loc], np.tile(np.rint(4 * np.array(lo)).astype(np.int64), (loc.sum(), 1))), d[loc]
    return glob, loc


def test_coarse_to_fine_recovers_global_and_local_motion_exactly(case):
    h, runs, g, lo = case
    tr = runs["coarse-to-fine"]
    d = tr.qpositions[1] - tr.qpositions[0]
    glob, loc = _expect(d, _determined(h.points, g, lo), g, lo)
    # the local nodes include finer-level nodes, which got there from the coarser level's prediction
    new0 = ~np.isin(np.arange(len(h.points)), h.levels[1].node_ids)
    assert np.any(loc & new0) and np.any(glob & new0)
    for lv in h.levels:
        assert np.all(orientations(tr.qpositions[1], lv.simplices) > 0)


def test_single_level_recovers_the_same_determined_motion(case):
    h, runs, g, lo = case
    d = runs["single"].qpositions[1] - runs["single"].qpositions[0]
    _expect(d, _determined(h.points, g, lo), g, lo)
    for lv in h.levels:
        assert np.all(orientations(runs["single"].qpositions[1], lv.simplices) > 0)


@pytest.mark.parametrize("motion", MOTIONS)
def test_coded_motion_decodes_to_the_tracked_positions(case, motion):
    h, runs, _, _ = case
    tr = runs[motion]
    assert tr.params["motion"] == motion
    dec = decode_motion(tr.payload, h)
    assert np.array_equal(dec.qpositions, tr.qpositions)
    assert np.allclose(dec.bits, tr.bits)


def test_bad_motion_option_is_one_line_error():
    f = textured(48, 40, seed=0)
    with pytest.raises(OptionError, match=r"^motion must be one of coarse-to-fine, single, got 'fine'$"):
        track(np.stack([f, f]), motion="fine")
    with pytest.raises(OptionError, match="motion must be one of"):
        from hdmesh.video import tracking

        tracking.track_step(None, [], [], np.zeros((0, 2), np.int64), None, None, None, (4, 4), motion="x")


def test_cli_motion_option(tmp_path, capsys):
    import json
    import os

    from PIL import Image

    from hdmesh.cli import main

    pytest.importorskip("hdmesh.image2d.hierarchy")
    d = tmp_path / "seq"
    d.mkdir()
    f0 = textured(64, 48, seed=5)
    for t in range(3):
        Image.fromarray(np.clip(np.rint(_shift(f0, t, 0)), 0, 255).astype(np.uint8)).save(d / f"{t}.png")
    out = tmp_path / "bad"
    assert main(["track", str(d), "-o", str(out), "--motion", "fine"]) == 2
    err = capsys.readouterr().err
    assert err == "hdmesh: error: motion must be one of coarse-to-fine, single, got 'fine'\n", err
    assert not out.exists()
    assert main(["track", str(d), "-o", str(tmp_path / "ok"), "--motion", "single", "--nodes", "30",
                 "--levels", "2", "--json", "--no-gif"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["options"]["motion"] == doc["params"]["motion"] == "single"
    assert os.path.exists(tmp_path / "ok" / "summary.json")


def test_residual_bits_model():
    from hdmesh.video.tracking import _residual_bits

    # per component: a zero flag; else flag + sign + Exp-Golomb of |r| (2 floor(log2 |r|) + 1)
    r = np.array([[0, 0], [1, -1], [2, 3], [-4, 7], [8, 0]])
    assert _residual_bits(r).tolist() == [2, 6, 10, 14, 10]
