"""Exactness of the stream: every level decodes to the encoder's nodes, loops, flags and simplices."""

import numpy as np
import pytest

from hdmesh.codec import canonical_hierarchy, decode, decode_stream, encode, read_info
from hdmesh.errors import InputError, OptionError
from hdmesh.mesh import Frame, Hierarchy, Level, canonical_simplices

from ._codec_synth import synthetic_2d, synthetic_3d


from hdmesh.io.outputs import same_json  # noqa: E402


def assert_same_hierarchy(a: Hierarchy, b: Hierarchy):
    assert a.kind == b.kind and a.n_levels == b.n_levels
    assert np.array_equal(a.points, b.points) and a.points.dtype == b.points.dtype
    assert np.array_equal(a.frame.origin, b.frame.origin) and a.frame.scale == b.frame.scale
    assert a.params == b.params and a.meta == b.meta
    for x, y in zip(a.levels, b.levels):
        assert x.level == y.level
        assert np.array_equal(x.node_ids, y.node_ids)
        assert np.array_equal(x.is_boundary, y.is_boundary)
        assert [lp.tolist() for lp in x.loops] == [lp.tolist() for lp in y.loops]
        assert np.array_equal(canonical_simplices(x.simplices), canonical_simplices(y.simplices))
        assert same_json(x.info, y.info)  # a mask's flags are an array


CASES = {
    "2d-square": lambda: (synthetic_2d(1), "test-cdt2d"),
    "2d-hole": lambda: (synthetic_2d(2, holes=True, n_levels=5), "test-cdt2d"),
    "2d-one-level": lambda: (synthetic_2d(3, n_levels=1), "test-cdt2d"),
    "3d": lambda: (synthetic_3d(4), "test-alpha3d"),
    "3d-stored-flags": lambda: (synthetic_3d(5, stored_flags=True), "test-alpha3d"),
}


@pytest.fixture(scope="module", params=sorted(CASES))
def case(request):
    h, rebuild = CASES[request.param]()
    return h, rebuild, encode(h, rebuild=rebuild)


def test_decode_is_the_canonical_hierarchy(case):
    h, rebuild, data = case
    assert_same_hierarchy(decode(data), canonical_hierarchy(h))


def test_canonical_form_keeps_the_meshes(case):
    """Relabelling only: the same node positions, simplices and loops as sets of positions."""
    h, _, _ = case
    c = canonical_hierarchy(h)
    for x, y in zip(h.levels, c.levels):
        sx = {frozenset(map(tuple, h.points[t].tolist())) for t in x.simplices}
        sy = {frozenset(map(tuple, c.points[t].tolist())) for t in y.simplices}
        assert sx == sy and len(sx) == len(x.simplices)
        assert sorted(map(tuple, h.points[x.node_ids].tolist())) == sorted(map(tuple, c.points[y.node_ids].tolist()))
        lx = sorted(sorted(map(tuple, h.points[lp].tolist())) for lp in x.loops)
        ly = sorted(sorted(map(tuple, c.points[lp].tolist())) for lp in y.loops)
        assert lx == ly


def test_encode_is_deterministic_and_idempotent(case):
    h, rebuild, data = case
    assert encode(h, rebuild=rebuild) == data
    assert encode(decode(data), rebuild=rebuild) == data
    assert encode(canonical_hierarchy(h), rebuild=rebuild) == data


def test_first_k_layers_give_the_coarsest_k_levels(case):
    h, _, data = case
    c = canonical_hierarchy(h)
    for k in range(1, h.n_levels + 1):
        g = decode(data, levels=k)
        want = c.levels[h.n_levels - k:]
        assert g.n_levels == k
        n = want[0].n_nodes
        assert np.array_equal(g.points, c.points[:n])
        assert_same_hierarchy(g, Hierarchy(c.kind, c.points[:n], want, c.frame, c.params, c.meta))
    assert decode(data, levels=99).n_levels == h.n_levels


def test_verify_option_checks_the_rebuilder(case):
    h, rebuild, data = case
    assert encode(h, rebuild=rebuild, verify=True) == data


def test_info_counts(case):
    h, _, data = case
    info = read_info(data)
    assert info["n_levels"] == h.n_levels and info["nodes"] == len(h.points)
    assert [r["nodes"] for r in info["layers"]] == [lv.n_nodes for lv in h.levels]
    assert info["header_bytes"] + sum(r["layer_bytes"] for r in info["layers"]) + 8 == len(data)
    assert info["complete"] and info["total_bytes"] == len(data)


def test_sections_round_trip_and_unknown_tags_are_kept():
    h = synthetic_2d(5, n_levels=2)
    data = encode(h, rebuild="test-cdt2d", extra_sections=[(b"MOTN", b"\x01\x02"), (b"ZZZZ", b"")])
    ds = decode_stream(data)
    assert ds.sections == {b"MOTN": b"\x01\x02", b"ZZZZ": b""}
    assert read_info(data)["sections"] == {"MOTN": 14, "ZZZZ": 12}
    assert_same_hierarchy(ds.hierarchy, canonical_hierarchy(h))


