"""A 3D level's alpha description in binary (format 1.2, docs/stream.md section 6.11).

With ``FLAG_LAYER_PARAMS`` every layer of an ``"alpha3d"`` stream carries its level's alpha
description (:mod:`hdmesh.tetra3d.alpha`) as a length-prefixed block, coded and validated field by
field, so that rebuilding a mesh never reads the JSON metadata:

```
kind   u8     0 hull | 1 global | 2 fixed | 3 local | 4 mask | 5 density
1, 2:  value  f64     finite, >= 0
3:     grid   varint  1..256;  lo 3 x varint(zigzag), |lo| <= 2^32;  extent 3 x varint, 1..2^32;
       values grid^3 x f64, finite, >= 0
4:     ref    f64     finite, > 0: the reference radius of the flags' contexts;
       flags  the rest: range-coded, one per tetrahedron of the level's full Delaunay
              tetrahedralization in mask order (:mod:`hdmesh.codec.coders.masks`)
5:     lo     3 x varint(zigzag), |lo| <= 2^32;  size  varint, a power of two in 1..2^32;
       cells  varint 1..65536;  splits  ceil(cells / 8) bytes, cell j's 0/1 flag in bit j % 8 of byte
              j // 8 (unused high bits 0), a complete octree in preorder no deeper than log2(size);
       values (7 x (number of 1 flags) + 1) x f64, one per leaf, finite, >= 0
```

The description's other keys (``counts``, ``alpha_min``, ``alpha_max``, ``global``, ``optimal``) are
informative only and stay in the metadata (full metadata) or are dropped.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field

import numpy as np

from hdmesh.codec.rangecoder import RangeDecoder, RangeEncoder
from hdmesh.errors import StreamCorruptError

__all__ = ["CRITICAL_KEYS", "CodedMask", "pack_alpha", "unpack_alpha", "layer_alpha", "informative_part",
           "link_masks", "mask_rows"]

KIND_HULL, KIND_GLOBAL, KIND_FIXED, KIND_LOCAL, KIND_MASK, KIND_DENSITY = range(6)
_KINDS = {"hull": KIND_HULL, "global": KIND_GLOBAL, "fixed": KIND_FIXED, "local": KIND_LOCAL, "mask": KIND_MASK,
          "density": KIND_DENSITY}
#: the keys of an alpha description the binary block carries (the rest is informative)
CRITICAL_KEYS = ("mode", "value", "grid", "lo", "extent", "values", "keep", "size", "splits")
_F64 = struct.Struct("<d")


def _varint(v: int) -> bytes:
    """LEB128, as the container's (docs/stream.md section 1)."""
    out = bytearray()
    while True:
        b = v & 0x7F
        v >>= 7
        out.append(b | (0x80 if v else 0))
        if not v:
            return bytes(out)


def _zz(v: int) -> int:
    return 2 * v if v >= 0 else -2 * v - 1


@dataclass(frozen=True)
class CodedMask:
    """A level's keep flags as the stream holds them, decoded once the level's full Delaunay
    tetrahedra are known (:meth:`flags`).  In a format 1.4 stream with ``FLAG_MASK_PARENT`` a mask whose
    next coarser level also carries one is linked to it (``parent``): its flags are coded with the coarser level's flag of each shared tetrahedron as a context
    (docs/stream.md 6.11), so that level's flags are decoded first (:meth:`result`, kept in ``cache``;
    ``n``: the mask's own level's node count, for that)."""

    coded: bytes
    ref: float
    parent: "CodedMask | None" = field(default=None, compare=False, repr=False)
    n: int = field(default=-1, compare=False)
    cache: dict = field(default_factory=dict, compare=False, repr=False)

    def flags(self, points, full_tets, order=None, neighbors=None) -> np.ndarray:
        """The flags in mask order; ``order`` = :func:`hdmesh.tetra3d.alpha.mask_order` of the
        tetrahedra where the caller has it already, ``neighbors`` their face neighbours (rows of
        ``full_tets``, -1 on the hull) likewise: then they are renumbered, not matched again."""
        from hdmesh.codec.coders.masks import decode_mask
        from hdmesh.kernel.canonical import is_canonical_array
        from hdmesh.tetra3d.alpha import mask_order

        t = np.asarray(full_tets, dtype=np.int64).reshape(-1, 4)
        if order is None:
            order = mask_order(points, t)
        nb = None
        if neighbors is not None:
            position = np.empty(len(t), dtype=np.int64)
            position[order] = np.arange(len(t))
            nb = np.asarray(neighbors, dtype=np.int64)[order]
            nb = np.where(nb >= 0, position[np.maximum(nb, 0)], -1)
        par = None
        if self.parent is not None:
            from hdmesh.codec.coders.masks import parent_flags

            if not is_canonical_array(t):  # every caller's tetrahedra are canonical; a safe path otherwise
                raise StreamCorruptError("a linked mask needs its level's tetrahedra in canonical form")
            coarse, coarse_keep = self.parent.result(points)
            par = parent_flags(t, coarse, coarse_keep)[order]
        flags = decode_mask(RangeDecoder(self.coded), points, t[order], self.ref, nb, par)
        keep = np.empty(len(t), dtype=bool)
        keep[order] = flags
        self.cache["result"] = (t, keep)  # for a finer level's mask (its parent context)
        return flags

    def result(self, points):
        """``(tetrahedra, keep)``: this level's full canonical Delaunay tetrahedra and their flags (row by
        row), decoded where no earlier call did (ids ``0 .. n - 1`` of ``points``, the levels nested)."""
        if "result" not in self.cache:
            from hdmesh.kernel.api import delaunay3d

            pts = np.ascontiguousarray(np.asarray(points)[:self.n], dtype=np.int64)
            self.flags(pts, np.asarray(delaunay3d(pts), dtype=np.int64))
        return self.cache["result"]


