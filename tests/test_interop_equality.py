"""Value equality, hash and repr of Hierarchy and Level: independent of node numbering, never raising."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import hdmesh
from hdmesh.codec import canonical_hierarchy
from hdmesh.mesh import Frame, Hierarchy, Level
from tests._codec_synth import synthetic_2d, synthetic_3d
from tests._interop import renumbered, small_mesh2d, small_mesh3d


@pytest.fixture(scope="module")
def h2d():
    return small_mesh2d()


@pytest.fixture(scope="module")
def h3d():
    return small_mesh3d()


def _replace_level(h, k, **changes):
    levels = list(h.levels)
    levels[k] = dataclasses.replace(levels[k], **changes)
    return dataclasses.replace(h, levels=levels)


def test_repr_is_compact(h2d, h3d):
    nodes = [lv.n_nodes for lv in h2d.levels]
    assert repr(h2d) == f"Hierarchy(kind='2d', levels={h2d.n_levels}, nodes={nodes})"
    assert repr(h3d).startswith("Hierarchy(kind='3d', levels=3, nodes=[300, ")
    lv = h2d.levels[1]
    assert repr(lv) == f"Level(level=1, nodes={lv.n_nodes}, boundary={lv.n_boundary}, triangles={len(lv.simplices)})"
    assert "tetrahedra=" in repr(h3d.levels[0])
    assert len(repr(h2d)) < 120 and "array" not in repr(h2d) + repr(lv)
    assert repr(h2d.mesh(0)) == f"LevelMesh(level=0, points=({nodes[0]}, 2), simplices={h2d.mesh(0).simplices.shape})"


@pytest.mark.parametrize("which", ["2d", "3d"])
def test_equal_whatever_the_numbering(which, h2d, h3d):
    h = h2d if which == "2d" else h3d
    g = renumbered(h, seed=1)
    assert not np.array_equal(g.points, h.points)  # really another numbering
    assert g == h and h == g and hash(g) == hash(h)
    assert h == h and h.canonical() == h and canonical_hierarchy(g) == h
    assert not (g != h)
    assert len({h, g, h.canonical()}) == 1


@pytest.mark.parametrize("which", ["2d", "3d"])
def test_decoded_equals_encoded(which, h2d, h3d):
    h = h2d if which == "2d" else h3d
    g = hdmesh.decode(hdmesh.encode(h))
    assert g == h and hash(g) == hash(h)
    assert hdmesh.decode(hdmesh.encode(renumbered(h, seed=2))) == h


@pytest.mark.parametrize("case", ["2d", "2d-holes", "3d", "3d-stored-flags"])
def test_decoded_equals_encoded_synthetic(case):
    h = {"2d": lambda: synthetic_2d(1), "2d-holes": lambda: synthetic_2d(2, holes=True, n_levels=5),
         "3d": lambda: synthetic_3d(4), "3d-stored-flags": lambda: synthetic_3d(5, stored_flags=True)}[case]()
    rebuild = "test-cdt2d" if case.startswith("2d") else "test-alpha3d"
    assert hdmesh.decode(hdmesh.encode(h, rebuild=rebuild)) == h


def test_a_difference_anywhere_makes_them_unequal(h2d):
    h = h2d
    lv = h.levels[1]
    flags = lv.is_boundary.copy()
    flags[np.flatnonzero(~flags)[0]] = True
    assert _replace_level(h, 1, is_boundary=flags) != h
    assert _replace_level(h, 1, info={**lv.info, "note": 1}) != h
    assert _replace_level(h, 1, level=7) != h
    assert _replace_level(h, 1, simplices=lv.simplices[1:]) != h
    flipped = lv.simplices[:, [0, 2, 1]]  # the same triangles, the other orientation
    assert _replace_level(h, 1, simplices=flipped) != h
    if lv.loops:
        assert _replace_level(h, 1, loops=tuple(lp[::-1] for lp in lv.loops)) != h
    assert dataclasses.replace(h, frame=Frame(np.array([0.0, 0.5]), 1.0)) != h
    assert dataclasses.replace(h, params={**h.params, "nodes": -1}) != h
    assert dataclasses.replace(h, meta={"x": 1}) != h
    assert h.coarsest(2) != h and h.coarsest(h.n_levels) == h
    moved = h.points.copy()
    moved[0] += [1000, 0]
    assert dataclasses.replace(h, points=moved) != h


def test_documents_compare_as_json():
    """A tuple is a list, a numpy scalar its value, NaN is NaN: what a saved or streamed file holds."""
    lv = Level(0, [0, 1, 2], [[0, 1, 2]], [1, 1, 1], info={"a": (1, 2), "b": np.float64("nan"), "c": np.int64(3)})
    same = Level(0, [0, 1, 2], [[1, 2, 0]], [1, 1, 1], info={"c": 3, "b": float("nan"), "a": [1, 2]})
    assert lv == same and hash(lv) == hash(same)
    assert lv != Level(0, [0, 1, 2], [[0, 1, 2]], [1, 1, 1], info={"a": [1, 2]})


def test_comparing_with_other_types_never_raises(h2d):
    assert (h2d == 1) is False and (h2d != "x") is True
    assert (h2d.levels[0] == None) is False  # noqa: E711
    assert h2d.levels[0] != h2d  # a Level is not a Hierarchy
    assert isinstance(hash(h2d), int) and isinstance(hash(h2d.levels[0]), int)
    odd = Level(0, [0, 1, 2], [[0, 1, 2]], [1, 1, 1], info={"f": object()})  # not JSON-able
    assert odd == odd and odd != Level(0, [0, 1, 2], [[0, 1, 2]], [1, 1, 1], info={"f": object()})


def test_hierarchies_that_are_not_encodable_compare_too():
    """A coarsest() slice (level 0 lacks nodes) and hierarchies of different shapes: no error."""
    pts = np.array([[0, 0], [4, 0], [0, 4], [4, 4], [1, 2]])
    l0 = Level(0, np.arange(5), [[0, 1, 4], [1, 3, 4], [3, 2, 4], [2, 0, 4]], [1, 1, 1, 1, 0])
    l1 = Level(1, np.arange(4), [[0, 1, 3], [0, 3, 2]], [1, 1, 1, 1])
    h = Hierarchy("2d", pts, [l0, l1], Frame.identity(2))
    base = h.coarsest(1)
    perm = np.array([4, 2, 0, 1, 3])
    moved = Hierarchy("2d", pts[np.argsort(perm)], [Level(1, np.sort(perm[:4]), perm[l1.simplices], [1] * 4)],
                      Frame.identity(2))
    assert base == moved and hash(base) == hash(moved)
    assert base != h and h != Hierarchy("3d", np.zeros((1, 3)), [], Frame.identity(3))
    assert Hierarchy("2d", np.zeros((0, 2)), [], Frame.identity(2)) == Hierarchy("2d", np.zeros((0, 2)), [],
                                                                                   Frame.identity(2))


def test_a_malformed_hierarchy_compares_unequal_without_raising():
    bad = Hierarchy("2d", [[0, 0], [1, 0], [0, 1]], [Level(0, [0, 1, 7], [[0, 1, 7]], [1, 1, 1])], Frame.identity(2))
    other = Hierarchy("2d", [[0, 0], [1, 0], [0, 1]], [Level(0, [0, 1, 2], [[0, 1, 2]], [1, 1, 1])],
                      Frame.identity(2))
    assert bad != other and bad == bad and isinstance(hash(bad), int)


def test_canonical_is_idempotent_and_cached(h3d):
    c = h3d.canonical()
    assert c.canonical() is c and h3d.canonical() is c
    assert np.array_equal(c.levels[0].node_ids, np.arange(len(c.points)))
    for lv in c.levels:
        assert np.array_equal(lv.node_ids, np.arange(lv.n_nodes))  # coarser levels are prefixes
