"""Mode 4, faces (3D, format 1.1): a new node coded by the coarse boundary face it lies near.

Per face the count of new nodes, then each one's rank of its projection along the face's dominant
axis (:mod:`hdmesh.codec.coders.lattice`) and its signed offset from the face's plane, exact integers;
the nodes no face takes go by the kd or children coder.  docs/stream.md section 6.10.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hdmesh.codec.coders.chains import _check_box
from hdmesh.codec.coders.children import decode_children, encode_children
from hdmesh.codec.coders.kdtrie import decode_kd_set, encode_kd_set
from hdmesh.codec.coders.lattice import (
    _isqrt,
    _rank_in_tri_fast,
    _tri_box,
)
from hdmesh.codec.coders.points import (
    _BOUNDARY_FACES_RECENT,
    FACE_R2_QUANTILES,
    N_CLASSES,
    _bitlen,
    spacing_classes,
)
from hdmesh.codec.coders.ranks import _dec_rank, _enc_uniform, _gap_ctx
from hdmesh.codec.coders.slots import (
    _half_heights,
    _point_in_tri_tab,
    _tri_slots,
)

# ---------------------------------------------------------------- 2D: nodes inside coarse triangles
from hdmesh.codec.rangecoder import UIntModel, _enc_uint  # noqa: E402
from hdmesh.errors import StreamCorruptError
from hdmesh.kernel.canonical import sorted3

# ---------------------------------------------------------------- 3D: nodes near the coarse surface (mode 4)
# A finer level's boundary node was removed because it lies close to the plane of its neighbours
# (tetra3d's decimation criterion), so it sits near a boundary face of the coarser alpha mesh.  Each
# face is projected along its normal's dominant axis (a 2D triangle, exact integers); a new node is
# coded by its face (counts), the rank of its projection among the projected triangle's lattice
# points (the 2D triangle coder's enumeration, 6.5), and its signed offset from the face's plane
# along the dropped axis.  Nodes near no face go to a kd set.
#: mode 4 needs bit_length(max span) <= FACE_MAX_BITS so that the plane arithmetic fits int64
FACE_MAX_BITS = 18


#: the decoder's work bound for mode 4 (column steps): sum over faces of (projected width + 1), and
#: sum over the coded nodes of (their face's projected width + height + 2), each at most this
FACE_WORK_BASE = 1 << 26


FACE_WORK_PER_NODE = 4096


class NotApplicable(Exception):
    """The encoder's: this coder cannot take the layer (it is not tried)."""


@njit(cache=True)
def _face_extents(P, tri):
    """(width + 1, height + 1) of each projected triangle's bounding box."""
    out = np.zeros((tri.shape[0], 2), dtype=np.int64)
    for t in range(tri.shape[0]):
        xmin, xmax, ymin, ymax = _tri_box(P, tri[t, 0], tri[t, 1], tri[t, 2])
        out[t, 0] = xmax - xmin + 1
        out[t, 1] = ymax - ymin + 1
    return out


_BOUNDARY_FACES_KEEP = 16


def boundary_faces(tets):
    """Faces held by exactly one tetrahedron, corners ascending, rows in lexicographic order, and
    the fourth corner of that tetrahedron (inside the mesh).  The results are read-only; those of
    the last few read-only arrays are kept and given again for the same array."""
    recent = _BOUNDARY_FACES_RECENT
    frozen = isinstance(tets, np.ndarray) and not tets.flags.writeable
    if frozen:
        for ref, res in recent:
            if ref() is tets:
                return res
    out = _boundary_faces(tets)
    for a in out:
        a.flags.writeable = False
    if frozen:
        import weakref

        recent[:] = [(r, v) for r, v in recent if r() is not None][-(_BOUNDARY_FACES_KEEP - 1):]
        recent.append((weakref.ref(tets), out))
    return out


