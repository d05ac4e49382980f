"""Batch benchmark: jobs per second of ``hdmesh batch`` (Dask, 1 and 2 workers) vs the serial shell loop.

    .venv/bin/python bench/bench_batch.py [--quick] [--workers N]

Two job sets, generated here (seeded):

(a) 200 small 2D frames (``--quick``: 40): 64x64 smooth textures, each with a disk mask beside it
    (``fNNN_mask.png``), ``mesh2d --nodes 80`` (default options otherwise, levels.png included);
(b) 20 small 3D models: point clouds of 300-490 points (``.xyz``), ``mesh3d --levels 3``.

Each set runs three ways, timed in the same run, every one from a fresh interpreter:

* **serial**: a shell script with one ``python -m hdmesh ARGV`` line per job (the loop a user
  would write), run by ``bash``;
* **batch 1** and **batch 2**: ``python -m hdmesh batch JOBS.jsonl -o ROOT --workers N`` (wall
  time includes the interpreter, the local cluster's start and its shutdown).

Printed: seconds and jobs per second of each, the ratio batch / serial, the 1 -> 2 worker scaling,
the per-job seconds inside the workers (first job of a worker, which loads numba's cached kernels,
and the others), and a check that every batch result is byte-identical to the serial one.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
SRC = os.path.join(os.path.dirname(HERE), "src")


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = SRC + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def make_2d(folder, n):
    from PIL import Image
    from scipy import ndimage

    os.makedirs(folder)
    rng = np.random.default_rng(0)
    yy, xx = np.mgrid[:64, :64]
    jobs = []
    for i in range(n):
        img = ndimage.gaussian_filter(rng.random((64, 64)), 2.5)
        img = ((img - img.min()) / np.ptp(img) * 255).astype(np.uint8)
        r = 18 + (i % 7)
        mask = (((yy - 32) ** 2 + (xx - 32) ** 2) < r * r).astype(np.uint8) * 255
        f, m = os.path.join(folder, f"f{i:03d}.png"), os.path.join(folder, f"f{i:03d}_mask.png")
        Image.fromarray(img).save(f)
        Image.fromarray(mask).save(m)
        jobs.append({"command": "mesh2d", "input": f, "mask": m, "args": ["--nodes", "80"]})
    return jobs


def make_3d(folder, n):
    os.makedirs(folder)
    rng = np.random.default_rng(1)
    jobs = []
    for i in range(n):
        k = 300 + 10 * (i % 20)
        p = rng.normal(size=(k, 3)) * np.array([1.0, 0.7 + 0.02 * i, 0.5])
        path = os.path.join(folder, f"m{i:02d}.xyz")
        np.savetxt(path, p, fmt="%.6f")
        jobs.append({"command": "mesh3d", "input": path, "args": ["--levels", "3"]})
    return jobs


def folder_bytes(path):
    out = {}
    for base, _, files in os.walk(path):
        for f in files:
            p = os.path.join(base, f)
            with open(p, "rb") as fh:
                out[os.path.relpath(p, path)] = fh.read()
    return out


def run_serial(jobs, root, work):
    script = os.path.join(work, "serial.sh")
    with open(script, "w") as fh:
        fh.write("set -e\n")
        for j in jobs:
            argv = [j["command"], j["input"]] + (["--mask", j["mask"]] if j.get("mask") else []) + j["args"]
            argv += ["-o", os.path.join(root, os.path.splitext(os.path.basename(j["input"]))[0])]
            fh.write(shlex.join([sys.executable, "-m", "hdmesh", *argv]) + " > /dev/null\n")
    t0 = time.perf_counter()
    subprocess.run(["bash", script], check=True, env=_env())
    return time.perf_counter() - t0


def run_batch(manifest, root, workers):
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "hdmesh", "batch", manifest, "-o", root, "--workers", str(workers)],
                   check=True, env=_env(), stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    with open(os.path.join(root, "batch.jsonl")) as fh:
        recs = [json.loads(line) for line in fh]
    assert all(r["status"] == "ok" for r in recs), [r["error"] for r in recs if r["status"] != "ok"]
    return wall, recs


def bench_set(label, jobs, work, workers):
    manifest = os.path.join(work, f"{label}.jsonl")
    with open(manifest, "w") as fh:
        for j in jobs:
            fh.write(json.dumps(j) + "\n")
    n = len(jobs)
    serial_root = os.path.join(work, f"{label}_serial")
    t_serial = run_serial(jobs, serial_root, work)
    rows = [("serial shell loop", t_serial)]
    per_job = {}
    same = True
    for w in workers:
        root = os.path.join(work, f"{label}_batch{w}")
        wall, recs = run_batch(manifest, root, w)
        rows.append((f"batch, {w} worker{'s' if w > 1 else ''}", wall))
        first = [r["seconds"] for r in recs if r["worker_jobs_before"] == 0]
        later = [r["seconds"] for r in recs if r["worker_jobs_before"] > 0]
        per_job[w] = (np.mean(first), np.mean(later) if later else float("nan"),
                      max(r["peak_rss_mb"] for r in recs))
        for r in recs:
            same &= folder_bytes(r["output"]) == folder_bytes(os.path.join(serial_root, r["name"]))
    print(f"\n[{label}] {n} jobs ({jobs[0]['command']} {' '.join(jobs[0]['args'])})")
    print(f"{'run':24s} {'seconds':>8s} {'jobs/s':>7s} {'x serial':>9s}")
    for name, t in rows:
        print(f"{name:24s} {t:8.1f} {n / t:7.2f} {t_serial / t:9.2f}")
    if len(workers) > 1:
        t1, t2 = rows[1][1], rows[2][1]
        print(f"scaling {workers[0]} -> {workers[1]} workers: {t1 / t2:.2f}x")
    for w, (f, later, peak) in per_job.items():
        print(f"in the workers ({w}): first job of a worker {f:.2f} s, later jobs {later:.2f} s mean; "
              f"peak RSS {peak:.0f} MiB")
    print(f"batch results byte-identical to the serial ones: {same}")
    return same


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="40 2D frames instead of 200")
    ap.add_argument("--workers", type=int, default=2, help="the larger worker count (default 2)")
    ap.add_argument("--jobs2d", type=int, default=None, help="2D jobs (default 200, --quick 40)")
    ap.add_argument("--jobs3d", type=int, default=20, help="3D jobs (default 20)")
    args = ap.parse_args(argv)
    try:
        import distributed  # noqa: F401
    except ImportError:
        print("bench_batch needs dask[distributed]: pip install 'hdmesh[batch]'")
        return 1
    n2 = args.jobs2d if args.jobs2d is not None else 40 if args.quick else 200
    workers = [1, args.workers] if args.workers > 1 else [1]
    print(f"hdmesh batch benchmark: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f} at start")
    work = tempfile.mkdtemp(prefix="hdmesh-bench-batch-")
    try:
        ok = bench_set("2d", make_2d(os.path.join(work, "in2d"), n2), work, workers)
        ok &= bench_set("3d", make_3d(os.path.join(work, "in3d"), args.jobs3d), work, workers)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    print(f"\nload average {os.getloadavg()[0]:.2f} at the end (the machine is shared: ratios, not seconds)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
