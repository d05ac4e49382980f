"""Hostile but well-formed ``.hdm`` streams (every CRC correct) for the limit and fuzz tests.

Each builder starts from a real stream, rewrites the parts it attacks and writes the container again
with :func:`hdmesh.codec.format.write_stream`, so only the decoder's own checks can refuse it.
"""

from __future__ import annotations

import struct

from hdmesh.codec.format import StreamHeader, parse_stream, write_stream
from hdmesh.codec.syntax import MAX_LEVELS, MODE_MORTON


def rewrite(data: bytes, *, layers=None, sections=None, **header_changes) -> bytes:
    """``data`` with its layers, sections or header fields replaced (CRCs and length recomputed)."""
    ps = parse_stream(data)
    h = StreamHeader(**{**ps.header.__dict__, **header_changes})
    layers = ps.layers if layers is None else layers
    sections = list(ps.sections.items()) if sections is None else sections
    return write_stream(h, list(layers), sections)


def empty_layers(data: bytes, n_empty: int = MAX_LEVELS - 1) -> bytes:
    """The base layer of ``data`` followed by ``n_empty`` enhancement layers that add no node
    (mode Morton, 0 new nodes, no coded bytes: the range decoder reads zeros: no new loop, no node).
    Every level repeats the base level's info, so each one's mesh is the base level's."""
    ps = parse_stream(data)
    h = ps.header
    c0 = h.counts[0]
    meta = dict(h.meta)
    infos = meta.get("levels_info")
    if infos:
        meta["levels_info"] = [infos[0]] * (n_empty + 1)
    empty = bytes([MODE_MORTON, 0])
    return write_stream(StreamHeader(**{**h.__dict__, "counts": (c0,) * (n_empty + 1), "meta": meta}),
                        [ps.layers[0]] + [empty] * n_empty, list(ps.sections.items()))


def huge_motion(data: bytes, n_frames: int = 2**31 - 1) -> bytes:
    """``data`` with a ``MOTN`` section claiming ``n_frames`` frames of every node and holding a few
    bytes per level (the allocation ``n_frames x nodes`` is what the decoder must refuse)."""
    ps = parse_stream(data)
    h = ps.header
    head = struct.pack("<4sBBIIIB", b"HDMV", 1, 2, n_frames, h.counts[-1], 0, h.n_levels)
    chunks = b"".join(struct.pack("<I", 8) + bytes(8) for _ in range(h.n_levels))
    sections = [(t, p) for t, p in ps.sections.items() if t != b"MOTN"] + [(b"MOTN", head + chunks)]
    return write_stream(h, list(ps.layers), sections)


def dense_base(dim: int, n: int, *, rebuild: str | None = None, info=None) -> bytes:
    """A one-level stream of ``n`` nodes, the first ``n`` Morton keys of a cube (a valid stream:
    ``n / 64`` bytes, padded as encoders pad): small to send, large to decode."""
    import numpy as np

    from hdmesh.codec.format import _varint
    from hdmesh.codec.rangecoder import RangeEncoder, UIntModel

    bits = max(1, -(-(n - 1).bit_length() // dim))
    span = (1 << bits) - 1
    enc = RangeEncoder()
    z = np.zeros(n, dtype=np.int64)
    enc.encode_uints(UIntModel(1), z, z)
    coded = enc.finish()
    if dim == 2:  # no loop: the base layer starts with n_loops = 0 (coded in the same range coder)
        enc = RangeEncoder()
        enc.encode_uints(UIntModel(4), np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64))
        enc.encode_uints(UIntModel(1), z, z)
        coded = enc.finish()
    payload = bytes([MODE_MORTON]) + _varint(n) + coded
    payload += b"\x00" * max(0, -(-n // 64) - len(payload))
    if rebuild is None:
        rebuild = "cdt2d" if dim == 2 else "alpha3d"
    if info is None:
        info = {} if dim == 2 else {"alpha": {"mode": "hull"}}
    meta = {"levels_info": [info]} if info else {}
    h = StreamHeader(dim, 0, 0, (n,), (0.0,) * dim, 1.0, (0,) * dim, (span,) * dim, rebuild, meta)
    return write_stream(h, [payload])
