"""``.hdm`` bytes -> Hierarchy (see ``docs/stream.md``).

Layers are decoded coarsest first; each adds its new nodes (ids following the
coarser level's, in lexicographic order of position), its loops (2D) and its
``is_boundary`` flags.  Level meshes (:mod:`hdmesh.codec.levels`): for the
built-in rebuilds one Delaunay triangulation (2D, :mod:`hdmesh.kernel.incremental2d`)
or tetrahedralization (3D, :mod:`hdmesh.kernel.incremental3d`) is grown coarse to fine
by the kernel's insertion, and each level is cut from it (2D: its loops inserted
into a copy; 3D: its alpha filter) — "incremental".  Where that path is off or
does not apply, the opt-in local paths ("inserted", "derived": local removal of
the independent set from the next finer level) or a build from scratch
("built", "rebuilt") take over.  ``DecodedStream.level_sources`` says which way
each level went.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hdmesh.codec.coders.alpha_params import CodedMask, layer_alpha, link_masks
from hdmesh.codec.coders.chains import decode_chains, decode_loop_refinement, loop_segments_of
from hdmesh.codec.coders.children import decode_children
from hdmesh.codec.coders.faces import decode_on_faces
from hdmesh.codec.coders.kdbox import decode_kd_mode
from hdmesh.codec.coders.points import box_bits, decode_point_set
from hdmesh.codec.coders.holes import decode_in_holes, decode_in_triangles
from hdmesh.codec.format import StreamHeader, _Reader, parse_stream, stream_bytes
from hdmesh.codec.layers import base_loop_mesh_input, loop_triangles, tets_boundary
from hdmesh.codec.layer_nodes import frozen, lex_keys, merge_new_nodes, refine_loops
from hdmesh.codec.levels import Alpha3DDeriver, NotDerivable, get_deriver, get_incremental
from hdmesh.codec.limits import DecodeLimits, check_stream, repeated_levels
from hdmesh.codec.rangecoder import BitModel, RangeDecoder
from hdmesh.codec.registry import get_rebuilder, info_problem, rebuild_info_keys
from hdmesh.codec.syntax import (FLAG_LAYER_PARAMS, CTX_BASE, CTX_CHILD, CTX_LOOP, CTX_NEW, CTX_OLD, DEFAULT_MAX_LOOPS,
                                 FLAG_BOUNDARY_STORED, FLAG_MASK_PARENT, MAX_LEVELS, KD_MODES, MODE_CHILDREN,
                                 MODE_FACES, MODE_MORTON, MODE_HOLES, MODE_NAMES, MODE_TRIANGLES, N_BIT_CTX, TRIANGLE_MODES, misc_model)
from hdmesh.errors import (HdmeshError, OptionError, StreamCorruptError, StreamError, StreamLimitError,
                           StreamTruncatedError)
from hdmesh.kernel.canonical import as_canonical
from hdmesh.kernel.incremental2d import IncrementalCDT, Unsupported
from hdmesh.mesh import Frame, Hierarchy, Level

__all__ = ["decode", "decode_stream", "read_info", "DecodedStream"]


@dataclass(frozen=True)
class DecodedStream:
    """What :func:`decode_stream` read.

    ``hierarchy`` holds the decoded levels (the coarsest ``levels_decoded``) or
    None when not even the base layer is complete; ``complete`` is False for a
    truncated stream (``problem`` says where it ends).

    Examples
    --------
    >>> from hdmesh.codec import decode_stream, encode; from hdmesh.mesh import Frame, Hierarchy, Level
    >>> h = Hierarchy("2d", [[0, 0], [0, 4], [4, 0], [4, 4]],
    ...               [Level(0, range(4), [[0, 2, 1], [1, 2, 3]], [1] * 4, [[0, 2, 3, 1]])], Frame.identity(2))
    >>> ds = decode_stream(encode(h))
    >>> ds.complete, ds.levels_decoded, ds.hierarchy == h
    (True, 1, True)
    """

    hierarchy: Hierarchy | None
    sections: dict
    complete: bool
    levels_decoded: int
    n_levels: int
    header: StreamHeader
    header_bytes: int
    layer_bytes: tuple  # bytes per complete layer, coarsest (base) first
    section_bytes: dict = field(default_factory=dict)
    problem: str = ""
    #: how each decoded level's mesh was made, coarsest first: "built" (the rebuild method from
    #: scratch), "incremental" (2D: the coarser level's triangulation continued by insertion),
    #: "inserted" (2D, opt-in: Lawson-flip insertion into the coarser CDT), "derived" (local
    #: removal from the next finer level, module levels.py), "rebuilt" (a precondition of the
    #: local path failed: built from scratch instead) or "reused" (the layer added no node and the
    #: level's info is its neighbour's: the same mesh, its arrays shared)
    level_sources: tuple = ()


class _State:
    """The decoder's running state: positions (offsets) of the nodes so far, loops, flags."""

    def __init__(self, header: StreamHeader, max_loops: int):
        self.h = header
        self.max_loops = max_loops
        self.d = header.dim
        self.span = np.asarray(header.bbox_max, dtype=np.int64) - np.asarray(header.bbox_min, dtype=np.int64)
        self.bits = box_bits(self.span)
        self.q = np.zeros((0, self.d), dtype=np.int64)
        self.loops: list = []
        self.flags = np.zeros(0, dtype=bool)
        self.keys = np.zeros(0, dtype=np.int64)  # sorted layer_nodes.lex_keys of all nodes so far
        self.located = None
        self.segments = None  # loop_segments of self.loops, kept while they do not change
        self.loop_cat = self.loop_lens = None  # np.concatenate(self.loops) and the lengths, where known
        self.checked = None  # (loop_cat, loop_lens) where no id repeats in them (the level's CDT need not check)
        self.loop_dt = None  # 2D base layer in triangle mode: (IncrementalCDT of the loop nodes, their ids)

    def _add_nodes(self, new_q, n_new):
        """Unique new positions -> ids; returns the id of every row of new_q."""
        if n_new == 0 and not len(new_q):  # a layer that adds no node: nothing to merge (O(1), not O(n))
            return np.zeros(0, dtype=np.int64)
        ids, self.q, self.keys = merge_new_nodes(self.q, self.keys, new_q, n_new, self.bits)
        return ids

    def base(self, dec, n_new, mode, func, info, incremental=False):
        ctx_bits = None
        parts, loop_rows = [], []
        if self.d == 2:
            misc = misc_model()
            (n_loops,) = dec.decode_uints(misc, [0])
            if n_loops > n_new // 3:
                raise StreamCorruptError(f"base layer claims {n_loops} loops for {n_new} nodes")
            if n_loops > self.max_loops:
                raise StreamLimitError(f"base layer has {n_loops} loops, more than max_loops={self.max_loops}",
                                       "max_loops")
            lens = dec.decode_uints(misc, np.ones(int(n_loops), dtype=np.int64))
            if len(lens) and (lens.min() < 3 or lens.sum() > n_new):
                raise StreamCorruptError("base layer loop lengths do not fit its node count")
            parts = decode_chains(dec, lens, 2, self.span)
            start = 0
            for ln in lens:
                loop_rows.append(np.arange(start, start + ln))
                start += int(ln)
        loop_q = np.concatenate(parts) if parts else np.zeros((0, self.d), dtype=np.int64)
        n_loop_nodes = len(np.unique(lex_keys(loop_q, self.bits))) if len(loop_q) else 0
        if mode == MODE_TRIANGLES:
            if not parts:
                raise StreamCorruptError("triangle mode in a base layer without loops")
            lq, lloops = base_loop_mesh_input(loop_q, loop_rows, self.bits)
            try:
                tri = None
                if incremental:  # the built-in cdt2d: the kernel's CDT directly (the same triangles, exact)
                    try:
                        inc = IncrementalCDT()
                        inc.add(lq)
                        tri = inc.level(lloops)  # kept: the base level continues this triangulation
                        self.loop_dt = (inc, lloops)
                    except Unsupported:
                        tri = None  # the rebuild method names the fault
                if tri is None:
                    tri = loop_triangles(func, lq, lloops, info, np.asarray(self.h.bbox_min, dtype=np.int64))
            except HdmeshError as exc:
                raise StreamCorruptError(f"the base loops cannot be triangulated ({exc})") from None
            interior, _ = decode_in_triangles(dec, lq, tri, n_new - n_loop_nodes, self.bits, self.span)
        elif mode in KD_MODES:
            ref = np.unique(loop_q, axis=0) if len(loop_q) else np.zeros((0, self.d), dtype=np.int64)
            interior = decode_kd_mode(mode, dec, n_new - n_loop_nodes, ref, self.d, self.bits, self.span)
        else:
            interior = decode_point_set(dec, n_new - n_loop_nodes, self.d, self.bits, self.span)
        ids = self._add_nodes(np.concatenate([loop_q, interior]), n_new)
        self.loops = [frozen(ids[r]) for r in loop_rows]
        if self.loop_dt is not None:  # the loop nodes' triangulation and each of its points' id
            final = np.empty(len(lq), dtype=np.int64)
            for r, lr in zip(loop_rows, self.loop_dt[1]):
                final[lr] = ids[r]
            self.loop_dt = (self.loop_dt[0], final)
        self.loop_cat = self.loop_lens = self.checked = None
        ctx_bits = np.full(n_new, CTX_BASE, dtype=np.int64)
        return ctx_bits

    def enhancement(self, dec, n_new, mode, tri, stored):
        nc = len(self.q)
        self.located = None  # triangle mode: the coarse triangle of each new node (-1: none / loop node)
        nf = nc + n_new
        ctx_bits = old_flags = None  # the flags' contexts: only where they are stored (else O(n) a layer)
        if stored:
            old_flags = self.flags.astype(np.int64)
            ctx_bits = np.empty(nf, dtype=np.int64)
            ctx_bits[:nc] = CTX_OLD + old_flags
        parts = []
        loop_info = None
        if self.d == 2:
            if self.segments is None:
                self.segments = loop_segments_of(self.q, self.loops, self.loop_cat, self.loop_lens)
            counts, ins_q = decode_loop_refinement(dec, None, n_new, self.span, self.segments)
            misc = misc_model()
            (n_nl,) = dec.decode_uints(misc, [0])
            if n_nl > n_new // 3:
                raise StreamCorruptError(f"layer claims {n_nl} new loops for {n_new} new nodes")
            if n_nl + len(self.loops) > self.max_loops:
                raise StreamLimitError(f"level has {n_nl + len(self.loops)} loops, more than "
                                       f"max_loops={self.max_loops}", "max_loops")
            lens = dec.decode_uints(misc, np.ones(int(n_nl), dtype=np.int64))
            if len(lens) and (lens.min() < 3 or lens.sum() + len(ins_q) > n_new):
                raise StreamCorruptError("layer's new loops do not fit its node count")
            nl_q = decode_chains(dec, lens, 2, self.span)
            parts = [ins_q] + nl_q
            loop_info = (counts, [len(x) for x in nl_q])
        loop_q = np.concatenate(parts) if parts else np.zeros((0, self.d), dtype=np.int64)
        n_loop_new = len(np.unique(lex_keys(loop_q, self.bits))) if len(loop_q) else 0
        n_int = n_new - n_loop_new
        if mode == MODE_CHILDREN:
            child_q, parent = decode_children(dec, self.q, n_int, self.span)
        elif mode in TRIANGLE_MODES:
            if tri is None:
                raise StreamCorruptError("triangle mode in a stream without coarse triangles")
            child_q, t_of = (decode_in_holes if mode == MODE_HOLES else decode_in_triangles)(dec, self.q, tri, n_int, self.bits, self.span)
        elif mode == MODE_MORTON:
            child_q = decode_point_set(dec, n_int, self.d, self.bits, self.span)
        elif mode in KD_MODES:
            child_q = decode_kd_mode(mode, dec, n_int, self.q, self.d, self.bits, self.span)
        elif mode == MODE_FACES and self.d == 3:
            if tri is None:
                raise StreamCorruptError("faces mode in a stream without coarse tetrahedra")
            child_q, _ = decode_on_faces(dec, self.q, tri, n_int, self.bits, self.span)
        else:
            raise StreamCorruptError(f"unknown layer coding mode {mode}")
        ids = self._add_nodes(np.concatenate([loop_q, child_q]), n_new)
        loop_ids, child_ids = ids[:len(loop_q)], ids[len(loop_q):]
        if mode in TRIANGLE_MODES:
            self.located = np.full(n_new, -1, dtype=np.int64)
            self.located[child_ids - nc] = t_of
        if ctx_bits is not None:
            ctx_bits[loop_ids] = CTX_LOOP
            if mode == MODE_CHILDREN:
                ctx_bits[child_ids] = CTX_CHILD + old_flags[parent]
            elif mode in TRIANGLE_MODES:
                ctx_bits[child_ids] = np.where(t_of >= 0, CTX_CHILD + old_flags[tri[np.maximum(t_of, 0), 0]],
                                               CTX_NEW)
            else:
                ctx_bits[child_ids] = CTX_NEW
        if loop_info is not None and (len(ins_q) or loop_info[1]):  # else the loops are the coarser level's
            self.segments = None
            counts, nl_lens = loop_info
            self.loops, self.loop_cat, self.loop_lens, checked = refine_loops(
                self.loops, self.loop_cat, self.loop_lens, counts, loop_ids, nl_lens)
            self.checked = (self.loop_cat, self.loop_lens) if checked else None
        return ctx_bits

    def boundary(self, dec, ctx_bits, stored, added):
        n = len(self.q)
        if stored:
            self.flags = dec.decode_bits(BitModel(N_BIT_CTX), ctx_bits).astype(bool)
        elif not added and len(self.flags) == n:
            pass  # no node added, so the loops are the coarser level's: so are the flags
        else:  # 2D: the loops' nodes; 3D: replaced once the level's tetrahedra are rebuilt
            self.flags = np.zeros(n, dtype=bool)
            if self.loops:
                self.flags[np.concatenate(self.loops) if self.loop_cat is None else self.loop_cat] = True


