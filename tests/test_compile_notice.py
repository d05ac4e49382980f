"""The first-run compile path: nothing compiles at import, and the 'compiling' line shows exactly when
numba compiles (issue: a fast first run)."""

from __future__ import annotations

import io
import os
import subprocess
import sys

import numpy as np
from numba import njit

from hdmesh.cli import compile_notice

_COUNT_COMPILES = """
import sys
from numba.core import event

class Count(event.Listener):
    n = 0
    def on_start(self, ev):
        Count.n += 1
    def on_end(self, ev):
        pass

event.register("numba:compile", Count())
import hdmesh, hdmesh.kernel, hdmesh.geometry.tables3d, hdmesh.codec, hdmesh.image2d.hierarchy
import hdmesh.tetra3d, hdmesh.video, hdmesh.quality, hdmesh.cli
print(Count.n)
"""


def test_importing_every_stage_compiles_no_kernel(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    r = subprocess.run([sys.executable, "-c", _COUNT_COMPILES], capture_output=True, text=True, env=env, check=True)
    assert r.stdout.strip() == "0"
    assert not (tmp_path / "cache").exists() or not any((tmp_path / "cache").rglob("*.nbi"))


def test_notice_appears_once_when_a_kernel_compiles_and_never_on_a_hit(monkeypatch):
    monkeypatch.setattr(compile_notice, "_INSTALLED", [])
    out = io.StringIO()
    compile_notice.install("mesh2d", show=True, stream=out)
    try:
        @njit(cache=False)
        def twice(a):
            return 2 * a

        assert out.getvalue() == ""  # defining compiles nothing
        assert twice(np.int64(3)) == 6  # first call: compiles
        line = out.getvalue()
        assert line.startswith("hdmesh: compiling kernels (first run only, about 25 s") and line.count("\n") == 1
        assert twice(np.int64(4)) == 8  # compiled signature: no event, no second line
        twice(np.float64(1.5))  # a new signature compiles, but the notice is once per process
        assert out.getvalue() == line
    finally:
        from numba.core import event

        for listener in compile_notice._INSTALLED:
            event.unregister("numba:compile", listener)


def test_no_notice_when_not_shown(monkeypatch):
    monkeypatch.setattr(compile_notice, "_INSTALLED", [])
    out = io.StringIO()
    compile_notice.install("mesh3d", show=False, stream=out)
    assert compile_notice._INSTALLED == []

    @njit(cache=False)
    def plus_one(a):
        return a + 1

    assert plus_one(np.int64(1)) == 2
    assert out.getvalue() == ""


def test_warm_command_prints_no_compile_line(tmp_path):
    """With the kernels cached (a first run fills the cache), a second run says nothing about compiling."""
    from PIL import Image

    yy, xx = np.mgrid[0:64, 0:64]
    img = (128 + 60 * np.sin(xx / 5.0) * np.cos(yy / 7.0)).astype(np.uint8)
    mask = ((xx - 32) ** 2 + (yy - 32) ** 2 < 26**2).astype(np.uint8) * 255
    Image.fromarray(img).save(tmp_path / "f.png")
    Image.fromarray(mask).save(tmp_path / "m.png")
    argv = [sys.executable, "-m", "hdmesh", "mesh2d", str(tmp_path / "f.png"), "--mask", str(tmp_path / "m.png"),
            "--progress", "--nodes", "60"]
    first = subprocess.run(argv + ["-o", str(tmp_path / "a")], capture_output=True, text=True)
    assert first.returncode == 0, first.stderr
    second = subprocess.run(argv + ["-o", str(tmp_path / "b")], capture_output=True, text=True)
    assert second.returncode == 0, second.stderr
    assert "compiling kernels" not in second.stderr
