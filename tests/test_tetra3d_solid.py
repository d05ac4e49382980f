"""The solid of a surface with faces or of a volume (issue 9, items 1-2), on small generated solids."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hdmesh.errors import DegenerateInputError, InputError, ReadError
from hdmesh.mesh import load
from hdmesh.tetra3d import mesh3d
from hdmesh.tetra3d.winding import exact_winding_numbers, winding_numbers
from tests._cli import DATA, assert_one_line_error, run_cli
from tests._solids import check_levels, cube, icosphere, polyhedron_volume, write_off


@pytest.fixture(scope="module")
def sphere_off(tmp_path_factory):
    v, f = icosphere(3)
    return write_off(tmp_path_factory.mktemp("s") / "sphere.off", v, f), v, f


def _inside_exact(h, v, f):
    """The exact winding number of the quantized surface at the centroid of every level's tetrahedra."""
    q = np.rint((v - h.frame.origin) / h.frame.scale)
    out = []
    for lv in h.levels:
        cen = h.points[lv.simplices].astype(float).mean(axis=1)
        out.append(exact_winding_numbers(q, f, cen))
    return out


def test_sphere_solid_levels(sphere_off):
    path, v, f = sphere_off
    h = mesh3d(path, levels=4)
    o = h.meta["object"]
    assert o["kind"] == "surface" and o["shells"] == 1 and o["interior_nodes"] > 0
    assert o["volume"] == pytest.approx(polyhedron_volume(v, f), rel=1e-3)
    # the polyhedron's Delaunay tets inside it fill it to within 3 %
    check_levels(h, pieces=1, volume=o["volume"], rel_tol=0.03)
    for w in _inside_exact(h, v, f):
        assert (w >= 0.5 - 1e-9).all()
    assert h.levels[0].n_nodes > len(v)            # interior lattice nodes were added
    assert h.levels[-1].n_nodes < h.levels[0].n_nodes


def test_two_shells_give_at_most_two_pieces(tmp_path):
    v1, f1 = icosphere(2)
    v2, f2 = icosphere(2, 0.7, (3.0, 0.0, 0.0))
    path = write_off(tmp_path / "two.off", np.concatenate([v1, v2]), np.concatenate([f1, f2 + len(v1)]))
    h = mesh3d(path, levels=3)
    assert h.meta["object"]["shells"] == 2
    check_levels(h, pieces=2, volume=h.meta["object"]["volume"], rel_tol=0.05)
    assert h.levels[0].info["components"] == 2


def test_inward_faces_and_a_cavity(tmp_path):
    # the outer sphere's faces reversed (a file facing in), and an inner sphere: a hollow ball
    v1, f1 = icosphere(3, 1.0)
    v2, f2 = icosphere(2, 0.5)
    path = write_off(tmp_path / "hollow.off", np.concatenate([v1, v2]),
                     np.concatenate([f1[:, ::-1], f2 + len(v1)]))
    h = mesh3d(path, levels=2)
    o = h.meta["object"]
    assert o["shells"] == 2 and o["flipped_shells"] == 2
    want = polyhedron_volume(v1, f1) - polyhedron_volume(v2, f2)
    assert o["volume"] == pytest.approx(want, rel=1e-3)
    check_levels(h, pieces=2, volume=want, rel_tol=0.05)
    lv = h.levels[0]
    cen = h.frame.to_world(h.points[lv.simplices].astype(float).mean(axis=1).round())
    assert (np.linalg.norm(cen, axis=1) > 0.45).all()     # nothing kept in the cavity


