"""Stage 6, video: the 2D hierarchical mesh tracked through a sequence (the dynamic mesh).

* :func:`track` -> :class:`Track`: design on the first frame, track every node coarse to fine,
  predict each frame through every level's mesh, code the node motion
  (:mod:`hdmesh.video.pipeline`, which holds the whole sequence of steps).
* :func:`motion_activity`: the temporal saliency of section 2.3.
* :func:`read_frames`, :func:`read_masks`: the sequence readers (:mod:`hdmesh.io.video`).

Modules: ``motion`` (dense motion estimators), ``tracking`` (coarse-to-fine or single-level node
tracking without fold-over, ``track(motion=...)``), ``warp`` (mesh-based motion-compensated
prediction), ``saliency`` (motion activity as node cost), ``motion_codec`` (the ``MOTN`` section),
``blockmatch`` and ``blocksplit`` (the block-matching baselines: 16x16, and 16x16 split to 8x8).
"""

from hdmesh.io.video import read_frames, read_masks
from hdmesh.video.pipeline import Track, motion_activity, track

__all__ = ["Track", "track", "motion_activity", "read_frames", "read_masks"]
