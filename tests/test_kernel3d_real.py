"""The 3D kernel on real data from ../shared/data (point clouds and a CT volume).

Point clouds are quantized with :func:`hdmesh.quantize` (16 bits); the volume's
voxels above a threshold form a subset of an integer grid, the most degenerate
real input there is (cospherical cubes, coplanar hull faces everywhere).
"""

from __future__ import annotations

import numpy as np
import pytest

import hdmesh
from hdmesh.kernel.removal3d import remove_vertices
from hdmesh.kernel.tetrahedralize import tetrahedralize, tetrahedralize_with_neighbors
from hdmesh.mesh import canonical_simplices
from tests._kernel3d_checks import canonical_sets, check_triangulation

pytestmark = pytest.mark.shared_data


def read_off_points(path):
    """Vertices of an OFF / NOFF / COFF file (the first three numbers of each vertex line)."""
    lines = [ln.split("#")[0].strip() for ln in path.read_text().splitlines()]
    lines = [ln for ln in lines if ln]
    head = 1 if lines[0].endswith("OFF") and len(lines[0].split()) == 1 else 0
    nv = int(lines[head].split()[0])
    return np.array([[float(x) for x in ln.split()[:3]] for ln in lines[head + 1 : head + 1 + nv]])


@pytest.mark.parametrize("name", ["bunny-1000.off", "dragon-3000.off"])
def test_point_clouds(shared_data, name):
    xyz = read_off_points(shared_data / "3d" / "point_clouds" / name)
    q = hdmesh.quantize(xyz, 16)
    P = np.unique(np.asarray(q.points, np.int64), axis=0)
    T, N = tetrahedralize_with_neighbors(P - P.min(axis=0))
    check_triangulation(P, T, N)
    assert np.array_equal(hdmesh.delaunay3d(P), T)
    rng = np.random.default_rng(0)
    ref = canonical_sets(T)
    for _ in range(5):
        perm = rng.permutation(len(P))
        assert canonical_sets(perm[hdmesh.delaunay3d(P[perm] + rng.integers(-(2**40), 2**40, 3))]) == ref


def test_volume_voxels(shared_data):
    vol = np.fromfile(shared_data / "3d" / "volumes" / "neghip_64x64x64_uint8.raw", np.uint8).reshape(64, 64, 64)
    sub = vol[::2, ::2, ::2]
    P = np.argwhere(sub > 40).astype(np.int64)
    assert len(P) > 1000
    T, N = tetrahedralize_with_neighbors(P - P.min(axis=0))
    check_triangulation(P, T, N)
    rng = np.random.default_rng(1)
    for _ in range(3):
        perm = rng.permutation(len(P))
        assert np.array_equal(canonical_simplices(perm[hdmesh.delaunay3d(P[perm])]), T)
    # one Luby round of removal equals a rebuild
    pri = rng.permutation(len(P))
    e = np.concatenate([T[:, [i, j]] for i in range(4) for j in range(i + 1, 4)])
    best = pri.copy()
    np.minimum.at(best, e[:, 0], pri[e[:, 1]])
    np.minimum.at(best, e[:, 1], pri[e[:, 0]])
    rem = np.flatnonzero(best == pri)
    keep = np.setdiff1d(np.arange(len(P)), rem)
    L = P - P.min(axis=0)
    assert np.array_equal(remove_vertices(L, T, rem), canonical_simplices(keep[tetrahedralize(L[keep])]))