def link_masks(descs, counts) -> None:
    """Format 1.4, ``FLAG_MASK_PARENT``: link each mask description of ``descs`` (the levels' alpha
    descriptions, coarsest first; ``counts`` their node counts) to the next coarser level's mask, in place."""
    from dataclasses import replace

    prev = None
    for i, d in enumerate(descs):
        if isinstance(d, dict) and isinstance(d.get("keep"), CodedMask):
            d["keep"] = prev = replace(d["keep"], parent=prev, n=int(counts[i]), cache={})
        else:
            prev = None


def mask_rows(full_tets, keep_in_mask_order, order):
    """``(tetrahedra, keep)``: a mask level's full canonical tetrahedra and their flags row by row (the
    description holds them in mask order, ``order`` = :func:`hdmesh.tetra3d.alpha.mask_order` of the
    tetrahedra), what a finer level's :func:`pack_alpha` takes as ``parent``."""
    t = np.asarray(full_tets, dtype=np.int64).reshape(-1, 4)
    keep = np.empty(len(t), dtype=bool)
    keep[order] = np.asarray(keep_in_mask_order, dtype=bool)
    return t, keep


def informative_part(desc: dict) -> dict:
    """The keys of ``desc`` the binary block does not carry."""
    return {k: v for k, v in desc.items() if k not in CRITICAL_KEYS}