# what a failed local derivation may raise (its preconditions are checked, the rest is a safety net)
_NOT_DERIVABLE = (NotDerivable, HdmeshError, ValueError, IndexError, AssertionError, ArithmeticError)


def _build_level(func, deriver, points, n, loops, info, number):
    """Level ``number`` (ids 0..n-1) from scratch: the rebuild method's simplices (and the deriver's state)."""
    alpha = info.get("alpha") if isinstance(info, dict) else None
    if deriver is None and isinstance(alpha, dict) and isinstance(alpha.get("keep"), CodedMask):
        deriver = Alpha3DDeriver()  # a coded mask is decoded over the full tetrahedra the deriver builds
    try:
        if deriver is not None:
            return deriver.build(points, n, loops, info)
        return as_canonical(np.asarray(func(points, np.arange(n), loops, info), dtype=np.int64)), None
    except HdmeshError as exc:
        raise StreamCorruptError(f"level {number}: the mesh cannot be rebuilt ({exc})") from None
    except (ValueError, IndexError, KeyError, TypeError, ArithmeticError) as exc:
        # a rebuilder given nodes it cannot take (a crafted stream with valid CRCs): one clear line
        raise StreamCorruptError(f"level {number}: the mesh cannot be rebuilt "
                                 f"({type(exc).__name__}: {exc})") from None


