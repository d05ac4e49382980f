"""The public 3D local removal, hdmesh.kernel.api.remove_vertices3d: equal to a rebuild, clear errors."""

import numpy as np
import pytest

from hdmesh import DegenerateInputError, InputError, InvalidShapeError, delaunay3d
from hdmesh.kernel.api import remove_vertices3d
from hdmesh.mesh import canonical_simplices


def _independent(tets, n, rng):
    taken = np.zeros(n, bool)
    blocked = np.zeros(n, bool)
    for v in rng.permutation(n):
        if blocked[v]:
            continue
        taken[v] = True
        blocked[np.unique(tets[(tets == v).any(axis=1)])] = True
    return np.flatnonzero(taken)


@pytest.mark.parametrize("kind", ["random", "grid"])
def test_equals_rebuild(kind):
    rng = np.random.default_rng(7)
    if kind == "random":
        pts = np.unique(rng.integers(0, 2**12, (400, 3)), axis=0)
    else:
        pts = np.array([[x, y, z] for x in range(6) for y in range(6) for z in range(6)])
    tets = delaunay3d(pts)
    removed = _independent(tets, len(pts), rng)[:40]
    got = remove_vertices3d(pts, tets, removed)
    keep = np.setdiff1d(np.arange(len(pts)), removed)
    want = keep[delaunay3d(pts[keep])]
    assert np.array_equal(canonical_simplices(got), canonical_simplices(want))
    assert not np.isin(got, removed).any()


def test_errors():
    pts = np.array([[x, y, z] for x in (0, 2) for y in (0, 2) for z in (0, 2)] + [[1, 1, 1]])
    tets = delaunay3d(pts)
    with pytest.raises(InputError, match="independent"):
        remove_vertices3d(pts, tets, [0, 8])  # 0 and the centre share a tetrahedron
    with pytest.raises(InvalidShapeError, match=r"shape \(m, 4\)"):
        remove_vertices3d(pts, tets[:, :3], [8])
    with pytest.raises(InputError, match="outside"):
        remove_vertices3d(pts, tets, [9])
    flat = np.array([[0, 0, 0], [4, 0, 0], [0, 4, 0], [4, 4, 0], [1, 1, 3]])
    with pytest.raises(DegenerateInputError):
        remove_vertices3d(flat, delaunay3d(flat), [4])
