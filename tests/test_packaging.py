"""The package as a user gets it (issue 13, item 1): ``python -m build`` makes an sdist and a wheel from
the working tree, the sdist holds what a build needs, and the wheel installed into a fresh venv (no
system site-packages, no clone on the path) runs ``hdmesh --version`` and a real mesh2d -> encode ->
decode round trip from a folder outside the clone.

Slow (a build, a venv, the dependencies installed from the package index or pip's cache, the kernels
compiled once in the new venv): one venv for the whole check.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tarfile
import zipfile

import numpy as np
import pytest
from PIL import Image

from tests._images import texture

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

pytestmark = pytest.mark.slow


def _version() -> str:
    with open(os.path.join(ROOT, "src", "hdmesh", "_version.py")) as fh:
        text = fh.read()
    return re.search(r'__version__ = "([^"]+)"', text).group(1)


def _env() -> dict:
    """The environment without this checkout on the path: what a user's shell has."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    env["PYTHONNOUSERSITE"] = "1"
    return env


def _run(argv, cwd, timeout=900):
    r = subprocess.run([str(a) for a in argv], cwd=cwd, env=_env(), capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, f"{argv}: exit {r.returncode}\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
    return r


@pytest.fixture(scope="module")
def dist(tmp_path_factory):
    pytest.importorskip("build", reason="python -m build needs the 'build' package (the test extra has it)")
    out = tmp_path_factory.mktemp("dist")
    # sdist first, then the wheel built from the unpacked sdist: a file the sdist lacks breaks the wheel
    _run([sys.executable, "-m", "build", "--outdir", out, ROOT], cwd=out)
    return out


def test_sdist_holds_what_a_build_needs(dist):
    v = _version()
    sdists = sorted(p for p in os.listdir(dist) if p.endswith(".tar.gz"))
    assert sdists == [f"hdmesh-{v}.tar.gz"], os.listdir(dist)
    with tarfile.open(dist / sdists[0]) as tf:
        names = {n.split("/", 1)[1] for n in tf.getnames() if "/" in n}
    for need in ("pyproject.toml", "README.md", "LICENSE", "src/hdmesh/__init__.py", "src/hdmesh/_version.py",
                 "src/hdmesh/py.typed", "src/hdmesh/cli/command.py", "src/hdmesh/kernel/predicates2d.py"):
        assert need in names, need
    # every module of the package is in it (a subpackage left out by the package finder would be missing)
    tracked = {os.path.relpath(os.path.join(d, f), ROOT) for d, _, fs in os.walk(os.path.join(ROOT, "src", "hdmesh"))
               for f in fs if f.endswith(".py")}
    assert tracked <= names, sorted(tracked - names)[:5]
    assert not any("__pycache__" in n or n.endswith((".nbi", ".nbc")) for n in names)


def test_wheel_installs_in_a_fresh_venv_and_runs(dist, tmp_path):
    v = _version()
    wheels = sorted(p for p in os.listdir(dist) if p.endswith(".whl"))
    assert wheels == [f"hdmesh-{v}-py3-none-any.whl"], os.listdir(dist)
    with zipfile.ZipFile(dist / wheels[0]) as zf:
        names = set(zf.namelist())
        meta = zf.read(f"hdmesh-{v}.dist-info/METADATA").decode()
        entry = zf.read(f"hdmesh-{v}.dist-info/entry_points.txt").decode()
    assert "hdmesh/py.typed" in names and "hdmesh/cli/progress.py" in names
    assert "Requires-Dist: tqdm" in meta and "hdmesh = hdmesh.cli:main" in entry
    assert not any(n.startswith(("tests/", "bench/", "docs/")) for n in names)

    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", venv], cwd=tmp_path)  # no --system-site-packages: only what pip installs
    py, hdmesh = venv / "bin" / "python", venv / "bin" / "hdmesh"
    _run([py, "-m", "pip", "install", "--quiet", dist / wheels[0]], cwd=tmp_path, timeout=1800)
    work = tmp_path / "work"  # outside the clone: nothing of the checkout can be imported from here
    work.mkdir()
    where = _run([py, "-c", "import hdmesh, sys; print(hdmesh.__file__); print(sys.flags.no_user_site)"], cwd=work)
    assert where.stdout.splitlines()[0].startswith(str(venv)), where.stdout
    assert _run([hdmesh, "--version"], cwd=work).stdout.strip() == f"hdmesh {v}"

    Image.fromarray(texture(40, 48, seed=5)).save(work / "img.png")
    m = np.zeros((40, 48), np.uint8)
    m[4:36, 5:43] = 255
    Image.fromarray(m).save(work / "mask.png")
    _run([hdmesh, "mesh2d", "img.png", "--mask", "mask.png", "-o", "res", "--nodes", "60", "--levels", "3",
          "--no-png"], cwd=work)
    _run([hdmesh, "-q", "encode", "res", "-o", "res.hdm", "--metadata", "full"], cwd=work)  # == compares info too
    _run([hdmesh, "-q", "decode", "res.hdm", "-o", "dec"], cwd=work)
    same = _run([py, "-c", "import hdmesh; a = hdmesh.read('res'); b = hdmesh.read('dec'); print(a == b, b.n_levels)"],
                cwd=work)
    assert same.stdout.split() == ["True", "3"], same.stdout
    bad = subprocess.run([str(hdmesh), "decode", "missing.hdm", "-o", "x"], cwd=work, env=_env(),
                         capture_output=True, text=True, timeout=300)
    assert bad.returncode == 1 and bad.stderr.startswith("hdmesh: error: "), bad.stderr  # a data error
