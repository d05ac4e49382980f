"""The ``.hdm`` container: magic, version, header, layers, sections, trailer.

The layout is specified in ``docs/stream.md``; this module reads and writes it
and nothing else (what a layer's coded bytes mean is :mod:`hdmesh.codec.encoder`
and :mod:`hdmesh.codec.decoder`).  All integers are little-endian.

``MAGIC`` (8) | major u8 | minor u8 | header_len u32 | header | header_crc u32 |
layer * n_levels (``len varint | payload | crc u32``, coarsest first) |
section * (``tag 4 | len u32 | payload | crc u32``) | ``b"HEND"`` | stream_crc u32

Every byte is covered by a CRC-32 (zlib's), and the header states the total
stream length, so truncation (fewer bytes than stated), trailing garbage (more)
and damage (a CRC mismatch at the stated length) are told apart.
"""

from __future__ import annotations

import json
import math
import os
import struct
import zlib
from dataclasses import dataclass, field

from hdmesh.codec.syntax import (
    END_TAG,
    FLAG_FRAME_IDENTITY,
    FLAG_LAYER_PARAMS,
    FLAG_MASK_PARENT,
    FLAG_PROVENANCE,
    KNOWN_FLAGS,
    LAYER_PARAMS_MINOR,
    MASK_PARENT_MINOR,
    MAGIC,
    MAX_COORD_SPAN,
    MAX_KEY_BITS,
    MAX_LEVELS,
    MAX_META_BYTES,
    MAX_NODES,
    MAX_PROVENANCE,
    MINOR_BY_MODE,
    NODES_PER_BYTE,
    PROVENANCE_MINOR,
    VERSION,
)
from hdmesh.errors import StreamCorruptError, StreamError, StreamSourceError, StreamTruncatedError
from hdmesh.io.jsonsafe import check_strict, json_default, loads_bounded
from hdmesh.kernel.quantization import frame_problem

__all__ = ["StreamHeader", "ParsedStream", "write_stream", "parse_stream", "dumps_json", "pack_metadata",
           "stream_bytes", "stated_length"]

_PRE = struct.Struct("<BBI")  # major, minor, header_len
_U32 = struct.Struct("<I")


_BYTES = (bytes, bytearray, memoryview)


def stream_bytes(data):
    """The stream a reader was given: ``data`` itself (bytes-like), a file's bytes (a path: str or
    os.PathLike) or ``data.read()`` (a binary file object); else :class:`StreamSourceError`."""
    if isinstance(data, _BYTES):
        return data
    if isinstance(data, (str, os.PathLike)):
        path = os.fspath(data)
        try:
            with open(path, "rb") as fh:
                return fh.read()
        except OSError as exc:
            why = "no such file" if isinstance(exc, FileNotFoundError) else (exc.strerror or str(exc))
            raise StreamSourceError(f"data must be bytes, a path or a binary file object: {path!r}: {why}") from None
    read = getattr(data, "read", None)
    if callable(read):
        out = read()
        if not isinstance(out, _BYTES):
            raise StreamSourceError(f"data: the file object's read() gave {type(out).__name__}, not bytes "
                                    f"(open the file in binary mode, 'rb')")
        return out
    raise StreamSourceError(f"data must be bytes, a path or a binary file object, got {type(data).__name__}")


def dumps_json(doc) -> bytes:
    """Canonical JSON bytes (sorted keys, no spaces) of a JSON-able document; strict JSON only
    (``ValueError`` on NaN or infinity, which JSON does not have)."""
    return json.dumps(doc, sort_keys=True, separators=(",", ":"), default=json_default,
                      allow_nan=False).encode("utf-8")


def pack_metadata(meta: dict) -> bytes:
    """The header's metadata field: zlib of :func:`dumps_json`, or nothing for ``{}``.

    ``ValueError`` where a decoder would refuse it: NaN or infinity, containers nested deeper than
    :data:`hdmesh.io.jsonsafe.MAX_DEPTH`, or more text than it inflates (``min(MAX_META_BYTES,
    256 x compressed + 1 MiB)``).
    """
    if not meta:
        return b""
    problem = check_strict(meta)
    if problem:
        raise ValueError(problem)
    doc = dumps_json(meta)
    packed = zlib.compress(doc, 9)
    if len(doc) > _meta_cap(len(packed)):
        raise ValueError(f"{len(doc)} bytes of JSON, more than a decoder inflates ({_meta_cap(len(packed))})")
    return packed


