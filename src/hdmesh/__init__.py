"""hdmesh: hierarchical Delaunay meshes, 2D content-based and 3D tetrahedral.

The system of Celasun, Melkisetoglu and Tekalp, "Optimal Design of 2D/3D
Hierarchical Content-Based Meshes for Multimedia" (DGCI 2005):

* :func:`delaunay2d`, :func:`constrained_delaunay2d`, :func:`delaunay3d`: the
  exact, canonical Delaunay kernel on integer coordinates (the same simplices
  for the same point set whatever the input order, after any integer
  translation, on any machine); :func:`quantize` maps float points into it.
* :func:`mesh2d`: the content-based 2D mesh of a video object plane and its
  Delaunay hierarchy; :func:`mesh3d`: the 3D alpha-tetrahedral hierarchy.
* :func:`encode` / :func:`decode`: the node-only progressive stream.
* :func:`track`: the 2D mesh tracked through a video.
* :class:`Hierarchy`, :class:`Level`, :func:`load`: the data model;
  ``Hierarchy.mesh(k)`` (a :class:`LevelMesh`: scipy's ``points``, ``simplices``,
  ``neighbors``), ``to_meshio(k)``, ``to_pyvista(k)``: one level for other libraries.
* :func:`read`: a hierarchy from any hdmesh output (hierarchy.npz, a result
  folder, an .hdm stream).

Submodules are imported on first use so that ``import hdmesh`` stays cheap.
"""

from __future__ import annotations

import importlib

from hdmesh.errors import *  # noqa: F401,F403  (the exception tree is part of the API)
from hdmesh.errors import __all__ as _error_names

from hdmesh._version import __version__

# public name -> module that defines it (imported lazily, PEP 562)
_LAZY = {
    "delaunay2d": "hdmesh.kernel",
    "constrained_delaunay2d": "hdmesh.kernel",
    "delaunay3d": "hdmesh.kernel",
    "quantize": "hdmesh.kernel",
    "Quantized": "hdmesh.kernel",
    "Hierarchy": "hdmesh.mesh",
    "Level": "hdmesh.mesh",
    "LevelMesh": "hdmesh.mesh",
    "load": "hdmesh.mesh",
    "read": "hdmesh.codec",
    "mesh2d": "hdmesh.image2d.hierarchy",
    "mesh3d": "hdmesh.tetra3d",
    "encode": "hdmesh.codec",
    "decode": "hdmesh.codec",
    "track": "hdmesh.video",
}

__all__ = sorted(_LAZY) + list(_error_names) + ["__version__"]


def __getattr__(name: str):
    try:
        module = _LAZY[name]
    except KeyError:
        raise AttributeError(f"module 'hdmesh' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return __all__
