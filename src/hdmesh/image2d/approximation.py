"""How well a 2D level represents its image: the PSNR of the piecewise-linear approximation.

A content-based mesh is a compact model of its video object plane: the luma at the level's nodes,
interpolated linearly over its triangles (what mesh-based motion compensation and MPEG-4's mesh object
render).  :func:`level_psnr` measures it inside the object, so node-selection rules (the saliency ``C_n``,
``--remove``, ``--contour``) can be compared by what they do to each level's image quality.
"""

from __future__ import annotations

import numpy as np

__all__ = ["piecewise_linear", "level_psnr"]


def piecewise_linear(points, simplices, values, shape) -> tuple[np.ndarray, np.ndarray]:
    """``(image, covered)``: ``values`` at ``points`` (n, 2) (x, y) interpolated over ``simplices`` (m, 3)
    at every pixel centre of ``shape`` (H, W) that a triangle covers; 0 elsewhere.

    >>> img, cov = piecewise_linear(np.array([[0, 0], [4, 0], [0, 4]]), np.array([[0, 1, 2]]), np.array([0., 4., 8.]), (5, 5))
    >>> float(img[2, 1]), int(cov.sum())
    (5.0, 15)
    """
    from hdmesh.geometry.raster2d import barycentric_fill

    out = np.zeros(tuple(shape) + (1,), dtype=np.float64)
    covered = np.zeros(shape, dtype=np.bool_)
    tris = np.ascontiguousarray(simplices, dtype=np.int64).reshape(-1, 3)
    if len(tris):
        barycentric_fill(np.ascontiguousarray(points, dtype=np.float64), tris,
                         np.ascontiguousarray(values, dtype=np.float64).reshape(-1, 1), out, covered,
                         np.zeros(shape, dtype=np.int64))
    return out[..., 0], covered


def level_psnr(hierarchy, image, mask=None) -> list[float]:
    """PSNR (dB, peak 255) of each level's piecewise-linear approximation of ``image`` inside the object.

    ``image``: the luma (H, W) the hierarchy was built on; ``mask``: the object (default: the pixels level
    0's triangles cover).  A level's model is the luma at its nodes, linear over its triangles; an object
    pixel that the level's triangles do not cover (its coarser contour cuts it off) takes the value of the
    nearest of the level's nodes.  Infinite where the model is exact.
    """
    from scipy.spatial import cKDTree

    luma = np.asarray(image, dtype=np.float64)
    pts = hierarchy.points
    if mask is None:
        _, obj = piecewise_linear(pts, hierarchy.levels[0].simplices, np.zeros(len(pts)), luma.shape)
    else:
        obj = np.asarray(mask, dtype=bool)
    values = luma[pts[:, 1], pts[:, 0]]
    out = []
    for lv in hierarchy.levels:
        model, cov = piecewise_linear(pts, lv.simplices, values, luma.shape)
        gap = obj & ~cov
        if gap.any():
            ys, xs = np.nonzero(gap)
            _, near = cKDTree(pts[lv.node_ids]).query(np.column_stack([xs, ys]))
            model[ys, xs] = values[lv.node_ids[near]]
        err = (model[obj] - luma[obj]) ** 2
        mse = float(err.mean()) if err.size else 0.0
        out.append(float("inf") if mse == 0 else float(10.0 * np.log10(255.0**2 / mse)))
    return out
