"""``hdmesh mesh3d``: outputs, summary consistency, byte-identical reruns, bad inputs."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hdmesh.cli import main
from hdmesh.mesh import load


def _xyz(path, pts):
    path.write_text("\n".join(" ".join(repr(float(v)) for v in p) for p in pts) + "\n")
    return path


@pytest.fixture(scope="module")
def cat_run(shared_data, tmp_path_factory):
    out = tmp_path_factory.mktemp("cat") / "out"
    cat = shared_data / "3d" / "point_clouds" / "cat.off"
    rc = main(["mesh3d", str(cat), "-o", str(out), "--alpha", "local", "--levels", "3"])
    assert rc == 0
    return cat, out


@pytest.mark.shared_data
def test_outputs_and_summary_match_hierarchy(cat_run):
    import meshio

    _, out = cat_run
    names = sorted(p.name for p in out.iterdir())
    assert names == [".hdmesh-manifest.json", "alpha_global_vs_local.png", "hierarchy.npz", "level_00.png",
                     "level_00.vtu", "level_01.png", "level_01.vtu", "level_02.png", "level_02.vtu", "levels.png",
                     "levels.pvd", "summary.json"]
    summary = json.loads((out / "summary.json").read_text())
    h = load(out)
    assert len(summary["levels"]) == h.n_levels == 3
    for row, lv in zip(summary["levels"], h.levels):
        assert row["nodes"] == lv.n_nodes and row["boundary_nodes"] == lv.n_boundary
        assert row["tetrahedra"] == len(lv.simplices) and row["components"] == lv.info["components"]
        assert isinstance(row["alpha"], list) and row["alpha_mode"] == "local"
        assert row["volume_test"] == pytest.approx(lv.info["volume_test"])
        if row["level"] >= 1:
            prev = summary["levels"][row["level"] - 1]
            assert prev["nodes"] - row["nodes"] == row["removed_boundary"] + row["removed_interior"]
            assert row["dmax"] > 0
        m = meshio.read(out / f"level_{lv.level:02d}.vtu")
        assert len(m.points) == lv.n_nodes and len(m.cells_dict["tetra"]) == len(lv.simplices)
        np.testing.assert_array_equal(m.point_data["node_id"], lv.node_ids)
        np.testing.assert_array_equal(m.point_data["is_boundary"].astype(bool), lv.is_boundary)
    comp = summary["alpha_comparison"]
    assert comp["local"]["components"] <= comp["global"]["components"]


@pytest.mark.shared_data
def test_byte_identical_rerun(cat_run, tmp_path, capsys):
    cat, out = cat_run
    again = tmp_path / "again"
    assert main(["mesh3d", str(cat), "-o", str(again), "--alpha", "local", "--levels", "3"]) == 0
    for p in out.iterdir():
        assert (again / p.name).read_bytes() == p.read_bytes(), p.name
    text = capsys.readouterr().out
    assert "B.V." in text and "Volume" in text and "components: global alpha" in text


def test_json_output_and_help(tmp_path, capsys):
    rng = np.random.default_rng(0)
    src = _xyz(tmp_path / "p.xyz", rng.random((80, 3)))
    assert main(["mesh3d", str(src), "-o", str(tmp_path / "o"), "--json", "--no-pictures", "--levels", "2",
                 "--dmax", "0.01,0.02"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["levels"][1]["dmax"] == pytest.approx(0.01)
    assert set(doc["alpha_comparison"]) == {"global", "local"}
    assert not any(p.suffix == ".png" for p in (tmp_path / "o").iterdir())
    with pytest.raises(SystemExit):
        main(["mesh3d", "--help"])
    assert "examples:" in capsys.readouterr().out


def test_duplicates_are_reported(tmp_path, capsys):
    rng = np.random.default_rng(1)
    x = rng.random((40, 3))
    src = _xyz(tmp_path / "d.xyz", np.vstack([x, x[:3]]))
    assert main(["mesh3d", str(src), "-o", str(tmp_path / "o"), "--no-pictures", "--levels", "1"]) == 0
    assert "merged 3 input points" in capsys.readouterr().err


def _bad_cases(tmp_path):
    rng = np.random.default_rng(2)
    x = rng.random((40, 3))
    cases = {
        "unknown format": ((tmp_path / "a.foo"), "unknown format", []),
        "missing": (tmp_path / "missing.off", "no such file", []),
        "three points": (_xyz(tmp_path / "three.xyz", x[:3]), "at least 4 points", []),
        "coplanar": (_xyz(tmp_path / "flat.xyz", np.column_stack([x[:, :2], np.zeros(40)])), "coplanar", []),
        "nan": (_xyz(tmp_path / "nan.xyz", np.vstack([x, [[np.nan, 0, 0]]])), "row 40", []),
        "duplicates": (_xyz(tmp_path / "dup.xyz", np.vstack([x, x[:1]])), "coincide", ["--on-duplicates", "error"]),
        "tiny alpha": (_xyz(tmp_path / "ok.xyz", x), "keeps no tetrahedron", ["--alpha", "1e-9"]),
        "bad alpha": (_xyz(tmp_path / "ok2.xyz", x), "alpha", ["--alpha-min", "-3", "--alpha", "local"]),
    }
    (tmp_path / "a.foo").write_text("1 2 3\n")
    raw = tmp_path / "vol.raw"
    np.zeros(1000, np.uint8).tofile(raw)
    cases["shape mismatch"] = (raw, "1000 bytes, but shape 10x10x11", ["--shape", "10x10x11"])
    garbage = tmp_path / "broken.ply"
    garbage.write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 5\n\x00\x01")
    cases["unreadable"] = (garbage, "broken.ply", [])
    return cases


@pytest.mark.parametrize("case", ["unknown format", "missing", "three points", "coplanar", "nan", "duplicates",
                                  "tiny alpha", "bad alpha", "shape mismatch", "unreadable"])
def test_bad_inputs_one_line_error_nothing_written(tmp_path, capsys, case):
    src, match, extra = _bad_cases(tmp_path)[case]
    out = tmp_path / "result"
    rc = main(["mesh3d", str(src), "-o", str(out), *extra])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == (2 if case == "bad alpha" else 1), (rc, err)  # a negative --alpha-min is usage; the rest data
    assert len(err) == 1 and err[0].startswith("hdmesh: error:") and match in err[0], err
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".result")]