def decode_stream(data, *, levels: int | None = None, partial: bool = False, max_nodes: int | None = None,
                  max_levels: int = MAX_LEVELS, max_loops: int = DEFAULT_MAX_LOOPS,
                  max_mesh_nodes: int | None = None, metadata: bool = True, progress=None) -> DecodedStream:
    """Decode an ``.hdm`` stream.

    Parameters
    ----------
    data : bytes, str, os.PathLike or binary file object
        The stream itself, a path to an ``.hdm`` file, or an object whose
        ``read()`` returns the stream's bytes (a file opened ``"rb"``).
    levels : int, optional
        Decode only the coarsest ``levels`` levels (at least 1; more than the
        stream has means all).
    partial : bool
        Accept a truncated stream: decode the complete layers it holds and
        return ``complete=False`` instead of raising :class:`StreamTruncatedError`.
    max_nodes, max_levels, max_loops, max_mesh_nodes : int, optional
        Decoding limits (docs/stream.md 3.1), checked before anything is allocated
        for what they bound: nodes of the decoded levels (default 2**23 in 2D, 2**20
        in 3D), levels of the stream (4096), loops of a 2D level (2**16), and the node
        counts of the levels whose mesh is built, summed (a level that adds no node
        and keeps its info repeats the coarser mesh and is not counted; default 64x
        the finest decoded level's nodes, at least 2**16).
    metadata : bool
        Read the header's JSON metadata (``params``, ``meta``, each level's
        informative ``info``).  ``False`` leaves it unread: a format 1.2 stream
        rebuilds every mesh from its binary fields alone (older 3D streams
        carry their alpha values in the metadata, which is then read anyway).
    progress : callable(phase, done, total), optional
        Called as each layer is decoded (``phase="layers"``) and as each coarser level is derived
        from the next finer one (``"levels"``); the command line draws its progress bar with it.

    Raises
    ------
    StreamTruncatedError
        The stream is cut short and ``partial`` is False; ``exc.partial`` holds
        the :class:`DecodedStream` of its complete layers.
    StreamCorruptError
        A checksum or a decoded value is inconsistent.
    StreamLimitError
        The stream asks for more than a limit above, or more memory than there is.
    StreamError
        Not a stream, an unsupported version, impossible sizes, trailing bytes.
    StreamSourceError
        ``data`` is none of the above, or a path that cannot be read (also a
        :class:`~hdmesh.errors.ReadError`, an ``OSError``).

    Examples
    --------
    >>> from hdmesh.codec import encode; from hdmesh.mesh import Frame, Hierarchy, Level
    >>> l0 = Level(0, range(5), [[0, 2, 4], [0, 4, 1], [1, 4, 3], [2, 3, 4]], [1, 1, 1, 1, 0], [[0, 2, 3, 1]])
    >>> l1 = Level(1, range(4), [[0, 2, 1], [1, 2, 3]], [1, 1, 1, 1], [[0, 2, 3, 1]])
    >>> h = Hierarchy("2d", [[0, 0], [0, 4], [4, 0], [4, 4], [1, 2]], [l0, l1], Frame.identity(2))
    >>> ds = decode_stream(encode(h), levels=1)      # the base layer only: the coarsest level
    >>> ds.complete, ds.levels_decoded, ds.n_levels, len(ds.hierarchy.points)
    (True, 1, 2, 4)
    """
    if levels is not None:
        if isinstance(levels, bool) or not isinstance(levels, (int, np.integer)) or levels < 1:
            raise OptionError(f"levels must be a positive integer, got {levels!r}")
    limits = DecodeLimits(max_nodes, max_levels, max_loops, max_mesh_nodes)
    try:
        return _decode(stream_bytes(data), levels, partial, limits, bool(metadata), progress or (lambda *a: None))
    except MemoryError:
        raise StreamLimitError("not enough memory to decode this stream (decode fewer levels, lower the "
                               "limits or use a machine with more memory)") from None


