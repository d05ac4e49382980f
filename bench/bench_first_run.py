"""Benchmark: a new user's first run (issue "A fast first run").

What is measured, in one run:

1. ``install_s``: ``pip install`` (non-editable, quiet) of a fresh ``git clone``
   of this repository into a fresh venv.  With ``--reuse-venv PYTHON`` nothing
   is installed: the clone's code runs through ``PYTHONPATH=CLONE/src`` (checked
   with ``hdmesh.__file__``).  The clone holds the *committed* tree only; use
   ``--tree PATH`` to measure an existing tree (uncommitted work) instead.
2. ``cold_s``: the wall time of each first command, in order, each in its own
   interpreter (startup included), all with one fresh, empty ``NUMBA_CACHE_DIR``
   so that a later command reuses what an earlier one compiled, as a user sees:
   ``import hdmesh``, ``hdmesh --help``, ``mesh2d`` (160x120 grey PNG, ellipse
   mask, 250 nodes), ``mesh3d`` (500 points on and in a sphere, ``.xyz``),
   ``encode`` and ``decode`` of the 2D result, ``track`` (5 frames of 160x120 PNG),
   ``demo`` (not with ``--quick``).  So ``mesh3d`` cold is "first mesh3d after a
   first mesh2d".  ``warm_s``: the same commands again (on-disk cache filled);
   ``ratio`` = cold / warm.  The cache's file count and size after the cold pass
   are reported too.  Numba would otherwise write its cache into ``__pycache__``
   next to the sources, so ``NUMBA_CACHE_DIR`` is always set and any
   ``*.nbi``/``*.nbc`` under the tree's ``src`` are deleted first.
3. Per-kernel compile cost: one more cold process (its own empty cache) runs
   ``mesh2d``, ``mesh3d`` and ``encode``/``decode`` of both through the Python API
   with a listener on numba's ``numba:compile`` event.  Compiles nest (a caller's
   typing compiles its callees), so each function's time is *exclusive*: its
   compile time minus that of the compiles nested in it; the total is the sum.
4. A summary against the issue's targets: first ``mesh2d`` and first ``mesh3d``
   must take <= 20 s (goal <= 3 s); ``import hdmesh`` and ``--help`` < 0.3 s.

Usage::

    .venv/bin/python bench/bench_first_run.py                  # clone, fresh venv, pip install
    .venv/bin/python bench/bench_first_run.py --quick --reuse-venv .venv/bin/python
    .venv/bin/python bench/bench_first_run.py --tree . --json first_run.json
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile
import time

REPO = pathlib.Path(__file__).resolve().parent.parent
TIMEOUT = 1800  # seconds per command


def _make_inputs(d: pathlib.Path) -> dict:
    """Generated inputs: grey PNG + ellipse mask, a 5-frame PNG sequence, 500 points (.xyz)."""
    import numpy as np
    from PIL import Image

    h, w = 120, 160
    y, x = np.mgrid[0:h, 0:w].astype(float)

    def frame(dx=0.0, dy=0.0):
        v = 128 + 60 * np.sin((x - dx) / 9.0) * np.cos((y - dy) / 7.0) + 40 * np.exp(-((x - dx - 80) ** 2 + (y - dy - 60) ** 2) / 300)
        return np.clip(v, 0, 255).astype(np.uint8)

    mask = ((((x - 80) / 60) ** 2 + ((y - 60) / 45) ** 2) <= 1).astype(np.uint8) * 255
    Image.fromarray(frame()).save(d / "image.png")
    Image.fromarray(mask).save(d / "mask.png")
    (d / "frames").mkdir()
    for t in range(5):
        Image.fromarray(frame(1.5 * t, 0.8 * t)).save(d / "frames" / f"frame_{t:03d}.png")
    rng = np.random.default_rng(0)
    p = rng.normal(size=(500, 3))
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    p[300:] *= rng.uniform(0, 1, size=(200, 1)) ** (1 / 3)  # 300 on the sphere, 200 inside
    np.savetxt(d / "cloud.xyz", p, fmt="%.6f")
    return dict(image=d / "image.png", mask=d / "mask.png", frames=d / "frames", cloud=d / "cloud.xyz")


def _commands(inp: dict, out: pathlib.Path, quick: bool) -> list[tuple[str, list[str]]]:
    """(name, argv after the interpreter) of each first command, in order."""
    m = ["-m", "hdmesh"]
    cmds = [
        ("import hdmesh", ["-c", "import hdmesh; print(hdmesh.__file__)"]),
        ("hdmesh --help", m + ["--help"]),
        ("mesh2d", m + ["mesh2d", str(inp["image"]), "--mask", str(inp["mask"]), "--nodes", "250", "-o", str(out / "m2d")]),
        ("mesh3d", m + ["mesh3d", str(inp["cloud"]), "-o", str(out / "m3d")]),
        ("encode", m + ["encode", str(out / "m2d"), "-o", str(out / "a.hdm")]),
        ("decode", m + ["decode", str(out / "a.hdm"), "-o", str(out / "dec")]),
        ("track", m + ["track", str(inp["frames"]), "--mask", str(inp["mask"]), "-o", str(out / "track")]),
    ]
    if not quick:
        cmds.append(("demo", m + ["demo", "-o", str(out / "demo")]))
    return cmds


def _run(python: str, argv: list[str], env: dict, cwd: pathlib.Path) -> tuple[float, subprocess.CompletedProcess]:
    t0 = time.perf_counter()
    r = subprocess.run([python, *argv], env=env, cwd=cwd, capture_output=True, text=True, timeout=TIMEOUT)
    return time.perf_counter() - t0, r


def _cache_stats(d: pathlib.Path) -> tuple[int, float]:
    files = [p for p in d.rglob("*") if p.is_file()]
    return len(files), sum(p.stat().st_size for p in files) / 2**20


def _child_compile(inp_dir: str) -> None:
    """In a cold process: time every numba compile (exclusive) during the Python-API pipeline."""
    from numba.core import event

    stack, per = [], {}  # stack of [t_start, nested_s]; per: name -> [signatures, exclusive_s, inclusive_s]

    class Compiles(event.Listener):
        def on_start(self, ev):
            stack.append([time.perf_counter(), 0.0])

        def on_end(self, ev):
            t0, nested = stack.pop()
            incl = time.perf_counter() - t0
            if stack:
                stack[-1][1] += incl
            f = ev.data["dispatcher"].py_func
            row = per.setdefault(f"{f.__module__}.{f.__qualname__}", [set(), 0.0, 0.0])
            row[0].add(str(ev.data["args"]))
            row[1] += incl - nested
            row[2] += incl

    event.register("numba:compile", Compiles())
    t0 = time.perf_counter()
    import hdmesh

    d = pathlib.Path(inp_dir)
    h2 = hdmesh.mesh2d(str(d / "image.png"), mask=str(d / "mask.png"), nodes=250)
    h3 = hdmesh.mesh3d(str(d / "cloud.xyz"))
    for h in (h2, h3):
        hdmesh.decode(hdmesh.encode(h))
    wall = time.perf_counter() - t0
    rows = sorted(([k, len(v[0]), v[1], v[2]] for k, v in per.items()), key=lambda r: -r[2])
    print(json.dumps(dict(wall_s=wall, file=hdmesh.__file__, functions=rows)))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="skip the demo command")
    ap.add_argument("--tree", type=pathlib.Path, help="use this tree instead of a fresh clone of the repository")
    ap.add_argument("--reuse-venv", metavar="PYTHON", help="run with this interpreter and PYTHONPATH=TREE/src (no install)")
    ap.add_argument("--json", metavar="FILE", help="also write the results as JSON to FILE")
    ap.add_argument("--keep", action="store_true", help="keep the temporary folder (printed)")
    ap.add_argument("--child-compile", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child_compile:
        _child_compile(args.child_compile)
        return 0

    t_start = time.perf_counter()
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="hdmesh_first_run_"))
    res: dict = dict(quick=args.quick, tmp=str(tmp))
    try:
        if args.tree:
            tree = args.tree.resolve()
        else:
            tree = tmp / "clone"
            subprocess.run(["git", "clone", "--quiet", str(REPO), str(tree)], check=True)
            res["commit"] = subprocess.run(["git", "-C", str(tree), "rev-parse", "--short", "HEAD"],
                                           capture_output=True, text=True).stdout.strip()
        res["tree"] = str(tree)
        stale = list((tree / "src").rglob("*.nb[ic]"))
        for p in stale:
            p.unlink()
        res["stale_cache_files_deleted"] = len(stale)

        env = dict(os.environ)
        for k in ("NUMBA_DISABLE_JIT", "PYTHONPATH"):
            env.pop(k, None)
        if args.reuse_venv:
            python = args.reuse_venv
            env["PYTHONPATH"] = str(tree / "src")
            res["install_s"] = None
        else:
            subprocess.run([sys.executable, "-m", "venv", str(tmp / "venv")], check=True)
            python = str(tmp / "venv" / "bin" / "python")
            t0 = time.perf_counter()
            subprocess.run([python, "-m", "pip", "install", "--quiet", "--disable-pip-version-check", str(tree)],
                           check=True, cwd=tmp)
            res["install_s"] = time.perf_counter() - t0
        res["python"] = python

        (tmp / "inputs").mkdir()
        inp = _make_inputs(tmp / "inputs")
        rows = {}
        # cold: nothing compiled (a `pip install .` without `hdmesh warmup`); then `hdmesh warmup` into a
        # second empty cache (what `make install` does) and the same first commands after it; then warm
        for phase, cache_name in (("cold", "numba_cache_cold"), ("after_warmup", "numba_cache"), ("warm", "numba_cache")):
            cache = tmp / cache_name
            cache.mkdir(exist_ok=True)
            env["NUMBA_CACHE_DIR"] = str(cache)
            if phase == "after_warmup":
                dt, r = _run(python, ["-m", "hdmesh", "warmup", "-q"], env, tmp)
                res["warmup_s"], res["warmup_rc"] = dt, r.returncode
                if r.returncode != 0:
                    print(f"!! warmup exited {r.returncode}:\n{r.stderr[-3000:]}", file=sys.stderr)
                print(f"   hdmesh warmup {dt:7.2f} s", flush=True)
            out = tmp / phase
            out.mkdir()
            for name, cmd in _commands(inp, out, args.quick):
                dt, r = _run(python, cmd, env, tmp)
                row = rows.setdefault(name, dict(command=name))
                row[f"{phase}_s"] = dt
                row[f"{phase}_rc"] = r.returncode
                if r.returncode != 0:
                    print(f"!! {phase} {name} exited {r.returncode}:\n{r.stderr[-3000:]}", file=sys.stderr)
                if name == "import hdmesh" and phase == "cold":
                    res["hdmesh_file"] = r.stdout.strip()
                print(f"   {phase:<12} {name:<14} {dt:7.2f} s", flush=True)
            res[f"cache_{phase}_files"], res[f"cache_{phase}_mb"] = _cache_stats(cache)
        for row in rows.values():
            row["ratio"] = row["cold_s"] / row["warm_s"]
        res["commands"] = list(rows.values())
        expect = tree / "src" if args.reuse_venv else tmp / "venv"
        if not res.get("hdmesh_file", "").startswith(str(expect)):
            print(f"!! hdmesh was imported from {res.get('hdmesh_file')!r}, not from {expect}", file=sys.stderr)

        cache2 = tmp / "numba_cache_compile"
        cache2.mkdir()
        dt, r = _run(python, [str(pathlib.Path(__file__).resolve()), "--child-compile", str(tmp / "inputs")],
                     dict(env, NUMBA_CACHE_DIR=str(cache2)), tmp)
        if r.returncode != 0:
            print(f"!! compile profile exited {r.returncode}:\n{r.stderr[-3000:]}", file=sys.stderr)
            res["compile"] = None
        else:
            res["compile"] = dict(json.loads(r.stdout.strip().splitlines()[-1]), process_s=dt)
        res["total_s"] = time.perf_counter() - t_start
        _report(res)
        if args.json:
            pathlib.Path(args.json).write_text(json.dumps(res, indent=1, sort_keys=True))
    finally:
        if args.keep:
            print(f"kept {tmp}")
        else:
            shutil.rmtree(tmp, ignore_errors=True)
    return 0 if all(r["cold_rc"] == 0 and r["after_warmup_rc"] == 0 and r["warm_rc"] == 0
                    for r in res.get("commands", [])) else 1


def _report(res: dict) -> None:
    print(f"\ntree {res['tree']} (commit {res.get('commit', '-')}), python {res['python']}")
    print(f"hdmesh imported from {res.get('hdmesh_file')}")
    if res["install_s"] is not None:
        print(f"pip install (fresh venv, non-editable): {res['install_s']:.1f} s")
    print(f"hdmesh warmup (make install runs it): {res['warmup_s']:.1f} s, exit {res['warmup_rc']}")
    print(f"\n{'command':<15} {'cold s':>8} {'after warmup s':>15} {'warm s':>8} {'cold/warm':>10}  rc")
    for r in res["commands"]:
        print(f"{r['command']:<15} {r['cold_s']:>8.2f} {r['after_warmup_s']:>15.2f} {r['warm_s']:>8.2f} {r['ratio']:>10.1f}"
              f"  {r['cold_rc']}/{r['after_warmup_rc']}/{r['warm_rc']}")
    print(f"NUMBA_CACHE_DIR after the cold pass: {res['cache_cold_files']} files, {res['cache_cold_mb']:.1f} MiB;"
          f" after warmup + first commands: {res['cache_after_warmup_files']} files, {res['cache_after_warmup_mb']:.1f} MiB")
    c = res["compile"]
    if c:
        fns = c["functions"]
        total = sum(f[2] for f in fns)
        print(f"\nnumba compiles, Python API mesh2d + mesh3d + encode/decode, cold: {len(fns)} functions, "
              f"{sum(f[1] for f in fns)} signatures, {total:.1f} s exclusive of {c['wall_s']:.1f} s pipeline wall "
              f"({c['process_s']:.1f} s process)")
        print(f"{'function':<70} {'sigs':>4} {'excl s':>7} {'incl s':>7}")
        for name, nsig, excl, incl in fns[:20]:
            print(f"{name[-70:]:<70} {nsig:>4} {excl:>7.2f} {incl:>7.2f}")
    by = {r["command"]: r for r in res["commands"]}
    print("\nafter install = after `make install` (pip install + hdmesh warmup); without warmup: the cold column")
    print(f"{'target (issue: A fast first run)':<36} {'measured s':>10} {'must':>7} {'goal':>7}  ok   cold s")
    for name, label, must, goal in (("mesh2d", "first mesh2d after install", 20, 3),
                                    ("mesh3d", "first mesh3d, 500 points", 20, 3),
                                    ("import hdmesh", "import hdmesh (cold)", 0.3, 0.3),
                                    ("hdmesh --help", "hdmesh --help (cold)", 0.3, 0.3)):
        r = by[name]
        v = r["after_warmup_s"]
        ok = "goal" if v <= goal else ("must" if v <= must else "NO")
        print(f"{label:<36} {v:>10.2f} {'<=' + str(must):>7} {'<=' + str(goal):>7}  {ok:<4} {r['cold_s']:>6.1f}")
    print(f"total benchmark time {res['total_s']:.0f} s")


if __name__ == "__main__":
    sys.exit(main())
