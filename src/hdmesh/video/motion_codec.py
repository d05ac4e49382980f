"""Coded node motion: the ``MOTN`` section of an .hdm stream (format in docs/stream_motion.md).

Every node's displacement from frame t-1 to frame t is coded once per frame,
at the coarsest level the node belongs to (the base codes its nodes, each
finer level the nodes it adds), nodes in the lexicographic (x, y) order of
their frame-0 positions (not by node id: a stream decoder may number nodes
otherwise), in quarter pixels -- the exact integers the
tracker used (:mod:`hdmesh.video.tracking`), so decoded meshes equal the
encoder's.  Per frame and level a 2-bit *mode* picks the predictor:

* base level: 0 = zero motion, 1 = temporal (the node's previous displacement);
* finer levels: 0 = spatial (exact piecewise-affine interpolation of the
  coarser level's displacements, :func:`~hdmesh.video.tracking.predict_from_coarser`),
  1 = temporal, 2 = spatio-temporal (previous displacement + the spatial
  interpolation of the coarser level's change of displacement).

The encoder takes the mode with the smallest sum of absolute residuals (ties:
lowest mode).  Residuals are binarized (zero flag, sign, Exp-Golomb prefix
with adaptive contexts, raw suffix) and coded with an adaptive binary range
coder (the LZMA one: 11-bit probabilities, shift 5).  Each level is its own
chunk coded through all frames, so a decoder that wants the coarsest j levels
reads j chunks and stops (progressive motion).

``bits`` per frame per level are the information content of the coded
decisions, ``-sum log2 p``, which the decoder reproduces; a chunk's real size
is that sum plus at most 40 bits of coder flush and 32 bits of length field.
"""

from __future__ import annotations

import math
import os
import struct

import numpy as np

from hdmesh.errors import StreamCorruptError, StreamError, StreamLimitError, StreamTruncatedError
from hdmesh.io.interop import meshio_mesh
from hdmesh.video.tracking import QUARTER, new_nodes_per_level, point_rank, predict_from_coarser

__all__ = ["FORMAT_VERSION", "TAG", "encode_motion", "decode_motion", "write_decoded_frames", "write_frame_vtu",
           "MotionStream"]

TAG = b"MOTN"
FORMAT_VERSION = 1
_MAGIC = b"HDMV"
_HEADER = struct.Struct("<4sBBIIIB")  # magic, version, precision bits, frames, nodes, first frame, levels

_PROB_BITS = 11
_PROB_ONE = 1 << _PROB_BITS
_MOVE = 5
_TOP = 1 << 24
_N_PREFIX = 20
#: an adaptive decision costs at least -log2(2017/2048) = 0.022 bits (shift 5): a chunk of ``size``
#: bytes holds at most about 364 x size of them; 512 x (size + 8) is the bound a decoder checks
DECISIONS_PER_BYTE = 512
#: decoding limits (keyword options of decode_motion): frames, and frames x nodes (16 bytes each)
DEFAULT_MAX_FRAMES = 2**16
DEFAULT_MAX_FRAME_NODES = 2**26


