"""``hdmesh warmup``: compile the kernels now, into numba's on-disk cache, two processes at once.

The kernels are numba functions compiled on first use and cached on disk (next to the installed
sources, or in numba's user cache where that folder is read-only, or in ``NUMBA_CACHE_DIR``).  A
command's first run would otherwise pay the compilation (tens of seconds each, about two minutes
for everything on a 2-core machine); ``make install`` runs this once so that the first real run
starts in about a second.  The work: every command of the pipeline on small generated inputs
through the real command line (so the same kernels and signatures compile as in a user's run),
the 2D half (mesh2d, mesh2d --poly, encode, decode, track) and the 3D half (mesh3d of a volume and of a point
cloud, encode, decode) in two processes side by side.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time


EPILOG = """\
examples:
  hdmesh warmup                   compile everything (both halves in parallel)
  hdmesh warmup --part 3d         the 3D half only
  NUMBA_CACHE_DIR=/shared/cache hdmesh warmup    a cache for read-only installs or worker pools
"""

PARTS = ("2d", "3d")


def register(sub) -> None:
    import argparse

    p = sub.add_parser("warmup", help="compile the numba kernels into the on-disk cache now (first runs in seconds)",
                       description="Run every command once on small generated inputs so that numba compiles and "
                                   "caches its kernels now instead of on a user's first real run; the 2D and 3D "
                                   "halves run in two processes at once.",
                       epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--part", choices=PARTS + ("all",), default="all", help="which half to compile (default: all)")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    p.set_defaults(func=run)


def run(args) -> int:
    t0 = time.perf_counter()
    parts = PARTS if args.part == "all" else (args.part,)
    if len(parts) == 1:
        _run_part(parts[0])
    else:
        # one child process per half: numba compiles on one core per process
        children = [subprocess.Popen([sys.executable, "-m", "hdmesh", "warmup", "--part", part, "--quiet"],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
                    for part in parts]
        failed = []
        for part, child in zip(parts, children):
            _, err = child.communicate()
            if child.returncode != 0:
                failed.append(f"{part}: {(err or '').strip().splitlines()[-1:] or ['exit ' + str(child.returncode)]}")
        if failed:
            from hdmesh.errors import HdmeshError

            raise HdmeshError("warmup failed: " + "; ".join(failed))
    if not args.quiet:
        print(f"hdmesh: kernels compiled and cached ({', '.join(parts)}) in {time.perf_counter() - t0:.0f} s")
    return 0


def _call(argv) -> None:
    import contextlib
    import io

    from hdmesh.cli.command import main

    with contextlib.redirect_stdout(io.StringIO()):
        rc = main(argv)
    if rc != 0:
        from hdmesh.errors import HdmeshError

        raise HdmeshError(f"warmup step 'hdmesh {' '.join(map(str, argv))}' exited {rc}")


def _run_part(part: str) -> None:
    import numpy as np

    from PIL import Image

    from hdmesh.io import samples

    with tempfile.TemporaryDirectory(prefix="hdmesh-warmup-") as tmp:
        if part == "2d":
            frames, masks, _ = samples.affine_sequence(3)
            seq = os.path.join(tmp, "seq")
            os.makedirs(os.path.join(seq, "masks"))
            for t, (f, m) in enumerate(zip(frames, masks)):
                Image.fromarray(f).save(os.path.join(seq, f"{t:05d}.png"))
                Image.fromarray((m * 255).astype(np.uint8)).save(os.path.join(seq, "masks", f"{t:05d}.png"))
            first, mask0 = os.path.join(seq, "00000.png"), os.path.join(seq, "masks", "00000.png")
            _call(["mesh2d", first, "--mask", mask0, "-o", os.path.join(tmp, "m2")])
            _call(["encode", os.path.join(tmp, "m2"), "-o", os.path.join(tmp, "m2.hdm")])
            _call(["decode", os.path.join(tmp, "m2.hdm"), "-o", os.path.join(tmp, "d2")])
            _call(["info", os.path.join(tmp, "m2.hdm")])
            _call(["track", seq, "--masks", os.path.join(seq, "masks"), "-o", os.path.join(tmp, "tr")])
            # the PSLG path (mesh2d --poly): a square with a hole and a region, so its kernels compile too
            poly = os.path.join(tmp, "sq.poly")
            with open(poly, "w") as f:
                f.write("8 2 0 0\n1 0 0\n2 8 0\n3 8 8\n4 0 8\n5 2 2\n6 6 2\n7 6 6\n8 2 6\n8 0\n"
                        "1 1 2\n2 2 3\n3 3 4\n4 4 1\n5 5 6\n6 6 7\n7 7 8\n8 8 5\n1\n1 4 3\n1\n1 1 4 1.0\n")
            _call(["mesh2d", "--poly", poly, "-o", os.path.join(tmp, "p2")])
        else:
            vol = os.path.join(tmp, "torus.npy")
            np.save(vol, samples.bumpy_torus_volume(size=32))
            rng = np.random.default_rng(0)
            cloud = os.path.join(tmp, "cloud.xyz")
            np.savetxt(cloud, rng.normal(size=(400, 3)), fmt="%.6f")
            # a surface with faces (the solid's kernels: the side walk, the exact winding sum): the convex
            # hull of points on a sphere, its facets as scipy gives them (facing both ways)
            from scipy.spatial import ConvexHull

            ball = rng.normal(size=(300, 3))
            ball /= np.linalg.norm(ball, axis=1)[:, None]
            hull = ConvexHull(ball)
            surface = os.path.join(tmp, "ball.off")
            with open(surface, "w") as f:
                f.write(f"OFF\n{len(ball)} {len(hull.simplices)} 0\n")
                f.writelines(f"{x:.6f} {y:.6f} {z:.6f}\n" for x, y, z in ball)
                f.writelines(f"3 {a} {b} {c}\n" for a, b, c in hull.simplices)
            _call(["mesh3d", surface, "-o", os.path.join(tmp, "s")])
            for name, argv in (("v", [vol, "--alpha", "local", "--nodes", "400"]), ("c", [cloud])):
                out = os.path.join(tmp, name)
                _call(["mesh3d", *argv, "-o", out])
                _call(["encode", out, "-o", out + ".hdm"])
                _call(["decode", out + ".hdm", "-o", out + "_dec"])
