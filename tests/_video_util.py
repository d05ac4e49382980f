"""Helpers for the video tests: small hierarchies built with the hdmesh kernel, synthetic sequences."""

from __future__ import annotations

import numpy as np

from hdmesh.mesh import Frame, Hierarchy, Level, canonical_simplices


def kernel_hierarchy(width, height, *, step=16, margin=8, levels=3, seed=0):
    """A jittered-grid node set over the frame and nested levels (every other node kept), each level the
    canonical Delaunay triangulation (hdmesh.delaunay2d) of its nodes."""
    from hdmesh import delaunay2d

    rng = np.random.default_rng(seed)
    xs = np.arange(margin, width - margin + 1, step)
    ys = np.arange(margin, height - margin + 1, step)
    gx, gy = np.meshgrid(xs, ys)
    pts = np.column_stack([gx.ravel(), gy.ravel()]).astype(np.int64)
    jitter = rng.integers(-step // 4, step // 4 + 1, size=pts.shape)
    pts = np.clip(pts + jitter, 0, [width - 1, height - 1])
    pts = np.unique(pts, axis=0)
    ids = np.arange(len(pts), dtype=np.int64)
    out = []
    for k in range(levels):
        simp = ids[delaunay2d(pts[ids])]
        out.append(Level(k, ids, canonical_simplices(simp), np.zeros(len(ids), dtype=bool)))
        keep = rng.random(len(ids)) < 0.5
        keep[:4] = True
        ids = ids[keep]
    return Hierarchy("2d", pts, out, Frame.identity(2))


def textured(width, height, seed=0):
    """A smooth random texture (0..255 float), good for optical flow."""
    from scipy import ndimage

    rng = np.random.default_rng(seed)
    a = ndimage.gaussian_filter(rng.normal(size=(height, width)), 2.0)
    a = (a - a.min()) / (a.max() - a.min())
    return 20.0 + 215.0 * a


def affine_frames(image, affines):
    """Frames ``image`` moved by each affine (2, 3) mapping frame-0 (x, y) to frame t (cubic)."""
    from scipy import ndimage

    out = []
    for a in affines:
        ainv = np.linalg.inv(a[:, :2])
        off = -ainv @ a[:, 2]
        out.append(ndimage.affine_transform(image, ainv[::-1, ::-1], offset=off[::-1], order=3, mode="nearest"))
    return np.clip(np.stack(out), 0, 255)


def rotation_affines(n, width, height, *, deg=0.8, scale=0.005, shift=(1.2, -0.7)):
    cx, cy = width / 2.0, height / 2.0
    out = []
    for t in range(n):
        ang = np.deg2rad(deg * t)
        s = 1.0 + scale * t
        a = s * np.array([[np.cos(ang), -np.sin(ang)], [np.sin(ang), np.cos(ang)]])
        b = np.array([cx, cy]) + np.array(shift) * t - a @ np.array([cx, cy])
        out.append(np.column_stack([a, b]))
    return np.stack(out)


def write_mp4(path, luma) -> None:
    """Encode grey frames (uint8 (H, W) each) as an MPEG-4 video (PyAV, which the test must have)."""
    import av

    h, w = luma[0].shape
    with av.open(str(path), "w") as c:
        s = c.add_stream("mpeg4", rate=25)
        s.width, s.height, s.pix_fmt = w, h, "yuv420p"
        for y in luma:
            for p in s.encode(av.VideoFrame.from_ndarray(np.stack([y] * 3, -1), format="rgb24")):
                c.mux(p)
        for p in s.encode():
            c.mux(p)