class _Models:
    """Adaptive bit models of one chunk."""

    def __init__(self):
        self.mode = [_PROB_ONE // 2] * 3
        self.zero = [_PROB_ONE // 2] * 2
        self.sign = [_PROB_ONE // 2] * 2
        self.prefix = [[_PROB_ONE // 2] * _N_PREFIX for _ in range(2)]


def _cost(p: int, bit: int) -> float:
    return -math.log2((p if bit == 0 else _PROB_ONE - p) / _PROB_ONE)


class _Encoder:
    def __init__(self):
        self.low = 0
        self.range = 0xFFFFFFFF
        self.cache = 0
        self.cache_size = 1
        self.out = bytearray()
        self.bits = 0.0

    def _shift_low(self):
        if self.low < 0xFF000000 or self.low >= (1 << 32):
            carry = self.low >> 32
            temp = self.cache
            while True:
                self.out.append((temp + carry) & 0xFF)
                temp = 0xFF
                self.cache_size -= 1
                if self.cache_size == 0:
                    break
            self.cache = (self.low >> 24) & 0xFF
        self.cache_size += 1
        self.low = (self.low & 0x00FFFFFF) << 8

    def bit(self, probs, i, bit):
        p = probs[i]
        self.bits += _cost(p, bit)
        bound = (self.range >> _PROB_BITS) * p
        if bit == 0:
            self.range = bound
            probs[i] = p + ((_PROB_ONE - p) >> _MOVE)
        else:
            self.low += bound
            self.range -= bound
            probs[i] = p - (p >> _MOVE)
        while self.range < _TOP:
            self.range <<= 8
            self._shift_low()

    def direct(self, value, nbits):
        for j in range(nbits - 1, -1, -1):
            self.range >>= 1
            if (value >> j) & 1:
                self.low += self.range
            self.bits += 1.0
            while self.range < _TOP:
                self.range <<= 8
                self._shift_low()

    def finish(self) -> bytes:
        for _ in range(5):
            self._shift_low()
        return bytes(self.out)


class _Decoder:
    def __init__(self, data: bytes):
        self.data = data
        self.pos = 0
        self.range = 0xFFFFFFFF
        self.code = 0
        self.bits = 0.0
        for _ in range(5):
            self.code = (self.code << 8) | self._byte()

    def _byte(self):
        if self.pos >= len(self.data):
            raise StreamTruncatedError("motion chunk ends early")
        b = self.data[self.pos]
        self.pos += 1
        return b

    def bit(self, probs, i):
        p = probs[i]
        bound = (self.range >> _PROB_BITS) * p
        if self.code < bound:
            self.range = bound
            probs[i] = p + ((_PROB_ONE - p) >> _MOVE)
            bit = 0
        else:
            self.code -= bound
            self.range -= bound
            probs[i] = p - (p >> _MOVE)
            bit = 1
        self.bits += _cost(p, bit)
        while self.range < _TOP:
            self.range <<= 8
            self.code = ((self.code << 8) | self._byte()) & 0xFFFFFFFF
        return bit

    def direct(self, nbits):
        value = 0
        for _ in range(nbits):
            self.range >>= 1
            if self.code >= self.range:
                self.code -= self.range
                b = 1
            else:
                b = 0
            value = (value << 1) | b
            self.bits += 1.0
            while self.range < _TOP:
                self.range <<= 8
                self.code = ((self.code << 8) | self._byte()) & 0xFFFFFFFF
        return value


def _put_int(enc, models, comp, r):
    enc.bit(models.zero, comp, int(r != 0))
    if r == 0:
        return
    enc.bit(models.sign, comp, int(r < 0))
    m = abs(r)  # >= 1: Exp-Golomb of m: prefix e = floor(log2 m), suffix e bits
    e = m.bit_length() - 1
    for j in range(e):
        enc.bit(models.prefix[comp], min(j, _N_PREFIX - 1), 1)
    enc.bit(models.prefix[comp], min(e, _N_PREFIX - 1), 0)
    if e:
        enc.direct(m - (1 << e), e)


def _get_int(dec, models, comp):
    if not dec.bit(models.zero, comp):
        return 0
    neg = dec.bit(models.sign, comp)
    e = 0
    while dec.bit(models.prefix[comp], min(e, _N_PREFIX - 1)):
        e += 1
        if e > 40:
            raise StreamCorruptError("motion chunk: impossible residual length")
    m = (1 << e) + (dec.direct(e) if e else 0)
    return -m if neg else m


def _put_mode(enc, models, mode):
    enc.bit(models.mode, 0, int(mode != 0))
    if mode != 0:
        enc.bit(models.mode, 1, int(mode == 2))


def _get_mode(dec, models):
    if not dec.bit(models.mode, 0):
        return 0
    return 2 if dec.bit(models.mode, 1) else 1


def _predictions(hierarchy, k, ids, qprev, disp, dprev, rank):
    """The candidate predictions (list indexed by mode) of the displacements of ``ids`` at level k."""
    if k == hierarchy.n_levels - 1:
        return [np.zeros((len(ids), 2), dtype=np.int64), dprev[ids]]
    coarse = hierarchy.levels[k + 1]
    spatial = predict_from_coarser(qprev, disp, coarse, ids, rank)
    change = predict_from_coarser(qprev, disp - dprev, coarse, ids, rank)
    return [spatial, dprev[ids], dprev[ids] + change]


class MotionStream:
    """A decoded (or about to be encoded) motion section: ``qpositions`` (T, N, 2) int64 and bits (T-1, L)."""

    def __init__(self, qpositions, bits, first_frame=0, chunk_bytes=()):
        self.qpositions = qpositions
        self.bits = bits
        self.first_frame = first_frame
        self.chunk_bytes = tuple(chunk_bytes)

    @property
    def positions(self):
        """Positions in pixels (T, N, 2) float64; NaN for nodes of levels not decoded."""
        p = self.qpositions.astype(np.float64) / QUARTER
        p[self.qpositions < 0] = np.nan
        return p


def encode_motion(track_or_positions, hierarchy=None, *, first_frame: int = 0):
    """Code the node motion of a track as the ``MOTN`` payload.

    Parameters
    ----------
    track_or_positions : :class:`hdmesh.video.Track` or ndarray of shape (T, N, 2), int64
        A track (its ``qpositions`` and ``hierarchy``) or quarter-pixel positions.
    hierarchy : Hierarchy, optional
        Needed when positions are given.

    Returns
    -------
    payload : bytes
    bits : ndarray of shape (T - 1, L), float64
        Bits of frame t (row t - 1) at level k (column k), mode included.
    """
    if hierarchy is None:
        hierarchy = track_or_positions.hierarchy
        q = np.asarray(track_or_positions.qpositions, dtype=np.int64)
        first_frame = int(track_or_positions.frame_numbers[0])
    else:
        q = np.asarray(track_or_positions, dtype=np.int64)
    n_frames, n_nodes = q.shape[0], q.shape[1]
    if n_nodes != len(hierarchy.points) or not np.array_equal(q[0], QUARTER * hierarchy.points):
        raise StreamError("motion: frame 0 positions must be the hierarchy's points (in quarter pixels)")
    n_levels = hierarchy.n_levels
    new_ids = new_nodes_per_level(hierarchy)
    rank = point_rank(hierarchy.points)
    bits = np.zeros((max(n_frames - 1, 0), n_levels))
    chunks = []
    for k in range(n_levels - 1, -1, -1):
        ids = new_ids[k]
        enc, models = _Encoder(), _Models()
        dprev = np.zeros((n_nodes, 2), dtype=np.int64)
        for t in range(1, n_frames):
            disp = q[t] - q[t - 1]
            before = enc.bits
            cands = _predictions(hierarchy, k, ids, q[t - 1], disp, dprev, rank)
            costs = [int(np.abs(disp[ids] - c).sum()) for c in cands]
            mode = int(np.argmin(costs))
            _put_mode(enc, models, mode)
            res = (disp[ids] - cands[mode]).tolist()
            for rx, ry in res:
                _put_int(enc, models, 0, rx)
                _put_int(enc, models, 1, ry)
            bits[t - 1, k] = enc.bits - before
            dprev = disp
        chunks.append(enc.finish())
    head = _HEADER.pack(_MAGIC, FORMAT_VERSION, 2, n_frames, n_nodes, first_frame, n_levels)
    body = b"".join(struct.pack("<I", len(c)) + c for c in chunks)
    return head + body, bits


def _chunk_sizes(data, n_levels, want):
    """(offset, size) of the chunks of the coarsest ``want`` levels, coarsest first."""
    pos, out = _HEADER.size, []
    for k in range(n_levels - 1, n_levels - 1 - want, -1):
        if pos + 4 > len(data):
            raise StreamTruncatedError(f"motion section ends before level {k}")
        (size,) = struct.unpack_from("<I", data, pos)
        pos += 4
        if pos + size > len(data):
            raise StreamTruncatedError(f"motion section: level {k} chunk is cut short")
        out.append((pos, size))
        pos += size
    return out


def decode_motion(payload: bytes, hierarchy, *, levels: int | None = None, max_frames: int = DEFAULT_MAX_FRAMES,
                  max_frame_nodes: int = DEFAULT_MAX_FRAME_NODES) -> MotionStream:
    """Rebuild every frame's node positions from a ``MOTN`` payload.

    Parameters
    ----------
    payload : bytes
    hierarchy : Hierarchy
        The hierarchy the motion belongs to (frame 0).
    levels : int, optional
        Decode only the coarsest ``levels`` levels (default: all); positions of
        nodes of finer levels are then -1 in ``qpositions`` (NaN in ``positions``).
    max_frames, max_frame_nodes : int
        Limits (docs/stream.md 3.1): frames (2**16), frames x nodes (2**26, 1 GiB of
        positions): :class:`~hdmesh.errors.StreamLimitError` beyond them.  Each decoded
        level's chunk must also be large enough for its frames x nodes decisions
        (``DECISIONS_PER_BYTE``), else :class:`~hdmesh.errors.StreamCorruptError`;
        both are checked before the positions are allocated.

    Returns
    -------
    :class:`MotionStream` with ``qpositions`` (T, N, 2) int64 (quarter pixels),
    ``positions`` (float64 pixels) and ``bits`` (T - 1, L).
    """
    data = bytes(payload)
    if len(data) < _HEADER.size:
        raise StreamTruncatedError("motion section shorter than its header")
    magic, version, prec, n_frames, n_nodes, first, n_levels = _HEADER.unpack_from(data, 0)
    if magic != _MAGIC:
        raise StreamCorruptError("motion section: bad magic (not an hdmesh motion payload)")
    if version > FORMAT_VERSION:
        raise StreamError(f"motion section version {version} is newer than this hdmesh ({FORMAT_VERSION})")
    if prec != 2:
        raise StreamCorruptError(f"motion section: unsupported precision {prec}")
    if n_nodes != len(hierarchy.points) or n_levels != hierarchy.n_levels:
        raise StreamError(f"motion section is for {n_nodes} nodes in {n_levels} levels, the hierarchy has "
                          f"{len(hierarchy.points)} nodes in {hierarchy.n_levels} levels")
    want = n_levels if levels is None else max(1, min(int(levels), n_levels))
    if n_frames < 1:
        raise StreamCorruptError("motion section: no frame (frame 0 is the hierarchy's)")
    if n_frames > max_frames:
        raise StreamLimitError(f"motion section has {n_frames} frames, more than max_frames={max_frames}",
                               "max_frames")
    if n_frames * n_nodes > max_frame_nodes:
        raise StreamLimitError(f"motion section has {n_frames} frames of {n_nodes} nodes, more than "
                               f"max_frame_nodes={max_frame_nodes}", "max_frame_nodes")
    new_ids = new_nodes_per_level(hierarchy)
    chunks = _chunk_sizes(data, n_levels, want)
    for j, (_, size) in enumerate(chunks):
        k = n_levels - 1 - j
        need = max(n_frames - 1, 0) * (1 + 2 * len(new_ids[k]))  # a mode a frame, a zero flag a component
        if need > DECISIONS_PER_BYTE * (size + 8):
            raise StreamCorruptError(f"motion section: level {k} chunk of {size} bytes cannot hold {n_frames} "
                                     f"frames of {len(new_ids[k])} nodes")
    rank = point_rank(hierarchy.points)
    q = np.full((n_frames, n_nodes, 2), -1, dtype=np.int64)
    q[0] = QUARTER * hierarchy.points
    bits = np.zeros((max(n_frames - 1, 0), n_levels))
    sizes = []
    # the nodes of the levels decoded so far (a mask, not q >= 0: a node tracked out of the frame's top
    # or left edge has a negative position, which the -1 of "not decoded" must not hide)
    known = np.zeros((n_nodes, 1), dtype=bool)
    for j, (pos, size) in enumerate(chunks):
        k = n_levels - 1 - j
        chunk = data[pos:pos + size]
        sizes.append(size)
        dec, models = _Decoder(chunk), _Models()
        ids = new_ids[k]
        dprev = np.zeros((n_nodes, 2), dtype=np.int64)
        for t in range(1, n_frames):
            # displacements of coarser nodes are known (decoded before); ours are filled in below
            disp = np.where(known, q[t] - q[t - 1], 0)
            before = dec.bits
            mode = _get_mode(dec, models)
            cands = _predictions(hierarchy, k, ids, q[t - 1], disp, dprev, rank)
            if mode >= len(cands):
                raise StreamCorruptError(f"motion section: level {k} frame {t} has an invalid mode {mode}")
            res = np.array([[_get_int(dec, models, 0), _get_int(dec, models, 1)] for _ in range(len(ids))],
                           dtype=np.int64).reshape(-1, 2)
            disp[ids] = cands[mode] + res
            q[t, ids] = q[t - 1, ids] + disp[ids]
            bits[t - 1, k] = dec.bits - before
            dprev = disp
        known[ids] = True
    return MotionStream(q, bits, first, sizes)


def write_frame_vtu(path, positions, level, *, frame: int | None = None) -> None:
    """Write one level of the mesh with nodes at ``positions`` (N, 2) (global ids, image coordinates) as
    VTU, in the viewers' frame of the level files (:func:`hdmesh.io.vtkfiles.y_up`: ``x = column,
    y = -row``), with field data ``level``, ``y_up`` and ``frame`` (when given)."""
    from hdmesh.io.vtkfiles import write_vtu, y_up

    pts, tris = y_up(np.asarray(positions, dtype=np.float64)[level.node_ids], level.local_simplices())
    mesh = meshio_mesh(pts, tris, {"node_id": level.node_ids, "is_boundary": level.is_boundary})
    field = {"level": np.array([level.level]), "y_up": np.array([1])}
    if frame is not None:
        field["frame"] = np.array([int(frame)])
    # raw base64 binary: byte-stable and without meshio's warning about ASCII VTU
    write_vtu(path, mesh, field, compression=None)


def write_decoded_frames(folder, hierarchy, payload, *, levels: int | None = None, **limits) -> list[dict]:
    """Decode a ``MOTN`` payload and write ``frame_<t>_level_<k>.vtu`` (``t`` four digits, ``k`` as the level
    files pad it: ``frame_0003_level_02.vtu``) for every frame and decoded level, with ``frames_level_<k>.pvd``
    per level and ``frames.pvd`` (the finest decoded level): ParaView
    collections that play the frames as time steps.

    Returns one row per frame: ``frame`` (0-based index in the section),
    ``source_frame`` (the frame number in the input video) and ``bits`` (level
    -> bits of that frame's motion at that level; frame 0 is the geometry and
    has none).
    """
    ms = decode_motion(payload, hierarchy, levels=levels, **limits)
    n_frames = ms.qpositions.shape[0]
    want = hierarchy.n_levels if levels is None else max(1, min(int(levels), hierarchy.n_levels))
    decoded = range(hierarchy.n_levels - want, hierarchy.n_levels)
    pos = ms.positions
    from hdmesh.io.outputs import write_pvd
    from hdmesh.io.vtkfiles import level_name_width

    width = level_name_width(lv.level for lv in hierarchy.levels)
    rows = []
    steps = {k: [] for k in decoded}
    for t in range(n_frames):
        for k in decoded:
            lv = hierarchy.levels[k]
            name = f"frame_{t:04d}_level_{lv.level:0{width}d}.vtu"
            write_frame_vtu(os.path.join(folder, name), pos[t], lv, frame=t)
            steps[k].append((t, name))
        row = {"frame": t, "source_frame": ms.first_frame + t}
        if t > 0:
            row["bits"] = {str(hierarchy.levels[k].level): round(float(ms.bits[t - 1, k]), 3) for k in decoded}
        rows.append(row)
    for k in decoded:
        write_pvd(os.path.join(folder, f"frames_level_{hierarchy.levels[k].level:0{width}d}.pvd"), steps[k])
    write_pvd(os.path.join(folder, "frames.pvd"), steps[min(decoded)])
    return rows
