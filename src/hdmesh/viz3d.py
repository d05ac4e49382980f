"""Pictures of 3D hierarchies (paper Figs. 3-5), matplotlib Agg, imported lazily.

* :func:`render_surface`: the boundary surface (faces held by one kept
  tetrahedron) of one mesh, flat-shaded by a fixed light, to a PNG.
* :func:`save_level_pictures`: ``level_<k>.png`` for every level.
* :func:`render_alpha_comparison`: global against local alpha side by side
  (Fig. 3), one panel per mesh.

All views use the same camera (elevation 20, azimuth -60 unless given) and
equal axis scaling; outputs are deterministic (no timestamps in the PNG).
"""

from __future__ import annotations

import os

import numpy as np

__all__ = ["render_surface", "save_level_pictures", "render_alpha_comparison"]

_LIGHT = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])


def _figure(ncols: int, size: float = 4.5):
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    fig = Figure(figsize=(size * ncols, size), dpi=100)
    axes = [fig.add_subplot(1, ncols, i + 1, projection="3d") for i in range(ncols)]
    return fig, axes


def _draw(ax, world_points, simplices, title, elev, azim, lims):
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from hdmesh.tetra3d.topology import boundary_faces

    p = np.asarray(world_points, dtype=np.float64)
    f = boundary_faces(simplices)
    if len(f):
        tri = p[f]
        nrm = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        ln = np.linalg.norm(nrm, axis=1)
        ln[ln == 0] = 1
        shade = 0.35 + 0.65 * np.abs((nrm / ln[:, None]) @ _LIGHT)
        colors = np.column_stack([0.55 * shade, 0.7 * shade, 0.9 * shade, np.ones(len(f))])
        ax.add_collection3d(Poly3DCollection(tri, facecolors=colors, edgecolors=(0.1, 0.1, 0.2, 0.35),
                                             linewidths=0.2))
    (x0, y0, z0), (x1, y1, z1) = lims
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_zlim(z0, z1)
    ax.set_box_aspect((x1 - x0, y1 - y0, z1 - z0))
    ax.view_init(elev=elev, azim=azim)
    ax.set_axis_off()
    ax.set_title(title, fontsize=9)


def _limits(world_points):
    p = np.asarray(world_points, dtype=np.float64)
    lo, hi = p.min(0), p.max(0)
    span = np.maximum(hi - lo, 1e-12 * max(1.0, float(np.abs(p).max())))
    hi = lo + span
    return lo, hi


def _save(fig, path):
    tmp = os.fspath(path) + ".tmp.png"
    fig.savefig(tmp, format="png", metadata={"Software": None})
    os.replace(tmp, path)


def render_surface(world_points, simplices, path, *, title: str = "", elev: float = 20, azim: float = -60):
    """Render the boundary surface of tetrahedra ``simplices`` (ids into ``world_points``) to ``path``."""
    fig, (ax,) = _figure(1)
    _draw(ax, world_points, simplices, title, elev, azim, _limits(world_points))
    _save(fig, path)


def save_level_pictures(hierarchy, folder, *, elev: float = 20, azim: float = -60) -> list[str]:
    """``level_<k>.png`` for every level of a 3D hierarchy; returns the file names."""
    world = hierarchy.world_points()
    lims = _limits(world)
    names = []
    for lv in hierarchy.levels:
        fig, (ax,) = _figure(1)
        title = f"level {lv.level}: {lv.n_nodes} vertices, {lv.n_boundary} boundary, {len(lv.simplices)} tets"
        _draw(ax, world, lv.simplices, title, elev, azim, lims)
        name = f"level_{lv.level}.png"
        _save(fig, os.path.join(folder, name))
        names.append(name)
    return names


def render_alpha_comparison(world_points, panels, path, *, elev: float = 20, azim: float = -60):
    """Side-by-side boundary surfaces; ``panels`` is a list of ``(title, simplices)`` (Fig. 3)."""
    lims = _limits(world_points)
    fig, axes = _figure(len(panels))
    for ax, (title, simp) in zip(axes, panels):
        _draw(ax, world_points, simp, title, elev, azim, lims)
    _save(fig, path)
