"""Pictures of 3D hierarchies (paper Figs. 3-5): boundary surfaces rendered to PNG.

* :func:`render_surface`: the boundary surface (the faces held by one kept
  tetrahedron) of one mesh, flat-shaded, to a PNG.
* :func:`save_level_pictures`: ``level_<k>.png`` (``level_00.png`` ..., padded as the VTU files) for
  every level, one camera.
* :func:`render_alpha_comparison`: global against local alpha side by side
  (Fig. 3), one panel per mesh.

The renderer is a small painter's-algorithm rasteriser on Pillow (faces sorted
far to near, Lambert shading from a fixed light, thin dark edges), not
matplotlib's mplot3d: mplot3d costs about a second of import and drawing for
the paper-sized model (the whole ``hdmesh mesh3d cat.off`` command must stay
well under 2 s) and minutes for 10^5 faces, and its depth sorting is the same
painter's algorithm anyway.  The camera matches mplot3d's default
(elevation 20 deg, azimuth -60 deg, orthographic, z up).  Outputs are
deterministic (no timestamps, stable sort).
"""

from __future__ import annotations

import os

import numpy as np

__all__ = ["render_surface", "save_level_pictures", "render_alpha_comparison", "project"]

_LIGHT = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
SIZE = 480


def project(points, *, elev: float = 20, azim: float = -60):
    """Orthographic view: ``(x, y, depth)`` columns, y up, larger depth nearer the viewer."""
    e, a = np.radians(elev), np.radians(azim)
    view = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    right = np.cross([0.0, 0.0, 1.0], view)
    right /= np.linalg.norm(right)
    up = np.cross(view, right)
    p = np.asarray(points, dtype=np.float64)
    return np.column_stack([p @ right, p @ up, p @ view])


def _frame(world_points, elev, azim, size):
    """Screen transform fitted to all points, shared by the panels of one picture."""
    xyz = project(world_points, elev=elev, azim=azim)
    lo, hi = xyz[:, :2].min(0), xyz[:, :2].max(0)
    span = float(max(hi[0] - lo[0], hi[1] - lo[1])) or 1.0
    margin, top = 12, 24
    s = (size - 2 * margin - top) / span
    off = np.array([margin + (size - 2 * margin - s * (hi[0] - lo[0])) / 2 - s * lo[0],
                    top + margin + (size - top - 2 * margin - s * (hi[1] - lo[1])) / 2 + s * hi[1]])
    return xyz, s, off


def _panel(world_points, simplices, title, xyz, s, off, size):
    from PIL import Image, ImageDraw

    from hdmesh.geometry.topology3d import boundary_faces

    img = Image.new("RGB", (size, size), (255, 255, 255))
    draw = ImageDraw.Draw(img)
    p = np.asarray(world_points, dtype=np.float64)
    f = boundary_faces(simplices) if len(simplices) else np.zeros((0, 3), np.int64)
    if len(f):
        depth = xyz[f, 2].mean(axis=1)
        order = np.lexsort((np.arange(len(f)), depth))  # far first, ties by face order
        tri = p[f]
        nrm = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        ln = np.linalg.norm(nrm, axis=1)
        ln[ln == 0] = 1
        shade = 0.35 + 0.65 * np.abs((nrm / ln[:, None]) @ _LIGHT)
        rgb = np.column_stack([110 * shade + 30, 150 * shade + 30, 200 * shade + 40]).astype(int)
        sx = off[0] + s * xyz[:, 0]
        sy = off[1] - s * xyz[:, 1]
        for k in order:
            a, b, c = f[k]
            draw.polygon([(sx[a], sy[a]), (sx[b], sy[b]), (sx[c], sy[c])], fill=tuple(rgb[k]),
                         outline=(40, 45, 70))
    draw.text((8, 6), title, fill=(0, 0, 0))
    return img


def _save(img, path):
    tmp = os.fspath(path) + ".tmp.png"
    img.save(tmp, format="PNG")
    os.replace(tmp, path)


def render_surface(world_points, simplices, path, *, title: str = "", elev: float = 20, azim: float = -60,
                   size: int = SIZE):
    """Render the boundary surface of tetrahedra ``simplices`` (ids into ``world_points``) to ``path``."""
    xyz, s, off = _frame(world_points, elev, azim, size)
    _save(_panel(world_points, simplices, title, xyz, s, off, size), path)


def save_level_pictures(hierarchy, folder, *, elev: float = 20, azim: float = -60, size: int = SIZE) -> list[str]:
    """``level_<k>.png`` for every level of a 3D hierarchy (one camera for all); returns the file names."""
    from hdmesh.io.vtkfiles import level_file_name, level_name_width

    width = level_name_width(lv.level for lv in hierarchy.levels)
    world = hierarchy.world_points()
    xyz, s, off = _frame(world, elev, azim, size)
    names = []
    for lv in hierarchy.levels:
        title = (f"level {lv.level} boundary surface: {lv.n_nodes} nodes ({lv.n_boundary} boundary), "
                 f"{len(lv.simplices)} tetrahedra")
        name = level_file_name(lv.level, width, "png")
        _save(_panel(world, lv.simplices, title, xyz, s, off, size), os.path.join(folder, name))
        names.append(name)
    return names


def render_alpha_comparison(world_points, panels, path, *, elev: float = 20, azim: float = -60, size: int = SIZE):
    """Side-by-side boundary surfaces; ``panels`` is a list of ``(title, simplices)`` (Fig. 3)."""
    from PIL import Image

    xyz, s, off = _frame(world_points, elev, azim, size)
    imgs = [_panel(world_points, simp, title, xyz, s, off, size) for title, simp in panels]
    out = Image.new("RGB", (size * len(imgs), size), (255, 255, 255))
    for i, im in enumerate(imgs):
        out.paste(im, (i * size, 0))
    _save(out, path)
