"""hdmesh encode / decode / info: outputs, atomic writes, truncated and damaged streams."""

import json
import os
import sys

import numpy as np
import pytest

from hdmesh.cli import main
from hdmesh.codec import canonical_hierarchy, decode, encode
from hdmesh.mesh import load

from ._codec_synth import synthetic_2d
from ._cli import run_cli


@pytest.fixture(scope="module")
def npz(tmp_path_factory):
    d = tmp_path_factory.mktemp("h")
    synthetic_2d(31, size=40, n_interior=50, n_levels=3).save(d / "hierarchy.npz")
    return d


def test_encode_decode_info(npz, tmp_path, capsys):
    hdm = tmp_path / "a.hdm"
    rc, out, _ = run_cli(capsys, "encode", npz, "-o", hdm)
    assert rc == 0 and "3 levels" in out and hdm.is_file()
    assert [p.name for p in tmp_path.iterdir()] == ["a.hdm"]  # no temporary left behind
    rc2, _, _ = run_cli(capsys, "encode", npz / "hierarchy.npz", "-o", tmp_path / "b.hdm")
    assert rc2 == 0 and (tmp_path / "b.hdm").read_bytes() == hdm.read_bytes()

    rc, out, _ = run_cli(capsys, "info", hdm)
    assert rc == 0 and "bits/new node" in out and "total:" in out
    rc, out, _ = run_cli(capsys, "info", hdm, "--json")
    info = json.loads(out)
    assert rc == 0 and info["n_levels"] == 3 and info["total_bytes"] == hdm.stat().st_size

    rc, out, _ = run_cli(capsys, "decode", hdm, "-o", tmp_path / "d")
    assert rc == 0
    names = sorted(os.listdir(tmp_path / "d"))
    assert names == [".hdmesh-manifest.json", "hierarchy.npz", "level_00.vtu", "level_01.vtu", "level_02.vtu",
                     "levels.pvd", "summary.json"]
    summary = json.loads((tmp_path / "d" / "summary.json").read_text())
    assert summary["stream"]["complete"] and summary["stream"]["levels_decoded"] == 3
    assert [r["nodes"] for r in summary["levels"]] == [lv.n_nodes for lv in load(npz).levels]
    g = load(tmp_path / "d")
    c = canonical_hierarchy(load(npz))
    assert np.array_equal(g.points, c.points)
    assert all(np.array_equal(a.simplices, b.simplices) for a, b in zip(g.levels, c.levels))

    rc, _, _ = run_cli(capsys, "decode", hdm, "-o", tmp_path / "k", "--levels", "2")
    assert rc == 0 and sorted(os.listdir(tmp_path / "k")) == [".hdmesh-manifest.json", "hierarchy.npz", "level_01.vtu",
                                                              "level_02.vtu", "levels.pvd", "summary.json"]
    import meshio

    m = meshio.read(tmp_path / "k" / "level_02.vtu")
    assert len(m.points) == c.levels[2].n_nodes


def test_truncated_stream_needs_partial(npz, tmp_path, capsys):
    data = encode(load(npz))
    cut = tmp_path / "cut.hdm"
    cut.write_bytes(data[:len(data) - 30])
    rc, _, err = run_cli(capsys, "decode", cut, "-o", tmp_path / "x")
    assert rc == 1 and "truncated" in err and "level(s) could be rebuilt" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "x").exists()
    rc, out, err = run_cli(capsys, "decode", cut, "-o", tmp_path / "x", "--partial", "--json")
    assert rc == 0 and "rebuilt 2 of 3 levels" in err
    assert json.loads(out)["stream"]["levels_decoded"] == 2
    assert sorted(os.listdir(tmp_path / "x")) == [".hdmesh-manifest.json", "hierarchy.npz", "level_01.vtu",
                                                  "level_02.vtu", "levels.pvd", "summary.json"]
    rc, out, _ = run_cli(capsys, "info", cut)
    assert rc == 1 and "INCOMPLETE" in out
    # so short that not even the base layer is whole: an error even with --partial
    cut.write_bytes(data[:40])
    rc, _, err = run_cli(capsys, "decode", cut, "-o", tmp_path / "y", "--partial")
    assert rc == 1 and not (tmp_path / "y").exists()


