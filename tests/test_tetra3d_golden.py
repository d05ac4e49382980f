"""Pinned outputs of small deterministic 3D hierarchies: any change to a level's nodes, simplices, boundary
flags, removed counts, alpha values or quality numbers changes a hash here.

Written before the performance work on the hierarchy (tables per level, reuse across levels) so that the
optimisations are checked to leave every result byte-identical.  Changed once on purpose: since the
levels are built in the canonical (lexicographic) order of the quantized points, so that ties and float
sums no longer follow the input's row order, the hashes of inputs whose rows were not already in that
order changed (the grid's did not: its rows are lexicographic).  Integers are hashed exactly; floats
(alpha values, quality means, dmax) as ``repr`` of the float64, i.e. exactly too.
"""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest

from hdmesh.tetra3d import mesh3d
from hdmesh.tetra3d.hierarchy import alpha_variants


def _digest(h) -> str:
    m = hashlib.sha256()
    m.update(np.ascontiguousarray(h.points, np.int64).tobytes())
    for lv in h.levels:
        m.update(np.ascontiguousarray(lv.node_ids, np.int64).tobytes())
        m.update(np.ascontiguousarray(lv.simplices, np.int64).tobytes())
        m.update(np.ascontiguousarray(lv.is_boundary, bool).tobytes())
        # the per-level "volume" (issue 9) was added after these hashes: leaving it out shows every
        # earlier figure unchanged; tests/test_tetra3d_solid.py checks the volume itself
        m.update(json.dumps({k: v for k, v in lv.info.items() if k != "volume"}, sort_keys=True).encode())
    m.update(json.dumps(h.meta, sort_keys=True).encode())
    return m.hexdigest()[:16]


def _ball(n, seed):
    p = np.random.default_rng(seed).normal(size=(n, 3))
    return p / np.linalg.norm(p, axis=1, keepdims=True) * np.random.default_rng(seed + 1).random((n, 1)) ** 0.5


GOLDEN = {
    ("uniform", "global", "delaunay"): "9033f6307d4778f8",
    ("uniform", "local", "delaunay"): "2a870269b8b66cd4",
    ("uniform", "global", "mesh"): "2c9233736ad5f873",
    ("ball", "global", "delaunay"): "876d7bc116e65292",
    ("ball", "local", "delaunay"): "fbe9e3cc02ea15d3",
    ("grid", "global", "delaunay"): "79bf0b64713c7411",
}


def _points(kind):
    if kind == "uniform":
        return np.random.default_rng(2024).random((1500, 3))
    if kind == "ball":
        return _ball(1200, 7)
    g = np.arange(7)
    return np.array([[x, y, z] for x in g for y in g for z in g], float)   # cospherical ties everywhere


@pytest.mark.parametrize("kind,alpha,indep", sorted(GOLDEN))
def test_pinned_hierarchy(kind, alpha, indep):
    h = mesh3d(_points(kind), levels=4, alpha=alpha, independent_in=indep)
    assert _digest(h) == GOLDEN[(kind, alpha, indep)]


CAT_GOLDEN = {"global": "f0f1c36eece92574", "local": "11c916d4071f4061"}


@pytest.mark.shared_data
@pytest.mark.parametrize("alpha", sorted(CAT_GOLDEN))
def test_pinned_cat(shared_data, alpha):
    h = mesh3d(shared_data / "3d" / "point_clouds" / "cat.off", levels=4, alpha=alpha)
    assert _digest(h) == CAT_GOLDEN[alpha]


def test_pinned_alpha_variants():
    h = mesh3d(_points("ball"), levels=1)
    av = alpha_variants(h)
    m = hashlib.sha256()
    for name in ("global", "local"):
        m.update(np.ascontiguousarray(av[name]["simplices"], np.int64).tobytes())
        m.update(json.dumps({k: v for k, v in av[name].items() if k != "simplices"}, sort_keys=True).encode())
    assert m.hexdigest()[:16] == "fca8cca02df91d34"