@pytest.mark.parametrize("tag", [b"HEND", b"AB", b"A\x00CD", "MOTN"])
def test_bad_section_tags(tag):
    with pytest.raises(InputError, match="extra_sections"):
        encode(synthetic_2d(5, n_levels=1), rebuild="test-cdt2d", extra_sections=[(tag, b"")])


def test_bad_levels_option():
    data = encode(synthetic_2d(5, n_levels=2), rebuild="test-cdt2d")
    for bad in (0, -1, 1.5, True):
        with pytest.raises(OptionError):
            decode(data, levels=bad)


def test_pathological_grid_and_cocircular_points():
    """A full integer grid (every interior point cocircular with neighbours) inside a square loop."""
    g = np.array([(x, y) for x in range(9) for y in range(9)], dtype=np.int64)
    border = [i for i, (x, y) in enumerate(g) if x in (0, 8) or y in (0, 8)]
    # order the border counter-clockwise
    ang = np.arctan2(g[border, 1] - 4, g[border, 0] - 4)
    loop = np.array(border)[np.argsort(ang)]
    from ._codec_synth import cdt_rebuild
    ids0 = np.arange(len(g))
    keep = ~(((g[:, 0] % 2) == 1) & ((g[:, 1] % 2) == 1))  # remove the odd-odd points: independent
    ids1 = ids0[keep]
    lv0 = Level(0, ids0, cdt_rebuild(g, ids0, [loop], {}), np.isin(ids0, loop), [loop])
    lv1 = Level(1, ids1, cdt_rebuild(g, ids1, [loop], {}), np.isin(ids1, loop), [loop])
    h = Hierarchy("2d", g, [lv0, lv1], Frame.identity(2))
    data = encode(h, rebuild="test-cdt2d", verify=True)
    assert_same_hierarchy(decode(data), canonical_hierarchy(h))


def test_is_boundary_not_from_loops_is_stored():
    h = synthetic_2d(6, n_levels=2)
    lv = h.levels[0]
    flags = lv.is_boundary.copy()
    flags[np.flatnonzero(~flags)[:3]] = True  # flags that the loops do not imply
    h2 = Hierarchy("2d", h.points, [Level(0, lv.node_ids, lv.simplices, flags, lv.loops, lv.info), h.levels[1]],
                   h.frame, h.params, h.meta)
    data = encode(h2, rebuild="test-cdt2d")
    assert read_info(data)["boundary_flags"] == "stored"
    assert_same_hierarchy(decode(data), canonical_hierarchy(h2))


def test_bad_hierarchies_are_refused():
    h = synthetic_2d(7, n_levels=2)
    lv0, lv1 = h.levels
    # level 1 not a subset of level 0 (level 0 lacks a node)
    short = Level(0, lv0.node_ids[:-1], lv0.simplices[:0], lv0.is_boundary[:-1], lv0.loops)
    with pytest.raises(InputError, match="level 0 must hold every node"):
        encode(Hierarchy("2d", h.points, [short, lv1], h.frame), rebuild="test-cdt2d")
    # a loop of the coarse level that the fine level drops
    fine = Level(0, lv0.node_ids, lv0.simplices, lv0.is_boundary, (), lv0.info)
    with pytest.raises(InputError, match="counterpart"):
        encode(Hierarchy("2d", h.points, [fine, lv1], h.frame), rebuild="test-cdt2d")
    with pytest.raises(InputError, match="Hierarchy"):
        encode("not a hierarchy")
    far = Hierarchy("2d", h.points * (2**21), h.levels, h.frame)
    with pytest.raises(InputError, match="span"):
        encode(far, rebuild="test-cdt2d")


def test_boundary_flags_derived_or_stored():
    for h, rebuild, want in [(synthetic_2d(8, n_levels=2), "test-cdt2d", "derived from the loops"),
                             (synthetic_3d(8), "test-alpha3d", "derived from the tetrahedra"),
                             (synthetic_3d(8, stored_flags=True), "test-alpha3d", "stored")]:
        assert read_info(encode(h, rebuild=rebuild))["boundary_flags"] == want


def test_no_metadata_keeps_what_rebuilding_needs():
    h = synthetic_3d(9)
    small = encode(h, rebuild="test-alpha3d", metadata=False)
    assert len(small) < len(encode(h, rebuild="test-alpha3d"))
    g = decode(small)
    c = canonical_hierarchy(h)
    assert g.params == {} and g.meta == {}
    for a, b in zip(g.levels, c.levels):
        assert a.info == {"alpha": b.info["alpha"]}
        assert np.array_equal(a.simplices, canonical_simplices(b.simplices))
    h2 = synthetic_2d(9, n_levels=3)
    g2 = decode(encode(h2, rebuild="test-cdt2d", metadata=False))
    assert all(lv.info == {} for lv in g2.levels) and read_info(encode(h2, rebuild="test-cdt2d", metadata=False))["metadata_bytes"] == 0