def faces_from_neighbors(tets, neighbors):
    """:func:`boundary_faces` of a mesh whose face neighbours are known (-1: none): the faces with no
    neighbour, sorted as there, without the sort of all 4m faces."""
    t, k = np.nonzero(np.asarray(neighbors) < 0)
    others = np.array([[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]])[k]
    s = np.asarray(tets, dtype=np.int64)
    f = np.sort(s[t[:, None], others], axis=1)
    o = np.lexsort((f[:, 2], f[:, 1], f[:, 0]))
    return np.ascontiguousarray(f[o]), np.ascontiguousarray(s[t, k][o])


def seed_boundary_faces(tets, faces, opp) -> None:
    """Give :func:`boundary_faces` of the read-only ``tets`` these results (computed another way)."""
    import weakref

    assert not tets.flags.writeable
    for a in (faces, opp):
        a.flags.writeable = False
    recent = _BOUNDARY_FACES_RECENT
    recent[:] = [(r, v) for r, v in recent if r() is not None][-(_BOUNDARY_FACES_KEEP - 1):]
    recent.append((weakref.ref(tets), (faces, opp)))


def _boundary_faces(tets):
    t = np.asarray(tets, dtype=np.int64)
    if len(t) == 0:
        return np.zeros((0, 3), dtype=np.int64), np.zeros(0, dtype=np.int64)
    if t.min() >= 0 and t.max() < (1 << 21):
        k, opp = _face_keys_opp(np.ascontiguousarray(t))
        # the single keys by a plain sort (5-10x faster than an argsort of the 4m keys), then the
        # fourth corner of each through a small hash of those keys
        ks = np.sort(k)
        single = np.ones(len(ks), dtype=bool)
        same = ks[1:] == ks[:-1]
        single[1:] &= ~same
        single[:-1] &= ~same
        kb = ks[single]
        m21 = (1 << 21) - 1
        return np.stack([kb >> 42, (kb >> 21) & m21, kb & m21], axis=1), _opp_of_keys(k, opp, kb)
    f = np.sort(np.concatenate([t[:, [1, 2, 3]], t[:, [0, 2, 3]], t[:, [0, 1, 3]], t[:, [0, 1, 2]]]), axis=1)
    opp = np.concatenate([t[:, 0], t[:, 1], t[:, 2], t[:, 3]])
    if t.max() < (1 << 21):
        k = (f[:, 0] << 42) | (f[:, 1] << 21) | f[:, 2]
    else:
        k = np.unique(f, axis=0, return_inverse=True)[1].reshape(-1)
    o = np.argsort(k, kind="stable")
    k = k[o]
    single = np.ones(len(k), dtype=bool)
    same = k[1:] == k[:-1]
    single[1:] &= ~same
    single[:-1] &= ~same
    return f[o[single]], opp[o[single]]


def face_geometry(coarse_q, faces, opp):
    """Per face: normal N (exact cross product, turned to point out of the mesh: away from ``opp``),
    dropped axis (largest |N_a|, lowest axis on a tie), the kept axes, and the projected
    counter-clockwise 2D triangles as (P2, tri2)."""
    Q = np.asarray(coarse_q, dtype=np.int64)
    A, B, C = Q[faces[:, 0]], Q[faces[:, 1]], Q[faces[:, 2]]
    N0 = np.cross(B - A, C - A)
    N = np.where((np.sum(N0 * (Q[opp] - A), axis=1) > 0)[:, None], -N0, N0)
    ax = np.argmax(np.abs(N), axis=1)
    keep = np.array([[1, 2], [0, 2], [0, 1]], dtype=np.int64)[ax]
    nf = len(faces)
    P2 = np.empty((3 * nf, 2), dtype=np.int64)
    for j, X in enumerate((A, B, C)):
        P2[j::3] = np.take_along_axis(X, keep, axis=1)
    tri2 = np.arange(3 * nf, dtype=np.int64).reshape(nf, 3)
    na = N0[np.arange(nf), ax]
    # orient2d of the projection (kept axes in increasing order) is +-N[ax]: + for ax 0 and 2, - for ax 1
    cw = np.where(ax == 1, -na, na) < 0
    tri2[cw] = tri2[cw][:, [0, 2, 1]]
    return N, ax, keep, P2, tri2