def _layer_alpha(ps, infos, todo):
    """Format 1.2: each layer's alpha description from its binary block (every field checked), the
    informative keys of the metadata's (if read) beside it."""
    out = [dict(x) for x in infos]
    for i in range(todo):
        extra = out[i].get("alpha")
        out[i]["alpha"] = {**(extra if isinstance(extra, dict) else {}), **layer_alpha(ps.layers[i], f"layer {i}")}
    if ps.header.flags & FLAG_MASK_PARENT:  # 1.4: a mask after a mask takes its flags as contexts (6.11)
        link_masks([x.get("alpha") for x in out[:todo]], ps.header.counts)
    return out


def _decode(data, levels, partial, limits, metadata=True, tick=lambda *a: None) -> DecodedStream:
    ps = parse_stream(data, metadata)
    h = ps.header
    binary = bool(h.flags & FLAG_LAYER_PARAMS)
    if binary and not (h.dim == 3 and h.rebuild == "alpha3d"):
        raise StreamCorruptError(f"header: layer parameters are defined for 3D 'alpha3d' streams only, not "
                                 f"{h.dim}D {h.rebuild!r}")
    if not metadata and not binary and rebuild_info_keys(h.rebuild) != ():
        ps = parse_stream(data, True)  # a 1.0/1.1 stream whose meshes need values of its metadata
        h = ps.header
    want = h.n_levels if levels is None else min(int(levels), h.n_levels)
    todo = min(want, len(ps.layers))
    meta = ps.header.meta
    infos = meta.get("levels_info", [{}] * h.n_levels)
    numbers = [h.level_offset + h.n_levels - 1 - i for i in range(h.n_levels)]
    if (not isinstance(infos, list) or len(infos) != h.n_levels or not all(isinstance(x, dict) for x in infos)
            or not isinstance(meta.get("params", {}), dict) or not isinstance(meta.get("meta", {}), dict)):
        raise StreamCorruptError("header metadata does not describe every level")
    if binary:
        infos = _layer_alpha(ps, infos, todo)
    modes = [ps.layers[i][0] if ps.layers[i] else -1 for i in range(todo)]
    # same[i]: level i's mesh is level i-1's (no node added, same info): reused, not rebuilt
    same = repeated_levels(h, infos, todo)
    check_stream(h, todo, same, modes, limits)
    for i in range(todo):
        problem = info_problem(h.rebuild, infos[i])
        if problem:
            raise StreamCorruptError(f"header metadata: level {numbers[i]}: {problem}")
    func = get_rebuilder(h.rebuild) if todo else None
    deriver = get_deriver(h.rebuild) if todo else None
    incremental = get_incremental(h.rebuild) if todo else None
    st = _State(h, limits.max_loops)
    stored = bool(h.flags & FLAG_BOUNDARY_STORED)
    new_counts = h.new_counts
    # a level is built while decoding only where the next layer predicts from its triangles (2D
    # mode 1) or where no local derivation exists; the others come from the next finer level by
    # local removal once every layer is decoded (module levels.py), finest built once
    simps, states, loops_of, flags_of = [None] * todo, [None] * todo, [None] * todo, [None] * todo
    sources = ["built"] * todo
    tri = None
    bmin = np.asarray(h.bbox_min, dtype=np.int64)
    for i in range(todo):
        tick("layers", i, todo)
        payload = ps.layers[i]
        if not payload:
            raise StreamCorruptError(f"layer {i}: empty")
        mode = payload[0]
        if ((i == 0 and mode in (MODE_CHILDREN, MODE_FACES, MODE_HOLES)) or (h.dim == 2 and mode == MODE_FACES)
                or (h.dim == 3 and mode == MODE_HOLES) or mode not in MODE_NAMES):
            raise StreamCorruptError(f"layer {i}: unknown coding mode {mode}")
        r = _Reader(payload, f"layer {i}")
        r.take(1)
        if r.varint() != new_counts[i]:
            raise StreamCorruptError(f"layer {i}: its node count disagrees with the header's")
        if binary:
            r.take(r.varint())  # the alpha parameters, read above
        dec = RangeDecoder(payload[r.pos:])
        try:
            if i == 0:
                ctx_bits = st.base(dec, new_counts[i], mode, func, infos[0], incremental is not None and h.dim == 2)
            else:
                ctx_bits = st.enhancement(dec, new_counts[i], mode, tri, stored)
            st.boundary(dec, ctx_bits, stored, i == 0 or new_counts[i] > 0)
        except StreamLimitError as exc:
            raise StreamLimitError(f"layer {i}: {exc}", exc.limit) from None
        except StreamError as exc:
            raise StreamCorruptError(f"layer {i}: {exc}") from None
        except (ValueError, IndexError, OverflowError) as exc:
            raise StreamCorruptError(f"layer {i}: inconsistent coded data ({type(exc).__name__})") from None
        # the loops are read-only arrays of their own (made once when they change): shared, not copied
        loops_of[i] = loops_of[i - 1] if same[i] else tuple(st.loops)
        checked = st.checked if st.loops and loops_of[i][0] is st.loops[0] else None
        flags_of[i] = flags_of[i - 1] if same[i] and not stored else st.flags.copy()
        needed = i + 1 < todo and modes[i + 1] in (TRIANGLE_MODES if h.dim == 2 else (MODE_FACES,))
        if same[i] and simps[i - 1] is not None:
            simps[i], states[i], sources[i] = simps[i - 1], states[i - 1], "reused"
            tri = simps[i] if needed else None
            continue
        # the 2D incremental path works on the offsets alone: the positions only where another path needs them
        points = None if h.dim == 2 and incremental is not None and deriver is None else st.q + bmin
        if i > 0 and deriver is not None and st.located is not None and simps[i - 1] is not None:
            # 2D triangle mode: insert the new nodes into the coarser level's triangles
            try:
                simps[i], states[i] = deriver.insert(points, int(h.counts[i - 1]), len(st.q), simps[i - 1],
                                                     loops_of[i - 1], loops_of[i], st.located)
                sources[i] = "inserted"
            except _NOT_DERIVABLE:
                sources[i] = "rebuilt"
        if simps[i] is None and incremental is not None:
            # the next finer triangulation continues this one: insert the layer's nodes, cut the CDT
            try:
                if i == 0 and st.loop_dt is not None and incremental.n == 0:
                    try:  # the base level continues the loop nodes' triangulation (the same triangles)
                        st.loop_dt[0].extend_renumbered(st.loop_dt[1], st.q)
                        incremental.inc = st.loop_dt[0]
                    except Unsupported:
                        pass  # from scratch below
                    st.loop_dt = None
                incremental.reserve(h.counts[todo - 1])
                incremental.add(st.q[incremental.n:])
                simps[i] = incremental.level(points, loops_of[i], infos[i], i == todo - 1, checked)
                sources[i] = "incremental"
            except Unsupported:
                incremental = None  # this level and the finer ones from scratch (which names the fault)
        if simps[i] is None and (deriver is None or needed or i == todo - 1):
            points = st.q + bmin if points is None else points
            simps[i], states[i] = _build_level(func, deriver, points, len(st.q), loops_of[i], infos[i], numbers[i])
        if simps[i] is not None and h.dim == 3:
            simps[i].flags.writeable = False  # final; lets predict.boundary_faces reuse its faces
        tri = simps[i] if needed else None
    tick("layers", todo, todo)
    points = st.q + bmin
    counts = h.counts
    for i in range(todo - 2, -1, -1):  # coarser levels from finer ones, by local removal
        tick("levels", todo - 2 - i, todo - 1)
        if simps[i] is None and same[i + 1]:
            simps[i], states[i], sources[i] = simps[i + 1], states[i + 1], "reused"
        elif simps[i] is None:
            sources[i] = "derived"
            try:
                simps[i], states[i] = deriver.derive(points, int(counts[i]), int(counts[i + 1]), states[i + 1],
                                                     loops_of[i + 1], loops_of[i], infos[i])
            except _NOT_DERIVABLE:
                # a precondition of the local removal fails: rebuild from scratch
                sources[i] = "rebuilt"
                simps[i], states[i] = _build_level(func, deriver, points, int(counts[i]), loops_of[i], infos[i],
                                                   numbers[i])
        states[i + 1] = None
    if todo > 1:
        tick("levels", todo - 1, todo - 1)
    lv_out = []
    for i in range(todo):
        if same[i]:  # the coarser level's arrays, shared (read-only, not copied): O(1) a repeated level
            prev = lv_out[i - 1]
            if binary and isinstance(infos[i]["alpha"].get("keep"), CodedMask):  # the same flags
                infos[i]["alpha"]["keep"] = infos[i - 1]["alpha"]["keep"]
            flags = prev.is_boundary if not stored else flags_of[i]
            lv_out.append(Level(int(numbers[i]), prev.node_ids, prev.simplices, flags, prev.loops, infos[i]))
            continue
        ids = np.arange(int(counts[i]))
        if not stored and h.dim == 3:
            flags_of[i] = tets_boundary(ids, simps[i])  # its boundary faces are shared with mode 4
        lv_out.append(Level(int(numbers[i]), _given(ids), _given(simps[i]), _given(flags_of[i]), loops_of[i],
                            infos[i]))
    hier = None
    if todo:
        hier = Hierarchy("2d" if h.dim == 2 else "3d", _given(points), lv_out[::-1],
                         Frame(np.asarray(h.origin), h.scale), meta.get("params", {}), meta.get("meta", {}))
    out = DecodedStream(hier, dict(ps.sections), ps.complete, todo, h.n_levels, h, ps.header_bytes,
                        tuple(ps.layer_bytes), dict(ps.section_bytes), ps.problem, tuple(sources))
    if not ps.complete and not partial:
        raise StreamTruncatedError(f"{ps.problem}; {len(ps.layers)} of {h.n_levels} layers complete "
                                   "(decode with partial=True / --partial to keep them)", partial=out)
    return out


