"""Hierarchy -> ``.hdm`` bytes (see ``docs/stream.md``).

The encoder first puts the hierarchy in *canonical form* (:func:`canonical_hierarchy`):
global node ids ordered by the coarsest level a node belongs to (base nodes
first), then lexicographically by position (x, then y, then z); loops rotated to
start at their smallest id and sorted by it.  The decoder rebuilds exactly this
form, so ``decode(encode(h)) == canonical_hierarchy(h)`` and, because a decoded
hierarchy is canonical, ``encode(decode(s)) == s``.
"""

from __future__ import annotations

import numpy as np

from hdmesh.codec.choice import LayerInputs, choose_payload
from hdmesh.codec.coders.alpha_params import informative_part, mask_rows, pack_alpha
from hdmesh.codec.coders.chains import encode_chain, encode_loop_refinement
from hdmesh.codec.coders.children import encode_children
from hdmesh.codec.coders.faces import NotApplicable, encode_on_faces, faces_mode_allowed
from hdmesh.codec.coders.holes import HOLES_MAX_NODES, HOLES_MAX_TRIANGLES, encode_in_holes
from hdmesh.codec.coders.kdbox import encode_kdbox, worth_coding as kdbox_worth
from hdmesh.codec.coders.kdtrie import encode_kd_set
from hdmesh.codec.coders.points import box_bits, encode_point_set
from hdmesh.codec.coders.triangles import TRI_RASTER_MAX, encode_in_triangles, triangle_mode_allowed
from hdmesh.codec.format import StreamHeader, _check_tag, _varint, pack_metadata, write_stream
from hdmesh.codec.layers import base_loop_mesh_input, derived_boundary, loop_triangles
from hdmesh.codec.levels import get_incremental
from hdmesh.codec.rangecoder import BitModel, RangeEncoder
from hdmesh.codec.registry import default_rebuild_name, get_rebuilder, rebuild_info_keys
from hdmesh.codec.syntax import (CTX_BASE, CTX_CHILD, CTX_LOOP, CTX_NEW, CTX_OLD, FLAG_BOUNDARY_STORED,
                                 FLAG_LAYER_PARAMS, FLAG_MASK_PARENT, MAX_COORD_SPAN, MAX_KEY_BITS, MAX_NODES,
                                 MODE_CHILDREN, MODE_FACES, MODE_KD,
                                 MODE_HOLES, MODE_KDBOX, MODE_MORTON, MODE_TRIANGLES, N_BIT_CTX, NODES_PER_BYTE,
                                 misc_model)
from hdmesh.errors import HdmeshError, InputError
from hdmesh.kernel.canonical import canonical_simplices
from hdmesh.kernel.incremental2d import Unsupported
from hdmesh.kernel.quantization import frame_problem
from hdmesh.mesh import Hierarchy, Level

__all__ = ["encode", "canonical_hierarchy"]

def canonical_hierarchy(h: Hierarchy) -> Hierarchy:
    """``h`` with canonical node ids and loops (what :func:`hdmesh.decode` returns).

    Node ids: nodes of the base level first, then those first present in each
    finer level, each group in lexicographic order of position.  Simplices and
    ``is_boundary`` are relabelled, loops rotated to start at their smallest id
    and sorted by it.  Levels, info, params and meta are unchanged.  This is
    :meth:`hdmesh.Hierarchy.canonical` after the checks the stream needs (level 0
    holding every node, each coarser level a subset of the finer one).

    Examples
    --------
    >>> import numpy as np
    >>> from hdmesh.mesh import Frame, Hierarchy, Level
    >>> pts = np.array([[0, 0], [0, 4], [4, 0], [4, 4], [1, 2]])
    >>> loop = np.array([0, 2, 3, 1])
    >>> l0 = Level(0, np.arange(5), [[0, 2, 4], [0, 4, 1], [1, 4, 3], [2, 3, 4]], [1, 1, 1, 1, 0], [loop])
    >>> l1 = Level(1, np.arange(4), [[0, 2, 1], [1, 2, 3]], [1, 1, 1, 1], [loop])
    >>> h = Hierarchy("2d", pts, [l0, l1], Frame.identity(2))
    >>> c = canonical_hierarchy(h)
    >>> c.points.tolist()        # base nodes first, then each finer level's new ones, each group sorted
    [[0, 0], [0, 4], [4, 0], [4, 4], [1, 2]]
    >>> c == h
    True
    """
    _check_nesting(h)
    return h.canonical()