def _meta_cap(packed_len: int) -> int:
    # inflate no more than the compressed size can honestly justify
    return min(MAX_META_BYTES, 256 * packed_len + 2**20)


@dataclass(frozen=True)
class StreamHeader:
    """Everything the header says (see docs/stream.md, "Header")."""

    dim: int
    flags: int
    level_offset: int  # ``level`` number of the finest level (levels are numbered finest = offset)
    counts: tuple  # nodes per level, coarsest first; counts[-1] = all nodes
    origin: tuple
    scale: float
    bbox_min: tuple
    bbox_max: tuple
    rebuild: str
    meta: dict = field(default_factory=dict)  # {"params", "meta", "levels_info" (coarsest first)}
    stream_length: int = 0
    #: format 1.4's provenance record (FLAG_PROVENANCE): decoded as ``meta["meta"]["encoder"]``
    provenance: str = ""

    @property
    def n_levels(self) -> int:
        return len(self.counts)

    @property
    def new_counts(self) -> list:
        """Nodes first appearing in each layer, coarsest (base) first."""
        return [self.counts[0]] + [self.counts[i] - self.counts[i - 1] for i in range(1, len(self.counts))]

    def _written_meta(self) -> dict:
        """The JSON metadata as written: without what unpacking made of a provenance record (that is written
        as the record again, not as JSON too, which decoders refuse)."""
        doc = self.meta
        if self.provenance and doc.get("meta") == {"encoder": self.provenance}:
            doc = {k: v for k, v in doc.items() if k != "meta"}
        return doc

    def metadata_size(self) -> int:
        """Bytes of the header's metadata field (zlib'd JSON) as written; a provenance record is apart."""
        return len(pack_metadata(self._written_meta()))

    def pack(self) -> bytes:
        d = self.dim
        meta = pack_metadata(self._written_meta())
        name = self.rebuild.encode("ascii")
        identity = all(v == 0.0 for v in self.origin) and self.scale == 1.0
        flags = self.flags | (FLAG_FRAME_IDENTITY if identity else 0) | (FLAG_PROVENANCE if self.provenance else 0)
        parts = [struct.pack("<BB", d, flags), _varint(len(self.counts)), _varint(self.level_offset),
                 _varint(self.stream_length)]
        if not identity:
            parts.append(struct.pack(f"<{d}dd", *self.origin, self.scale))
        parts += [_varint(_zz(v)) for v in self.bbox_min]
        parts += [_varint(b - a) for a, b in zip(self.bbox_min, self.bbox_max)]
        parts += [_varint(c) for c in self.counts]
        parts += [_varint(len(name)), name, _varint(len(meta)), meta]
        if self.provenance:
            text = self.provenance.encode("ascii")
            if len(text) > MAX_PROVENANCE or not all(0x20 <= c <= 0x7E for c in text):
                raise ValueError(f"provenance must be 1..{MAX_PROVENANCE} printable ASCII characters")
            parts += [_varint(len(text)), text]
        return b"".join(parts)

    @classmethod
    def unpack(cls, buf: bytes, metadata: bool = True) -> "StreamHeader":
        """The header of ``buf``; with ``metadata=False`` the JSON metadata is skipped unread
        (``meta`` is then ``{}``): nothing a 1.2 stream's meshes need is in it."""
        r = _Reader(buf, "header")
        dim, flags = r.struct(struct.Struct("<BB"))
        if dim not in (2, 3):
            raise StreamCorruptError(f"header: dimension must be 2 or 3, got {dim}")
        if flags & ~KNOWN_FLAGS:
            raise StreamError(f"header: unknown flag bits 0x{flags & ~KNOWN_FLAGS:02x} (stream made by a newer hdmesh?)")
        n_levels = r.varint()
        if not 1 <= n_levels <= MAX_LEVELS:
            raise StreamCorruptError(f"header: number of levels must be in 1..{MAX_LEVELS}, got {n_levels}")
        level_offset = r.varint()
        if level_offset > MAX_LEVELS:
            raise StreamCorruptError(f"header: first level number {level_offset} out of range")
        stream_length = r.varint()
        if flags & FLAG_FRAME_IDENTITY:
            origin, scale = (0.0,) * dim, 1.0
        else:
            vals = r.struct(struct.Struct(f"<{dim}dd"))
            origin, scale = tuple(vals[:dim]), vals[dim]
            if not all(math.isfinite(v) for v in vals) or not scale > 0:
                raise StreamCorruptError("header: frame origin/scale must be finite with scale > 0")
        bmin = tuple(_unzz(r.varint()) for _ in range(dim))
        span = tuple(r.varint() for _ in range(dim))
        for a, w in zip(bmin, span):
            if not w < MAX_COORD_SPAN or abs(a) >= 2**62:
                raise StreamCorruptError(f"header: coordinate box [{a}, {a + w}] is wider than 2**26")
        bmax = tuple(a + w for a, w in zip(bmin, span))
        problem = frame_problem(origin, scale, bmin, bmax)
        if problem:  # finite but huge: world coordinates would overflow to infinity
            raise StreamCorruptError(f"header: {problem}")
        if max(1, max(span).bit_length()) * dim > MAX_KEY_BITS:
            raise StreamCorruptError(f"header: coordinate box too wide for {dim}D Morton keys "
                                     f"(at most {MAX_KEY_BITS // dim} bits per axis)")
        counts = tuple(r.varint() for _ in range(n_levels))
        if counts[-1] > MAX_NODES:
            raise StreamError(f"header: claims {counts[-1]} nodes (more than {MAX_NODES})")
        if counts[0] < 1 or any(counts[i] < counts[i - 1] for i in range(1, n_levels)):
            raise StreamCorruptError(f"header: level node counts must be >= 1 and grow towards the finest "
                                     f"(no negative new-node counts), got {list(counts)}")
        try:
            rebuild = r.take(r.varint()).decode("ascii")
        except UnicodeDecodeError:
            raise StreamCorruptError("header: rebuild method name is not ASCII") from None
        raw = r.take(r.varint())
        provenance = ""
        if flags & FLAG_PROVENANCE:
            n = r.varint()
            text = r.take(n)
            if not 1 <= n <= MAX_PROVENANCE or not all(0x20 <= c <= 0x7E for c in text):
                raise StreamCorruptError(f"header: provenance must be 1..{MAX_PROVENANCE} printable ASCII characters")
            provenance = text.decode("ascii")
        r.end()
        meta = {}
        if raw and metadata:
            try:
                d = zlib.decompressobj()
                cap = _meta_cap(len(raw))
                text = d.decompress(raw, cap)
                if d.unconsumed_tail or not d.eof or d.unused_data:
                    raise StreamCorruptError("header: metadata is not one complete zlib stream "
                                             f"(or inflates beyond {cap} bytes)")
                # strict and bounded: no NaN / Infinity, no nesting deeper than MAX_DEPTH (a deep
                # document would otherwise end json.loads in a RecursionError)
                meta = loads_bounded(text)
            except (zlib.error, ValueError) as exc:
                if isinstance(exc, StreamError):
                    raise
                raise StreamCorruptError(f"header: metadata unreadable ({exc})") from None
            if not isinstance(meta, dict):
                raise StreamCorruptError("header: metadata must be a JSON object")
        if provenance and metadata:
            if "meta" in meta:
                raise StreamCorruptError("header: a provenance record and a JSON 'meta' both")
            meta = {**meta, "meta": {"encoder": provenance}}
        return cls(dim, flags & ~(FLAG_FRAME_IDENTITY | FLAG_PROVENANCE), level_offset, counts, origin, scale, bmin,
                   bmax, rebuild, meta, stream_length, provenance)