def face_prediction(coarse_q, faces, N, ax, keep, f, uv):
    """Predicted dropped coordinate of projected points ``uv`` on face rows ``f``: the plane through
    the face, rounded half up: ``floor((2 num + den) / (2 den))``, den = |N_ax| (exact int64)."""
    Q = np.asarray(coarse_q, dtype=np.int64)
    A = Q[faces[f, 0]]
    n = N[f]
    a = ax[f]
    r = np.arange(len(f))
    nu = np.take_along_axis(n, keep[f], axis=1)
    au = np.take_along_axis(A, keep[f], axis=1)
    den = n[r, a]
    num = den * A[r, a] - nu[:, 0] * (uv[:, 0] - au[:, 0]) - nu[:, 1] * (uv[:, 1] - au[:, 1])
    sg = np.where(den < 0, -1, 1)
    num, den = num * sg, np.maximum(den * sg, 1)  # den 0: a degenerate face (holds no node)
    return np.floor_divide(2 * num + den, 2 * den)


def faces_mode_allowed(coarse_q, tets, bits) -> bool:
    if bits > FACE_MAX_BITS or len(tets) == 0:
        return False
    faces, opp = boundary_faces(tets)
    if len(faces) == 0:
        return False
    N, ax = face_geometry(coarse_q, faces, opp)[:2]
    return bool(np.any(N[np.arange(len(faces)), ax] != 0))


def _size_class(N, ax):
    """Per face: ``min(bit_length(|N_ax|), 32)`` (|N_ax| = twice the projected area), O(1) a face."""
    return np.minimum(_bitlen(np.abs(N[np.arange(len(N)), ax])), N_CLASSES - 1)


def _face_slots_of(P2, tri2, r2min, which):
    """slots (6.10 step 4) of the faces ``which``; 0 elsewhere."""
    slots = np.zeros(len(tri2), dtype=np.int64)
    if len(which):
        sub = np.zeros(len(which), dtype=np.int64)
        _tri_slots(P2, np.ascontiguousarray(tri2[which]), r2min, sub)
        slots[which] = sub
    return slots


@njit(cache=True, inline="always")
def _face_point(P, tri, r2min, t, rank, out, k, h, hh):
    """Row k of ``out``: the allowed point of ``rank`` in face ``t``; False where there is none
    (:func:`slots._point_in_tri_tab`: :func:`_point_in_tri_fast`'s point, its column scans tabled)."""
    pt = np.zeros(2, dtype=np.int64)
    if _point_in_tri_tab(P, tri[t, 0], tri[t, 1], tri[t, 2], r2min, rank, pt, h, hh):
        out[k, 0] = pt[0]
        out[k, 1] = pt[1]
        return True
    return False


@njit(cache=True, nogil=True)
def _face_ranks_range(P, tri, r2min, seq_tri, seq_pt, out, lo, hi):
    for k in range(lo, hi):
        t = seq_tri[k]
        out[k] = _rank_in_tri_fast(P, tri[t, 0], tri[t, 1], tri[t, 2], r2min, seq_pt[k, 0], seq_pt[k, 1])


@njit(cache=True, nogil=True)
def _face_points_range(P, tri, r2min, seq_tri, ranks, out, lo, hi):
    bad = 0
    h = _isqrt(r2min - 1) if r2min >= 1 else -1
    hh = _half_heights(r2min, h)
    for k in range(lo, hi):
        if not _face_point(P, tri, r2min, seq_tri[k], ranks[k], out, k, h, hh):
            bad += 1
    return bad


#: nodes a thread's chunk of the face coder's rank / point search holds (each a column search of its face,
#: microseconds where the exclusion radius is large): chunks in Python threads (hdmesh.kernel.chunks), each
#: writing its own rows, the same arrays for any thread count
FACE_CHUNK_MIN = 1 << 11


def _face_ranks(P, tri, r2min, seq_tri, seq_pt, out):
    """Rank of each point among its face's allowed points (-1: not an allowed point); in threads for many
    points (:data:`FACE_CHUNK_MIN` a chunk)."""
    from hdmesh.kernel.chunks import map_ranges

    map_ranges(lambda lo, hi: _face_ranks_range(P, tri, r2min, seq_tri, seq_pt, out, lo, hi), seq_tri.shape[0],
               FACE_CHUNK_MIN)