def _check_nesting(h) -> None:
    """The checks the stream needs before canonical ids exist (level 0 holding every node, each
    coarser level a subset of the finer one); InputError naming the fault."""
    if not isinstance(h, Hierarchy):
        raise InputError(f"encode needs an hdmesh.Hierarchy, got {type(h).__name__}")
    n = len(h.points)
    if h.n_levels < 1:
        raise InputError("hierarchy has no levels")
    if not np.array_equal(h.levels[0].node_ids, np.arange(n)):
        raise InputError("hierarchy: level 0 must hold every node (node_ids 0..N-1)")
    depth = np.zeros(n, dtype=np.int64)
    for k, lv in enumerate(h.levels):
        ids = lv.node_ids
        if len(ids) == 0:
            raise InputError(f"hierarchy: level {lv.level} has no nodes")
        if np.any(np.diff(ids) <= 0) or ids[0] < 0 or ids[-1] >= n:
            raise InputError(f"hierarchy: level {lv.level} node_ids must be sorted, distinct, in 0..N-1")
        if k and not np.all(depth[ids] == k - 1):
            raise InputError(f"hierarchy: level {lv.level} nodes are not a subset of level "
                             f"{h.levels[k - 1].level}'s")
        depth[ids] = k


def _encoding_form(h: Hierarchy):
    """What the encoder reads of :func:`canonical_hierarchy` ``(h)`` (checked by it first), without
    the canonical row order of every level's simplices, which no coder reads: 2D levels carry no
    simplices here (the coarse meshes are rebuilt as the decoder does), 3D ones carry them relabelled
    (for the derived boundary flags, which take any row order).  The cached canonical form when
    ``h`` has one.  At 10^6 2D nodes the simplices' sort was 1.5 s of a 6 s encode."""
    from types import SimpleNamespace

    from hdmesh.kernel.canonical import canonical_loops, canonical_renumbering

    cached = h.__dict__.get("_canonical")
    if cached is not None:
        return cached
    order, newid = canonical_renumbering(h.points, [lv.node_ids for lv in h.levels])
    levels = []
    for lv in h.levels:
        # level k is the canonical ids 0 .. n_k - 1 (the checks above): placed, not sorted
        n_k = lv.n_nodes
        ids = newid[lv.node_ids]
        flags = np.empty(n_k, dtype=lv.is_boundary.dtype)
        flags[ids] = lv.is_boundary
        simp = newid[lv.simplices] if h.kind == "3d" and len(lv.simplices) else None
        levels.append(SimpleNamespace(level=lv.level, node_ids=np.arange(n_k, dtype=np.int64), simplices=simp,
                                      is_boundary=flags, loops=tuple(canonical_loops([newid[lp] for lp in lv.loops])),
                                      info=lv.info, n_nodes=n_k))
    return SimpleNamespace(kind=h.kind, dim=h.dim, points=h.points[order], levels=levels, frame=h.frame,
                           params=h.params, meta=h.meta, n_levels=h.n_levels)


def _check_loops(lv: Level, n_nodes: int):
    for lp in lv.loops:
        if len(lp) < 3:
            raise InputError(f"hierarchy: level {lv.level} has a loop of {len(lp)} nodes (3 or more needed)")
        if len(np.unique(lp)) != len(lp) or lp.min() < 0 or lp.max() >= n_nodes:
            raise InputError(f"hierarchy: level {lv.level} has a loop that repeats a node or leaves the level")


METADATA = ("full", "lean", "none")


