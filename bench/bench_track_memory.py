"""Peak memory of ``hdmesh track`` on 100 vs 1000 small generated frames: the frames are streamed.

    .venv/bin/python bench/bench_track_memory.py [--quick] [--frames 100,1000] [--size 176x144]

Generates a folder of QCIF frames (a smooth texture moving by a sub-pixel shift per frame) and a
folder of one mask per frame, then runs, each in a fresh interpreter, measuring its peak resident
memory (``ru_maxrss``):

* ``hdmesh track FRAMES --masks MASKS -o OUT --nodes 60 --levels 3`` (default outputs: the stream,
  the GIF, the plots; every frame's meshes only with ``--frame-meshes`` since issue 16), for each
  frame count;
* the baseline in the same run: reading the same frames and masks all at once
  (``read_frames`` + ``read_masks``, what ``track`` did before it streamed).

The goal: the peak at 1000 frames within 1.2x of the peak at 100 frames.  ``--quick``: 50 and 500.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

SRC = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "src")

CHILD = r"""
import contextlib, io, resource, sys, time
mode, frames, masks, out, n = sys.argv[1:6]
t0 = time.perf_counter()
if mode == "track":
    from hdmesh.cli import main
    with contextlib.redirect_stdout(io.StringIO()):
        rc = main(["track", frames, "--masks", masks, "-o", out, "--nodes", "60", "--levels", "3"])
    assert rc == 0, rc
else:
    from hdmesh.io.video import read_frames, read_masks
    f, _ = read_frames(frames)
    read_masks(masks=masks, shape=f.shape[1:], n_frames=len(f))
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, time.perf_counter() - t0)
"""


def make(folder, n, w, h):
    from PIL import Image
    from scipy import ndimage

    fr, mk = os.path.join(folder, "frames"), os.path.join(folder, "masks")
    os.makedirs(fr)
    os.makedirs(mk)
    rng = np.random.default_rng(0)
    big = ndimage.gaussian_filter(rng.random((h + 64, w + 64)), 2.5)
    big = (big - big.min()) / np.ptp(big) * 255
    yy, xx = np.mgrid[:h, :w]
    for t in range(n):
        dy, dx = 8 + 6 * np.sin(t / 40), 8 + 0.03 * (t % 400)
        f = ndimage.shift(big, (-dy, -dx), order=1, mode="nearest")[:h, :w]
        Image.fromarray(np.clip(np.rint(f), 0, 255).astype(np.uint8)).save(os.path.join(fr, f"{t:05d}.png"))
        m = ((yy - h / 2) ** 2 / (0.4 * h) ** 2 + (xx - w / 2) ** 2 / (0.4 * w) ** 2) < 1
        Image.fromarray(m.astype(np.uint8) * 255).save(os.path.join(mk, f"{t:05d}.png"))
    return fr, mk


def child(mode, fr, mk, out, n):
    env = dict(os.environ)
    env["PYTHONPATH"] = SRC + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    res = subprocess.run([sys.executable, "-c", CHILD, mode, fr, mk, out, str(n)], env=env, check=True,
                         capture_output=True, text=True)
    peak, secs = map(float, res.stdout.split())
    return peak, secs


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="50 and 500 frames")
    ap.add_argument("--frames", default=None, help="two frame counts, e.g. 100,1000")
    ap.add_argument("--size", default="176x144", help="frame size WxH (default 176x144, QCIF)")
    args = ap.parse_args(argv)
    counts = [int(c) for c in (args.frames or ("50,500" if args.quick else "100,1000")).split(",")]
    w, h = (int(v) for v in args.size.lower().split("x"))
    work = tempfile.mkdtemp(prefix="hdmesh-bench-trackmem-")
    rows = []
    try:
        for n in counts:
            t0 = time.perf_counter()
            fr, mk = make(os.path.join(work, f"in{n}"), n, w, h)
            gen = time.perf_counter() - t0
            peak, secs = child("track", fr, mk, os.path.join(work, f"out{n}"), n)
            base, bsecs = child("eager", fr, mk, "-", n)
            rows.append((n, peak, secs, base, bsecs, gen))
            shutil.rmtree(os.path.join(work, f"out{n}"), ignore_errors=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    print(f"hdmesh track, {w}x{h} frames, --masks, --nodes 60 --levels 3, default outputs")
    print(f"{'frames':>7s} {'track peak MiB':>15s} {'track s':>8s} {'read-all peak MiB':>18s}")
    for n, peak, secs, base, _, _ in rows:
        print(f"{n:7d} {peak:15.1f} {secs:8.1f} {base:18.1f}")
    (n0, p0, *_), (n1, p1, *_) = rows[0], rows[-1]
    b0, b1 = rows[0][3], rows[-1][3]
    print(f"track peak {n1} / {n0} frames: {p1 / p0:.3f}x (goal <= 1.2x); reading all at once: {b1 / b0:.3f}x")
    return 0 if p1 / p0 <= 1.2 else 1


if __name__ == "__main__":
    sys.exit(main())
