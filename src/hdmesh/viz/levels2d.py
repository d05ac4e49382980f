"""Pictures of 2D hierarchies in the style of the paper's Figs. 1-2.

``levels_png`` draws every level of a hierarchy over the image, one panel per
level; on each level (except the base) the nodes that the *next* step
removes are marked as in the paper: boundary nodes as empty squares,
interior nodes as filled squares, in the level's colour (:mod:`hdmesh.viz.palette`: the colour the
layer map gives the nodes whose coarsest level that is).  Triangle edges are yellow, the constraint
loops red.

``layers_png`` is the *layer map* of Figs. 1(a) and 2(a): the finest mesh with every node marked by the
coarsest level it belongs to (:func:`hdmesh.mesh.coarsest_levels`), one colour per layer (the palette
every hdmesh picture shares, :mod:`hdmesh.viz.palette`), with a legend;
layers alternate between empty and filled squares as in the paper.

Drawn with Pillow (already needed to read images), not matplotlib: importing
matplotlib and rendering six panels cost about 1 s here, more than the whole
paper-sized ``mesh2d`` run, which must feel instant.  The PNG carries no
timestamp, so equal hierarchies give byte-identical files.
"""

from __future__ import annotations

import math

import numpy as np

from hdmesh.viz.palette import draw_level_legend, level_colour

__all__ = ["levels_png", "render_levels", "layers_png", "render_layer_map"]

_EDGE = (255, 212, 0)
_LOOP = (255, 48, 48)
_MARK_EDGE = (0, 0, 0)


def _view_box(pts, shape, crop: bool):
    """The image window drawn: the nodes' bounding box plus 6 pixels (``crop``), else the whole image."""
    h, w = shape[:2]
    if not crop:
        return 0, 0, w - 1, h - 1
    pad = 6
    return (max(int(pts[:, 0].min()) - pad, 0), max(int(pts[:, 1].min()) - pad, 0),
            min(int(pts[:, 0].max()) + pad, w - 1), min(int(pts[:, 1].max()) + pad, h - 1))


def render_levels(hierarchy, image, *, columns: int | None = None, panel_width: int = 480, crop: bool = True,
                  edge_limit: int = 50_000):
    """The levels picture as a ``PIL.Image`` (RGB); see the module docstring.

    Levels with more than ``edge_limit`` triangles are drawn without their
    edges (loops and node marks only; the title says so): at that density the
    edges fill the panel anyway, and drawing them one by one would take longer
    than building the hierarchy.
    """
    from PIL import Image, ImageDraw

    img = np.asarray(image, dtype=np.float64)
    pts = hierarchy.points
    x0, y0, x1, y1 = _view_box(pts, img.shape, crop)
    cw, ch = x1 - x0 + 1, y1 - y0 + 1
    scale = panel_width / cw
    pw, ph = panel_width, max(1, int(round(ch * scale)))
    base = Image.fromarray(np.clip(img[y0:y1 + 1, x0:x1 + 1], 0, 255).astype(np.uint8), mode="L")
    base = base.resize((pw, ph), Image.NEAREST).convert("RGB")
    nl = hierarchy.n_levels
    cols = columns or min(nl, 3)
    rows = math.ceil(nl / cols)
    title_h, gap = 30, 6
    sheet = Image.new("RGB", (cols * pw + (cols + 1) * gap, rows * (ph + title_h) + (rows + 1) * gap), "white")
    # pixel centre (x, y) -> panel coordinates
    sx = (pts[:, 0] - x0 + 0.5) * scale
    sy = (pts[:, 1] - y0 + 0.5) * scale
    half = max(2, min(5, int(round(0.35 * panel_width / max(math.sqrt(len(pts)), 1)))))
    for k, lv in enumerate(hierarchy.levels):
        r, c = divmod(k, cols)
        ox, oy = gap + c * (pw + gap), gap + r * (ph + title_h + gap)
        panel = base.copy()
        d = ImageDraw.Draw(panel)
        s = lv.simplices
        if len(s) <= edge_limit:
            # every edge once (u < v); a hull edge seen only as v -> u is a loop segment, drawn below
            for a, b in ((0, 1), (1, 2), (2, 0)):
                for u, v in zip(s[:, a].tolist(), s[:, b].tolist()):
                    if u < v:
                        d.line((sx[u], sy[u], sx[v], sy[v]), fill=_EDGE, width=1)
        for lp in lv.loops:
            q = [(sx[i], sy[i]) for i in lp.tolist()]
            d.line(q + q[:1], fill=_LOOP, width=2)
        title = f"level {lv.level}: {lv.n_nodes} nodes ({lv.n_boundary} boundary), {len(s)} triangles"
        if len(s) > edge_limit:
            title += " (edges not drawn)"
        if k + 1 < nl:
            nxt = hierarchy.levels[k + 1]
            gone = np.setdiff1d(lv.node_ids, nxt.node_ids, assume_unique=True)
            isb = np.isin(gone, lv.node_ids[lv.is_boundary])
            mark = level_colour(lv.level)  # a removed node's coarsest level is this one
            for i in gone[isb].tolist():
                d.rectangle((sx[i] - half, sy[i] - half, sx[i] + half, sy[i] + half), outline=mark, width=2)
            for i in gone[~isb].tolist():
                d.rectangle((sx[i] - half, sy[i] - half, sx[i] + half, sy[i] + half), fill=mark, outline=_MARK_EDGE)
            sub = (f"next step removes {int(isb.sum())} boundary (empty squares), {int((~isb).sum())} interior "
                   f"(filled)")
        else:
            sub = "base level"
        sheet.paste(panel, (ox, oy + title_h))
        td = ImageDraw.Draw(sheet)
        td.text((ox, oy + 2), title, fill=(0, 0, 0))
        td.text((ox, oy + 15), sub, fill=(60, 60, 60))
    return sheet


