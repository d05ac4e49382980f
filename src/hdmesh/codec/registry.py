"""Mesh rebuilders by name: how a decoder turns a level's nodes back into simplices.

The stream stores no simplices; the header names the rebuild method, and the
decoder calls the SAME function the hierarchy builder used:

* ``"cdt2d"``: :func:`hdmesh.image2d.hierarchy.level_simplices` ``(points, node_ids, loops)``,
  the constrained Delaunay triangulation of the level's nodes with its loops;
* ``"alpha3d"``: :func:`hdmesh.tetra3d.level_simplices` ``(points, node_ids, info)``,
  canonical Delaunay plus the alpha filter that ``level.info`` describes.

Both are imported on first use.  :func:`register_rebuilder` adds others (the
codec tests use it for kernel-only reference rebuilders).
"""

from __future__ import annotations

import importlib

from hdmesh.errors import StreamError

__all__ = ["register_rebuilder", "get_rebuilder", "default_rebuild_name", "rebuild_info_keys", "info_problem"]

# name -> (module, function, which level data the function takes besides points, node_ids,
#          the level.info keys it reads)
_BUILTIN = {
    "cdt2d": ("hdmesh.image2d.hierarchy", "level_simplices", "loops", ()),
    "alpha3d": ("hdmesh.tetra3d", "level_simplices", "info", ("alpha",)),
}
_DEFAULT = {"2d": "cdt2d", "3d": "alpha3d"}
_REGISTERED: dict = {}


def default_rebuild_name(kind: str) -> str:
    return _DEFAULT[kind]


def register_rebuilder(name: str, func, *, info_keys=None) -> None:
    """Register ``func(points, node_ids, loops, info) -> simplices`` under ``name``.

    ``info_keys``: the ``level.info`` keys ``func`` reads (None: possibly all), kept in
    streams written with ``metadata=False``.

    Examples
    --------
    >>> def hull_only(points, node_ids, loops, info):   # a toy method: a level's triangles from its nodes
    ...     from hdmesh.kernel import delaunay2d
    ...     return node_ids[delaunay2d(points[node_ids])]
    >>> register_rebuilder("doc-example-hull", hull_only)
    >>> get_rebuilder("doc-example-hull") is hull_only
    True
    """
    if not name.isascii() or not 0 < len(name) < 64:
        raise ValueError("a rebuilder name is 1..63 ASCII characters")
    _REGISTERED[name] = (func, None if info_keys is None else tuple(info_keys))


def rebuild_info_keys(name: str):
    """The ``level.info`` keys the rebuild method ``name`` reads (None: all)."""
    if name in _REGISTERED:
        return _REGISTERED[name][1]
    if name in _BUILTIN:
        return _BUILTIN[name][3]
    return None


def info_problem(name: str, info: dict) -> str | None:
    """What a built-in rebuild method cannot use in a level's ``info`` (read from a stream), or None:
    a decoder checks each level's before rebuilding, so forged metadata is one clear error."""
    if name == "alpha3d":
        from hdmesh.codec.coders.alpha_params import CodedMask
        from hdmesh.tetra3d.alpha import alpha_description_problem

        desc = info.get("alpha")
        if isinstance(desc, dict) and desc.get("mode") == "mask" and isinstance(desc.get("keep"), CodedMask):
            return None  # checked field by field when the stream was read; decoded with the mesh
        return alpha_description_problem(info.get("alpha")) if "alpha" in info else "no 'alpha' description"
    return None


def get_rebuilder(name: str):
    """The callable ``(points, node_ids, loops, info) -> simplices`` for ``name``."""
    if name in _REGISTERED:
        return _REGISTERED[name][0]
    if name not in _BUILTIN:
        raise StreamError(f"unknown mesh rebuild method {name!r} in the stream header")
    modname, funcname, takes, _ = _BUILTIN[name]
    try:
        func = getattr(importlib.import_module(modname), funcname)
    except (ImportError, AttributeError):
        raise StreamError(f"rebuilding {name!r} meshes needs {modname}.{funcname}, which this "
                          "installation lacks") from None
    if takes == "loops":
        return lambda points, node_ids, loops, info: func(points, node_ids, loops)
    return lambda points, node_ids, loops, info: func(points, node_ids, info)