def _face_points(P, tri, r2min, seq_tri, ranks, slots, out):
    """The allowed point of each rank (ranks already checked below the face's slots) (:func:`_point_in_tri_fast`),
    in threads for many points; returns the number of failures (0 on consistent data)."""
    from hdmesh.kernel.chunks import map_ranges

    return sum(map_ranges(lambda lo, hi: _face_points_range(P, tri, r2min, seq_tri, ranks, out, lo, hi),
                          seq_tri.shape[0], FACE_CHUNK_MIN))


@njit(cache=True)
def _encode_face_ranks(st, out, slots, counts, gap_probs, seq_tri, ranks, start):
    """6.5 step 4 on precomputed ranks; returns the index reached (the output buffer filled up)."""
    scratch = np.zeros(1, dtype=np.int32)
    for k in range(start, seq_tri.shape[0]):
        t = seq_tri[k]
        base = ranks[k - 1] + 1 if k > 0 and seq_tri[k - 1] == t else 0
        if st[4] + st[3] + 256 > out.shape[0]:
            return k
        if counts[t] == 1:
            _enc_uniform(st, out, scratch, ranks[k] - base, slots[t] - base)
        else:
            _enc_uint(st, out, gap_probs, _gap_ctx(slots[t], counts[t]), ranks[k] - base)
    return seq_tri.shape[0]


@njit(cache=True)
def _decode_face_ranks(st, data, slots, counts, gap_probs, seq_tri, ranks, limit):
    scratch = np.zeros(1, dtype=np.int32)
    for k in range(seq_tri.shape[0]):
        t = seq_tri[k]
        base = ranks[k - 1] + 1 if k > 0 and seq_tri[k - 1] == t else 0
        r = _dec_rank(st, data, scratch, gap_probs, slots[t], counts[t], base, limit)
        if r < 0:
            return False
        ranks[k] = r
    return True


@njit(cache=True, inline="always")
def _key_hash(key, mask):
    # Fibonacci hashing in uint64 (wrapping multiplication is defined there, not in int64)
    return np.int64((np.uint64(key) * np.uint64(0x9E3779B97F4A7C15)) >> np.uint64(40)) & mask


@njit(cache=True)
def _opp_of_keys(keys, opp, wanted):
    """``opp`` of the (single) occurrence of each of the distinct ``wanted`` keys in ``keys``."""
    size = 16
    while size < 4 * len(wanted):
        size *= 2
    mask = size - 1
    table = np.full(size, -1, dtype=np.int64)
    slot = np.empty(size, dtype=np.int64)
    for i in range(len(wanted)):
        h = _key_hash(wanted[i], mask)
        while table[h] >= 0:
            h = (h + 1) & mask
        table[h] = wanted[i]
        slot[h] = i
    out = np.full(len(wanted), -1, dtype=np.int64)
    for j in range(len(keys)):
        h = _key_hash(keys[j], mask)
        while table[h] >= 0:
            if table[h] == keys[j]:
                out[slot[h]] = opp[j]
                break
            h = (h + 1) & mask
    return out


@njit(cache=True)
def _face_keys_opp(tets):
    """(4m,) keys ``(a << 42) | (b << 21) | c`` of the tetrahedra's faces (corners a < b < c) and the
    fourth corner of each."""
    m = tets.shape[0]
    keys = np.empty(4 * m, dtype=np.int64)
    opp = np.empty(4 * m, dtype=np.int64)
    for t in range(m):
        for f in range(4):
            a = -1
            b = -1
            c = -1
            for j in range(4):
                if j == f:
                    continue
                v = tets[t, j]
                if a < 0:
                    a = v
                elif b < 0:
                    b = v
                else:
                    c = v
            a, b, c = sorted3(a, b, c)
            keys[4 * t + f] = (a << 42) | (b << 21) | c
            opp[4 * t + f] = tets[t, f]
    return keys, opp


