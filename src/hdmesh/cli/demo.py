"""``hdmesh demo``: the whole pipeline on built-in sample data.

Each step runs the real subcommand (through :func:`hdmesh.cli.main`) on
samples from :mod:`hdmesh.io.samples` (scikit-image's bundled coins image, a
generated torus volume, a generated affine sequence), so the demo exercises
exactly what a user runs:

1. ``mesh2d``: 2D hierarchy of the coins video object plane -> ``OUT/coins2d/``
2. ``mesh3d``: 3D hierarchy of the torus volume -> ``OUT/torus3d/``
3. ``encode`` / ``decode`` / ``info``: both hierarchies through the stream,
   checked level by level against the encoder's meshes -> ``OUT/*.hdm``
4. ``track``: the 2D mesh tracked through the affine sequence -> ``OUT/track/``
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import time


from hdmesh.errors import HdmeshError


def register(sub) -> None:
    from hdmesh.cli.command import plain

    from hdmesh.cli.options import add_force

    p = sub.add_parser(
        "demo",
        help="run the whole pipeline on built-in sample data",
        description=plain(__doc__),
        epilog="examples:\n"
               "  hdmesh demo                      everything, results in ./out/\n"
               "  hdmesh demo -o /tmp/hd           results elsewhere\n"
               "  hdmesh demo --skip track,mesh3d  only the 2D hierarchy and its stream\n",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("-o", "--output", default="out", help="folder for all results (default: ./out), written "
                                                           "atomically like every -o DIR")
    add_force(p)
    p.add_argument("--skip", default="", help="comma-separated steps to skip: mesh2d,mesh3d,stream,track")
    p.set_defaults(func=run)


def _have(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except ModuleNotFoundError:
        return False


def _step(title: str):
    print(f"\n== {title}", flush=True)
    return time.perf_counter()


def _done(t0: float, what: str) -> None:
    print(f"   -> {what}  ({time.perf_counter() - t0:.2f} s)", flush=True)


def _call(argv) -> None:
    from hdmesh.cli import main

    print("   $ hdmesh " + " ".join(argv), flush=True)
    rc = main(argv)
    if rc != 0:
        raise HdmeshError(f"demo step 'hdmesh {argv[0]}' failed with exit status {rc}")


def _same_hierarchy(a, b) -> bool:
    """Equal level by level: the same node positions and the same simplices (as point tuples)."""
    if a.n_levels != b.n_levels:
        return False
    for la, lb in zip(a.levels, b.levels):
        nodes_a = {tuple(p) for p in a.points[la.node_ids].tolist()}
        nodes_b = {tuple(p) for p in b.points[lb.node_ids].tolist()}
        cells_a = {frozenset(map(tuple, c)) for c in a.points[la.simplices].tolist()}
        cells_b = {frozenset(map(tuple, c)) for c in b.points[lb.simplices].tolist()}
        if nodes_a != nodes_b or cells_a != cells_b or len(la.simplices) != len(lb.simplices):
            return False
    return True


def run(args) -> int:
    from hdmesh.io.outputs import atomic_output_dir

    out = os.path.abspath(args.output)
    skip = {s.strip() for s in args.skip.split(",") if s.strip()}
    # the whole folder is one result: built aside, its manifest written, renamed into place
    with atomic_output_dir(args.output, force=args.force) as tmp:
        here = os.getcwd()
        os.chdir(tmp)  # each step's paths are relative to the results folder, as a user would type them
        try:
            _steps(out, skip)
        finally:
            os.chdir(here)
    print(f"\nall results in {out}", file=sys.stdout)
    return 0


def _steps(out: str, skip: set) -> None:
    """Every step, run in the (temporary) results folder; ``out`` is where it will be."""
    import numpy as np

    from PIL import Image

    from hdmesh.io import samples
    from hdmesh.mesh import load

    sample_dir = "samples"
    os.makedirs(sample_dir, exist_ok=True)

    t0 = _step("built-in samples (scikit-image's coins image; generated torus volume and sequence)")
    image, mask = samples.coins_vop()
    img_path = os.path.join(sample_dir, "coins.png")
    mask_path = os.path.join(sample_dir, "coins_mask.png")
    Image.fromarray(image).save(img_path)
    Image.fromarray((mask * 255).astype(np.uint8)).save(mask_path)
    torus_path = os.path.join(sample_dir, "torus_volume.npy")
    np.save(torus_path, samples.bumpy_torus_volume())
    frames, masks, _ = samples.affine_sequence(6)
    seq_dir = os.path.join(sample_dir, "sequence")
    os.makedirs(os.path.join(seq_dir, "masks"), exist_ok=True)
    for t, (f, m) in enumerate(zip(frames, masks)):
        Image.fromarray(f).save(os.path.join(seq_dir, f"{t:05d}.png"))
        Image.fromarray((m * 255).astype(np.uint8)).save(os.path.join(seq_dir, "masks", f"{t:05d}.png"))
    _done(t0, os.path.join(out, sample_dir))

    made = []
    if "mesh2d" not in skip:
        t0 = _step("2D: content-based mesh of a video object plane and its Delaunay hierarchy")
        _call(["mesh2d", img_path, "--mask", mask_path, "-o", "coins2d"])
        made.append("coins2d")
        _done(t0, os.path.join(out, "coins2d", "levels.png"))
    if "mesh3d" not in skip:
        t0 = _step("3D: alpha-tetrahedral hierarchy of a volume (nodes at salient voxels)")
        _call(["mesh3d", torus_path, "-o", "torus3d", "--alpha", "local", "--nodes", "600"])
        made.append("torus3d")
        _done(t0, os.path.join(out, "torus3d"))
    if "stream" not in skip and _have("hdmesh.codec"):
        for name in made:
            t0 = _step(f"stream: {name} -> node-only progressive stream -> decoded meshes")
            hdm = f"{name}.hdm"
            _call(["encode", name, "-o", hdm])
            _call(["info", hdm])
            dec = f"{name}_decoded"
            _call(["decode", hdm, "-o", dec])
            same = _same_hierarchy(load(name), load(dec))
            if not same:
                raise HdmeshError(f"decoded {name} differs from the encoder's hierarchy")
            size = os.path.getsize(hdm)
            _done(t0, f"{os.path.join(out, hdm)}: {size} bytes; every decoded level equals the encoder's mesh")
    if "track" not in skip and _have("hdmesh.video"):
        t0 = _step("video: the 2D mesh tracked through a sequence")
        _call(["track", seq_dir, "--masks", os.path.join(seq_dir, "masks"), "-o", "track"])
        _done(t0, os.path.join(out, "track"))