def _varint(v: int) -> bytes:
    """LEB128: 7 bits a byte, least significant first, high bit = more bytes follow."""
    if v < 0:
        raise ValueError("varint of a negative number")
    out = bytearray()
    while True:
        b = v & 0x7F
        v >>= 7
        if v:
            out.append(b | 0x80)
        else:
            out.append(b)
            return bytes(out)


def _zz(v: int) -> int:
    return 2 * v if v >= 0 else -2 * v - 1


def _unzz(u: int) -> int:
    return u >> 1 if not u & 1 else -(u >> 1) - 1


class _Reader:
    def __init__(self, buf, what):
        self.buf, self.pos, self.what = buf, 0, what

    def take(self, n):
        if self.pos + n > len(self.buf):
            raise StreamCorruptError(f"{self.what}: field runs past its end")
        out = bytes(self.buf[self.pos:self.pos + n])
        self.pos += n
        return out

    def struct(self, s):
        return s.unpack(self.take(s.size))

    def varint(self):
        v, shift = 0, 0
        while True:
            (b,) = self.take(1)
            v |= (b & 0x7F) << shift
            if not b & 0x80:
                return v
            shift += 7
            if shift > 63:
                raise StreamCorruptError(f"{self.what}: a varint longer than 64 bits")

    def end(self):
        if self.pos != len(self.buf):
            raise StreamCorruptError(f"{self.what}: {len(self.buf) - self.pos} unexplained bytes at its end")


