"""Read-only array copies: what the frozen containers (Level, Hierarchy, Quantized, Track) hold."""

from __future__ import annotations

import numpy as np


def readonly(a, dtype=None) -> np.ndarray:
    """A read-only copy of ``a`` (as ``dtype`` when given): a frozen container's arrays never change."""
    a = np.array(a, dtype=dtype, copy=True)
    a.setflags(write=False)
    return a
