"""``track`` reads its frames lazily: a folder one file at a time, a video through PyAV's decoder as an
iterator, a sequence item by item; memory holds a few frames whatever the length, and the results are
those of the whole sequence read at once."""

from __future__ import annotations

import gc
import weakref

import numpy as np
import pytest
from PIL import Image

import hdmesh.io.video as vio
from hdmesh.errors import InputError
from hdmesh.video import track
from tests._video_util import textured
from ._video_util import write_mp4


def _frames(n, w=48, h=40):
    base = textured(w + 2 * n, h + n, seed=2)
    return [np.ascontiguousarray(base[(t // 2):(t // 2) + h, t:t + w]) for t in range(n)]


class LiveFrames:
    """A sequence that makes each frame when asked for and counts how many are alive at once."""

    def __init__(self, frames):
        self.frames, self.alive, self.peak, self.reads = frames, 0, 0, 0

    def __len__(self):
        return len(self.frames)

    def __getitem__(self, t):
        a = np.array(self.frames[t], dtype=np.float64)
        self.reads += 1
        self.alive += 1
        self.peak = max(self.peak, self.alive)
        weakref.finalize(a, self._gone)
        return a

    def _gone(self):
        self.alive -= 1


def test_folder_read_one_file_at_a_time(tmp_path, monkeypatch):
    for t, f in enumerate(_frames(6)):
        Image.fromarray(np.clip(f, 0, 255).astype(np.uint8)).save(tmp_path / f"{t:02d}.png")
    calls = []
    real = vio._read_image
    monkeypatch.setattr(vio, "_read_image", lambda p: calls.append(p) or real(p))
    seq = vio.open_frames(str(tmp_path), start=1)
    assert calls == [] and seq.count == 5
    it = iter(seq)
    next(it)
    assert len(calls) == 2  # the first two are read before any is given out (length and size checks)
    for k, _ in enumerate(it, start=2):
        assert len(calls) == k
    assert seq.info["frames"] == 5 and seq.info["kind"] == "folder" and seq.info["first_frame"] == 1


def test_track_holds_a_few_frames_and_gives_the_same_results():
    frames = _frames(24)
    live = LiveFrames(frames)
    gc.collect()
    lazy = track(live, nodes=40, levels=2)
    eager = track(np.stack(frames), nodes=40, levels=2)
    assert live.reads == 24 and live.peak <= 4
    for name in ("qpositions", "psnr", "psnr_zero_motion", "psnr_global_affine", "fold_overs", "bits"):
        assert np.array_equal(getattr(lazy, name), getattr(eager, name)), name
    assert lazy.payload == eager.payload and lazy.info == eager.info


def test_temporal_saliency_and_reference_first_streamed():
    frames = _frames(10)
    live = LiveFrames(frames)
    a = track(live, nodes=40, levels=2, temporal_saliency=True, saliency_frames=4, reference="first")
    b = track(np.stack(frames), nodes=40, levels=2, temporal_saliency=True, saliency_frames=4, reference="first")
    assert live.peak <= 6 and np.array_equal(a.qpositions, b.qpositions) and np.array_equal(a.psnr, b.psnr)


def test_video_decoded_as_an_iterator(tmp_path):
    pytest.importorskip("av")
    w, h = 48, 32
    frames = [np.clip(f, 0, 255).astype(np.uint8) for f in _frames(7, w, h)]
    mp4 = tmp_path / "v.mp4"
    write_mp4(mp4, frames)
    seq = vio.open_frames(str(mp4), start=1, frames=4)
    assert seq.count is None and seq.info["frames"] is None
    got = list(seq)
    assert len(got) == 4 and seq.info["frames"] == 4
    arr, info = vio.read_frames(str(mp4), start=1, frames=4)
    assert np.array_equal(np.stack(got), arr) and info == seq.info
    masks = tmp_path / "masks"
    masks.mkdir()
    for t in range(4):  # 4 masks for 6 frames from frame 1: found out once the frames run past them
        Image.fromarray(np.full((h, w), 255, np.uint8)).save(masks / f"{t}.png")
    with pytest.raises(InputError, match=r"4 masks, but frames 1\.\.6 need 7"):
        track(str(mp4), masks=str(masks), start=1, nodes=30, levels=2)


def test_masks_read_when_needed(tmp_path):
    for t in range(5):
        Image.fromarray(np.full((10, 12), 255 if t != 3 else 0, np.uint8)).save(tmp_path / f"{t}.png")
    mask0, per = vio.open_masks(masks=str(tmp_path), shape=(10, 12), start=1, n_frames=4)
    assert mask0.all() and len(per) == 4 and per[1].shape == (10, 12)
    with pytest.raises(InputError, match="3.png: mask is empty"):
        per[2]  # checked when read
    with pytest.raises(InputError, match=r"5 masks, but frames 1\.\.5 need 6"):
        vio.open_masks(masks=str(tmp_path), shape=(10, 12), start=1, n_frames=5)
