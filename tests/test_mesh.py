"""The data model: canonical simplex order, save/load round trip, read-only arrays."""

import numpy as np
import pytest

from hdmesh.errors import ReadError
from hdmesh.mesh import Frame, Hierarchy, Level, canonical_simplices, load


def _tiny():
    pts = np.array([[0, 0], [4, 0], [0, 4], [4, 4], [2, 1]])
    l0 = Level(0, [0, 1, 2, 3, 4], [[0, 1, 4], [1, 3, 4], [3, 2, 4], [2, 0, 4]], [1, 1, 1, 1, 0],
               loops=[np.array([0, 1, 3, 2])], info={})
    l1 = Level(1, [0, 1, 2, 3], [[0, 1, 3], [0, 3, 2]], [1, 1, 1, 1], loops=[np.array([0, 1, 3, 2])],
               info={"removed_boundary": 0, "removed_interior": 1, "dmax": 1.5})
    return Hierarchy("2d", pts, [l0, l1], Frame.identity(2), {"nodes": 5}, {"input": "tiny"})


def test_canonical_simplices_2d_rotation_keeps_orientation():
    s = canonical_simplices(np.array([[4, 2, 3], [1, 0, 2]]))
    assert s.tolist() == [[0, 2, 1], [2, 3, 4]]


def test_canonical_simplices_3d_parity():
    # an odd permutation of a positive tetrahedron must come back with its last two swapped
    s = canonical_simplices(np.array([[1, 0, 2, 3]]))
    assert s.tolist() == [[0, 1, 3, 2]]
    s = canonical_simplices(np.array([[1, 2, 0, 3]]))  # even permutation
    assert s.tolist() == [[0, 1, 2, 3]]


def test_save_load_round_trip_is_byte_stable(tmp_path):
    h = _tiny()
    h.save(tmp_path / "a.npz")
    h.save(tmp_path / "b.npz")
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()
    g = load(tmp_path / "a.npz")
    assert g.kind == "2d" and g.n_levels == 2
    for a, b in zip(h.levels, g.levels):
        assert np.array_equal(a.node_ids, b.node_ids)
        assert np.array_equal(a.simplices, b.simplices)
        assert np.array_equal(a.is_boundary, b.is_boundary)
        assert [lp.tolist() for lp in a.loops] == [lp.tolist() for lp in b.loops]
        assert a.info == b.info
    assert g.params == h.params and g.meta == h.meta


def test_arrays_are_read_only():
    h = _tiny()
    with pytest.raises(ValueError):
        h.points[0, 0] = 7
    with pytest.raises(ValueError):
        h.levels[0].simplices[0, 0] = 7


def test_load_errors(tmp_path):
    with pytest.raises(ReadError, match="no such file"):
        load(tmp_path / "missing.npz")
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(ReadError, match="not a readable"):
        load(bad)


def test_segments_from_loops():
    lv = _tiny().levels[0]
    assert lv.segments.tolist() == [[0, 1], [1, 3], [3, 2], [2, 0]]
