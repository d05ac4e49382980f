"""``hdmesh track`` as a whole command against the tracker alone and the block-matching baseline (issue 16).

    .venv/bin/python bench/bench_track.py [--quick] [--frames N] [--nodes N] [--repeat R] [--compare SRC]

Generates a QCIF (176x144) video of N frames (default 300; ``--quick``: 60): a smooth random texture
moving along a slow curve, encoded as MPEG-4 by PyAV (a folder of PNG frames where PyAV is missing).
Then, in the same run, frames per second of:

* **command**: ``hdmesh track VIDEO -o OUT --nodes 200`` in a fresh interpreter, wall clock from start
  to exit (Python start-up, imports, design of the first frame, tracking, PSNR of every level and of
  the baselines, coding, every default output: stream, summary, level meshes, GIF, plots);
* **command + frame meshes**: the same with ``--frame-meshes`` (every frame's meshes as VTU files);
* **tracker alone**: the hierarchy's nodes tracked through the decoded frames (pyramids, support,
  coarse-to-fine estimation, prediction, fold-over correction: ``hdmesh.video.pipeline._run`` without
  the measurement), in this process;
* **block matching alone**: the 16x16 full-search half-pel baseline (``hdmesh.video.blockmatch``) of
  every frame pair, in this process.

* with ``--compare SRC``: the whole command of another checkout (``PYTHONPATH=SRC``, e.g. the main
  branch's ``src``) on the same video, for a before/after in one run.

Each row in wall-clock and in CPU seconds (user + system of the process; on a shared machine the wall
clock also counts other jobs).  Best of ``--repeat`` (default 2, ``--quick`` 1) after one untimed warm-up
command (numba's cache).  The issue's target: the command at >= 25 frames/s at 200 nodes on 300 QCIF
frames, goal >= 60.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

SRC = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "src")
sys.path.insert(0, SRC)


def make_video(folder, n, w=176, h=144):
    """The test video: a path to an MPEG-4 file, or to a folder of PNG frames without PyAV."""
    from scipy import ndimage

    rng = np.random.default_rng(0)
    big = ndimage.gaussian_filter(rng.random((h + 64, w + 64)), 2.5)
    big = (big - big.min()) / np.ptp(big) * 255
    frames = []
    for t in range(n):
        dy, dx = 8 + 6 * np.sin(t / 40), 8 + 6 * np.cos(t / 30)
        f = ndimage.shift(big, (-dy, -dx), order=1, mode="nearest")[:h, :w]
        frames.append(np.clip(np.rint(f), 0, 255).astype(np.uint8))
    try:
        import av
    except ImportError:
        from PIL import Image

        path = os.path.join(folder, "frames")
        os.makedirs(path)
        for t, f in enumerate(frames):
            Image.fromarray(f).save(os.path.join(path, f"{t:05d}.png"))
        return path, "PNG frames (PyAV missing)"
    path = os.path.join(folder, "qcif.mp4")
    with av.open(path, "w") as c:
        s = c.add_stream("mpeg4", rate=25)
        s.width, s.height, s.pix_fmt = w, h, "yuv420p"
        for y in frames:
            for p in s.encode(av.VideoFrame.from_ndarray(np.stack([y] * 3, -1), format="rgb24")):
                c.mux(p)
        for p in s.encode():
            c.mux(p)
    return path, "MPEG-4 (PyAV)"


def _children_cpu():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def command(video, out, nodes, extra=(), src=SRC):
    """(wall, CPU) seconds of one ``hdmesh track`` in a fresh interpreter (the package at ``src``)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = src + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    shutil.rmtree(out, ignore_errors=True)
    c0, t0 = _children_cpu(), time.perf_counter()
    subprocess.run([sys.executable, "-m", "hdmesh", "track", video, "-o", out, "--nodes", str(nodes), *extra],
                   env=env, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0, _children_cpu() - c0


def in_process(fn):
    """(wall, CPU) seconds of ``fn()`` in this process."""
    c0, t0 = time.process_time(), time.perf_counter()
    fn()
    return time.perf_counter() - t0, time.process_time() - c0


def best(fn, repeat):
    """The best (wall, CPU) pair of ``repeat`` runs, each element on its own."""
    runs = [fn() for _ in range(repeat)]
    return min(r[0] for r in runs), min(r[1] for r in runs)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="60 frames, one repetition")
    ap.add_argument("--frames", type=int, help="frames of the generated video (default 300; --quick 60)")
    ap.add_argument("--nodes", type=int, default=200)
    ap.add_argument("--repeat", type=int, help="best of R (default 2; --quick 1)")
    ap.add_argument("--compare", metavar="SRC",
                    help="also time the whole command of the hdmesh package under SRC (an earlier checkout's src/)")
    a = ap.parse_args(argv)
    n = a.frames or (60 if a.quick else 300)
    repeat = a.repeat or (1 if a.quick else 2)

    from hdmesh.io.video import read_frames
    from hdmesh.video import pipeline
    from hdmesh.video.blockmatch import block_motion

    tmp = tempfile.mkdtemp(prefix="bench_track_")
    try:
        video, kind = make_video(tmp, n)
        out = os.path.join(tmp, "out")
        command(video, out, a.nodes)  # warm-up: numba kernels compiled into the cache
        t_cmd = best(lambda: command(video, out, a.nodes), repeat)
        t_meshes = best(lambda: command(video, out, a.nodes, ("--frame-meshes",)), repeat)
        t_other = None
        if a.compare:
            command(video, out, a.nodes, src=a.compare)  # its numba cache
            t_other = best(lambda: command(video, out, a.nodes, src=a.compare), repeat)

        frames, _ = read_frames(video)
        h = pipeline._design(frames[0], None, nodes=a.nodes, levels=None, mesh_options=None)

        def tracker():
            return in_process(lambda: pipeline._run(h, iter(frames), estimator="lk"))

        def blocks():
            return in_process(lambda: [block_motion(frames[t - 1], frames[t]) for t in range(1, len(frames))])

        tracker()  # warm-up in this process
        t_track = best(tracker, repeat)
        t_block = best(blocks, repeat)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    steps = n - 1
    rows = [("hdmesh track (whole command, default outputs)", n, t_cmd),
            ("hdmesh track --frame-meshes", n, t_meshes),
            ("tracker alone (in process)", steps, t_track),
            ("block matching 16x16 half-pel alone (in process)", steps, t_block)]
    if t_other is not None:
        rows.append((f"hdmesh track of {a.compare} (its default outputs)", n, t_other))
    load = os.getloadavg()[0]
    print(f"QCIF 176x144, {n} frames ({kind}), {a.nodes} nodes ({len(h.points)} placed, {h.n_levels} levels); "
          f"best of {repeat}; load average {load:.1f} on {os.cpu_count()} CPUs")
    print(f"{'what':50s} {'fps wall':>9s} {'fps CPU':>8s} {'s wall':>7s} {'s CPU':>7s} {'x command (wall)':>17s}")
    for name, frames_done, (wall, cpu) in rows:
        print(f"{name:50s} {frames_done / wall:9.1f} {frames_done / cpu:8.1f} {wall:7.2f} {cpu:7.2f} "
              f"{(frames_done / wall) / (n / t_cmd[0]):17.2f}")
    print("(CPU: user + system seconds of the process, less sensitive than wall time to other jobs on the machine)")
    fps = n / t_cmd[0]
    print(f"target: the whole command >= 25 frames/s (goal 60): {'meets' if fps >= 25 else 'misses'} it at "
          f"{fps:.1f} (wall), {n / t_cmd[1]:.1f} by CPU time")
    return 0


if __name__ == "__main__":
    sys.exit(main())