def test_faces_facing_both_ways_give_the_same_solid(tmp_path, sphere_off):
    # a file whose triangles face in and out at random (a convex hull's facets, a stitched soup): each
    # patch is turned to agree with its first face, then the shell outward, so the solid is the same
    path, v, f = sphere_off
    want = mesh3d(path, levels=3)
    flip = np.random.default_rng(4).random(len(f)) < 0.5
    g = f.copy()
    g[flip] = g[flip][:, ::-1]
    h = mesh3d(write_off(tmp_path / "mixed.off", v, g), levels=3)
    assert h.meta["object"]["turned_faces"] in (int(flip.sum()), int((~flip).sum()))
    assert [lv.n_nodes for lv in h.levels] == [lv.n_nodes for lv in want.levels]
    assert all(np.array_equal(a.simplices, b.simplices) for a, b in zip(h.levels, want.levels))
    check_levels(h, pieces=1, volume=want.meta["object"]["volume"], rel_tol=0.03)


def test_open_surface_still_meshes_the_solid(tmp_path):
    # a sphere with 6 faces missing: the winding number still says inside (Jacobson et al.'s point)
    v, f = icosphere(3)
    path = write_off(tmp_path / "open.off", v, f[6:])
    h = mesh3d(path, levels=2)
    check_levels(h, pieces=1, volume=polyhedron_volume(v, f), rel_tol=0.05)


def test_permuted_rows_and_faces_same_summary(tmp_path, capsys, sphere_off):
    _, v, f = sphere_off
    rng = np.random.default_rng(5)
    perm = rng.permutation(len(v))
    inv = np.empty_like(perm)
    inv[perm] = np.arange(len(v))
    f2 = inv[f][rng.permutation(len(f))]
    f2 = np.roll(f2, 1, axis=1)          # another corner first, same orientation
    a = write_off((tmp_path / "a").mkdir() or tmp_path / "a" / "m.off", v, f)
    b = write_off((tmp_path / "b").mkdir() or tmp_path / "b" / "m.off", v[perm], f2)
    outs = []
    for src in (a, b):
        out = src.parent / "out"
        rc, text, err = run_cli(capsys, "mesh3d", src, "-o", out, "--no-pictures", "--levels", "3")
        assert rc == 0, err
        assert "object: surface of 1280 faces, 1 shell(s)" in text and " iso " in text.splitlines()[1]
        outs.append(out)
    sa, sb = ((o / "summary.json").read_bytes() for o in outs)
    assert sa == sb
    summary = json.loads(sa)
    assert "keep" not in json.dumps(summary)        # never the flags in summary.json
    assert "alpha_comparison" not in summary and summary["meta"]["object"]["kind"] == "surface"
    row = summary["levels"][0]
    assert row["alpha_mode"] == "mask" and row["isolated_nodes"] == 0 and row["mask"]["kept"] == row["tetrahedra"]
    ha, hb = load(outs[0]), load(outs[1])
    assert ha == hb
    from hdmesh import decode, encode
    from hdmesh.tetra3d import level_simplices

    stream = encode(ha)
    assert stream == encode(hb)                      # the same stream bytes in any row and face order
    d = decode(stream)
    for la, lb in zip(ha.levels, d.levels):         # the decoder rebuilds every solid level exactly
        cells_a = {frozenset(map(tuple, c)) for c in ha.points[la.simplices].tolist()}
        cells_b = {frozenset(map(tuple, c)) for c in d.points[lb.simplices].tolist()}
        assert cells_a == cells_b
        assert np.array_equal(level_simplices(d.points, lb.node_ids, lb.info), lb.simplices)
    for lv in ha.levels:                            # the npz brings the masks back
        assert lv.info["alpha"]["keep"].dtype == bool


def test_npz_round_trip_keeps_masks(tmp_path, sphere_off):
    from hdmesh.tetra3d import level_simplices

    h = mesh3d(sphere_off[0], levels=2)
    h.save(tmp_path / "h.npz")
    g = load(tmp_path / "h.npz")
    assert g == h
    for lv in g.levels:
        assert np.array_equal(level_simplices(g.points, lv.node_ids, lv.info), lv.simplices)


def test_points_only_keeps_the_alpha_complex(sphere_off):
    # points on one sphere: every Delaunay tet has circumradius ~ 1, so the hull (alpha 0) shows the mode
    h = mesh3d(sphere_off[0], levels=1, solid=False, alpha=0)
    assert h.levels[0].info["alpha"]["mode"] == "hull" and "object" not in h.meta
    assert h.levels[0].n_nodes == len(sphere_off[1])


