"""Built-in sample data for the demo and for tests that need no external files.

Nothing here comes from ``../shared``: the 2D samples are images that
scikit-image ships inside its wheel (``skimage.data.coins``, public domain,
from the Library of Congress via scikit-image), the 3D volume and the
video sequence are generated.

* :func:`coins_vop`: a video object plane, the coins image and an object mask
  (Otsu threshold, holes filled, components touching the border and small
  specks removed): several components.
* :func:`bumpy_torus_volume`: a synthetic CT-like volume of a solid torus
  with a bump, for the 3D hierarchy of a volume (nodes at salient voxels).
* :func:`affine_sequence`: a short synthetic sequence, the coins image moved by
  a known affine motion per frame, with its masks, for tracking.
"""

from __future__ import annotations

import numpy as np

__all__ = ["coins_vop", "bumpy_torus_volume", "affine_sequence"]


def coins_vop():
    """The coins image (303 x 384, uint8) and a boolean object mask of its coins.

    >>> image, mask = coins_vop()
    >>> image.shape == mask.shape, mask.dtype == bool
    (True, True)
    """
    from scipy import ndimage
    from skimage import data
    from skimage.filters import threshold_otsu
    from skimage.segmentation import clear_border

    image = data.coins()
    mask = image > threshold_otsu(image)
    mask = ndimage.binary_opening(mask, structure=np.ones((3, 3)), iterations=2)
    mask = ndimage.binary_fill_holes(mask)
    mask = clear_border(mask)  # the bright background corner is no coin
    labels, n = ndimage.label(mask)
    sizes = ndimage.sum(mask, labels, index=np.arange(1, n + 1))
    keep = np.flatnonzero(sizes >= 400) + 1
    mask = np.isin(labels, keep)
    return image, mask


def bumpy_torus_volume(*, size: int = 48) -> np.ndarray:
    """A synthetic CT-like volume (uint8, shape (size, size, size), z, y, x): a solid torus with a bump.

    Intensity falls smoothly from 230 inside to 20 outside across the surface,
    with a brighter ring in the core, so both iso-surface and interior
    saliency have something to find.

    >>> vol = bumpy_torus_volume(size=24)
    >>> vol.shape, vol.dtype.name, int(vol.min()) < 40 < 200 < int(vol.max())
    ((24, 24, 24), 'uint8', True)
    """
    g = np.linspace(-1.6, 1.6, size)
    z, y, x = np.meshgrid(g, g, g, indexing="ij")
    q = np.sqrt(x**2 + y**2) - 1.0
    sdf = np.sqrt(q**2 + z**2) - 0.45 - 0.15 * np.exp(-((x - 1.0) ** 2 + y**2) / 0.1)
    body = 1.0 / (1.0 + np.exp(sdf / 0.04))
    core = np.exp(-(q**2 + z**2) / 0.02)
    return np.clip(20 + 190 * body + 40 * core, 0, 255).astype(np.uint8)


def affine_sequence(n_frames: int = 5):
    """A synthetic sequence: the coins image under a known per-frame affine motion.

    Returns ``(frames, masks, affines)``: ``frames`` (T, H, W) uint8, ``masks``
    (T, H, W) bool, ``affines`` (T, 2, 3) float64 mapping frame-0 pixel
    coordinates ``(x, y, 1)`` to frame ``t``.
    """
    from scipy import ndimage

    image, mask = coins_vop()
    h, w = image.shape
    frames, masks, affines = [], [], []
    cx, cy = w / 2.0, h / 2.0
    for t in range(n_frames):
        ang = np.deg2rad(0.6 * t)
        s = 1.0 + 0.004 * t
        a = s * np.array([[np.cos(ang), -np.sin(ang)], [np.sin(ang), np.cos(ang)]])
        shift = np.array([1.5 * t, 0.8 * t])
        b = np.array([cx, cy]) + shift - a @ np.array([cx, cy])
        affine = np.column_stack([a, b])
        # ndimage works in (row, col): invert the map x1 = A x0 + b
        ainv = np.linalg.inv(a)
        m_rc = ainv[::-1, ::-1]
        off_xy = -ainv @ b
        off_rc = off_xy[::-1]
        frames.append(np.clip(ndimage.affine_transform(image.astype(np.float64), m_rc, offset=off_rc,
                                                       order=1, mode="nearest"), 0, 255).astype(np.uint8))
        masks.append(ndimage.affine_transform(mask.astype(np.float64), m_rc, offset=off_rc, order=0) > 0.5)
        affines.append(affine)
    return np.stack(frames), np.stack(masks), np.stack(affines)
