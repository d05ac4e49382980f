"""Pictures of 2D hierarchies in the style of the paper's Figs. 1-2.

``levels_png`` draws every level of a hierarchy over the image, one panel per
level; on each level (except the base) the nodes that the *next* step
removes are marked as in the paper: boundary nodes as empty squares,
interior nodes as filled squares.  matplotlib (Agg, no pyplot state) is
imported only here; the PNG carries no timestamp or version, so equal
hierarchies give byte-identical files.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["levels_png"]


def levels_png(hierarchy, image, path, *, columns: int | None = None, crop: bool = True, dpi: int = 100) -> None:
    """Write the levels of a 2D ``hierarchy`` over ``image`` (luma (H, W)) to ``path`` (PNG)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.tri import Triangulation

    img = np.asarray(image, dtype=np.float64)
    h, w = img.shape[:2]
    pts = hierarchy.points.astype(np.float64)
    if crop:
        pad = 8
        x0, y0 = max(pts[:, 0].min() - pad, -0.5), max(pts[:, 1].min() - pad, -0.5)
        x1, y1 = min(pts[:, 0].max() + pad, w - 0.5), min(pts[:, 1].max() + pad, h - 0.5)
    else:
        x0, y0, x1, y1 = -0.5, -0.5, w - 0.5, h - 0.5
    nl = hierarchy.n_levels
    cols = columns or min(nl, 3)
    rows = math.ceil(nl / cols)
    aspect = (y1 - y0) / max(x1 - x0, 1.0)
    pw = 4.0
    fig = Figure(figsize=(pw * cols, pw * aspect * rows + 0.4 * rows), dpi=dpi)
    FigureCanvasAgg(fig)
    ms = max(2.5, min(6.0, 700.0 / max(math.sqrt(len(pts)) * cols, 1)))
    for k, lv in enumerate(hierarchy.levels):
        ax = fig.add_subplot(rows, cols, k + 1)
        ax.imshow(img, cmap="gray", vmin=0, vmax=255, interpolation="nearest")
        p = pts[lv.node_ids]
        if len(lv.simplices):
            tri = Triangulation(p[:, 0], p[:, 1], lv.local_simplices())
            ax.triplot(tri, color="#ffd400", lw=0.5)
        for lp in lv.loops:
            q = pts[np.append(lp, lp[0])]
            ax.plot(q[:, 0], q[:, 1], color="#ff3030", lw=0.8)
        title = f"level {lv.level}: {lv.n_nodes} nodes, {len(lv.simplices)} triangles"
        if k + 1 < nl:
            nxt = hierarchy.levels[k + 1]
            gone = np.setdiff1d(lv.node_ids, nxt.node_ids, assume_unique=True)
            isb = np.isin(gone, lv.node_ids[lv.is_boundary])
            gb, gi = pts[gone[isb]], pts[gone[~isb]]
            ax.plot(gb[:, 0], gb[:, 1], ls="none", marker="s", ms=ms, mfc="none", mec="#00e5ff", mew=1.2)
            ax.plot(gi[:, 0], gi[:, 1], ls="none", marker="s", ms=ms, mfc="#00e5ff", mec="#003040", mew=0.6)
            title += f"\nnext step removes {len(gb)} boundary (empty), {len(gi)} interior (filled)"
        else:
            title += "\nbase level"
        ax.set_title(title, fontsize=8)
        ax.set_xlim(x0, x1)
        ax.set_ylim(y1, y0)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.tight_layout()
    fig.savefig(path, format="png", metadata={"Software": None})
