"""Golden streams: the format must not change silently.

Each golden file in tests/golden/ is the stream of a small synthetic hierarchy
regenerated here deterministically (tests/_codec_synth.py, kernel only).  If
the bytes change, the format (or the coder, or the kernel's canonical result)
changed: bump the format version (docs/stream.md) and regenerate with
``HDMESH_REGEN_GOLDEN=1 pytest tests/test_codec_golden.py``.
"""

import hashlib
import os
import pathlib

import numpy as np
import pytest

from hdmesh.codec import canonical_hierarchy, decode, encode, read_info

from ._codec_synth import synthetic_2d, synthetic_3d, synthetic_grid_2d
from ._mask_synth import alpha_modes_hierarchy, ball_mask_hierarchy, density_hierarchy
from .test_codec_roundtrip import assert_same_hierarchy

GOLDEN = pathlib.Path(__file__).parent / "golden"

#: the 2D coders of format 1.0: the 1.0 golden files of the default-mode cases are coded with these (mode 5,
#: format 1.4, would take some of their layers now)
MODES_1_0 = ["children", "triangles", "morton", "kd"]
#: the 3D modes of formats 1.0 - 1.2: the files written before mode 6 (format 1.3) existed keep their bytes
OLD_3D = ["children", "morton", "kd", "faces"]

CASES = {
    "square2d": (lambda: synthetic_2d(21, size=32, n_interior=40, n_levels=3), "test-cdt2d", {"modes": MODES_1_0}),
    "hole2d": (lambda: synthetic_2d(22, size=48, n_interior=60, n_levels=4, holes=True), "test-cdt2d",
               {"extra_sections": [(b"MOTN", b"\x00\x01motion"), (b"XTRA", b"unknown to decoders")],
                "modes": MODES_1_0}),
    "cube3d": (lambda: synthetic_3d(23, n=70, size=24, n_levels=3), "test-alpha3d", {"modes": OLD_3D}),
    "cube3d-flags-lean": (lambda: synthetic_3d(24, n=50, size=20, n_levels=2, stored_flags=True), "test-alpha3d",
                          {"metadata": False, "modes": OLD_3D}),
    # jittered grid: the triangle coder wins its finer layers (modes [2, 3, 1, 1])
    "grid2d": (lambda: synthetic_grid_2d(41), "test-cdt2d", {"modes": MODES_1_0}),
    # every coder forced once, so each one's bytes are guarded
    "grid2d-children": (lambda: synthetic_grid_2d(43, g=9, n_levels=3), "test-cdt2d", {"modes": ["children"]}),
    "cube3d-children-flags": (lambda: synthetic_3d(44, n=60, size=20, n_levels=3, stored_flags=True), "test-alpha3d",
                              {"modes": ["children"]}),
    "grid2d-base-triangles": (lambda: synthetic_grid_2d(45, g=9, n_levels=2), "test-cdt2d", {"modes": ["triangles"]}),
    # format 1.1: layer mode 4 (faces), forced (the 1.0 files above stay as they were)
    "cube3d-faces-1.1": (lambda: synthetic_3d(46, n=90, size=24, n_levels=3), "test-alpha3d", {"modes": ["faces"]}),
    # format 1.2: the builders' "alpha3d" streams carry each level's alpha description in its layer,
    # every kind of description once, and kept sets given by a mask (a solid no alpha gives)
    "alpha3d-modes-1.2": (lambda: alpha_modes_hierarchy(47), "alpha3d", {"metadata": False, "modes": OLD_3D}),
    "ball3d-mask-1.2": (lambda: ball_mask_hierarchy(48, n=160, size=24), "alpha3d", {"modes": OLD_3D}),
    # density alpha (kind 5 of 6.11: octree regions), written by the h9alpha branch
    "density3d-1.2": (lambda: density_hierarchy(49), "alpha3d", {"metadata": False, "modes": OLD_3D}),
    # format 1.3: layer mode 6 (kd box), forced, on coordinates of a sub-lattice (steps 3, 1, 5), so the
    # value tables are coded on some axes and layers
    "lattice3d-kdbox-1.3": (lambda: synthetic_3d(50, n=110, size=12, n_levels=3, step=(3, 1, 5)), "test-alpha3d",
                            {"modes": ["kdbox"]}),
    # format 1.4: layer mode 5 (holes) on an independent-set hierarchy (every enhancement layer), on the
    # jittered grid whose removed nodes are not independent (its layers "loose", two of them "multi"),
    # and the lean stream's provenance record (the version pinned: the bytes must not follow the package's)
    "mis2d-holes-1.4": (lambda: synthetic_2d(50, size=48, n_interior=80), "test-cdt2d", {"modes": ["holes"]}),
    "grid2d-holes-1.4": (lambda: synthetic_grid_2d(41), "test-cdt2d", {"modes": ["holes"]}),
    "hole2d-lean-1.4": (lambda: synthetic_2d(22, size=48, n_interior=60, n_levels=4, holes=True), "test-cdt2d",
                        {"metadata": "lean", "modes": MODES_1_0}),
    # format 1.4: linked masks (FLAG_MASK_PARENT): each finer mask coded with the coarser one's flags
    "ball3d-linked-masks-1.4": (lambda: ball_mask_hierarchy(51, n=160, size=24), "alpha3d", {"modes": OLD_3D}),
}