@dataclass
class ParsedStream:
    """The container read from bytes: header, complete layer payloads, sections."""

    header: StreamHeader
    layers: list  # payload bytes of the complete, CRC-checked layers, coarsest first
    layer_bytes: list  # bytes each complete layer takes in the stream (length + payload + CRC)
    sections: dict
    section_bytes: dict
    header_bytes: int
    complete: bool
    problem: str = ""  # why the stream is incomplete
    minor: int = 0  # the stream's minor format version


def _crc(*parts) -> int:
    c = 0
    for p in parts:
        c = zlib.crc32(p, c)
    return c & 0xFFFFFFFF


def write_stream(header: StreamHeader, layers, sections=()) -> bytes:
    """Assemble a stream; ``header.stream_length`` is filled in here."""
    if len(layers) != header.n_levels:
        raise ValueError("one layer per level is needed")
    body = []
    for payload in layers:
        ln = _varint(len(payload))
        body.append(ln + payload + _U32.pack(_crc(ln, payload)))
    seen = set()
    for tag, payload in sections:
        _check_tag(tag)
        if tag in seen:
            raise ValueError(f"section {tag!r} given twice")
        seen.add(tag)
        ln = _U32.pack(len(payload))
        body.append(tag + ln + payload + _U32.pack(_crc(tag, ln, payload)))
    body = b"".join(body)
    # the stated length is a varint inside the header: iterate until the header's size is stable
    total = 0
    while True:
        hp = StreamHeader(**{**header.__dict__, "stream_length": total}).pack()
        new_total = len(MAGIC) + _PRE.size + len(hp) + 4 + len(body) + 8
        if new_total == total:
            break
        total = new_total
    minor = max([0] + [MINOR_BY_MODE.get(p[0], 0) for p in layers if p]
                + [LAYER_PARAMS_MINOR if header.flags & FLAG_LAYER_PARAMS else 0]
                + [PROVENANCE_MINOR if header.provenance else 0]
                + [MASK_PARENT_MINOR if header.flags & FLAG_MASK_PARENT else 0])
    pre = _PRE.pack(VERSION[0], minor, len(hp))
    head = MAGIC + pre + hp + _U32.pack(_crc(pre, hp))
    out = head + body
    out += END_TAG + _U32.pack(_crc(out, END_TAG))
    assert len(out) == total
    return out


def _peek_varint(data, pos, n):
    """(value, size) of the varint at pos; (None, 0) if the data ends inside it; (-1, 0) if longer
    than 9 bytes."""
    v, shift = 0, 0
    for i in range(10):
        if pos + i >= n:
            return None, 0
        b = data[pos + i]
        v |= (b & 0x7F) << shift
        if not b & 0x80:
            return v, i + 1
        shift += 7
    return -1, 0


