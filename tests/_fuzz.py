"""A structure-aware fuzzer for ``.hdm`` streams (tests/test_fuzz_streams.py).

A stream is taken apart into header fields, layer payloads and sections; one or more structural
mutations are applied (counts, lengths, varints, a layer's bytes, truncation, swapped / duplicated /
dropped layers, section tags and motion fields), and the stream is assembled again with EVERY CRC
recomputed, so the checksums do not hide the parser and decoder behind them.  Deterministic for a seed.
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass

import numpy as np

from hdmesh.codec.format import _PRE, _U32, StreamHeader, _varint, parse_stream
from hdmesh.codec.syntax import END_TAG, MAGIC, VERSION

_MOTN_HEAD = struct.Struct("<4sBBIIIB")


@dataclass
class Parts:
    header: StreamHeader
    layers: list
    sections: list  # [(tag, payload)]
    minor: int = 0
    trailing: bytes = b""  # raw bytes appended after the trailer
    cut: int | None = None  # truncate the assembled stream to this many bytes
    layer_len_delta: tuple = ()  # (layer index, delta): a length field that lies (payload unchanged)


def split(data: bytes) -> Parts:
    ps = parse_stream(data)
    return Parts(ps.header, list(ps.layers), list(ps.sections.items()), ps.minor)


def _crc(*parts) -> int:
    c = 0
    for p in parts:
        c = zlib.crc32(p, c)
    return c & 0xFFFFFFFF


def assemble(p: Parts) -> bytes:
    """The container of ``p``, checksums and stated length correct for what it holds (write_stream
    without its checks: any number of layers, any tags)."""
    body = []
    lie = dict(p.layer_len_delta)
    for k, payload in enumerate(p.layers):
        ln = _varint(max(0, len(payload) + lie.get(k, 0)))
        body.append(ln + payload + _U32.pack(_crc(ln, payload)))
    for tag, payload in p.sections:
        ln = _U32.pack(len(payload))
        body.append(tag + ln + payload + _U32.pack(_crc(tag, ln, payload)))
    body = b"".join(body)
    total = 0
    for _ in range(8):
        hp = StreamHeader(**{**p.header.__dict__, "stream_length": total}).pack()
        new_total = len(MAGIC) + _PRE.size + len(hp) + 4 + len(body) + 8
        if new_total == total:
            break
        total = new_total
    pre = _PRE.pack(VERSION[0], p.minor, len(hp))
    out = MAGIC + pre + hp + _U32.pack(_crc(pre, hp)) + body
    out += END_TAG + _U32.pack(_crc(out, END_TAG)) + p.trailing
    return out if p.cut is None else out[:p.cut]


def _hdr(p: Parts, **kw):
    p.header = StreamHeader(**{**p.header.__dict__, **kw})


def _some_count(rng, c):
    return int(rng.choice([0, 1, 2, 3, c - 1, c + 1, 2 * c, c + 64, 2**20, 2**31, 2**32 - 1, 2**40,
                           int(rng.integers(0, 2 * c + 2))]))


def _bytes(rng, n):
    return bytes(rng.integers(0, 256, size=n, dtype=np.uint8))


def _varint_edit(rng, payload):
    """Rewrite the layer's n_new varint (byte 1..): another value, or a malformed / overlong one."""
    i = 1
    while i < len(payload) and payload[i] & 0x80:
        i += 1
    rest = payload[i + 1:]
    new = rng.choice(["value", "overlong", "unterminated"])
    if new == "value":
        v = _varint(_some_count(rng, 8))
    elif new == "overlong":
        v = b"\x80" * int(rng.integers(1, 12)) + b"\x00"
    else:
        v = b"\xff" * int(rng.integers(1, 12))
    return payload[:1] + v + rest


