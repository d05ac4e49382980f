"""``hdmesh.read``: a :class:`~hdmesh.Hierarchy` from any file or folder hdmesh writes.

It lives with the codec because it is the lowest stage that knows both forms: the
``hierarchy.npz`` layout (:func:`hdmesh.load`, the data model's) and the ``.hdm`` stream
(:func:`hdmesh.decode`).  Files are told apart by their first bytes, not their names.
"""

from __future__ import annotations

import os

from hdmesh.codec.decoder import decode
from hdmesh.codec.syntax import MAGIC
from hdmesh.errors import InputError, ReadError, StreamError, StreamTruncatedError
from hdmesh.mesh import Hierarchy, load

__all__ = ["read"]

_ZIP = b"PK\x03\x04"  # an .npz is a zip archive
_WHAT = "an hdmesh hierarchy.npz, a result folder holding one, or an .hdm stream"


def read(path) -> Hierarchy:
    """Read a hierarchy from whatever hdmesh wrote.

    Parameters
    ----------
    path : str or os.PathLike
        A ``hierarchy.npz`` (:meth:`hdmesh.Hierarchy.save`), a result folder
        holding one (the output of ``hdmesh mesh2d``, ``mesh3d``, ``decode`` or
        ``track``), or an ``.hdm`` stream (``hdmesh encode``), which is decoded.

    Returns
    -------
    Hierarchy
        As saved (npz), or as :func:`hdmesh.decode` gives it (a stream).

    Raises
    ------
    ReadError
        A missing path, a folder without ``hierarchy.npz``, a file of another
        kind, or a damaged ``hierarchy.npz``.
    StreamError
        A damaged or truncated ``.hdm`` stream.

    Examples
    --------
    >>> import os, tempfile
    >>> import numpy as np
    >>> import hdmesh
    >>> from hdmesh.mesh import Frame, Hierarchy, Level
    >>> pts = np.array([[0, 0], [4, 0], [0, 4], [4, 4]])
    >>> lv = Level(0, np.arange(4), [[0, 1, 2], [1, 3, 2]], [True] * 4, [np.array([0, 1, 3, 2])])
    >>> h = Hierarchy("2d", pts, [lv], Frame.identity(2))
    >>> folder = tempfile.mkdtemp()
    >>> h.save(os.path.join(folder, "hierarchy.npz"))
    >>> with open(os.path.join(folder, "square.hdm"), "wb") as fh:
    ...     _ = fh.write(hdmesh.encode(h))
    >>> hdmesh.read(folder) == h, hdmesh.read(os.path.join(folder, "square.hdm")) == h
    (True, True)
    """
    if not isinstance(path, (str, os.PathLike)):
        raise InputError(f"path must be a str or os.PathLike, got {type(path).__name__}")
    p = os.fspath(path)
    if os.path.isdir(p):
        npz = os.path.join(p, "hierarchy.npz")
        if not os.path.isfile(npz):
            raise ReadError(f"{p}: a folder without hierarchy.npz; expected {_WHAT}")
        return load(npz)
    try:
        with open(p, "rb") as fh:
            head = fh.read(len(MAGIC))
    except FileNotFoundError:
        raise ReadError(f"{p}: no such file or folder") from None
    except OSError as exc:
        raise ReadError(f"{p}: cannot read it ({exc.strerror or exc})") from None
    if head.startswith(_ZIP):
        return load(p)
    if head and MAGIC.startswith(head):  # a stream (a short one is reported as truncated by decode)
        try:
            return decode(p)
        except StreamTruncatedError as exc:
            raise StreamTruncatedError(f"{p}: {exc}", partial=exc.partial) from None
        except StreamError as exc:
            raise type(exc)(f"{p}: {exc}") from None
    raise ReadError(f"{p}: not an hdmesh file; expected {_WHAT}")
