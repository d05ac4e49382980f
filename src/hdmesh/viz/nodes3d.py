"""``levels.png`` of a 3D hierarchy: the levels side by side, removed nodes marked, as the 2D figure.

Each panel is one level seen by the camera of :mod:`hdmesh.viz.levels3d` (orthographic, elevation
20, azimuth -60, z up; one frame fitted to all levels so they compare): the edges of its boundary
surface in grey, its nodes as dots coloured by the coarsest level that holds them, and the nodes
the next step removes as squares in the level's colour (boundary ones empty, interior ones filled).
The colours are the palette every picture shares (:mod:`hdmesh.viz.palette`); the legend under the
panels lists them.  The panel titles say the level's counts and what the next step removes.

Cheap on purpose (a projection, dots and lines on Pillow; no shading of thousands of tetrahedra),
so ``hdmesh mesh3d`` stays fast; dots are stamped with numpy, far ones first.  Deterministic (stable
sorts, no timestamp in the PNG).
"""

from __future__ import annotations

import math
import os

import numpy as np

from hdmesh.viz.levels3d import project
from hdmesh.viz.palette import LEGEND_ROW, draw_level_legend, level_colour

__all__ = ["render_levels3d", "levels3d_png"]

_EDGE = (175, 175, 175)
_TITLE_H = 34


def _boundary_edges(simplices) -> np.ndarray:
    """The distinct edges of the faces held by one tetrahedron, (e, 2) sorted rows."""
    from hdmesh.geometry.topology3d import boundary_faces

    if not len(simplices):
        return np.zeros((0, 2), np.int64)
    f = boundary_faces(simplices)
    e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    return np.unique(e, axis=0)


def render_levels3d(hierarchy, *, elev: float = 20, azim: float = -60, panel: int = 360,
                    columns: int | None = None, edge_limit: int = 60_000):
    """The 3D levels figure as a ``PIL.Image`` (RGB); see the module docstring.

    A level with more than ``edge_limit`` boundary edges is drawn without them (its title says so).
    """
    from PIL import Image, ImageDraw

    world = hierarchy.world_points()
    xyz = project(world, elev=elev, azim=azim)
    lo, hi = xyz[:, :2].min(0), xyz[:, :2].max(0)
    span = float(max(hi[0] - lo[0], hi[1] - lo[1])) or 1.0
    margin = 10
    s = (panel - 2 * margin) / span
    sx = margin + (panel - 2 * margin - s * (hi[0] - lo[0])) / 2 + s * (xyz[:, 0] - lo[0])
    sy = margin + (panel - 2 * margin - s * (hi[1] - lo[1])) / 2 + s * (hi[1] - xyz[:, 1])
    layer = hierarchy.mesh(0).coarsest_level  # aligned with levels[0].node_ids
    coarsest = np.full(len(world), -1, dtype=np.int64)
    coarsest[hierarchy.levels[0].node_ids] = layer
    order = np.argsort(xyz[:, 2], kind="stable")  # far first: near dots are stamped over far ones
    nl = hierarchy.n_levels
    cols = columns or min(nl, 4)
    rows = math.ceil(nl / cols)
    gap = 6
    numbers = [lv.level for lv in hierarchy.levels]
    legend = [(j, f"level {j}: coarsest level of {int((coarsest == j).sum())} nodes"
                  + (" (the base)" if j == numbers[-1] else ""), True) for j in numbers]
    legend_h = 34 + LEGEND_ROW * len(legend)
    width = cols * panel + (cols + 1) * gap
    sheet = Image.new("RGB", (width, rows * (panel + _TITLE_H + gap) + gap + legend_h), "white")
    half = max(2, min(4, int(round(0.3 * panel / max(math.sqrt(len(world)), 1)))))
    for k, lv in enumerate(hierarchy.levels):
        img = Image.new("RGB", (panel, panel), "white")
        d = ImageDraw.Draw(img)
        edges = _boundary_edges(lv.simplices)
        if len(edges) <= edge_limit:
            for a, b in edges.tolist():
                d.line((sx[a], sy[a], sx[b], sy[b]), fill=_EDGE, width=1)
        buf = np.asarray(img).copy()
        ids = order[np.isin(order, lv.node_ids)]
        px = np.clip(np.rint(sx[ids]).astype(np.int64), 1, panel - 2)
        py = np.clip(np.rint(sy[ids]).astype(np.int64), 1, panel - 2)
        colours = np.array([level_colour(j) for j in coarsest[ids]], dtype=np.uint8).reshape(-1, 3)
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                buf[py + dy, px + dx] = colours
        img = Image.fromarray(buf)
        d = ImageDraw.Draw(img)
        title = f"level {lv.level}: {lv.n_nodes} nodes ({lv.n_boundary} boundary), {len(lv.simplices)} tetrahedra"
        if len(edges) > edge_limit:
            title += " (edges not drawn)"
        if k + 1 < nl:
            gone = np.setdiff1d(lv.node_ids, hierarchy.levels[k + 1].node_ids, assume_unique=True)
            isb = np.isin(gone, lv.node_ids[lv.is_boundary])
            mark = level_colour(lv.level)
            for i, b in zip(gone.tolist(), isb.tolist()):
                box = (sx[i] - half, sy[i] - half, sx[i] + half, sy[i] + half)
                if b:
                    d.rectangle(box, outline=mark, width=2)
                else:
                    d.rectangle(box, fill=mark, outline=(0, 0, 0))
            sub = f"next step removes {int(isb.sum())} boundary (empty), {int((~isb).sum())} interior (filled)"
        else:
            sub = "base level"
        r, c = divmod(k, cols)
        ox, oy = gap + c * (panel + gap), gap + r * (panel + _TITLE_H + gap)
        sheet.paste(img, (ox, oy + _TITLE_H))
        td = ImageDraw.Draw(sheet)
        td.text((ox, oy + 2), title, fill=(0, 0, 0))
        td.text((ox, oy + 17), sub, fill=(60, 60, 60))
    td = ImageDraw.Draw(sheet)
    ly = rows * (panel + _TITLE_H + gap) + gap
    td.text((gap, ly), "dots: each node in the colour of the coarsest level that holds it; grey: boundary edges",
            fill=(0, 0, 0))
    td.text((gap, ly + 14), "squares: the nodes the next step removes (empty: boundary, filled: interior)",
            fill=(0, 0, 0))
    draw_level_legend(td, gap, ly + 32, legend)
    return sheet


def levels3d_png(hierarchy, path, **kwargs) -> None:
    """Write :func:`render_levels3d` of ``hierarchy`` to ``path`` (PNG, through a temporary file)."""
    tmp = os.fspath(path) + ".tmp.png"
    render_levels3d(hierarchy, **kwargs).save(tmp, format="PNG", optimize=False)
    os.replace(tmp, path)