def encode(h: Hierarchy, *, extra_sections=(), metadata: bool | str = True, rebuild: str | None = None,
           verify: bool = False, modes=None, progress=None) -> bytes:
    """Encode a hierarchy as a progressive node-only stream.

    Parameters
    ----------
    h : Hierarchy
        A 2D or 3D hierarchy (level 0 holding every node, each coarser level a
        subset of the finer one).
    extra_sections : sequence of (bytes, bytes)
        Extension sections ``(tag, payload)``, 4-byte ASCII tags (``b"MOTN"``:
        the video engineer's node motion); decoders skip tags they do not know.
    metadata : bool or {"full", "lean", "none"}
        ``"full"`` (or True, the default): carry ``params``, ``meta`` and every
        level's ``info`` (the decoded hierarchy equals the canonical input).
        ``"none"`` (or False): only the info keys the rebuild method reads (3D:
        ``alpha``), the smallest stream that still rebuilds every mesh exactly.
        ``"lean"`` (the command line's default): ``"none"`` plus a small
        provenance record, decoded as ``meta`` (``{"encoder": "hdmesh X.Y.Z"}``; a short
        text field of the header, format 1.4).
    rebuild : str, optional
        Name of the mesh rebuild method (default ``"cdt2d"`` / ``"alpha3d"``,
        the builders' own ``level_simplices``); see :mod:`hdmesh.codec.registry`.
    verify : bool
        Rebuild every level with that method and check it gives the level's
        simplices before writing (costs a full decode).
    modes : sequence of str, optional
        Restrict the per-layer coders to these (``"children"``, ``"triangles"``,
        ``"holes"``, ``"morton"``, ``"kd"``, ``"faces"``; default: all, the smallest wins); for tests and
        analysis.  The base layer falls back to ``"morton"`` if none applies.
    progress : callable(phase, done, total), optional
        Called as the layers are coded (``phase = "layers"``, coarsest first); the command line draws
        its progress bar with it.

    Returns
    -------
    bytes
        The stream; ``decode(encode(h))`` is :func:`canonical_hierarchy` ``(h)``.

    Examples
    --------
    >>> import numpy as np
    >>> from hdmesh.mesh import Frame, Hierarchy, Level
    >>> pts = np.array([[0, 0], [0, 4], [4, 0], [4, 4], [1, 2]])
    >>> loop = np.array([0, 2, 3, 1])
    >>> l0 = Level(0, np.arange(5), [[0, 2, 4], [0, 4, 1], [1, 4, 3], [2, 3, 4]], [1, 1, 1, 1, 0], [loop])
    >>> l1 = Level(1, np.arange(4), [[0, 2, 1], [1, 2, 3]], [1, 1, 1, 1], [loop])
    >>> h = Hierarchy("2d", pts, [l0, l1], Frame.identity(2))
    >>> from hdmesh.codec import decode
    >>> data = encode(h)
    >>> data[:4], decode(data) == h
    (b'\\x89HDM', True)
    >>> len(encode(h, metadata="none")) <= len(data)      # geometry and what rebuilding needs only
    True
    """
    allowed = None
    if modes is not None:
        names = {"children": MODE_CHILDREN, "triangles": MODE_TRIANGLES, "morton": MODE_MORTON, "kd": MODE_KD,
                 "faces": MODE_FACES, "holes": MODE_HOLES, "kdbox": MODE_KDBOX}
        try:
            allowed = {names[m] for m in modes}
        except (KeyError, TypeError):
            raise InputError(f"modes must be a subset of {sorted(names)}, got {modes!r}") from None
    sections = _checked_sections(extra_sections)
    _check_nesting(h)
    c = _encoding_form(h)
    dim = c.dim
    n = len(c.points)
    if n > MAX_NODES:
        raise InputError(f"hierarchy has {n} nodes, more than the format's {MAX_NODES}")
    rebuild = rebuild or default_rebuild_name(c.kind)
    bmin = c.points.min(axis=0)
    span = c.points.max(axis=0) - bmin
    bits = box_bits(span)
    if np.any(span >= MAX_COORD_SPAN) or bits * dim > MAX_KEY_BITS:
        raise InputError(f"hierarchy: coordinates span {span.tolist()}, wider than the stream's "
                         f"{min(26, MAX_KEY_BITS // dim)} bits per axis")
    if c.frame.origin.shape != (dim,):
        raise InputError(f"hierarchy: frame origin must be {dim} numbers, got {c.frame.origin.tolist()}")
    problem = frame_problem(c.frame.origin, c.frame.scale, bmin, bmin + span)
    if problem:
        raise InputError(f"hierarchy: {problem}")
    cf = c.levels[::-1]  # coarsest first
    mode = {True: "full", False: "none"}.get(metadata, metadata) if isinstance(metadata, bool) else metadata
    if mode not in METADATA:
        raise InputError(f"metadata must be True, False or one of {', '.join(METADATA)}, got {metadata!r}")
    binary = c.kind == "3d" and rebuild == "alpha3d"  # format 1.2: alpha descriptions in the layers
    if binary:
        _check_alpha(cf)  # each layer's block is packed in the loop, from the incremental full meshes
    meta = _metadata(c, cf, mode == "full", rebuild, binary)
    provenance = ""
    if mode == "lean":  # format 1.4: a short text field of the header, not zlib'd JSON (13 bytes instead of 43)
        from hdmesh._version import __version__

        provenance = f"hdmesh {__version__}"
    try:
        pack_metadata(meta)  # what the header will hold: refused now, not after coding every layer
    except ValueError as exc:
        raise InputError(f"hierarchy metadata: {exc}"
                         + ("; encode with metadata=False (--no-metadata) to leave params and meta out"
                            if mode == "full" else "")) from None
    if c.kind == "3d" and any(lv.loops for lv in c.levels):
        raise InputError("hierarchy: a 3D hierarchy has no loops")
    for lv in c.levels:
        _check_loops(lv, n)
    stored = any(not np.array_equal(lv.is_boundary, _derived_flags(c.kind, lv)) for lv in c.levels)
    for k, lv in enumerate(c.levels):
        if lv.level != c.levels[0].level + k:
            raise InputError("hierarchy: level numbers must be consecutive, finest first")
    q = c.points - bmin
    func = get_rebuilder(rebuild) if dim == 2 else None
    func3 = get_rebuilder(rebuild) if dim == 3 and n_faces_candidates(c, allowed) else None
    layers = []
    tri = coarse_full = None
    masks = binary and any(lv.info["alpha"]["mode"] == "mask" for lv in cf)
    # format 1.4: a mask level after a mask level is coded with that level's flags as contexts (6.11)
    linked = LINK_MASKS and binary and any(a.info["alpha"]["mode"] == b.info["alpha"]["mode"] == "mask"
                                           for a, b in zip(cf, cf[1:]))
    mask_parent = None
    plain_layers = []  # with linked masks: the layers as format 1.2 codes them, kept where they are smaller
    incremental = get_incremental(rebuild) if (func is not None or func3 is not None or masks) else None
    tick = progress or (lambda *a: None)
    boxes = _prefix_boxes(q, [lv.n_nodes for lv in cf])
    for i, lv in enumerate(cf):
        tick("layers", i, len(cf))
        n_new = lv.n_nodes - (cf[i - 1].n_nodes if i else 0)
        if i == 0:
            candidates = [MODE_MORTON, MODE_KD] + ([MODE_TRIANGLES] if func is not None and lv.loops else [])
            if dim == 3 and kdbox_worth(q[lv.node_ids], q[:0], span):  # last: 1.3 only where strictly smaller
                candidates.append(MODE_KDBOX)
        else:
            candidates = [MODE_CHILDREN, MODE_MORTON, MODE_KD]
            if tri is not None and dim == 2 and triangle_mode_allowed(q[:cf[i - 1].n_nodes], tri):
                ext = np.prod(boxes[i - 1][1] - boxes[i - 1][0] + 1)
                if ext <= TRI_RASTER_MAX:  # holes after triangles: a stream is 1.4 only where mode 5 is smaller
                    small = len(tri) <= HOLES_MAX_TRIANGLES and n_new <= HOLES_MAX_NODES
                    candidates[:0] = [MODE_TRIANGLES, MODE_HOLES] if small else [MODE_TRIANGLES]
            if tri is not None and dim == 3 and faces_mode_allowed(q[:cf[i - 1].n_nodes], tri, bits):
                candidates.append(MODE_FACES)  # last: on a tie the 1.0 modes win (the stream stays 1.0)
            if dim == 3 and kdbox_worth(q[cf[i - 1].n_nodes:lv.n_nodes], q[:cf[i - 1].n_nodes], span):
                candidates.append(MODE_KDBOX)  # after faces: a 1.3 stream only where it is strictly smaller
        if allowed is not None:
            candidates = [m for m in candidates if m in allowed] or ([MODE_MORTON] if i == 0 else [MODE_CHILDREN])
        # what every mode of the layer codes first (2D: the loops) is coded once; each mode goes on
        # from a copy of that coder state
        pre = RangeEncoder()
        if i == 0:
            ctx0, interior = _base_prefix(pre, q, lv)
            inputs = None
        else:
            ctx0, interior = _enhancement_prefix(pre, q, cf[i - 1], lv)
            inputs = LayerInputs(q[:cf[i - 1].n_nodes], q[interior], bits, coarse_full, boxes[i - 1], boxes[i])
        alt_block = None  # a linked mask's block coded without its parent: the stream-wide choice below
        if binary:
            parent = mask_parent if linked else None
            packed, incremental, mask_parent, plain = _layer_params(c, lv, q, incremental, parent)
            if plain is not None:
                alt_block = _varint(len(plain)) + plain
            block = _varint(len(packed)) + packed
        else:
            block = b""

        def code(mode, i=i, lv=lv, pre=pre, ctx0=ctx0, interior=interior, inputs=inputs, block=block, n_new=n_new,
                 tri=tri):
            enc = pre.copy()
            ctx_bits = ctx0.copy()
            try:
                if i == 0:
                    _encode_base(enc, q, lv, interior, bits, mode, func, bmin)
                else:
                    _encode_interior(enc, q, cf[i - 1], interior, ctx_bits, mode, tri, bits, inputs)
            except (HdmeshError, NotApplicable) as exc:
                # base: the loops alone cannot be triangulated; mode 4: the decoder's work bound
                if not isinstance(exc, HdmeshError if i == 0 else NotApplicable):
                    raise
                return None
            if stored:
                enc.encode_bits(BitModel(N_BIT_CTX), ctx_bits, lv.is_boundary.astype(np.int64))
            return bytes([mode]) + _varint(n_new) + block + enc.finish()

        best = choose_payload(candidates, code, inputs, dim)
        need = -(-n_new // NODES_PER_BYTE)
        layers.append(best + b"\x00" * max(0, need - len(best)))
        if linked:  # the same layer with its mask unlinked (every mode codes the block first, as is)
            if alt_block is not None:
                head = 1 + len(_varint(n_new))
                best = best[:head] + alt_block + best[head + len(block):]
            plain_layers.append(best + b"\x00" * max(0, need - len(best)))
        rebuild_func = func if func is not None else func3
        if rebuild_func is not None and i < len(cf) - 1:
            # the decoder predicts from the REBUILT coarse mesh (2D triangles, mode 4's tetrahedra), so the
            # encoder must use the same: grown coarse to fine as the decoder does, from scratch otherwise
            tri = coarse_full = None
            if incremental is not None:
                try:
                    incremental.reserve(n)
                    incremental.add(q[incremental.n:lv.n_nodes])
                    tri = incremental.level(c.points, lv.loops, lv.info, False)
                    if hasattr(incremental, "full"):  # 3D: the next layer's spacing classes read it
                        coarse_full = incremental.full()[0]
                except Unsupported:
                    incremental = None
            if tri is None:
                tri = canonical_simplices(np.asarray(rebuild_func(c.points, lv.node_ids, lv.loops, lv.info),
                                                     dtype=np.int64))
    tick("layers", len(cf), len(cf))
    if linked and LINK_MASKS != "always" and sum(map(len, plain_layers)) <= sum(map(len, layers)):
        # linked contexts learn from fewer tetrahedra each: on small masks they can cost more than they save
        layers, linked = plain_layers, False
    header = StreamHeader(
        dim=dim, flags=(FLAG_BOUNDARY_STORED if stored else 0) | (FLAG_LAYER_PARAMS if binary else 0)
        | (FLAG_MASK_PARENT if linked else 0), level_offset=int(c.levels[0].level),
        counts=tuple(lv.n_nodes for lv in cf), origin=tuple(float(v) for v in c.frame.origin),
        scale=float(c.frame.scale), bbox_min=tuple(int(v) for v in bmin),
        bbox_max=tuple(int(v) for v in bmin + span), rebuild=rebuild,
        meta=meta, provenance=provenance)
    data = write_stream(header, layers, sections)
    if verify:
        _verify(canonical_hierarchy(h), rebuild)
    return data


def _checked_sections(extra_sections) -> list:
    """``extra_sections`` as a list of ``(tag, payload)`` bytes pairs; InputError naming a bad one."""
    try:
        items = list(extra_sections)
    except TypeError:
        raise InputError(f"extra_sections must be a sequence of (tag, payload) pairs, got "
                         f"{type(extra_sections).__name__}") from None
    out, seen = [], set()
    for i, item in enumerate(items):
        if not isinstance(item, (tuple, list)) or len(item) != 2:
            raise InputError(f"extra_sections[{i}] must be a (tag, payload) pair, got {type(item).__name__}")
        tag, payload = item
        try:
            _check_tag(tag)
        except ValueError as exc:
            raise InputError(f"extra_sections[{i}]: {exc}") from None
        if tag in seen:
            raise InputError(f"extra_sections[{i}]: section {tag!r} given twice")
        seen.add(tag)
        if not isinstance(payload, (bytes, bytearray, memoryview)):
            raise InputError(f"extra_sections[{i}]: the payload of section {tag!r} must be bytes, got "
                             f"{type(payload).__name__}")
        payload = bytes(payload)
        if len(payload) > 2**32 - 1:
            raise InputError(f"extra_sections[{i}]: the payload of section {tag!r} is larger than 4 GiB")
        out.append((tag, payload))
    return out


def n_faces_candidates(c: Hierarchy, allowed) -> bool:
    """Whether mode 4 may be tried at all (3D, more than one level, not excluded by ``modes``)."""
    return c.n_levels > 1 and (allowed is None or MODE_FACES in allowed)


def _prefix_boxes(q, counts) -> list:
    """``(lo, hi)`` of ``q[:n]`` for each of the increasing ``counts`` (each node read once)."""
    out, lo, hi, start = [], None, None, 0
    for n in counts:
        part = q[start:n]
        if len(part):
            a, b = part.min(axis=0), part.max(axis=0)
            lo, hi = (a, b) if lo is None else (np.minimum(lo, a), np.maximum(hi, b))
        out.append((lo, hi))
        start = n
    return out


def _derived_flags(kind, lv) -> np.ndarray:
    """:func:`hdmesh.codec.layers.derived_boundary` of an encoding-form level (ids 0 .. n - 1: a 2D
    level's loop nodes are marked directly, no search)."""
    if kind != "2d":
        return derived_boundary(kind, lv)
    flags = np.zeros(lv.n_nodes, dtype=bool)
    if lv.loops:
        flags[np.concatenate(lv.loops)] = True
    return flags


def _check_alpha(cf) -> None:
    """Every level needs a valid alpha description (an 'alpha3d' stream rebuilds from it): refused
    before any layer is coded."""
    from hdmesh.tetra3d.alpha import alpha_description_problem

    for lv in cf:
        desc = lv.info.get("alpha") if isinstance(lv.info, dict) else None
        problem = "no 'alpha' description" if desc is None else alpha_description_problem(desc)
        if problem:
            raise InputError(f"hierarchy: level {lv.level}: {problem} (an 'alpha3d' stream rebuilds from it)")


#: format 1.4's linked masks (FLAG_MASK_PARENT), where the layers come out smaller; False writes masks as
#: format 1.2 did (the 1.2 golden files), "always" links them (tests)
LINK_MASKS = True


def _layer_params(c: Hierarchy, lv: Level, q, incremental, parent=None):
    """The level's alpha description as the binary block its layer carries, the incremental builder (None
    once it gave up), a mask's :func:`mask_rows` (the next finer mask's ``parent``) and, given ``parent``, the
    block coded without it (one set of tetrahedra and mask order for both).  A mask is packed against the
    level's full Delaunay tetrahedra: the incremental builder's (grown as the decoder does), else built anew."""
    from hdmesh.tetra3d.alpha import global_alpha, mask_order

    desc = lv.info["alpha"]
    if desc["mode"] != "mask":
        return pack_alpha(desc), incremental, None, None
    pts = np.ascontiguousarray(c.points[lv.node_ids], dtype=np.int64)
    full = None
    if incremental is not None:
        try:
            incremental.add(q[incremental.n:lv.n_nodes])
            full = incremental.full()[0]
        except Unsupported:
            incremental = None
    if full is None:
        from hdmesh.kernel.api import delaunay3d

        full = np.asarray(delaunay3d(pts), dtype=np.int64)
    ref = global_alpha(pts, full)  # the flags' context scale: any positive number decodes
    ref = ref if ref > 0 else 1.0
    order = mask_order(pts, full)
    try:
        plain = None if parent is None else pack_alpha(desc, pts, full, ref, None, order)
        return (pack_alpha(desc, pts, full, ref, parent, order), incremental,
                mask_rows(full, desc["keep"], order), plain)
    except ValueError as exc:
        raise InputError(f"hierarchy: level {lv.level}: {exc}") from None


def _metadata(c, cf, full: bool, rebuild: str, binary: bool = False) -> dict:
    if full and binary:  # the alpha descriptions travel in the layers; their informative keys here
        infos = []
        for lv in cf:
            info = {k: v for k, v in lv.info.items() if k != "alpha"}
            extra = informative_part(lv.info["alpha"])
            infos.append({**info, "alpha": extra} if extra else info)
        doc = {"params": c.params, "meta": c.meta, "levels_info": infos}
        return {k: v for k, v in doc.items() if v and (k != "levels_info" or any(infos))}
    if binary:
        return {}
    if full:
        infos = [lv.info for lv in cf]
        doc = {"params": c.params, "meta": c.meta, "levels_info": infos}
        return {k: v for k, v in doc.items() if v and (k != "levels_info" or any(infos))}
    keys = rebuild_info_keys(rebuild)
    infos = [dict(lv.info) if keys is None else {k: lv.info[k] for k in keys if k in lv.info} for lv in cf]
    return {"levels_info": infos} if any(infos) else {}


def _verify(c: Hierarchy, rebuild: str) -> None:
    func = get_rebuilder(rebuild)
    for lv in c.levels:
        got = canonical_simplices(np.asarray(func(c.points, lv.node_ids, lv.loops, lv.info)))
        if not np.array_equal(got, canonical_simplices(lv.simplices)):
            raise InputError(f"verify: rebuilding level {lv.level} with {rebuild!r} does not give its simplices "
                             "(the stream would not decode to this hierarchy)")


def _base_prefix(enc, q, lv: Level):
    """Code the base layer's loops (2D); return the boundary flags' contexts and the interior nodes."""
    ids = lv.node_ids
    if q.shape[1] == 2:
        misc = misc_model()
        enc.encode_uints(misc, [0], [len(lv.loops)])
        enc.encode_uints(misc, np.ones(len(lv.loops), dtype=np.int64), [len(lp) for lp in lv.loops])
        for lp in lv.loops:
            encode_chain(enc, q[lp])
    interior = ids[~np.isin(ids, np.concatenate(lv.loops))] if lv.loops else ids
    return np.full(len(ids), CTX_BASE, dtype=np.int64), interior


def _encode_base(enc, q, lv: Level, interior, bits: int, mode: int, func, bmin) -> None:
    if mode == MODE_TRIANGLES:
        lens = np.cumsum([0] + [len(lp) for lp in lv.loops])
        lq, lloops = base_loop_mesh_input(np.concatenate([q[lp] for lp in lv.loops]),
                                          [np.arange(lens[i], lens[i + 1]) for i in range(len(lv.loops))], bits)
        tri = loop_triangles(func, lq, lloops, lv.info, bmin)
        ext = np.prod(lq.max(axis=0) - lq.min(axis=0) + 1)
        if not triangle_mode_allowed(lq, tri) or ext > TRI_RASTER_MAX:
            raise InputError("base loops' triangles too large for triangle mode")  # not this mode
        encode_in_triangles(enc, lq, tri, q[interior], bits)
    elif mode == MODE_KD:
        ref = np.unique(np.concatenate(lv.loops)) if lv.loops else np.zeros(0, dtype=np.int64)
        encode_kd_set(enc, q[interior], q[ref], bits)
    elif mode == MODE_KDBOX:
        ref = np.unique(np.concatenate(lv.loops)) if lv.loops else np.zeros(0, dtype=np.int64)
        encode_kdbox(enc, q[interior], q[ref], q.max(axis=0))
    else:
        encode_point_set(enc, q[interior], bits)


def _enhancement_prefix(enc, q, coarse: Level, fine: Level):
    """Code an enhancement layer's loop refinement and new loops (2D); return the boundary flags'
    contexts so far and the new nodes off the loops (the ones the layer's mode codes)."""
    nc = coarse.n_nodes  # canonical: coarse ids are 0..nc-1, new ids nc..nf-1
    nf = fine.n_nodes
    ctx_bits = np.empty(nf, dtype=np.int64)
    cflag = coarse.is_boundary.astype(np.int64)
    ctx_bits[:nc] = CTX_OLD + cflag
    in_loop = np.zeros(nf, dtype=bool)
    if q.shape[1] == 2:
        fine_by_min = {int(lp[0]): lp for lp in fine.loops}
        counts, inserted = [], []
        for cl in coarse.loops:
            fl = fine_by_min.pop(int(cl[0]), None)
            if fl is None:
                raise InputError(f"hierarchy: a loop of level {coarse.level} has no counterpart in level "
                                 f"{fine.level} (the stream needs loops that persist towards finer levels)")
            where = np.full(nf, -1, dtype=np.int64)
            where[fl] = np.arange(len(fl))
            pos = where[cl]
            if np.any(pos < 0) or np.any(np.diff(pos) <= 0):
                raise InputError(f"hierarchy: a loop of level {coarse.level} is not a sub-sequence of its "
                                 f"loop in level {fine.level}")
            extra = np.setdiff1d(fl, cl)
            if len(extra) and extra.min() < nc:
                raise InputError(f"hierarchy: level {fine.level} adds to a loop a node that level "
                                 f"{coarse.level} has off the loop")
            counts.append(np.diff(np.append(pos, len(fl))) - 1)
            inserted.append(np.delete(fl, pos))
        counts = np.concatenate(counts) if counts else np.zeros(0, dtype=np.int64)
        inserted = np.concatenate(inserted) if inserted else np.zeros(0, dtype=np.int64)
        encode_loop_refinement(enc, [q[cl] for cl in coarse.loops], counts, q[inserted])
        new_loops = sorted(fine_by_min.values(), key=lambda a: int(a[0]))
        for lp in new_loops:
            if lp.min() < nc:
                raise InputError(f"hierarchy: level {fine.level} has a new loop through nodes of level {coarse.level}")
        misc = misc_model()
        enc.encode_uints(misc, [0], [len(new_loops)])
        enc.encode_uints(misc, np.ones(len(new_loops), dtype=np.int64), [len(lp) for lp in new_loops])
        for lp in new_loops:
            encode_chain(enc, q[lp])
        if fine.loops:
            in_loop[np.concatenate(fine.loops)] = True
        ctx_bits[inserted] = CTX_LOOP
        for lp in new_loops:
            ctx_bits[lp] = CTX_LOOP
    new = np.arange(nc, nf)
    return ctx_bits, new[~in_loop[nc:]]


def _encode_interior(enc, q, coarse: Level, interior, ctx_bits, mode: int, tri, bits: int, inputs) -> None:
    """Code an enhancement layer's new nodes off the loops with ``mode``; fill their ``ctx_bits``."""
    nc = coarse.n_nodes
    cflag = coarse.is_boundary.astype(np.int64)
    if mode == MODE_CHILDREN:
        order, parent = encode_children(enc, q[:nc], q[interior], inputs.spacing(), inputs.parent())
        ctx_bits[interior[order]] = CTX_CHILD + cflag[parent]
    elif mode in (MODE_TRIANGLES, MODE_HOLES):
        coder = encode_in_holes if mode == MODE_HOLES else encode_in_triangles
        t_of = coder(enc, q[:nc], tri, q[interior], bits, inputs.r2min(), inputs.locate(tri))
        ctx_bits[interior] = np.where(t_of >= 0, CTX_CHILD + cflag[tri[np.maximum(t_of, 0), 0]], CTX_NEW)
    elif mode == MODE_KD:
        kq, kn, _ = inputs.keys()
        encode_kd_set(enc, q[interior], q[:nc], bits, kn, kq)
        ctx_bits[interior] = CTX_NEW
    elif mode == MODE_KDBOX:
        encode_kdbox(enc, q[interior], q[:nc], q.max(axis=0))
        ctx_bits[interior] = CTX_NEW
    elif mode == MODE_FACES:
        encode_on_faces(enc, q[:nc], tri, q[interior], bits, inputs.spacing(), inputs.parent(), inputs.keys())
        ctx_bits[interior] = CTX_NEW
    else:
        encode_point_set(enc, q[interior], bits, inputs.keys()[1])
        ctx_bits[interior] = CTX_NEW