def _given(a):
    """``a`` marked read-only where the decoder made it and holds no other view of it (its own plain numpy
    array, ``base`` None): a frozen Level or Hierarchy then keeps it instead of copying it (the 10^5-node
    benchmark's six levels: 16 MB of triangles)."""
    if isinstance(a, np.ndarray) and a.base is None:
        a.flags.writeable = False
    return a


def decode(data, *, levels: int | None = None, max_nodes: int | None = None, max_levels: int = MAX_LEVELS,
           max_loops: int = DEFAULT_MAX_LOOPS, max_mesh_nodes: int | None = None,
           metadata: bool = True) -> Hierarchy:
    """Decode an ``.hdm`` stream to a :class:`~hdmesh.Hierarchy` (see :func:`decode_stream`).

    ``data`` is the stream's bytes, a path to an ``.hdm`` file (str or
    os.PathLike) or a binary file object (``read()`` gives the bytes); the
    ``max_*`` limits and ``metadata`` are :func:`decode_stream`'s (docs/stream.md 3.1).

    Examples
    --------
    >>> import numpy as np
    >>> from hdmesh.codec import encode, decode
    >>> from hdmesh.mesh import Frame, Hierarchy, Level
    >>> pts = np.array([[0, 0], [0, 4], [4, 0], [4, 4], [1, 2]])
    >>> loop = np.array([0, 2, 3, 1])
    >>> l0 = Level(0, np.arange(5), [[0, 2, 4], [0, 4, 1], [1, 4, 3], [2, 3, 4]], [1, 1, 1, 1, 0], [loop])
    >>> l1 = Level(1, np.arange(4), [[0, 2, 1], [1, 2, 3]], [1, 1, 1, 1], [loop])
    >>> h = Hierarchy("2d", pts, [l0, l1], Frame.identity(2))
    >>> g = decode(encode(h), levels=1)   # the base level only
    >>> g.levels[0].node_ids.tolist(), g.points.tolist()
    ([0, 1, 2, 3], [[0, 0], [0, 4], [4, 0], [4, 4]])
    >>> import io
    >>> decode(io.BytesIO(encode(h))) == h   # a binary file object (or a path); == ignores numbering
    True
    """
    return decode_stream(data, levels=levels, max_nodes=max_nodes, max_levels=max_levels, max_loops=max_loops,
                         max_mesh_nodes=max_mesh_nodes, metadata=metadata).hierarchy