def stated_length(data, offset: int = 0) -> int:
    """The total length that the stream starting at ``data[offset]`` states in its header (magic to trailer).

    Reads the magic, the container's pre-header and the header (CRC checked), nothing more: a reader of
    streams written back to back splits them with it.  Raises :class:`StreamError` (truncated:
    :class:`StreamTruncatedError`) where no valid header starts at ``offset``.
    """
    data = memoryview(bytes(data) if not isinstance(data, (bytes, bytearray)) else data)
    n = len(data)
    pos = offset + len(MAGIC)
    if n - offset < len(MAGIC) + _PRE.size:
        raise StreamTruncatedError(f"stream at byte {offset}: truncated in its header", partial=None)
    if bytes(data[offset:pos]) != MAGIC:
        raise StreamError(f"stream at byte {offset}: not an hdmesh stream (bad magic bytes)")
    major, minor, hlen = _PRE.unpack_from(data, pos)
    if major != VERSION[0]:
        raise StreamError(f"stream at byte {offset}: unsupported stream format version {major}.{minor}")
    end = pos + _PRE.size + hlen
    if n < end + 4:
        raise StreamTruncatedError(f"stream at byte {offset}: truncated in its header", partial=None)
    pre, hp = bytes(data[pos:pos + _PRE.size]), bytes(data[pos + _PRE.size:end])
    if _U32.unpack_from(data, end)[0] != _crc(pre, hp):
        raise StreamCorruptError(f"stream at byte {offset}: header CRC-32 mismatch: the stream is damaged")
    return StreamHeader.unpack(hp).stream_length


def _check_tag(tag):
    if not isinstance(tag, bytes) or len(tag) != 4 or not all(0x20 < b < 0x7F for b in tag):
        raise ValueError(f"section tag must be 4 printable ASCII bytes, got {tag!r}")
    if tag == END_TAG:
        raise ValueError(f"section tag {END_TAG!r} is reserved")