def _pick_slots(P2, tri2, which, r2min):
    """An estimate of the faces' slots (6.10 step 4) in O(1) a face: the closed projected triangle's
    lattice points by Pick's theorem, less the corners and about pi r2min / 2 points near them (the
    corners' disks cut by angles that sum to pi); exact for ``r2min = 1``."""
    t = tri2[which]
    a, b, c = P2[t[:, 0]], P2[t[:, 1]], P2[t[:, 2]]
    a2 = np.abs((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))
    edge = sum(np.gcd(np.abs(v[:, 0] - u[:, 0]), np.abs(v[:, 1] - u[:, 1])) for u, v in ((a, b), (b, c), (c, a)))
    pick = (a2 + edge) // 2 + 1
    return np.where(a2 > 0, np.maximum(pick - 3 - (np.pi / 2) * max(r2min - 1, 0), 1), 0)


def _rank_bits(slots, counts):
    """Bits of the ranks (6.10 step 5) estimated: log2 C(slots, count) a face."""
    from scipy.special import gammaln

    s = np.maximum(slots.astype(np.float64), counts)
    return float(np.sum(gammaln(s + 1) - gammaln(counts + 1) - gammaln(s - counts + 1)) / np.log(2))


def _faces_write(enc, Q, faces, N, ax, keep, P2, tri2, new_q, bits, face, uv_all, r2min, rest_coder, cache=None,
                 estimate=False):
    """Write mode 4's coded part: the nodes with ``face >= 0`` on their faces, the others by
    ``rest_coder`` (0 kd, 1 children).  False if the decoder's work bound would be exceeded.
    ``estimate``: code all but the ranks, and return the ranks' estimated bits instead (their exact
    slot counts cost O(sqrt(r2min)) a face, the rest O(1))."""
    from hdmesh.codec.coders.faces_search import _predict
    from hdmesh.codec.coders.points import morton_keys

    nf, m = len(faces), len(new_q)
    on = face >= 0
    enc.encode_uints(UIntModel(2), [0, 1], [r2min, rest_coder])
    cache = {} if cache is None else cache
    if "ext" not in cache:
        cache["ext"] = _face_extents(P2, tri2)
        cache["cls"] = _size_class(N, ax)
    ext, cls = cache["ext"], cache["cls"]
    counts = np.bincount(face[on], minlength=nf)
    live = N[np.arange(nf), ax] != 0
    assert not np.any(counts[~live])
    if int(np.sum(counts * (ext[:, 0] + ext[:, 1]))) > FACE_WORK_BASE + FACE_WORK_PER_NODE * (len(Q) + m):
        return False
    enc.encode_uints(UIntModel(N_CLASSES), cls[live], counts[live])
    if estimate:
        which = np.flatnonzero(counts)
        rank_bits = _rank_bits(_pick_slots(P2, tri2, which, r2min), counts[which])
    else:
        slots = _face_slots_of(P2, tri2, r2min, np.flatnonzero(counts))
    idx = np.flatnonzero(on)
    idx = idx[np.lexsort((uv_all[idx, 1], uv_all[idx, 0], face[idx]))]
    seq_tri = np.ascontiguousarray(face[idx])
    seq_pt = np.ascontiguousarray(uv_all[idx])
    if not estimate:
        gap = UIntModel(N_CLASSES)
        ranks = np.zeros(len(seq_tri), dtype=np.int64)
        _face_ranks(P2, tri2, r2min, seq_tri, seq_pt, ranks)
        if np.any(ranks < 0):
            raise AssertionError("a new node is not an allowed point of its face")
        k = 0
        while True:
            k = _encode_face_ranks(enc._st, enc._out, slots, counts, gap.probs, seq_tri, ranks, k)
            if k == len(seq_tri):
                break
            enc._grow()
    if len(idx):
        res = new_q[idx, ax[seq_tri]] - _predict(Q, faces, N, ax, keep, seq_tri, seq_pt)
        res = res * np.sign(N[seq_tri, ax[seq_tri]])  # positive: out of the coarse mesh
        enc.encode_sints(UIntModel(N_CLASSES), cls[seq_tri] >> 3, res)
    if rest_coder == 1:
        if "spacing" not in cache:
            cache["spacing"] = spacing_classes(Q)
        parent = cache.get("parent")  # a nearest coarse node of every new node, found once a layer
        encode_children(enc, Q, new_q[~on], cache["spacing"], None if parent is None else parent[~on])
    else:
        if "keys" not in cache:  # Morton keys of the coarse and new nodes, once a layer for every trial
            kn = morton_keys(new_q, bits)
            order = np.argsort(kn, kind="stable")
            cache["keys"] = (np.sort(morton_keys(Q, bits)), kn[order], order)
        kq, kn, order = cache["keys"]  # sorted: each trial's subsets stay sorted runs
        on_s = on[order]
        encode_kd_set(enc, new_q[~on], np.concatenate([Q, new_q[on]]), bits, kn[~on_s], np.concatenate([kq, kn[on_s]]))
    return rank_bits if estimate else True