@pytest.mark.parametrize("damage", ["missing", "magic", "flip", "garbage", "empty", "levels"])
def test_bad_inputs(npz, tmp_path, capsys, damage):
    data = bytearray(encode(load(npz)))
    f = tmp_path / "bad.hdm"
    extra = []
    if damage == "magic":
        data[0:4] = b"GIF8"
    elif damage == "flip":
        data[len(data) // 2] ^= 0x10
    elif damage == "garbage":
        data += b"\x00junk"
    elif damage == "empty":
        data = b""
    elif damage == "levels":
        extra = ["--levels", "0"]
    if damage != "missing":
        f.write_bytes(bytes(data))
    rc, out, err = run_cli(capsys, "decode", f, "-o", tmp_path / "out", *extra)
    assert rc == (2 if damage == "levels" else 1) and err.startswith("hdmesh: error: ")  # --levels 0: usage and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()
    want = {"missing": "no such file", "magic": "bad magic", "flip": "damaged", "garbage": "trailing garbage",
            "empty": "truncated", "levels": "--levels"}[damage]
    assert want in err
    if damage != "levels":
        rc, _, err = run_cli(capsys, "info", f)
        assert rc == 1 and want in err


def test_encode_bad_input_leaves_nothing(tmp_path, capsys):
    rc, _, err = run_cli(capsys, "encode", tmp_path / "nothing", "-o", tmp_path / "a.hdm")
    assert rc == 1 and "hdmesh: error:" in err and not (tmp_path / "a.hdm").exists()
    assert os.listdir(tmp_path) == []


def test_motion_section_absent_module_and_unknown_sections(npz, tmp_path, capsys, monkeypatch):
    h = load(npz)
    f = tmp_path / "m.hdm"
    f.write_bytes(encode(h, extra_sections=[(b"MOTN", b"xx"), (b"ABCD", b"?")]))
    monkeypatch.setitem(sys.modules, "hdmesh.video.motion_codec", None)  # import fails
    rc, _, err = run_cli(capsys, "decode", f, "-o", tmp_path / "d")
    assert rc == 0 and "MOTN section skipped" in err and "ABCD" in err
    summary = json.loads((tmp_path / "d" / "summary.json").read_text())
    assert "frames" not in summary and summary["stream"]["sections"] == {"MOTN": 14, "ABCD": 13}
    rc, out, _ = run_cli(capsys, "info", f)
    assert "section MOTN: 14 bytes" in out


def test_no_metadata_option(npz, tmp_path, capsys):
    rc, _, _ = run_cli(capsys, "encode", npz, "-o", tmp_path / "a.hdm", "--no-metadata")
    full = encode(load(npz))
    assert rc == 0 and (tmp_path / "a.hdm").stat().st_size < len(full)
    g = decode((tmp_path / "a.hdm").read_bytes())
    assert g.meta == {} and g.params == {}


def test_help_has_examples(capsys):
    for cmd in ("encode", "decode", "info"):
        with pytest.raises(SystemExit):
            main([cmd, "--help"])
        assert "examples:" in capsys.readouterr().out


def test_cli_default_stream_is_lean_with_provenance(npz, tmp_path, capsys):
    """The command line's default carries what rebuilding needs and a provenance record; --metadata full
    carries everything, --no-metadata nothing more."""
    import hdmesh
    from hdmesh._version import __version__

    sizes = {}
    for name, extra in (("lean", []), ("full", ["--metadata", "full"]), ("none", ["--no-metadata"])):
        rc, _, err = run_cli(capsys, "encode", npz, "-o", tmp_path / f"{name}.hdm", *extra)
        assert rc == 0, err
        sizes[name] = (tmp_path / f"{name}.hdm").stat().st_size
    assert sizes["none"] < sizes["lean"] < sizes["full"]
    lean = hdmesh.decode(tmp_path / "lean.hdm")
    assert lean.meta == {"encoder": f"hdmesh {__version__}"} and lean.params == {}
    full = hdmesh.decode(tmp_path / "full.hdm")
    assert full.params and np.array_equal(full.points, lean.points)  # same geometry, same canonical ids
    assert all(np.array_equal(a.simplices, b.simplices) and np.array_equal(a.node_ids, b.node_ids)
               for a, b in zip(full.levels, lean.levels))
    with pytest.raises(hdmesh.InputError, match="metadata must be"):
        hdmesh.encode(hdmesh.load(npz), metadata="some")