def pack_alpha(desc: dict, points=None, full_tets=None, ref: float | None = None, parent=None, order=None) -> bytes:
    """The binary block of ``desc``; a mask needs the level's integer ``points``, its full Delaunay
    tetrahedra (any order; canonical with ``parent``) and a reference radius ``ref`` > 0 (the encoder's
    choice).  ``parent`` (format 1.4, ``FLAG_MASK_PARENT``): the next coarser level's ``(tetrahedra, keep)``,
    its full canonical tetrahedra and their flags row by row, as :func:`mask_rows` gives them.  ``order``:
    :func:`hdmesh.tetra3d.alpha.mask_order` of the tetrahedra where the caller has it."""
    mode = desc["mode"]
    out = bytearray([_KINDS[mode]])
    if mode in ("global", "fixed"):
        out += _F64.pack(float(desc["value"]))
    elif mode == "local":
        out += _varint(int(desc["grid"]))
        for v in desc["lo"]:
            out += _varint(_zz(int(v)))
        for v in desc["extent"]:
            out += _varint(int(v))
        out += np.asarray(desc["values"], dtype="<f8").tobytes()
    elif mode == "density":
        for v in desc["lo"]:
            out += _varint(_zz(int(v)))
        splits = [int(v) for v in desc["splits"]]
        out += _varint(int(desc["size"])) + _varint(len(splits))
        packed = bytearray((len(splits) + 7) // 8)
        for j, f in enumerate(splits):
            packed[j // 8] |= f << (j % 8)
        out += bytes(packed) + np.asarray(desc["values"], dtype="<f8").tobytes()
    elif mode == "mask":
        from hdmesh.codec.coders.masks import encode_mask
        from hdmesh.tetra3d.alpha import mask_order

        if not (ref is not None and math.isfinite(ref) and ref > 0):
            raise ValueError(f"a mask needs a finite reference radius > 0, got {ref!r}")
        t = np.asarray(full_tets, dtype=np.int64).reshape(-1, 4)
        if order is None:
            order = mask_order(points, t)
        keep = np.asarray(desc["keep"], dtype=bool)
        if len(keep) != len(t):
            raise ValueError(f"the level's mask has {len(keep)} flags for {len(t)} tetrahedra")
        par = None
        if parent is not None:
            from hdmesh.codec.coders.masks import parent_flags

            par = parent_flags(t, *parent)[order]
        enc = RangeEncoder()
        encode_mask(enc, points, t[order], keep, ref, par)
        out += _F64.pack(float(ref)) + enc.finish()
    return bytes(out)


class _Block:
    def __init__(self, data: bytes, what: str):
        self.data, self.pos, self.what = data, 0, what

    def need(self, n: int):
        if self.pos + n > len(self.data):
            raise StreamCorruptError(f"{self.what}: the alpha parameters end early")

    def u8(self) -> int:
        self.need(1)
        self.pos += 1
        return self.data[self.pos - 1]

    def f64(self, name: str, positive=False) -> float:
        self.need(8)
        (v,) = _F64.unpack_from(self.data, self.pos)
        self.pos += 8
        if not math.isfinite(v) or v < 0 or (positive and v == 0):
            raise StreamCorruptError(f"{self.what}: alpha {name} must be finite and {'>' if positive else '>='} 0, "
                                     f"got {v!r}")
        return v

    def varint(self, name: str, lo: int, hi: int) -> int:
        v, shift = 0, 0
        while True:
            b = self.u8()
            v |= (b & 0x7F) << shift
            if not b & 0x80:
                break
            shift += 7
            if shift > 63:
                raise StreamCorruptError(f"{self.what}: alpha {name}: a varint longer than 64 bits")
        if not lo <= v <= hi:
            raise StreamCorruptError(f"{self.what}: alpha {name} = {v} outside {lo}..{hi}")
        return v

    def end(self):
        if self.pos != len(self.data):
            raise StreamCorruptError(f"{self.what}: {len(self.data) - self.pos} unexplained bytes after the alpha "
                                     f"parameters")


def layer_alpha(payload: bytes, what: str) -> dict:
    """The alpha description a layer's payload carries (``mode u8 | n_new varint | params_len varint |
    params``, docs/stream.md section 5), by :func:`unpack_alpha`."""
    b = _Block(bytes(payload), what)
    b.u8()
    b.varint("layer node count", 0, 2**64)
    n = b.varint("parameters' length", 0, len(payload))
    b.need(n)
    return unpack_alpha(b.data[b.pos:b.pos + n], what)


def unpack_alpha(data: bytes, what: str) -> dict:
    """The alpha description of a binary block, every field checked; a mask's flags stay coded
    (a :class:`CodedMask` under ``"keep"``)."""
    b = _Block(bytes(data), what)
    kind = b.u8()
    if kind == KIND_HULL:
        b.end()
        return {"mode": "hull"}
    if kind in (KIND_GLOBAL, KIND_FIXED):
        v = b.f64("value")
        b.end()
        return {"mode": "global" if kind == KIND_GLOBAL else "fixed", "value": v}
    if kind == KIND_LOCAL:
        g = b.varint("grid", 1, 256)
        lo = []
        for _ in range(3):
            u = b.varint("lo", 0, 2**33)
            lo.append(u // 2 if u % 2 == 0 else -(u + 1) // 2)
        extent = [b.varint("extent", 1, 2**32) for _ in range(3)]
        b.need(8 * g**3)  # before allocating: the values must be there
        vals = np.frombuffer(b.data, dtype="<f8", count=g**3, offset=b.pos)
        b.pos += 8 * g**3
        if not (np.isfinite(vals).all() and (vals >= 0).all()):
            raise StreamCorruptError(f"{what}: alpha values must be finite and >= 0")
        b.end()
        return {"mode": "local", "grid": g, "lo": lo, "extent": extent, "values": [float(v) for v in vals]}
    if kind == KIND_DENSITY:
        return _unpack_density(b, what)
    if kind == KIND_MASK:
        ref = b.f64("reference radius", positive=True)
        return {"mode": "mask", "keep": CodedMask(b.data[b.pos:], ref)}
    raise StreamCorruptError(f"{what}: unknown alpha kind {kind}")


def _unpack_density(b: _Block, what: str) -> dict:
    """Kind 5: the octree regions of density alpha (:mod:`hdmesh.tetra3d.octree`), every field checked
    before the values are read."""
    from hdmesh.tetra3d.octree import DENSITY_MAX_CELLS, density_description_problem, leaf_count

    lo = []
    for _ in range(3):
        u = b.varint("lo", 0, 2**33)
        lo.append(u // 2 if u % 2 == 0 else -(u + 1) // 2)
    size = b.varint("size", 1, 2**32)
    if size & (size - 1):
        raise StreamCorruptError(f"{what}: alpha size = {size} is not a power of two")
    cells = b.varint("cells", 1, DENSITY_MAX_CELLS)
    nbytes = (cells + 7) // 8
    b.need(nbytes)
    bits = np.unpackbits(np.frombuffer(b.data, dtype=np.uint8, count=nbytes, offset=b.pos), bitorder="little")
    b.pos += nbytes
    if bits[cells:].any():
        raise StreamCorruptError(f"{what}: alpha splits: bits set past the last cell")
    splits = [int(v) for v in bits[:cells]]
    nleaf = leaf_count(splits)
    b.need(8 * nleaf)
    vals = np.frombuffer(b.data, dtype="<f8", count=nleaf, offset=b.pos)
    b.pos += 8 * nleaf
    b.end()
    desc = {"mode": "density", "lo": lo, "size": size, "splits": splits, "values": [float(v) for v in vals]}
    problem = density_description_problem(desc)
    if problem:
        raise StreamCorruptError(f"{what}: {problem}")
    return desc