#: the encoder's trials (its choice, not the format's): nodes farther than ``L * median + 1`` from
#: their face's plane (L None: no limit), or closer than the ``R``-th quantile of the corner
#: distances, are coded with the rest
FACE_OFF_LIMITS = (None, 4, 2, 1)
#: the least share of a layer's estimated bytes an exclusion radius r2min > 1 must save to be used
FACE_R2_GAIN = 0.01


def encode_on_faces(enc, coarse_q, tets, new_q, bits, cls=None, parent=None, keys=None) -> np.ndarray:
    """Mode 4: code ``new_q`` by the coarse boundary face each lies near; the rest as a kd set or
    as children.  Returns each new node's face (-1: coded with the rest).  Raises NotApplicable
    where the decoder's work bound would be exceeded.  ``cls`` (:func:`spacing_classes` of
    ``coarse_q``), ``parent`` (:func:`hdmesh.codec.coders.children.assign_parents` of ``new_q``) and
    ``keys`` (:meth:`hdmesh.codec.choice.LayerInputs.keys`: the sorted Morton keys of ``coarse_q`` and
    ``new_q``, and the order sorting the latter) may be given when the caller has them:
    the trials then share them."""
    from hdmesh.codec.coders.faces_search import _faces_assign
    from hdmesh.codec.rangecoder import RangeEncoder

    Q = np.ascontiguousarray(coarse_q, dtype=np.int64)
    new_q = np.ascontiguousarray(new_q, dtype=np.int64)
    faces, opp = boundary_faces(tets)
    geo = face_geometry(Q, faces, opp)
    best, boff, uv_all, d2 = _faces_assign(Q, faces, *geo, new_q)
    ok = best >= 0
    med = int(np.median(boff[ok])) if ok.any() else 0

    def choice(lim, rq):
        on = ok.copy()
        if lim is not None:
            on &= boff <= lim * med + 1
        r2 = 1
        if on.any():
            r2 = max(1, int(np.quantile(d2[on], rq, method="lower")))
        on &= d2 >= r2
        return np.where(on, best, -1), (int(d2[on].min()) if on.any() else 1)

    cache = {} if cls is None else {"spacing": cls}
    if parent is not None:
        cache["parent"] = parent
    if keys is not None:
        cache["keys"] = keys

    def size(face, r2, rc):
        # an estimate (everything coded but the ranks, whose bits are estimated): each trial O(1) a
        # face; only the choice is coded in full
        e = RangeEncoder()
        rank_bits = _faces_write(e, Q, faces, *geo, new_q, bits, face, uv_all, r2, rc, cache, estimate=True)
        return None if rank_bits is False else len(e.finish()) + rank_bits / 8

    trials = {}
    for lim in FACE_OFF_LIMITS:  # the nodes on faces, then the rest coder, then the exclusion radius
        for rc in (0, 1):
            face, _ = choice(lim, 0.0)
            trials[(lim, None, rc)] = size(face, 1, rc)
    valid = {k: v for k, v in trials.items() if v is not None}
    if not valid:
        raise NotApplicable("faces too large for the decoder's work bound")
    lim, _, rc = min(valid, key=lambda k: (valid[k], list(trials).index(k)))
    plain = valid[(lim, None, rc)]
    for rq in FACE_R2_QUANTILES:
        face, r2 = choice(lim, rq)
        est = size(face, r2, rc)
        # an exclusion radius costs the decoder O(sqrt(r2min)) a face: taken only where it saves
        # FACE_R2_GAIN of the layer (the encoder's choice; r2min = 1 excludes the corners alone)
        if est is not None and est < plain * (1 - FACE_R2_GAIN):
            trials[(lim, rq, rc)] = est
    valid = {k: v for k, v in trials.items() if v is not None}
    lim, rq, rc = min(valid, key=lambda k: (valid[k], list(trials).index(k)))
    face, r2 = choice(lim, 0.0 if rq is None else rq)
    _faces_write(enc, Q, faces, *geo, new_q, bits, face, uv_all, 1 if rq is None else r2, rc, cache)
    return face