def levels_png(hierarchy, image, path, **kwargs) -> None:
    """Write :func:`render_levels` of ``hierarchy`` over ``image`` (luma (H, W)) to ``path`` (PNG)."""
    render_levels(hierarchy, image, **kwargs).save(path, format="PNG", optimize=False)


def render_layer_map(hierarchy, image, *, panel_width: int = 720, crop: bool = True):
    """The layer map as a ``PIL.Image`` (RGB): level 0's mesh, each node by its layer (see the module
    docstring); the legend lists each layer's node count."""
    from PIL import Image, ImageDraw

    from hdmesh.mesh import coarsest_levels

    layer = coarsest_levels(hierarchy)
    one = type(hierarchy)(hierarchy.kind, hierarchy.points, hierarchy.levels[:1], hierarchy.frame)
    panel = render_levels(one, image, columns=1, panel_width=panel_width, crop=crop)
    # reuse the level-0 panel's geometry: same crop and scale as render_levels
    pts = hierarchy.points
    x0, y0, x1, _ = _view_box(pts, np.shape(image), crop)
    scale = panel_width / (x1 - x0 + 1)
    gap, title_h = 6, 30
    sx = gap + (pts[:, 0] - x0 + 0.5) * scale
    sy = gap + title_h + (pts[:, 1] - y0 + 0.5) * scale
    half = max(2, min(6, int(round(0.4 * panel_width / max(np.sqrt(len(pts)), 1)))))
    nl = hierarchy.n_levels
    legend_h = 16 * nl + 8  # palette.LEGEND_ROW a layer
    sheet = Image.new("RGB", (panel.width, panel.height + legend_h), "white")
    sheet.paste(panel, (0, 0))
    d = ImageDraw.Draw(sheet)
    d.rectangle((gap, 2, panel.width - gap, title_h + 2), fill="white")
    d.text((gap, 2 + 2), f"node layers: each node marked by the coarsest of the {nl} levels it belongs to",
           fill=(0, 0, 0))
    rows = []
    for j in range(nl):
        col = level_colour(j)
        ids = np.flatnonzero(layer == j)
        for i in ids.tolist():
            box = (sx[i] - half, sy[i] - half, sx[i] + half, sy[i] + half)
            if j % 2:
                d.rectangle(box, fill=col, outline=(0, 0, 0))
            else:
                d.rectangle(box, outline=col, width=2)
        kind = "base level" if j == nl - 1 else f"leaves after level {j}"
        rows.append((j, f"layer {j}: {len(ids)} nodes ({kind})", bool(j % 2)))
    draw_level_legend(d, gap, panel.height + 4, rows)
    return sheet


def layers_png(hierarchy, image, path, **kwargs) -> None:
    """Write :func:`render_layer_map` of ``hierarchy`` over ``image`` (luma (H, W)) to ``path`` (PNG)."""
    render_layer_map(hierarchy, image, **kwargs).save(path, format="PNG", optimize=False)