def parse_stream(data, metadata: bool = True) -> ParsedStream:
    """Read the container; raise :class:`StreamError` on anything but a clean truncation.

    A stream cut short returns ``complete=False`` with the complete layers it
    holds (``problem`` says where it ends); the caller decides whether that is
    an error.
    """
    data = bytes(data)
    n = len(data)
    if n < len(MAGIC):
        if MAGIC.startswith(data):
            raise StreamTruncatedError(f"stream truncated: {n} bytes, shorter than the magic", partial=None)
        raise StreamError("not an hdmesh stream (bad magic bytes)")
    if data[:len(MAGIC)] != MAGIC:
        raise StreamError("not an hdmesh stream (bad magic bytes)")
    pos = len(MAGIC)
    if n < pos + _PRE.size:
        raise StreamTruncatedError(f"stream truncated in its header ({n} bytes)", partial=None)
    major, minor, hlen = _PRE.unpack_from(data, pos)
    if major != VERSION[0]:
        raise StreamError(f"unsupported stream format version {major}.{minor} (this hdmesh reads {VERSION[0]}.x)")
    if n < pos + _PRE.size + hlen + 4:
        raise StreamTruncatedError(f"stream truncated in its header ({n} bytes, header needs "
                                   f"{pos + _PRE.size + hlen + 4})", partial=None)
    pre = data[pos:pos + _PRE.size]
    hp = data[pos + _PRE.size:pos + _PRE.size + hlen]
    pos += _PRE.size + hlen
    (hcrc,) = _U32.unpack_from(data, pos)
    pos += 4
    if hcrc != _crc(pre, hp):
        raise StreamCorruptError("header CRC-32 mismatch: the stream is damaged")
    header = StreamHeader.unpack(hp, metadata)
    if header.flags & FLAG_LAYER_PARAMS and minor < LAYER_PARAMS_MINOR:
        raise StreamCorruptError(f"header: the layer-parameters flag needs format 1.{LAYER_PARAMS_MINOR}, "
                                 f"the stream says 1.{minor}")
    if header.provenance and minor < PROVENANCE_MINOR:
        raise StreamCorruptError(f"header: the provenance flag needs format 1.{PROVENANCE_MINOR}, the stream says 1.{minor}")
    if header.flags & FLAG_MASK_PARENT and (minor < MASK_PARENT_MINOR or not header.flags & FLAG_LAYER_PARAMS):
        raise StreamCorruptError(f"header: the linked-masks flag needs format 1.{MASK_PARENT_MINOR} and the "
                                 f"layer-parameters flag")
    header_bytes = pos
    total = header.stream_length
    if total < pos + 5 * header.n_levels + 8:
        raise StreamCorruptError(f"header: stream length {total} is too short for {header.n_levels} layers")
    # every new node needs 1/NODES_PER_BYTE byte of layer payload: refuse impossible counts before allocating
    need = sum(-(-c // NODES_PER_BYTE) for c in header.new_counts)
    if need > total - pos:
        raise StreamError(f"header claims {header.counts[-1]} nodes, more than a {total}-byte stream can hold")
    if n > total:
        raise StreamError(f"trailing garbage: {n - total} bytes after the end of the stream")
    truncated = n < total
    layers, layer_bytes = [], []
    problem = ""
    for k, cnt in enumerate(header.new_counts):
        ln, lsize = _peek_varint(data, pos, n)
        if ln is None:
            problem = f"stream truncated in layer {k} (of {header.n_levels})"
            break
        if ln < 0:
            raise StreamCorruptError(f"layer {k}: malformed length")
        end = pos + lsize + ln + 4
        if end > total:
            raise StreamCorruptError(f"layer {k}: length {ln} runs past the stated end of the stream")
        if end > n:
            problem = f"stream truncated in layer {k} (of {header.n_levels})"
            break
        payload = data[pos + lsize:pos + lsize + ln]
        (crc,) = _U32.unpack_from(data, end - 4)
        if crc != _crc(data[pos:pos + lsize], payload):
            raise StreamCorruptError(f"layer {k}: CRC-32 mismatch: the stream is damaged")
        if ln < -(-cnt // NODES_PER_BYTE):
            raise StreamCorruptError(f"layer {k}: {ln} bytes cannot hold {cnt} nodes")
        layers.append(payload)
        layer_bytes.append(end - pos)
        pos = end
    sections, section_bytes = {}, {}
    if len(layers) == header.n_levels:
        while True:
            if pos + 4 > n:
                problem = "stream truncated after its layers (in the sections or trailer)"
                break
            tag = data[pos:pos + 4]
            if tag == END_TAG:
                if pos + 8 > n:
                    problem = "stream truncated in its trailer"
                    break
                if pos + 8 != total:
                    raise StreamCorruptError("trailer found before the stated end of the stream")
                (crc,) = _U32.unpack_from(data, pos + 4)
                if crc != _crc(data[:pos + 4]):
                    raise StreamCorruptError("whole-stream CRC-32 mismatch: the stream is damaged")
                pos += 8
                break
            if pos + 8 > n:
                problem = "stream truncated in a section"
                break
            (ln,) = _U32.unpack_from(data, pos + 4)
            if pos + 12 + ln > total:
                raise StreamCorruptError(f"section {tag!r}: length {ln} runs past the stated end of the stream")
            if pos + 12 + ln > n:
                problem = f"stream truncated in section {tag!r}"
                break
            payload = data[pos + 8:pos + 8 + ln]
            (crc,) = _U32.unpack_from(data, pos + 8 + ln)
            if crc != _crc(data[pos:pos + 8], payload):
                raise StreamCorruptError(f"section {tag!r}: CRC-32 mismatch: the stream is damaged")
            try:
                _check_tag(tag)
            except ValueError:
                raise StreamCorruptError(f"section tag {tag!r} is not 4 printable ASCII bytes") from None
            if tag in sections:
                raise StreamCorruptError(f"section {tag!r} appears twice")
            sections[tag] = payload
            section_bytes[tag] = ln + 12
            pos += 12 + ln
    if truncated and not problem:
        problem = "stream truncated"
    if not truncated and problem:
        raise StreamCorruptError(f"stream structure inconsistent with its stated length ({problem})")
    return ParsedStream(header, layers, layer_bytes, sections, section_bytes, header_bytes, not truncated, problem,
                        minor)