#: streams an earlier encoder wrote (decoded, never regenerated): builder "alpha3d" streams of formats 1.0
#: and 1.1 carried the alpha descriptions in their JSON metadata (written by commit 77954ce)
LEGACY = {
    "alpha3d-json-1.0": lambda: alpha_modes_hierarchy(47),
    "alpha3d-json-1.1": lambda: alpha_modes_hierarchy(47),
}


@pytest.mark.parametrize("name", sorted(LEGACY))
def test_legacy_streams_still_decode(name):
    data = (GOLDEN / f"{name}.hdm").read_bytes()
    assert read_info(data)["version"] == name[-3:]
    c = canonical_hierarchy(LEGACY[name]())
    assert_same_hierarchy(decode(data), c)
    g = decode(data, metadata=False)  # its meshes need the metadata: read anyway
    assert all(np.array_equal(a.simplices, b.simplices) for a, b in zip(g.levels, c.levels))


@pytest.mark.parametrize("name", sorted(CASES))
def test_golden_stream_bytes(name, monkeypatch):
    make, rebuild, opts = CASES[name]
    monkeypatch.setattr("hdmesh._version.__version__", "0.1.0")  # the provenance record's text
    if name.endswith("-1.2"):  # masks as format 1.2 wrote them (linked masks are format 1.4)
        monkeypatch.setattr("hdmesh.codec.encoder.LINK_MASKS", False)
    if "linked" in name:  # linked even where that is not smaller (a small synthetic mask)
        monkeypatch.setattr("hdmesh.codec.encoder.LINK_MASKS", "always")
    data = encode(make(), rebuild=rebuild, **opts)
    path = GOLDEN / f"{name}.hdm"
    if os.environ.get("HDMESH_REGEN_GOLDEN"):
        path.write_bytes(data)
    want = path.read_bytes()
    assert data == want, (f"{name}: stream changed ({len(want)} -> {len(data)} bytes, sha256 "
                          f"{hashlib.sha256(data).hexdigest()[:16]}); see this module's docstring")


@pytest.mark.parametrize("name", sorted(CASES))
def test_golden_stream_decodes(name):
    make, rebuild, opts = CASES[name]
    h = make()
    g = decode((GOLDEN / f"{name}.hdm").read_bytes())
    c = canonical_hierarchy(h)
    if opts.get("metadata") is False:
        assert g.params == {} and g.meta == {}
        # 1.2: the critical keys of each alpha description only (the binary fields)
        from hdmesh.codec.coders.alpha_params import CRITICAL_KEYS

        keys = CRITICAL_KEYS if rebuild == "alpha3d" else None
        c = type(c)(c.kind, c.points, [type(lv)(lv.level, lv.node_ids, lv.simplices, lv.is_boundary, lv.loops,
                                                {"alpha": lv.info["alpha"] if keys is None else
                                                 {k: v for k, v in lv.info["alpha"].items() if k in keys}})
                                       for lv in c.levels], c.frame)
    if opts.get("metadata") == "lean":  # 2D: the provenance record only, as meta
        assert g.params == {} and g.meta == {"encoder": "hdmesh 0.1.0"}
        c = type(c)(c.kind, c.points, [type(lv)(lv.level, lv.node_ids, lv.simplices, lv.is_boundary, lv.loops, {})
                                       for lv in c.levels], c.frame, {}, {"encoder": "hdmesh 0.1.0"})
    assert_same_hierarchy(g, c)


def test_golden_files_are_small_and_listed():
    files = sorted(p.name for p in GOLDEN.glob("*.hdm"))
    assert files == sorted(f"{n}.hdm" for n in list(CASES) + list(LEGACY))
    for p in GOLDEN.glob("*.hdm"):
        assert p.stat().st_size < 4096
        info = read_info(p.read_bytes())
        assert info["complete"] and info["version"] == ("1." + p.stem[-1] if p.stem[-4:-1] == "-1." else "1.0")
    assert read_info((GOLDEN / "hole2d.hdm").read_bytes())["sections"] == {"MOTN": 20, "XTRA": 31}


def test_golden_streams_cover_every_coder():
    from hdmesh.codec.format import parse_stream

    modes = {p[0] for n in CASES for p in parse_stream((GOLDEN / f"{n}.hdm").read_bytes()).layers}
    assert modes == {0, 1, 2, 3, 4, 5, 6}


def test_golden_level_counts():
    """Readable numbers guarding the synthetic inputs themselves (a change here is not the codec's)."""
    got = {n: [lv.n_nodes for lv in CASES[n][0]().levels] for n in sorted(CASES)}
    assert all(np.all(np.diff(v) < 0) for v in got.values())
    assert got == {n: [r["nodes"] for r in read_info((GOLDEN / f"{n}.hdm").read_bytes())["layers"]]
                   for n in sorted(CASES)}
