"""Video object plane -> mesh nodes: image reading, saliency, contours, node selection.

* :mod:`hdmesh.io.images`: read images (PNG/JPEG/TIFF, 8/16-bit, grey/RGB/RGBA),
  one frame of raw I420 ``.yuv``, and object masks; luma conversion.
* :mod:`hdmesh.image2d.saliency`: image gradient and the SUSAN corner response
  (Smith and Brady 1997), the node cost ``C_n`` of the paper's eq. (1).
* :mod:`hdmesh.image2d.contours`: the boundary loops of a mask as simple,
  pairwise disjoint integer polygons through object pixel centres.
* :mod:`hdmesh.image2d.nodes`: boundary and interior node selection.

All coordinates are integer pixel positions ``(x, y) = (column, row)``.
"""

from hdmesh.io.images import read_image, read_mask, read_yuv_frame, to_luma
from hdmesh.image2d.saliency import gradient, susan_response, susan_corners, node_cost
from hdmesh.image2d.contours import mask_loops, loop_signed_area2

__all__ = ["read_image", "read_mask", "read_yuv_frame", "to_luma", "gradient", "susan_response",
           "susan_corners", "node_cost", "mask_loops", "loop_signed_area2"]
