"""Read-only array copies: what the frozen containers (Level, Hierarchy, Quantized, Track) hold."""

from __future__ import annotations

import numpy as np


def readonly(a, dtype=None) -> np.ndarray:
    """A read-only copy of ``a`` (as ``dtype`` when given): a frozen container's arrays never change.

    An array that is already read-only and owns its data (another frozen container's) is shared, not
    copied: levels that repeat a mesh (a decoded layer that adds no node) hold it once.
    """
    if (isinstance(a, np.ndarray) and not a.flags.writeable and a.base is None
            and (dtype is None or a.dtype == np.dtype(dtype))):
        return a
    a = np.array(a, dtype=dtype, copy=True)
    a.setflags(write=False)
    return a
