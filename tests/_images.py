"""Small generated images for the 2D tests."""

from __future__ import annotations

import numpy as np
from scipy import ndimage


def texture(h, w, seed=0):
    """A smooth random grey texture (h, w), uint8, the full 0..255 range (seeded)."""
    rng = np.random.default_rng(seed)
    img = ndimage.gaussian_filter(rng.random((h, w)), 3)
    img = (img - img.min()) / (np.ptp(img) + 1e-12)
    return (img * 255).astype(np.uint8)