def decode_on_faces(dec, coarse_q, tets, n_new, bits, span):
    """Return ``(new_q, face)`` (face -1: coded in the kd set)."""
    Q = np.ascontiguousarray(coarse_q, dtype=np.int64)
    if bits > FACE_MAX_BITS:
        raise StreamCorruptError("faces mode used with coordinates wider than it allows")
    faces, opp = boundary_faces(tets)
    if len(faces) == 0:
        raise StreamCorruptError("faces mode used where the coarse level has no boundary face")
    N, ax, keep, P2, tri2 = face_geometry(Q, faces, opp)
    r2min, rest_coder = dec.decode_uints(UIntModel(2), [0, 1])
    if r2min < 1 or r2min > (1 << 40) or rest_coder > 1:
        raise StreamCorruptError(f"exclusion radius {r2min} or rest coder {rest_coder} out of range")
    nf = len(faces)
    cls = _size_class(N, ax)
    live = np.flatnonzero(N[np.arange(nf), ax] != 0)
    counts = dec.decode_uints(UIntModel(N_CLASSES), cls[live])
    if len(counts) and (counts.max() > n_new or int(counts.sum()) > n_new):
        raise StreamCorruptError("face counts exceed the layer's new nodes")
    ext = _face_extents(P2, np.ascontiguousarray(tri2[live]))
    if len(counts) and int(np.sum(counts * (ext[:, 0] + ext[:, 1]))) > (FACE_WORK_BASE + FACE_WORK_PER_NODE
                                                                         * (len(Q) + n_new)):
        raise StreamCorruptError("face counts exceed the faces mode's work bound")
    slots = _face_slots_of(P2, tri2, int(r2min), live[counts > 0])
    seq_tri = np.ascontiguousarray(np.repeat(live, counts))
    uv = np.zeros((len(seq_tri), 2), dtype=np.int64)
    full = np.zeros(nf, dtype=np.int64)
    full[live] = counts
    ranks = np.zeros(len(seq_tri), dtype=np.int64)
    if not _decode_face_ranks(dec._st, dec._data, slots, full, UIntModel(N_CLASSES).probs, seq_tri, ranks,
                              dec.OVERRUN_LIMIT) or _face_points(P2, tri2, int(r2min), seq_tri, ranks, slots, uv):
        raise StreamCorruptError("node ranks inside faces are inconsistent")
    on_q = np.zeros((len(seq_tri), 3), dtype=np.int64)
    if len(seq_tri):
        res = dec.decode_sints(UIntModel(N_CLASSES), cls[seq_tri] >> 3)
        lim = 1 << (FACE_MAX_BITS + 1)
        if np.abs(res).max() > lim:
            raise StreamCorruptError("face offset outside the coordinate box")
        r = np.arange(len(seq_tri))
        np.put_along_axis(on_q, keep[seq_tri], uv, axis=1)
        on_q[r, ax[seq_tri]] = face_prediction(Q, faces, N, ax, keep, seq_tri, uv) + res * np.sign(N[r * 0 + seq_tri, ax[seq_tri]])
        _check_box(on_q, span)
    if rest_coder == 1:
        rest, _ = decode_children(dec, Q, n_new - len(seq_tri), span)
    else:
        rest = decode_kd_set(dec, n_new - len(seq_tri), np.concatenate([Q, on_q]), 3, bits, span)
    return np.concatenate([on_q, rest]), np.concatenate([seq_tri, np.full(len(rest), -1, dtype=np.int64)])
