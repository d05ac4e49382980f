"""The 3D levels figure (issue 13, item 6): levels side by side, removed nodes marked, the shared palette."""

from __future__ import annotations


import numpy as np
import pytest

from hdmesh.viz import nodes3d
from hdmesh.viz.nodes3d import render_levels3d
from hdmesh.viz.palette import LEVEL_COLOURS, level_colour, level_colour_hex
from tests._interop import small_mesh3d


@pytest.fixture(scope="module")
def h3():
    return small_mesh3d()


def _panel(sheet, k, cols, panel=360, gap=6):
    r, c = divmod(k, cols)
    ox, oy = gap + c * (panel + gap), gap + r * (panel + nodes3d._TITLE_H + gap) + nodes3d._TITLE_H
    return np.asarray(sheet)[oy:oy + panel, ox:ox + panel]


def _has(pixels, colour) -> int:
    return int((pixels == np.array(colour, dtype=np.uint8)).all(axis=-1).sum())


def test_panels_show_each_level_and_its_removed_nodes(h3):
    sheet = render_levels3d(h3)
    nl = h3.n_levels
    cols = min(nl, 4)
    assert sheet.width == cols * 360 + (cols + 1) * 6 and sheet.mode == "RGB"
    for k in range(nl):
        px = _panel(sheet, k, cols)
        for j in range(k):  # a node whose coarsest level is j < k is in no later level: not drawn
            assert _has(px, level_colour(j)) == 0, (k, j)
        assert _has(px, level_colour(h3.levels[k].level)) > 0  # the level's own nodes (and marks)
    # the finest panel marks removed nodes with squares bigger than a dot: more level-0 pixels than 3x3 per node
    gone = np.setdiff1d(h3.levels[0].node_ids, h3.levels[1].node_ids)
    assert _has(_panel(sheet, 0, cols), level_colour(0)) > 9 * len(gone)
    assert render_levels3d(h3).tobytes() == sheet.tobytes()  # deterministic


def test_one_palette():
    assert level_colour(len(LEVEL_COLOURS)) == level_colour(0)
    assert level_colour_hex(0) == "#0072b2" and len(set(LEVEL_COLOURS)) == len(LEVEL_COLOURS)


def test_mesh3d_writes_the_figure(tmp_path):
    from PIL import Image

    from hdmesh.cli import main

    rng = np.random.default_rng(2)
    (tmp_path / "p.xyz").write_text("\n".join(" ".join(repr(float(v)) for v in p) for p in rng.random((200, 3))))
    assert main(["mesh3d", str(tmp_path / "p.xyz"), "-o", str(tmp_path / "o"), "--levels", "3"]) == 0
    names = sorted(p.name for p in (tmp_path / "o").glob("*.png"))
    assert names == ["alpha_global_vs_local.png", "level_00.png", "level_01.png", "level_02.png", "levels.png"]
    with Image.open(tmp_path / "o" / "levels.png") as im:
        assert im.width == 3 * 360 + 4 * 6 and im.height > 360
