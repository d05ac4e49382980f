"""Audit of the determinism claims (issues 3, 4, 5, 6) across *processes*, and of ``--help``.

The team's determinism tests rerun inside one pytest process, where the hash seed, numba's
compiled state and the import order are shared.  Here each run is a fresh Python process (the
CLI's ``main``) with a different ``PYTHONHASHSEED``: mesh2d, mesh3d, encode, decode and track must give
byte-identical files (PNG, GIF and VTU included).  And every user-facing subcommand's ``--help``
teaches with an ``examples:`` epilog.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from hdmesh.cli import main

from ._files import folder_bytes

_SCRIPT = """
import sys
from hdmesh.cli import main
for line in sys.stdin.read().splitlines():
    argv = line.split("\\t")
    rc = main(argv)
    if rc != 0:
        sys.exit(f"{argv[0]} exited {rc}")
"""


def _hdmesh_runs(seed, runs):
    """All ``runs`` (argv lists) in one fresh process with hash seed ``seed``."""
    env = dict(os.environ, PYTHONHASHSEED=str(seed))
    lines = "\n".join("\t".join(map(str, argv)) for argv in runs)
    r = subprocess.run([sys.executable, "-c", _SCRIPT], input=lines, env=env, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    d = tmp_path_factory.mktemp("det_in")
    from scipy import ndimage

    rng = np.random.default_rng(21)
    img = (ndimage.gaussian_filter(rng.random((48, 64)), 2) * 255 / 0.6).clip(0, 255).astype(np.uint8)
    Image.fromarray(img).save(d / "img.png")
    m = np.zeros((48, 64), np.uint8)
    m[4:44, 6:58] = 255
    m[18:28, 24:36] = 0
    Image.fromarray(m).save(d / "mask.png")
    np.savetxt(d / "pts.xyz", rng.random((80, 3)))
    # a short sequence: the image shifted by one pixel per frame, as raw I420
    w, h = 64, 48
    frames = []
    for t in range(3):
        y = np.roll(img, t, axis=1)
        frames.append(np.concatenate([y.ravel(), np.full(w * h // 2, 128, np.uint8)]))
    (d / "seq.yuv").write_bytes(np.concatenate(frames).tobytes())
    return d


def test_outputs_byte_identical_across_processes(inputs, tmp_path):
    trees = []
    for run, seed in (("a", 1), ("b", 4242)):
        o = tmp_path / run
        _hdmesh_runs(seed, [
            ["mesh2d", inputs / "img.png", "--mask", inputs / "mask.png", "-o", o / "m2", "--nodes", "90",
             "--levels", "3"],
            ["mesh3d", inputs / "pts.xyz", "-o", o / "m3", "--levels", "3"],
            ["encode", o / "m2", "-o", o / "m2.hdm"],
            ["encode", o / "m3", "-o", o / "m3.hdm"],
            ["decode", o / "m3.hdm", "-o", o / "d3"],
            ["track", inputs / "seq.yuv", "--size", "64x48", "-o", o / "tr", "--nodes", "60", "--levels", "2"],
        ])
        trees.append(folder_bytes(o))
    a, b = trees
    assert sorted(a) == sorted(b)
    for name in ("m2/levels.png", "m2/summary.json", "m3/summary.json", "m2.hdm", "m3.hdm", "d3/summary.json",
                 "tr/summary.json", "tr/track.gif", "tr/track.hdm"):
        assert name in a, sorted(a)
    differ = [n for n in a if a[n] != b[n]]
    assert differ == []


@pytest.mark.parametrize("cmd", ["mesh2d", "mesh3d", "encode", "decode", "info", "track"])
def test_help_teaches_with_examples(cmd, capsys):
    with pytest.raises(SystemExit) as exc:
        main([cmd, "--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    assert "examples:" in text and f"hdmesh {cmd} " in text.split("examples:", 1)[1]


def test_library_never_prints(capfd):
    """House rule: the library never prints (progress only from the CLI)."""
    import hdmesh

    rng = np.random.default_rng(0)
    h = hdmesh.mesh2d(rng.random((40, 50)) * 255, nodes=60)
    h3 = hdmesh.mesh3d(rng.random((60, 3)))
    hdmesh.decode(hdmesh.encode(h))
    hdmesh.decode(hdmesh.encode(h3))
    frames = np.stack([np.roll(rng.random((40, 50)) * 255, t, axis=1) for t in range(3)])
    hdmesh.track(frames, nodes=40, levels=2)
    out, err = capfd.readouterr()
    assert out == "" and err == ""
