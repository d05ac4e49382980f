"""The API reference (issue 13, item 7): docs/api builds with Sphinx (autodoc + numpydoc) without a
warning, a broken reference fails the build, and every public function and class has a numpydoc
docstring with an Examples section (the examples themselves run as doctests: pytest's
``--doctest-modules`` over src/hdmesh, see pyproject.toml)."""

from __future__ import annotations

import importlib
import inspect
import os
import pkgutil
import subprocess
import sys

import pytest

import hdmesh

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
API = os.path.join(ROOT, "docs", "api")


def _sphinx(src, out, *extra):
    env = dict(os.environ, PYTHONPATH=os.path.join(ROOT, "src"))
    return subprocess.run([sys.executable, "-m", "sphinx", "-b", "dummy", "-W", "-n", "-q", *extra, src, str(out)],
                          capture_output=True, text=True, env=env, timeout=900)


def _public():
    """``(where, name, object)`` of every public function and class: hdmesh.__all__ and each subpackage's."""
    mods = ["hdmesh"] + sorted(f"hdmesh.{m.name}" for m in pkgutil.iter_modules(hdmesh.__path__) if m.ispkg)
    mods.append("hdmesh.quality")
    seen, out = set(), []
    for m in mods:
        mod = importlib.import_module(m)
        for name in getattr(mod, "__all__", ()):
            obj = getattr(mod, name)
            if not (inspect.isclass(obj) or inspect.isfunction(obj)) or id(obj) in seen:
                continue  # constants (NPZ_VERSION, COMMANDS) are data, documented where they are defined
            seen.add(id(obj))
            out.append((m, name, obj))
    return out


PUBLIC = _public()


def test_the_reference_builds_without_a_warning(tmp_path):
    pytest.importorskip("sphinx")
    pytest.importorskip("numpydoc")
    r = _sphinx(API, tmp_path / "out")
    assert r.returncode == 0, r.stderr[-4000:]


def test_a_broken_reference_fails_the_build(tmp_path):
    pytest.importorskip("sphinx")
    pytest.importorskip("numpydoc")
    src = tmp_path / "src"
    src.mkdir()
    (src / "conf.py").write_text(f"exec(open({os.path.join(API, 'conf.py')!r}).read())\n")
    (src / "index.rst").write_text("t\n=\n\n.. py:module:: hdmesh\n\nFine: :func:`mesh2d`, :class:`hdmesh.errors.ReadError`"
                                   ", :func:`numpy.gradient`.\n\nBroken: :func:`hdmesh.no_such_function`.\n")
    r = _sphinx(str(src), tmp_path / "out")
    assert r.returncode != 0 and "no_such_function" in r.stderr, r.stderr[-2000:]
    (src / "index.rst").write_text("t\n=\n\n.. py:module:: hdmesh\n\nFine: :func:`mesh2d`, :class:`hdmesh.errors.ReadError`"
                                   ", :func:`numpy.gradient`.\n")
    r = _sphinx(str(src), tmp_path / "out2")
    assert r.returncode == 0, r.stderr[-2000:]


def test_the_public_names_are_many():
    names = {n for _, n, _ in PUBLIC}
    assert {"mesh2d", "mesh3d", "encode", "decode", "Hierarchy", "Level", "track", "read", "HdmeshError",
            "run_batch", "main"} <= names and len(PUBLIC) > 60


@pytest.mark.parametrize("where, name, obj", PUBLIC, ids=[f"{w}.{n}" for w, n, _ in PUBLIC])
def test_every_public_object_has_a_numpydoc_docstring_with_examples(where, name, obj):
    numpydoc = pytest.importorskip("numpydoc.docscrape")
    doc = inspect.getdoc(obj)
    assert doc, f"{where}.{name} has no docstring"
    parsed = (numpydoc.ClassDoc(obj, config={"show_class_members": False}) if inspect.isclass(obj)
              else numpydoc.FunctionDoc(obj))
    assert parsed["Summary"], f"{where}.{name}: no one-line summary"
    examples = "\n".join(parsed["Examples"])
    assert ">>> " in examples, f"{where}.{name}: no Examples section with a runnable example"