def _ball_volume(shape=(30, 34, 38), balls=(((18.5, 16.5, 14.5), 11.0),)):
    z, y, x = np.mgrid[:shape[0], :shape[1], :shape[2]].astype(float)
    vol = np.zeros(shape, np.uint8)
    for (cx, cy, cz), r in balls:
        vol[(x - cx) ** 2 + (y - cy) ** 2 + (z - cz) ** 2 < r * r] = 200
    return vol


@pytest.mark.parametrize("balls", [(((18.5, 16.5, 14.5), 11.0),),
                                   (((10.5, 16.5, 14.5), 7.0), ((28.5, 16.5, 14.5), 6.0))])
def test_volume_iso_solid(balls):
    from scipy import ndimage

    vol = _ball_volume(balls=balls)
    h = mesh3d(vol, levels=3, volume_target=600)
    o = h.meta["object"]
    assert o["pieces"] == ndimage.label(vol > o["iso"])[1] == len(balls)
    assert o["voxels"] == int((vol > o["iso"]).sum())
    # nodes sit at the centres of the object's boundary voxels: about half a voxel of shell is missing
    check_levels(h, pieces=len(balls), volume=o["volume"], rel_tol=0.12)
    assert h.levels[0].info["components"] == len(balls)
    lv = h.levels[0]
    assert h.meta["source"]["volume"]["lattice_nodes"] > 0


# ------------------------------------------------------------------ the winding number
CUBE_V, CUBE_F = cube()
TET_V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
TET_F = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
coord = st.floats(-1.0, 2.0, allow_nan=False)


def _cube_distance(p):
    inside = np.all((p > 0) & (p < 1), axis=1)
    d_in = np.min(np.concatenate([p, 1 - p], axis=1), axis=1)
    d_out = np.linalg.norm(np.clip(p, 0, 1) - p, axis=1)
    return inside, np.where(inside, d_in, d_out)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(coord, coord, coord), min_size=1, max_size=30))
def test_winding_number_of_a_cube(pts):
    p = np.array(pts, float)
    inside, dist = _cube_distance(p)
    far = dist > 1e-3
    want = inside.astype(float)
    # the exact sum to rounding; the fast one (libigl's Barnes-Hut far field) to its ~1e-3 error
    for w, tol in ((exact_winding_numbers(CUBE_V, CUBE_F, p), 1e-6), (winding_numbers(CUBE_V, CUBE_F, p), 2e-2)):
        assert np.allclose(w[far], want[far], atol=tol)
        assert np.array_equal((w >= 0.5)[far], inside[far])


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(coord, coord, coord), min_size=1, max_size=30))
def test_winding_number_of_a_tetrahedron(pts):
    p = np.array(pts, float)
    s = p.sum(axis=1)
    inside = (p > 0).all(axis=1) & (s < 1)
    margin = np.minimum(np.abs(p).min(axis=1), np.abs(1 - s) / np.sqrt(3))
    far = margin > 1e-3
    w = exact_winding_numbers(TET_V, TET_F, p)
    assert np.allclose(w[far], inside[far].astype(float), atol=1e-6)
    wr = exact_winding_numbers(TET_V, TET_F[:, ::-1], p)      # reversed faces: -1 inside
    assert np.allclose(wr[far], -inside[far].astype(float), atol=1e-6)


