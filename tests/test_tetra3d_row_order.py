"""The same 3D point set in any row order gives the same hierarchy: the same levels as point sets, the
same summary.json and the same stream bytes (ties and sums follow the quantized coordinates, never the
input's row numbers)."""

from __future__ import annotations

import numpy as np
import pytest

import hdmesh
from hdmesh.cli import main
from hdmesh.tetra3d import mesh3d


def _level_sets(h):
    return [(frozenset(map(tuple, h.points[lv.node_ids].tolist())),
             frozenset(frozenset(map(tuple, h.points[s].tolist())) for s in lv.simplices),
             frozenset(map(tuple, h.points[lv.node_ids[lv.is_boundary]].tolist())))
            for lv in h.levels]


def _ball(n, seed):
    rng = np.random.default_rng(seed)
    p = rng.normal(size=(n, 3))
    return p / np.linalg.norm(p, axis=1, keepdims=True) * rng.random((n, 1)) ** 0.5


CASES = {
    "uniform": lambda: np.random.default_rng(5).random((900, 3)),
    "ball": lambda: _ball(800, 3),
    "grid": lambda: np.array([[x, y, z] for x in range(6) for y in range(6) for z in range(6)], float),
}


@pytest.mark.parametrize("alpha", ["global", "local", "density"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_permuted_rows_give_the_same_levels_and_stream(case, alpha):
    p = CASES[case]()
    h = mesh3d(p, levels=4, alpha=alpha)
    ref_sets, ref_stream = _level_sets(h), hdmesh.encode(h)
    rng = np.random.default_rng(11)
    for _ in range(3):
        perm = rng.permutation(len(p))
        g = mesh3d(p[perm], levels=4, alpha=alpha)
        assert [lv.info for lv in g.levels] == [lv.info for lv in h.levels]
        assert _level_sets(g) == ref_sets
        assert hdmesh.encode(g) == ref_stream
        # node ids stay the input's rows: level 0 holds every row, in ascending order
        assert np.array_equal(g.levels[0].node_ids, np.arange(len(p)))


def test_ties_in_removal_follow_coordinates_not_rows():
    """A grid removes among equal costs by position: reversing the rows changes nothing."""
    p = CASES["grid"]()
    a = mesh3d(p, levels=3)
    b = mesh3d(p[::-1].copy(), levels=3)
    assert _level_sets(a) == _level_sets(b)


def _write_xyz(path, p):
    np.savetxt(path, p, fmt="%.9f")


def _cli_outputs(tmp_path, name, src):
    out = tmp_path / name
    assert main(["mesh3d", str(src), "-o", str(out), "--levels", "3"]) == 0
    assert main(["encode", str(out), "-o", str(tmp_path / f"{name}.hdm")]) == 0
    summary = (out / "summary.json").read_text()
    return summary, (tmp_path / f"{name}.hdm").read_bytes()


def test_cli_summary_and_stream_byte_identical_for_permuted_rows(tmp_path, capsys):
    p = _ball(600, 9)
    for name, rows in (("a", p), ("b", p[np.random.default_rng(1).permutation(len(p))])):
        (tmp_path / name).mkdir()
        _write_xyz(tmp_path / name / "points.xyz", rows)
    sa, ha = _cli_outputs(tmp_path, "out_a", tmp_path / "a" / "points.xyz")
    sb, hb = _cli_outputs(tmp_path, "out_b", tmp_path / "b" / "points.xyz")
    capsys.readouterr()
    assert sa.replace(str(tmp_path / "a"), "IN") == sb.replace(str(tmp_path / "b"), "IN")
    assert ha == hb


@pytest.mark.shared_data
@pytest.mark.parametrize("model", ["point_clouds/cat.off", "point_clouds/bunny-1000.off"])
def test_real_models_in_any_row_order(shared_data, model):
    from hdmesh.io.models import read_points

    p = read_points(shared_data / "3d" / model)
    h = mesh3d(p, levels=4)
    perm = np.random.default_rng(2).permutation(len(p))
    g = mesh3d(p[perm], levels=4)
    assert _level_sets(g) == _level_sets(h)
    assert hdmesh.encode(g) == hdmesh.encode(h)
