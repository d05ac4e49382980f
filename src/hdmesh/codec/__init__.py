"""The progressive node-only stream (``.hdm``): base layer + enhancement layers.

Only node positions (lossless, in the hierarchy's integer frame) and what a
decoder cannot derive (2D: where boundary nodes go in their loops; 3D: the
boundary flags; the per-level facts such as alpha) are stored.  Each level's
simplices are rebuilt by the hierarchy builders' own ``level_simplices``.
The format is specified in ``docs/stream.md``.

* :func:`encode` ``(h, *, extra_sections=()) -> bytes``
* :func:`decode` ``(data, *, levels=None) -> Hierarchy`` (``data``: bytes, a path or a binary file)
* :func:`decode_stream` ``(data, *, levels=None, partial=False, max_nodes=None, ...) -> DecodedStream``
* :func:`read_info` ``(data) -> dict``
* :func:`read` ``(path) -> Hierarchy``: a hierarchy.npz, a result folder or an .hdm stream
* :func:`canonical_hierarchy`: the node numbering a decoded hierarchy has.
"""

from hdmesh.codec.decoder import DecodedStream, decode, decode_stream, read_info
from hdmesh.codec.encoder import canonical_hierarchy, encode
from hdmesh.codec.files import read
from hdmesh.codec.registry import register_rebuilder

__all__ = ["encode", "decode", "decode_stream", "read_info", "read", "DecodedStream", "canonical_hierarchy",
           "register_rebuilder"]