def _mutate_layer(rng, payload):
    kind = rng.integers(0, 8)
    b = bytearray(payload)
    if kind == 0 and b:  # mode byte
        b[0] = int(rng.choice([0, 1, 2, 3, 4, 5, 255]))
    elif kind == 1:
        return _varint_edit(rng, bytes(b))
    elif kind == 2 and len(b) > 2:  # flip bits in the coded part
        for _ in range(int(rng.integers(1, 4))):
            j = int(rng.integers(2, len(b)))
            b[j] ^= 1 << int(rng.integers(0, 8))
    elif kind == 3:  # truncate the payload
        return bytes(b[:int(rng.integers(0, len(b) + 1))])
    elif kind == 4:  # extend it
        return bytes(b) + _bytes(rng, int(rng.integers(1, 64)))
    elif kind == 5 and len(b) > 2:  # zero or 0xff the coded part
        fill = int(rng.choice([0, 255]))
        return bytes(b[:2]) + bytes([fill]) * (len(b) - 2)
    elif kind == 6 and len(b) > 2:  # random bytes over a span
        j = int(rng.integers(2, len(b)))
        m = int(rng.integers(1, 9))
        b[j:j + m] = _bytes(rng, m)
    else:
        return _bytes(rng, int(rng.integers(0, 2 * len(b) + 2)))
    return bytes(b)


def _mutate_motion(rng, payload):
    if len(payload) < _MOTN_HEAD.size:
        return _bytes(rng, 24)
    f = list(_MOTN_HEAD.unpack_from(payload, 0))
    rest = bytearray(payload[_MOTN_HEAD.size:])
    k = int(rng.integers(0, 7))
    if k == 0:
        f[3] = _some_count(rng, f[3]) % 2**32  # frames
    elif k == 1:
        f[4] = _some_count(rng, f[4]) % 2**32  # nodes
    elif k == 2:
        f[6] = int(rng.integers(0, 256))  # levels
    elif k == 3:
        f[int(rng.choice([1, 2]))] = int(rng.integers(0, 256))  # version / precision
    elif k == 4 and len(rest) >= 4:  # a chunk length
        struct.pack_into("<I", rest, 0, _some_count(rng, len(rest)) % 2**32)
    elif k == 5 and rest:
        for _ in range(int(rng.integers(1, 4))):
            j = int(rng.integers(0, len(rest)))
            rest[j] ^= 1 << int(rng.integers(0, 8))
    else:
        rest = rest[:int(rng.integers(0, len(rest) + 1))]
    return _MOTN_HEAD.pack(*f) + bytes(rest)


