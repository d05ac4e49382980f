"""Stage 1, the exact canonical Delaunay kernel (paper sections 2.1 and 3.1).

Integer coordinates, exact predicates with a symbolic perturbation ordered by
the points themselves, so the same point set gives the same simplices on any
machine and in any input order.  This is the only place where robustness lives;
every later stage decides topology through these functions.

* :func:`delaunay2d`, :func:`constrained_delaunay2d`, :func:`delaunay3d`
* :func:`remove_vertices`, :func:`remove_vertices3d`: local removal of an
  independent set, equal to a rebuild
* :func:`unique_points`, :func:`quantize` / :class:`Quantized`: into the kernel's frame
* :func:`canonical_simplices`: the one canonical row order of a simplex array

Modules: ``predicates2d`` / ``predicates3d`` (exact predicates), ``triangulate2d``
(2D Bowyer-Watson), ``cdt`` (constrained 2D), ``pslg`` (Triangle's domain rule,
hole seeds, regions), ``tetrahedralize`` (3D
Bowyer-Watson), ``removal2d`` / ``removal3d`` / ``cdt_removal`` (local
removal), ``incremental2d`` / ``incremental3d`` (resumable insertion for the
decoder), ``validate`` (input checks), ``api`` (the public functions).
"""

from hdmesh.kernel.api import constrained_delaunay2d, delaunay2d, delaunay3d, remove_vertices, remove_vertices3d
from hdmesh.kernel.validate import unique_points
from hdmesh.kernel.quantization import Quantized, quantize

__all__ = ["delaunay2d", "constrained_delaunay2d", "delaunay3d", "remove_vertices", "remove_vertices3d",
           "unique_points", "quantize", "Quantized"]
