"""The paper's percentage control (``--remove``) and the node layers (Figs. 1(a), 2(a))."""

from __future__ import annotations

import numpy as np
import pytest

from hdmesh import OptionError
from hdmesh.cli import main
from hdmesh.image2d.hierarchy import mesh2d, removal_target
from hdmesh.mesh import coarsest_levels, load

from ._images import texture


def _vop(seed=0):
    img = texture(90, 110, seed)
    yy, xx = np.mgrid[0:90, 0:110]
    mask = ((xx - 55) / 48.0) ** 2 + ((yy - 45) / 38.0) ** 2 <= 1
    mask[38:52, 48:62] = False  # a hole
    return img, mask


def _degree(lv, v):
    return len({int(u) for t in lv.simplices if v in t for u in t if u != v})


@pytest.mark.parametrize("fraction", [0.1, 0.15, 0.3])
def test_each_step_removes_the_fraction_within_the_rules(fraction):
    img, mask = _vop()
    h = mesh2d(img, mask=mask, nodes=200, levels=6, remove=fraction)
    assert h.n_levels >= 3
    for prev, lv in zip(h.levels, h.levels[1:]):
        removed = np.setdiff1d(prev.node_ids, lv.node_ids)
        target = removal_target(prev.n_nodes, fraction)
        nb, ni = lv.info["removed_boundary"], lv.info["removed_interior"]
        assert nb + ni == len(removed)
        if nb + ni < target:
            # short only where the rules leave no candidate: every interior node still there is marked
            # (a neighbour of a removed node) or has degree above 6
            gone = set(removed.tolist())
            nbrs = {int(u) for t in prev.simplices for u in t if gone & set(t.tolist())} - gone
            interior_left = set(lv.node_ids[~lv.is_boundary].tolist())
            assert all(v in nbrs or _degree(prev, v) > 6 for v in interior_left)
        else:
            assert nb + ni == target or (ni == 0 and nb >= target)


def test_interior_removals_are_the_cheapest_unmarked():
    """With a cap, the interior nodes removed are a prefix of the cost order among the eligible ones."""
    img, mask = _vop(3)
    a = mesh2d(img, mask=mask, nodes=180, levels=2)
    b = mesh2d(img, mask=mask, nodes=180, levels=2, remove=0.05)
    ra = np.setdiff1d(a.levels[0].node_ids, a.levels[1].node_ids)
    rb = np.setdiff1d(b.levels[0].node_ids, b.levels[1].node_ids)
    assert set(rb.tolist()) <= set(ra.tolist())  # same greedy order, stopped earlier
    assert len(rb) == max(removal_target(b.levels[0].n_nodes, 0.05), b.levels[1].info["removed_boundary"])
    assert len(rb) < len(ra)


def test_per_step_fractions_and_bad_values():
    img, mask = _vop(1)
    h = mesh2d(img, mask=mask, nodes=150, levels=3, remove=[0.1, 0.2])
    n = [lv.n_nodes for lv in h.levels]
    assert n[0] - n[1] <= removal_target(n[0], 0.1) + h.levels[1].info["removed_boundary"]
    for bad in (0, 1, 1.5, -0.1, "x", [0.1, 2]):
        with pytest.raises(OptionError):
            mesh2d(img, mask=mask, nodes=80, remove=bad)
    with pytest.raises(OptionError, match="levels need"):
        mesh2d(img, mask=mask, nodes=80, levels=4, remove=[0.1, 0.2])


def test_cli_remove_and_layer_map(tmp_path, capsys):
    from PIL import Image

    img, mask = _vop(2)
    Image.fromarray(img).save(tmp_path / "f.png")
    Image.fromarray(mask.astype(np.uint8) * 255).save(tmp_path / "m.png")
    assert main(["mesh2d", str(tmp_path / "f.png"), "--mask", str(tmp_path / "m.png"), "-o", str(tmp_path / "o"),
                 "--nodes", "150", "--levels", "4", "--remove", "0.15"]) == 0
    h = load(tmp_path / "o")
    assert h.params["remove"] == 0.15
    layers = coarsest_levels(h)
    for k, lv in enumerate(h.levels):
        # a node of level k has layer >= k; exactly k when the next level does not hold it
        assert np.all(layers[lv.node_ids] >= k)
        nxt = set(h.levels[k + 1].node_ids.tolist()) if k + 1 < h.n_levels else set()
        assert all((layers[v] == k) == (v not in nxt) for v in lv.node_ids.tolist())
    with Image.open(tmp_path / "o" / "layers.png") as im:
        assert im.size[0] > 100 and im.mode == "RGB"
    for bad in ("0", "1", "0.1,x", ""):
        rc = main(["mesh2d", str(tmp_path / "f.png"), "-o", str(tmp_path / "bad"), "--remove", bad])
        err = capsys.readouterr().err
        assert rc == 2 and err.startswith("hdmesh: error: ") and len(err.strip().splitlines()) == 1
        assert not (tmp_path / "bad").exists()


def test_contour_option_is_checked():
    img, mask = _vop(4)
    with pytest.raises(OptionError, match="contour"):
        mesh2d(img, mask=mask, nodes=80, contour="smooth")
    h = mesh2d(img, mask=mask, nodes=120, levels=3, contour="paper")
    assert h.params["contour"] == "paper"
    assert "contour" not in mesh2d(img, mask=mask, nodes=120, levels=2).params  # default bytes unchanged


#: the paper's Table 1 (Bream, 165 nodes): removed boundary / interior nodes per level with these Dmax
PAPER_TABLE1 = [(0.8997, 8, 18), (1.6246, 10, 14), (1.8342, 6, 11), (2.0613, 0, 7)]


@pytest.mark.shared_data
def test_table1_run_on_the_blackswan_frame(shared_data):
    """The paper's Table 1 parameters on a comparable object (DAVIS blackswan, frame 0): its Dmax values,
    its contour nodes (contour='paper'), 15% per step. Pinned, and within 2 of the paper's boundary counts."""
    d = shared_data / "2d" / "davis_blackswan"
    h = mesh2d(d / "images" / "00000.jpg", mask=d / "masks" / "00000.png", nodes=165, levels=5, contour="paper",
               dmax=[row[0] for row in PAPER_TABLE1], remove=0.15)
    got = [(lv.info["dmax"], lv.info["removed_boundary"], lv.info["removed_interior"]) for lv in h.levels[1:]]
    assert got == [(0.8997, 10, 15), (1.6246, 8, 13), (1.8342, 5, 13), (2.0613, 1, 14)]
    assert all(abs(g[1] - p[1]) <= 2 for g, p in zip(got, PAPER_TABLE1))
    default = mesh2d(d / "images" / "00000.jpg", mask=d / "masks" / "00000.png", nodes=165, levels=5,
                     dmax=[row[0] for row in PAPER_TABLE1], remove=0.15)
    # the default contour is pre-simplified: the paper's small Dmax values remove almost no boundary node
    assert sum(lv.info["removed_boundary"] for lv in default.levels[1:]) < sum(g[1] for g in got) / 2
