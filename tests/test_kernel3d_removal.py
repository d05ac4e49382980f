"""Local removal of an independent set of vertices (hdmesh.kernel.removal3d.remove_vertices).

The result must equal a from-scratch tetrahedralization of the remaining points
(as canonical arrays of ids into the original points), on grids (many
cospherical ties, hull vertices removed), random and degenerate sets, with
independent sets from one Luby round and from greedy maximal independent sets.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from hdmesh.kernel.removal3d import remove_vertices
from hdmesh.kernel.tetrahedralize import tetrahedralize
from hdmesh.mesh import canonical_simplices
from tests._kernel3d_checks import check_triangulation


def grid(k):
    return np.array(list(itertools.product(range(k), repeat=3)), np.int64)


def luby(T, n, seed):
    pri = np.random.default_rng(seed).permutation(n)
    e = np.concatenate([T[:, [i, j]] for i in range(4) for j in range(i + 1, 4)])
    best = pri.copy()
    np.minimum.at(best, e[:, 0], pri[e[:, 1]])
    np.minimum.at(best, e[:, 1], pri[e[:, 0]])
    return np.flatnonzero(best == pri)


def greedy_mis(T, n, seed):
    adj = [set() for _ in range(n)]
    for t in T:
        for a in t:
            adj[a].update(int(b) for b in t if b != a)
    blocked = np.zeros(n, bool)
    out = []
    for v in np.random.default_rng(seed).permutation(n):
        if not blocked[v]:
            out.append(v)
            blocked[v] = True
            blocked[list(adj[v])] = True
    return np.array(sorted(out), np.int64)


def _same_as_rebuild(P, T, rem):
    keep = np.setdiff1d(np.arange(len(P)), rem)
    R = remove_vertices(P, T, rem)
    ref = canonical_simplices(keep[tetrahedralize(P[keep])])
    assert np.array_equal(R, ref)
    assert not np.isin(R, rem).any()
    return R


def _sets():
    rng = np.random.default_rng(3)
    return {
        "grid3": grid(3),
        "grid6": grid(6),
        "grid10": grid(10),
        "small_box": np.unique(rng.integers(0, 5, (200, 3)), axis=0),
        "slab": np.unique(np.column_stack([rng.integers(0, 20, (300, 2)), rng.integers(0, 3, 300)]), axis=0),
        "random": np.unique(rng.integers(0, 2**16, (4000, 3)), axis=0),
        "cube_and_centre": np.array([[x, y, z] for x in (0, 2) for y in (0, 2) for z in (0, 2)] + [[1, 1, 1]]),
    }


SETS = _sets()


@pytest.mark.parametrize("name", sorted(SETS))
@pytest.mark.parametrize("pick", ["luby", "greedy"])
def test_removal_equals_rebuild(name, pick):
    P = SETS[name]
    T = tetrahedralize(P)
    for seed in range(2):
        rem = (luby if pick == "luby" else greedy_mis)(T, len(P), seed)
        keep = np.setdiff1d(np.arange(len(P)), rem)
        if np.linalg.matrix_rank((P[keep][1:] - P[keep][0]).astype(float)) < 3:
            continue
        R = _same_as_rebuild(P, T, rem)
        sub = np.full(len(P), -1)
        sub[keep] = np.arange(len(keep))
        check_triangulation(P[keep], sub[R], delaunay=name != "random")


def test_removal_chain_and_mask():
    """Removing level after level (as a hierarchy does), with a bool mask."""
    P = grid(7)
    T = tetrahedralize(P)
    alive = np.ones(len(P), bool)
    for seed in range(3):
        cand = greedy_mis(T, len(P), seed)
        cand = cand[alive[cand]]
        mask = np.zeros(len(P), bool)
        mask[cand] = True
        T2 = remove_vertices(P, T, mask)
        alive[cand] = False
        keep = np.flatnonzero(alive)
        assert np.array_equal(T2, canonical_simplices(keep[tetrahedralize(P[keep])]))
        T = T2  # the next round starts from the reduced mesh


def test_removal_rejects_dependent_sets():
    P = grid(3)
    T = tetrahedralize(P)
    a, b = T[0, :2]
    with pytest.raises(ValueError, match="independent"):
        remove_vertices(P, T, [a, b])
    with pytest.raises(ValueError, match="out of range"):
        remove_vertices(P, T, [len(P)])
    # a plane plus an apex: removing the apex leaves a plane
    Q = np.array([[x, y, 0] for x in range(3) for y in range(3)] + [[1, 1, 2]], np.int64)
    with pytest.raises(ValueError, match="coplanar"):
        remove_vertices(Q, tetrahedralize(Q), [9])


@pytest.mark.parametrize("name", ["grid10", "random"])
def test_removal_in_threads_equals_one_thread(name, monkeypatch):
    """The refills run in chunks (threads) above THREAD_MIN removed vertices: the same tetrahedra as in
    one chunk, and as a rebuild."""
    import numba

    import hdmesh.kernel.removal3d as removal3d

    if numba.get_num_threads() < 2:
        pytest.skip("one numba thread: no chunks to compare")
    P = SETS[name]
    T = tetrahedralize(P)
    rem = luby(T, len(P), 1)
    one = remove_vertices(P, T, rem)
    monkeypatch.setattr(removal3d, "THREAD_MIN", max(1, len(rem) // 5))
    assert np.array_equal(_same_as_rebuild(P, T, rem), one)


@pytest.mark.parametrize("name", sorted(SETS))
def test_removal_carries_the_face_neighbours(name, monkeypatch):
    """With the neighbours of the input, the result's neighbours (updated locally: carried over, from the
    link tetrahedralizations, joined across link faces) equal a fresh face matching of the result, in
    one chunk and in threads, along a chain of removals."""
    import hdmesh.kernel.removal3d as removal3d
    from hdmesh.geometry.topology3d import face_neighbors
    from hdmesh.kernel.tetrahedralize import tetrahedralize_with_neighbors

    P = SETS[name]
    T, NB = tetrahedralize_with_neighbors(P)
    alive = np.ones(len(P), bool)
    for seed in range(3):
        monkeypatch.setattr(removal3d, "THREAD_MIN", 2048 if seed % 2 == 0 else 3)
        rem = luby(T, len(P), seed)
        rem = rem[alive[rem]]
        keep = alive.copy()
        keep[rem] = False
        if keep.sum() < 5 or np.linalg.matrix_rank((P[keep][1:] - P[keep][0]).astype(float)) < 3:
            break
        R, RN = remove_vertices(P, T, rem, NB)
        assert np.array_equal(R, remove_vertices(P, T, rem))
        assert np.array_equal(RN, face_neighbors(R))
        T, NB, alive = R, RN, keep


def test_removal_of_rows_not_in_canonical_order():
    """The kept rows are merged with the sorted refills only when the input is canonical; shuffled rows
    (and rows rotated out of canonical form) take the full canonical sort: the same result."""
    P = SETS["random"]
    T = tetrahedralize(P)
    rem = luby(T, len(P), 2)
    want = remove_vertices(P, T, rem)
    rng = np.random.default_rng(9)
    shuffled = T[rng.permutation(len(T))]
    shuffled = shuffled[:, [1, 2, 0, 3]]  # an even permutation of each row: the same orientation
    assert np.array_equal(remove_vertices(P, shuffled, rem), want)


@pytest.mark.parametrize("bad", ["short", "wide", "beyond", "below"])
def test_removal_rejects_bad_neighbors(bad):
    """A neighbour table that cannot be the simplices' is a one-line InputError naming it (public API)."""
    from hdmesh.errors import InputError
    from hdmesh.kernel.api import remove_vertices3d
    from hdmesh.kernel.tetrahedralize import tetrahedralize_with_neighbors

    P = SETS["grid6"]
    T, NB = tetrahedralize_with_neighbors(P)
    nb = {"short": NB[:-1], "wide": np.hstack([NB, NB[:, :1]]), "beyond": np.where(NB == NB.max(), len(T), NB),
          "below": np.where(NB == -1, -2, NB)}[bad]
    with pytest.raises(InputError, match="neighbors must be") as err:
        remove_vertices3d(P, T, luby(T, len(P), 0), neighbors=nb)
    assert "\n" not in str(err.value)
