"""The per-level tables of the 3D hierarchy's fast path equal their reference computations exactly.

``hierarchy._LevelMesh`` takes the level-0 face neighbours from the kernel, the edge list, adjacency
and kept edges from one cache-friendly edge table, and the boundary-plane sums from a numba loop; each
is checked here against the plain computation it replaces (bit-identical floats included), on random,
grid (cospherical ties) and alpha-filtered meshes.
"""

from __future__ import annotations

import numpy as np
import pytest

from hdmesh.kernel.api import delaunay3d
from hdmesh.geometry.tables3d import csr_from_edges, csr_from_sorted_edges, edge_table, kept_edge_mask, kept_neighbors
from hdmesh.tetra3d.alpha import describe_alpha, keep_mask
from hdmesh.tetra3d.hierarchy import _delaunay3d_with_neighbors, boundary_distances
from hdmesh.geometry.topology3d import boundary_faces, face_neighbors, unique_edges


def _sets():
    rng = np.random.default_rng(11)
    g = np.arange(5)
    grid = np.array([[x, y, z] for x in g for y in g for z in g])
    rand = np.unique(rng.integers(0, 200, (1500, 3)), axis=0)
    rng.shuffle(rand)
    return {"random": rand, "grid": grid, "ball": np.unique((rng.normal(size=(800, 3)) * 300).astype(np.int64)
                                                              + 1000, axis=0)}


SETS = _sets()


@pytest.fixture(params=sorted(SETS))
def mesh(request):
    pts = SETS[request.param]
    tets, nb = _delaunay3d_with_neighbors(pts)
    keep = keep_mask(pts, tets, describe_alpha(pts, tets, "global"))
    return pts, tets, nb, keep


def test_kernel_build_with_neighbors_is_delaunay3d(mesh):
    pts, tets, nb, _ = mesh
    assert np.array_equal(tets, delaunay3d(pts))
    assert np.array_equal(nb, face_neighbors(tets))


def test_kept_neighbors_match_face_neighbors_of_the_kept(mesh):
    _, tets, nb, keep = mesh
    assert 0 < keep.sum() < len(keep) or len(keep) == keep.sum()
    assert np.array_equal(kept_neighbors(nb, keep), face_neighbors(tets[keep]))


def test_edge_table_adjacency_and_kept_edges(mesh):
    pts, tets, _, keep = mesh
    edges, src, eid = edge_table(tets, len(pts))
    assert np.array_equal(edges, unique_edges(tets))
    pairs = np.sort(tets[:, [[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]]].reshape(-1, 2), axis=1)
    assert np.array_equal(edges, np.unique(pairs, axis=0))  # numpy's own sort, the oracle
    # every occurrence names a tet that holds the edge, six per tet
    ends = edges[eid]
    assert np.all((tets[src] == ends[:, :1]).any(axis=1) & (tets[src] == ends[:, 1:]).any(axis=1))
    assert np.array_equal(np.bincount(src, minlength=len(tets)), np.full(len(tets), 6))
    assert np.array_equal(edges[kept_edge_mask(src, eid, keep, len(edges))], unique_edges(tets[keep]))
    indptr, indices = csr_from_sorted_edges(edges, len(pts))
    ref_ptr, ref_idx = csr_from_edges(edges, len(pts))
    assert np.array_equal(indptr, ref_ptr) and np.array_equal(indices, ref_idx)


def _sums_numpy(points, kept, n):
    """The numpy sums boundary_distances had before its numba kernel (the reference, bit for bit):
    area-weighted normals per vertex, and the count and coordinate sums of its boundary neighbours."""
    p = np.asarray(points, dtype=np.float64)
    f = boundary_faces(kept)
    area = 0.5 * np.cross(p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]])
    normal = np.zeros((n, 3))
    for c in range(3):
        normal[:, c] = np.bincount(f.ravel(), weights=np.repeat(area[:, c], 3), minlength=n)[:n]
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    e = np.unique(np.concatenate([e, e[:, ::-1]]) @ np.array([n, 1]))
    a, b = e // n, e % n
    cnt = np.bincount(a, minlength=n)[:n]
    cen = np.stack([np.bincount(a, weights=p[b, c], minlength=n)[:n] for c in range(3)], axis=1)
    return normal, cnt, cen


def test_boundary_distances_bit_identical_to_numpy(mesh):
    from hdmesh.tetra3d.kernels import boundary_plane_sums

    pts, tets, _, keep = mesh
    kept = tets[keep]
    for scale in (1.0, 0.37, 1e-9):
        p = np.asarray(pts * scale, dtype=np.float64)
        normal, cnt, cen = _sums_numpy(p, kept, len(pts))
        got_sums = boundary_plane_sums(p, np.ascontiguousarray(boundary_faces(kept), dtype=np.int64), len(pts))
        for ref, got in zip((normal, cnt, cen), got_sums):
            assert np.array_equal(ref, got)
        # the distance of each boundary vertex to the plane through its neighbours' centroid
        got = boundary_distances(pts * scale, kept, len(pts))
        ok = (cnt > 0) & np.any(normal != 0, axis=1)
        centroid = cen[ok] / cnt[ok, None]
        ref = np.full(len(pts), np.inf)
        ref[ok] = np.abs(np.einsum("ij,ij->i", p[ok] - centroid, normal[ok])) / np.linalg.norm(normal[ok], axis=1)
        assert np.allclose(ref[ok], got[ok], rtol=1e-12, atol=0) and np.array_equal(np.isinf(ref), np.isinf(got))
        assert np.isfinite(got).any()
