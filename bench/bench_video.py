"""Video benchmark: motion estimators on known motion, and tracking throughput on CIF frames.

    .venv/bin/python bench/bench_video.py [--quick]

1. Estimators (the measurement behind the choice in hdmesh.video.motion): a
   CIF frame (Akiyo frame 0 from ../shared/data, else a synthetic texture)
   moved by a known affine map (1 degree rotation, 1 % zoom, (2.3, -1.7) px);
   200 nodes inside the frame; error against the true displacement and time
   per frame pair, each beside pyramidal LK's in the same run.
2. Tracking throughput: the hierarchy of hdmesh.mesh2d on the first frame with
   200 and 2000 nodes, tracked through the CIF sequence (Akiyo, 10 frames);
   frames per second of the tracking (pyramids + coarse-to-fine estimation +
   prediction + fold-over correction) beside the motion estimator alone
   (pyramids + LK of the same nodes from zero); the goal is > 25 frames/s at
   200 nodes.  Best of 3 runs after a warm-up (numba compilation excluded).
"""

from __future__ import annotations

import argparse
import pathlib
import sys

import numpy as np

from _common import best_of

ROOT = pathlib.Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data" / "2d" / "akiyo_cif"


def cif_sequence(n):
    from hdmesh.video import read_frames

    yuv = DATA / "akiyo_cif_f000-009_352x288_i420.yuv"
    if yuv.is_file():
        return read_frames(str(yuv), size="352x288", frames=n)[0], "Akiyo CIF (../shared/data)"
    from scipy import ndimage

    rng = np.random.default_rng(0)
    img = ndimage.gaussian_filter(rng.normal(size=(288, 352)), 2.0)
    img = 30 + 200 * (img - img.min()) / np.ptp(img)
    frames = [ndimage.shift(img, (0.4 * t, 0.7 * t), order=3, mode="nearest") for t in range(n)]
    return np.stack(frames).astype(np.float32), "synthetic CIF texture (shared data absent)"


def estimators(quick):
    from scipy import ndimage

    from hdmesh.video import motion

    seq, what = cif_sequence(2)
    img = seq[0].astype(np.float64)
    h, w = img.shape
    ang, s = np.deg2rad(1.0), 1.01
    a = s * np.array([[np.cos(ang), -np.sin(ang)], [np.sin(ang), np.cos(ang)]])
    c = np.array([w / 2, h / 2])
    b = c + np.array([2.3, -1.7]) - a @ c
    ainv = np.linalg.inv(a)
    cur = ndimage.affine_transform(img, ainv[::-1, ::-1], offset=(-ainv @ b)[::-1], order=3, mode="nearest")
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(24, w - 24, 200), rng.uniform(24, h - 24, 200)])
    truth = pts @ a.T + b - pts
    print(f"\n[1] estimators: {what}, known affine motion, 200 nodes")
    print(f"{'estimator':10s} {'ms/frame':>9s} {'x LK':>7s} {'median px':>10s} {'mean px':>8s} {'p90 px':>7s} {'trusted':>8s}")
    methods = ["lk", "block", "ilk"] + ([] if quick else ["tvl1"])
    t_lk = None
    for m in methods:
        def run():
            pa, pb = motion.Pyramid(img), motion.Pyramid(cur)
            return motion.estimate(pa, pb, pts, method=m)
        run()
        dt, (flow, ok) = best_of(run, 1 if m == "tvl1" else 3)
        t_lk = dt if m == "lk" else t_lk
        e = np.linalg.norm(flow - truth, axis=1)
        print(f"{m:10s} {dt * 1e3:9.1f} {dt / t_lk:7.1f} {np.median(e):10.3f} {e.mean():8.3f} "
              f"{np.percentile(e, 90):7.3f} {ok.mean():8.2f}")


def throughput(quick):
    from hdmesh import mesh2d
    from hdmesh.video import motion
    from hdmesh.video.pipeline import _track_positions

    seq, what = cif_sequence(10 if not quick else 6)
    print(f"\n[2] tracking throughput: {what}, {len(seq)} frames ({len(seq) - 1} steps), 352x288")
    print(f"{'nodes':>6s} {'levels':>6s} {'track fps':>10s} {'estimator-only fps':>19s} {'ratio':>6s} "
          f"{'fold-overs':>10s}")
    rows = []
    for n in (200, 2000):
        h = mesh2d(np.clip(np.rint(seq[0]), 0, 255).astype(np.uint8), nodes=n)
        _track_positions(h, seq[:2], estimator="lk")  # warm-up (numba)

        def tracking():
            return _track_positions(h, seq, estimator="lk")

        def estimator_only():
            pts = h.points.astype(np.float64)
            prev = motion.Pyramid(seq[0])
            for t in range(1, len(seq)):
                cur = motion.Pyramid(seq[t], levels=prev.levels)
                motion.lucas_kanade(prev, cur, pts)
                prev = cur

        dt, (_, folds, _) = best_of(tracking, 3)
        de, _ = best_of(estimator_only, 3)
        steps = len(seq) - 1
        rows.append((len(h.points), steps / dt))
        print(f"{len(h.points):6d} {h.n_levels:6d} {steps / dt:10.1f} {steps / de:19.1f} {dt / de:6.2f} "
              f"{int(folds.sum()):10d}")
    fps200 = rows[0][1]
    print(f"goal > 25 frames/s at ~200 nodes: {'met' if fps200 > 25 else 'NOT met'} ({fps200:.1f} frames/s, "
          f"numba single-threaded)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="fewer frames, no TV-L1 (< 1 minute)")
    args = ap.parse_args(argv)
    estimators(args.quick)
    throughput(args.quick)
    return 0


if __name__ == "__main__":
    sys.exit(main())