# ------------------------------------------------------------------ bad input
def test_bad_faces_one_line_errors(tmp_path, capsys):
    v, f = cube()
    cases = {
        "missing.off": ("OFF\n8 1 0\n" + "\n".join(" ".join(map(str, r)) for r in v) + "\n3 0 1 9\n",
                        "face 0 names vertex 9, but the file has 8 vertices"),
        "nan.off": ("OFF\n8 1 0\n" + "\n".join(" ".join(map(str, r)) for r in v) + "\n3 0 1 nan\n",
                    "not an integer"),
        "missing.obj": ("".join(f"v {x} {y} {z}\n" for x, y, z in v) + "f 1 2 3\nf 1 2 12\n",
                        "face 1 names vertex 11, but the file has 8 vertices"),
        # the one-parse fast paths fall back to the line reader, whose messages name the line
        "token.off": ("OFF\n8 2 0\n" + "\n".join(" ".join(map(str, r)) for r in v) + "\n3 0 1 2\n3 0 1 x\n",
                      "face 1 has a vertex index 'x' that is not a number"),
        "forged.off": ("OFF\n8 99999999999 0\n" + "\n".join(" ".join(map(str, r)) for r in v) + "\n3 0 1 2\n",
                       "header says 99999999999 faces, file ends after 1"),
        "short.off": ("OFF\n8 1 0\n0 0 0\n1 0\n" + "\n".join(" ".join(map(str, r)) for r in v[2:]) + " 5\n3 0 1 2\n",
                      "vertex 1 has 2 coordinates"),
        "slash.obj": ("".join(f"v {x} {y} {z}\n" for x, y, z in v) + "f 1/1 2/1 3/1\nf 1/1 2/1 q/1\n",
                      "face 1 has a vertex index 'q' that is not a number"),
    }
    for name, (text, want) in cases.items():
        p = tmp_path / name
        p.write_text(text)
        with pytest.raises(ReadError, match=want.replace("(", r"\(")):
            mesh3d(p)
        rc, _, err = run_cli(capsys, "mesh3d", p, "-o", tmp_path / "o", "--no-pictures")
        assert_one_line_error(rc, err, want, code=DATA)  # a bad model file
        assert not (tmp_path / "o").exists()
    p = tmp_path / "nofaces.off"
    p.write_text("OFF\n8 0 0\n" + "\n".join(" ".join(map(str, r)) for r in v) + "\n")
    with pytest.raises(InputError, match="needs a surface with faces"):
        mesh3d(p, solid=True)
    rc, _, err = run_cli(capsys, "mesh3d", p, "-o", tmp_path / "o", "--no-pictures", "--solid")
    assert_one_line_error(rc, err, "0 faces", code=DATA)  # --solid on a file without faces: the data
    assert mesh3d(p, levels=1).levels[0].info["alpha"]["mode"] == "global"   # no faces: a point set


def test_volume_with_nothing_above_iso():
    with pytest.raises(DegenerateInputError, match="no voxel is above the iso value 300"):
        mesh3d(_ball_volume(), iso=300)


@pytest.mark.parametrize("ext", [".ply", ".stl", ".obj"])
def test_faces_from_ply_stl_obj(tmp_path, ext, sphere_off):
    import meshio

    _, v, f = sphere_off
    path = tmp_path / f"sphere{ext}"
    if ext == ".obj":
        path.write_text("".join(f"v {x!r} {y!r} {z!r}\n" for x, y, z in v.tolist())
                        + "".join(f"f {a + 1}/1 {b + 1}/1 {c + 1}/1\n" for a, b, c in f.tolist()))
    else:
        meshio.write(path, meshio.Mesh(v, [("triangle", f)]), binary=True)
    h = mesh3d(path, levels=2)
    assert h.meta["source"]["kind"] == "surface"
    check_levels(h, pieces=1, volume=polyhedron_volume(v, f), rel_tol=0.03)


def test_without_libigl_the_exact_sum_gives_the_same_levels(monkeypatch, sphere_off):
    pytest.importorskip("igl")
    h = mesh3d(sphere_off[0], levels=3)
    monkeypatch.setitem(__import__("sys").modules, "igl", None)   # import igl now raises ImportError
    g = mesh3d(sphere_off[0], levels=3)
    assert g.meta["object"]["winding"] == "numba-exact" and "pip install libigl" in g.meta["object"]["hint"]
    assert [lv.info["volume"] for lv in g.levels] == [lv.info["volume"] for lv in h.levels]
    assert all(a == b for a, b in zip(g.levels, h.levels))