def mutate(rng, p: Parts) -> str:
    """Apply one structural mutation to ``p`` in place; returns what it did (for a failure report)."""
    h = p.header
    L = len(p.layers)
    kind = int(rng.integers(0, 16))
    if kind == 0:  # one level's count
        i = int(rng.integers(0, h.n_levels))
        c = list(h.counts)
        c[i] = _some_count(rng, c[i])
        _hdr(p, counts=tuple(c))
        return f"count[{i}]={c[i]}"
    if kind == 1:  # every count scaled
        f = int(rng.choice([2, 64, 1000, 2**20]))
        _hdr(p, counts=tuple(min(c * f, 2**40) for c in h.counts))
        return f"counts*{f}"
    if kind in (2, 3, 4):
        i = int(rng.integers(0, L))
        p.layers[i] = _mutate_layer(rng, p.layers[i])
        return f"layer {i} payload"
    if kind == 5 and L > 1:  # swap two layers
        i, j = rng.choice(L, 2, replace=False)
        p.layers[i], p.layers[j] = p.layers[j], p.layers[i]
        return f"swap layers {i},{j}"
    if kind == 6:  # duplicate a layer (and its level count, so the header stays consistent)
        i = int(rng.integers(0, L))
        p.layers.insert(i, p.layers[i])
        c = list(h.counts)
        c.insert(i, c[i])
        infos = h.meta.get("levels_info")
        meta = dict(h.meta)
        if isinstance(infos, list) and infos:
            meta["levels_info"] = infos[:i + 1] + infos[i:]
        _hdr(p, counts=tuple(c), meta=meta)
        return f"duplicate layer {i}"
    if kind == 7 and L > 1:  # drop a layer (counts kept: a forged header) or with its count
        i = int(rng.integers(0, L))
        del p.layers[i]
        if rng.random() < 0.5:
            c = list(h.counts)
            del c[i]
            infos = h.meta.get("levels_info")
            meta = dict(h.meta)
            if isinstance(infos, list) and len(infos) > i:
                meta["levels_info"] = infos[:i] + infos[i + 1:]
            _hdr(p, counts=tuple(c), meta=meta)
        return f"drop layer {i}"
    if kind == 8:  # a layer length field that lies
        i = int(rng.integers(0, L))
        d = int(rng.choice([-3, -1, 1, 2, 100, 2**20]))
        p.layer_len_delta = ((i, d),)
        return f"layer {i} length {d:+d}"
    if kind == 9:  # truncation anywhere
        n = len(assemble(p))
        p.cut = int(rng.integers(0, n)) if n else 0  # an earlier cut may have left nothing
        return f"cut at {p.cut} of {n}"
    if kind == 10:  # a section's tag (may be non-ASCII, the end tag, or a duplicate)
        tag = bytes(rng.choice([b"HEND", b"MOTN", b"\x00\x01AB", b"ab c", bytes(_bytes(rng, 4))]))
        if p.sections and rng.random() < 0.6:
            j = int(rng.integers(0, len(p.sections)))
            p.sections[j] = (tag, p.sections[j][1])
        else:
            p.sections.append((tag, _bytes(rng, int(rng.integers(0, 16)))))
        return f"section tag {tag!r}"
    if kind == 11 and p.sections:  # a section's payload (MOTN: its fields)
        j = int(rng.integers(0, len(p.sections)))
        tag, pl = p.sections[j]
        p.sections[j] = (tag, _mutate_motion(rng, pl) if tag == b"MOTN" else _bytes(rng, len(pl)))
        return f"section {tag!r} payload"
    if kind == 12:  # header scalars
        what = rng.choice(["flags", "level_offset", "minor", "dim", "rebuild"])
        if what == "flags":
            _hdr(p, flags=int(rng.integers(0, 4)))
        elif what == "level_offset":
            _hdr(p, level_offset=int(rng.choice([0, 1, 4095, 4096, 4097])))
        elif what == "minor":
            p.minor = int(rng.integers(0, 256))
        elif what == "dim":
            d = int(rng.choice([2, 3]))
            _hdr(p, dim=d, origin=(0.0,) * d, bbox_min=tuple(h.bbox_min[:1]) * d, bbox_max=tuple(h.bbox_max[:1]) * d)
        else:
            _hdr(p, rebuild=str(rng.choice(["cdt2d", "alpha3d", "test-cdt2d", "test-alpha3d", "nope", ""])))
        return f"header {what}"
    if kind == 13:  # the coordinate box
        lo = tuple(int(v) for v in rng.integers(-4, 4, size=h.dim))
        hi = tuple(a + int(rng.choice([0, 1, 7, 63, 2**10, 2**20, 2**25])) for a in lo)
        _hdr(p, bbox_min=lo, bbox_max=hi)
        return f"bbox {lo}..{hi}"
    if kind == 14:  # level infos (metadata): another level's, none, or broken alpha
        meta = dict(h.meta)
        infos = meta.get("levels_info")
        choice = int(rng.integers(0, 4))
        if choice == 0:
            meta.pop("levels_info", None)
        elif choice == 1 and isinstance(infos, list) and infos:
            meta["levels_info"] = [infos[int(rng.integers(0, len(infos)))]] * len(infos)
        elif choice == 2:
            meta["levels_info"] = [{"alpha": {"mode": "global", "value": float(rng.choice([0.0, 1e-9, 3.0, 1e30]))}}
                                   for _ in range(h.n_levels)]
        else:
            meta["levels_info"] = [{"alpha": {"mode": "local", "grid": 1, "lo": [0, 0, 0], "extent": [1, 1, 1],
                                              "values": [2.0]}}] * h.n_levels
        _hdr(p, meta=meta)
        return "levels_info"
    if rng.random() < 0.7:  # the fall-through (and kind 15): mostly a layer's bytes, sometimes trailing
        i = int(rng.integers(0, L))
        p.layers[i] = _mutate_layer(rng, p.layers[i])
        return f"layer {i} payload"
    p.trailing = _bytes(rng, int(rng.integers(1, 9)))
    return "trailing bytes"


def sync_counts(p: Parts) -> str:
    """Rewrite every layer's n_new varint to the header's (a forged but self-consistent stream, so a
    count mutation reaches the coders instead of the cross-check)."""
    c = p.header.counts
    new = [c[0]] + [c[i] - c[i - 1] for i in range(1, len(c))]
    for k, payload in enumerate(p.layers[:len(new)]):
        if len(payload) < 2 or new[k] < 0:
            continue
        i = 1
        while i < len(payload) and payload[i] & 0x80:
            i += 1
        p.layers[k] = payload[:1] + _varint(new[k]) + payload[i + 1:]
    return "synced n_new"