def read_info(data) -> dict:
    """Header, layers and sections of a stream, without decoding positions.

    ``data``: bytes, a path or a binary file object, as for :func:`decode`.

    Returns a JSON-able dict: ``version``, ``kind``, ``levels`` (one row per
    level, finest first: ``level``, ``nodes``, ``new_nodes``, ``layer_bytes``,
    ``bits_per_new_node``, ``cumulative_bits_per_node``), ``header_bytes``,
    ``sections`` (tag -> bytes), ``total_bytes``, ``complete``.

    Examples
    --------
    >>> from hdmesh.codec import encode; from hdmesh.mesh import Frame, Hierarchy, Level
    >>> h = Hierarchy("2d", [[0, 0], [0, 4], [4, 0], [4, 4]],
    ...               [Level(0, range(4), [[0, 2, 1], [1, 2, 3]], [1] * 4, [[0, 2, 3, 1]])], Frame.identity(2))
    >>> info = read_info(encode(h))
    >>> info["kind"], info["n_levels"], info["nodes"], [row["nodes"] for row in info["layers"]]
    ('2d', 1, 4, [4])
    """
    data = bytes(stream_bytes(data))
    ps = parse_stream(data)
    h = ps.header
    numbers = [h.level_offset + h.n_levels - 1 - i for i in range(h.n_levels)]
    rows, cum = [], ps.header_bytes
    for i in range(h.n_levels):
        have = i < len(ps.layer_bytes)
        lb = ps.layer_bytes[i] if have else None
        new = h.new_counts[i]
        if have:
            cum += lb
        rows.append({
            "layer": i, "level": int(numbers[i]), "nodes": int(h.counts[i]), "new_nodes": int(new),
            "layer_bytes": lb, "complete": have,
            "coder": MODE_NAMES.get(ps.layers[i][0], "?") if have and ps.layers[i] else None,
            "bits_per_new_node": round(8 * lb / new, 4) if have and new else None,
            "cumulative_bits_per_node": round(8 * cum / h.counts[i], 4) if have else None,
        })
    from hdmesh.codec.format import VERSION

    return {
        "format": "hdm", "version": f"{VERSION[0]}.{ps.minor}",
        "kind": "2d" if h.dim == 2 else "3d", "rebuild": h.rebuild,
        "n_levels": h.n_levels, "nodes": int(h.counts[-1]),
        "boundary_flags": "stored" if h.flags & FLAG_BOUNDARY_STORED else ("derived from the loops" if h.dim == 2 else "derived from the tetrahedra"),
        "frame": {"origin": list(h.origin), "scale": h.scale},
        "bbox": {"min": list(h.bbox_min), "max": list(h.bbox_max)},
        "header_bytes": ps.header_bytes,
        "metadata_bytes": h.metadata_size(), "provenance": h.provenance,
        "layers": rows[::-1],  # finest first, as hierarchies list levels
        "sections": {tag.decode("ascii"): n for tag, n in ps.section_bytes.items()},
        "total_bytes": len(data), "stated_bytes": h.stream_length,
        "bits_per_node": round(8 * len(data) / h.counts[-1], 4),
        "complete": ps.complete, "problem": ps.problem,
    }
