"""docs/stream.md is a complete specification: an independent, slow, pure-Python reader written from
that document alone (no hdmesh.codec code) decodes every golden stream to the codec's own result.

Only the meshes come from outside the format: mode-1 (mode-4) layers need the coarser level's rebuilt
triangles (tetrahedra), which the spec defines as the rebuild method's output (taken here from the decoder).
"""

import json
import pathlib
import struct
import zlib

import numpy as np
import pytest

from hdmesh.codec import decode, decode_stream

from ._codec_synth import cdt_rebuild

GOLDEN = pathlib.Path(__file__).parent / "golden"


# ---------------------------------------------------------------- section 1 / 2 / 3
class Bytes:
    def __init__(self, b, pos=0):
        self.b, self.pos = b, pos

    def u8(self):
        self.pos += 1
        return self.b[self.pos - 1]

    def u32(self):
        self.pos += 4
        return struct.unpack("<I", self.b[self.pos - 4:self.pos])[0]

    def f64(self):
        self.pos += 8
        return struct.unpack("<d", self.b[self.pos - 8:self.pos])[0]

    def varint(self):
        v = s = 0
        while True:
            c = self.u8()
            v |= (c & 0x7F) << s
            s += 7
            if not c & 0x80:
                return v

    def take(self, n):
        self.pos += n
        return self.b[self.pos - n:self.pos]


def unzz(u):
    return u >> 1 if u % 2 == 0 else -(u >> 1) - 1


def read_container(data):
    r = Bytes(data)
    assert r.take(8) == b"\x89HDM\r\n\x1a\n"
    major, minor, hlen = r.u8(), r.u8(), r.u32()
    assert major == 1
    hdr = r.take(hlen)
    assert r.u32() == zlib.crc32(data[8:14 + hlen])
    h = Bytes(hdr)
    dim, flags = h.u8(), h.u8()
    L, offset, total = h.varint(), h.varint(), h.varint()
    assert total == len(data)
    if flags & 2:
        origin, scale = [0.0] * dim, 1.0
    else:
        origin = [h.f64() for _ in range(dim)]
        scale = h.f64()
    bmin = [unzz(h.varint()) for _ in range(dim)]
    span = [h.varint() for _ in range(dim)]
    counts = [h.varint() for _ in range(L)]
    rebuild = h.take(h.varint()).decode("ascii")
    raw = h.take(h.varint())
    meta = json.loads(zlib.decompress(raw)) if raw else {}
    if flags & 8:  # 1.4: the provenance record
        text = h.take(h.varint())
        assert minor >= 4 and 1 <= len(text) <= 255 and all(0x20 <= x <= 0x7E for x in text) and "meta" not in meta
        meta["meta"] = {"encoder": text.decode("ascii")}
    layers = []
    for _ in range(L):
        start = r.pos
        n = r.varint()
        payload = r.take(n)
        assert r.u32() == zlib.crc32(data[start:r.pos - 4])
        layers.append(payload)
    sections = {}
    while r.b[r.pos:r.pos + 4] != b"HEND":
        start = r.pos
        tag, n = r.take(4), r.u32()
        sections[tag] = r.take(n)
        assert r.u32() == zlib.crc32(data[start:r.pos - 4])
    r.take(4)
    assert r.u32() == zlib.crc32(data[:r.pos - 4]) and r.pos == len(data)
    return dict(dim=dim, flags=flags, L=L, offset=offset, origin=origin, scale=scale, bmin=bmin, span=span,
                counts=counts, rebuild=rebuild, meta=meta, layers=layers, sections=sections)


# ---------------------------------------------------------------- section 6.1
class RC:
    def __init__(self, data):
        self.d, self.pos, self.range, self.code = data, 0, 0xFFFFFFFF, 0
        for _ in range(4):
            self.code = (self.code << 8) | self.byte()

    def byte(self):
        b = self.d[self.pos] if self.pos < len(self.d) else 0
        self.pos += 1
        return b

    def bit(self, probs, i, adapt=True):
        p = probs[i]
        bound = (self.range >> 11) * p
        if self.code < bound:
            self.range, b = bound, 0
            if adapt:
                probs[i] = p + ((2048 - p) >> 4)
        else:
            self.code -= bound
            self.range -= bound
            b = 1
            if adapt:
                probs[i] = p - (p >> 4)
        while self.range < 2**24:
            self.range <<= 8
            self.code = ((self.code << 8) | self.byte()) & 0xFFFFFFFF
        return b

    def uniform(self, n):
        lo, hi = 0, n
        while hi - lo > 1:
            mid = (lo + hi) // 2
            p = min(2047, max(1, ((mid - lo) * 2048 + (hi - lo) // 2) // (hi - lo)))
            if self.bit([p], 0, adapt=False):
                lo = mid
            else:
                hi = mid
        return lo


class UM:
    def __init__(self, contexts):
        self.p = [[1024] * 4096 for _ in range(contexts)]

    def get(self, rc, c):
        row = self.p[c]
        nb = 0
        while nb < 63 and rc.bit(row, nb):
            nb += 1
        if nb == 0:
            return 0
        v = 1
        for j in range(nb - 2, -1, -1):
            v = (v << 1) | rc.bit(row, 64 + nb * 63 + j)
        return v

    def sget(self, rc, c):
        return unzz(self.get(rc, c))


class BM:
    def __init__(self, contexts):
        self.p = [1024] * contexts

    def get(self, rc, c):
        return rc.bit(self.p, c)


def bitlen(v):
    return int(v).bit_length()


# ---------------------------------------------------------------- 6.2 - 6.9
def morton(q, d, bits):
    return sum(((q[a] >> b) & 1) << (b * d + a) for b in range(bits) for a in range(d))


def unmorton(k, d, bits):
    return tuple(sum(((k >> (b * d + a)) & 1) << b for b in range(bits)) for a in range(d))


def morton_set(rc, n, d, bits):
    m, out, k = UM(1), [], -1
    for _ in range(n):
        k = k + 1 + m.get(rc, 0)
        out.append(unmorton(k, d, bits))
    return out


def chain(rc, m, d):
    um = UM(2 * d)
    p = [um.get(rc, a) for a in range(d)]
    out = [tuple(p)]
    for _ in range(m - 1):
        p = [p[a] + um.sget(rc, d + a) for a in range(d)]
        out.append(tuple(p))
    return out


def kd_set(rc, n, refs, d, bits):
    D = d * bits
    refk = sorted(morton(r, d, bits) for r in refs)
    bm, um = BM(96), UM(32)
    out = []

    def cnt(lo, hi):
        return sum(lo <= k < hi for k in refk)

    def walk(lo_key, k, n):
        if k == D:
            assert n == 1
            out.append(unmorton(lo_key, d, bits))
            return
        mid = lo_key + 2 ** (D - k - 1)
        cl, cr = cnt(lo_key, mid), cnt(mid, lo_key + 2 ** (D - k))
        if n == 1:
            rc_ = 0 if cl == cr == 0 else 1 if cr == 0 else 2 if cl == 0 else 3 if cl > cr else 4 if cl < cr else 5
            nl = 1 - bm.get(rc, rc_ * 16 + min((D - k) // d, 15))
        else:
            pred = (n * (cl + 1) + (cl + cr + 2) // 2) // (cl + cr + 2)
            nl = pred + um.sget(rc, (cl + cr > 0) * 16 + min(bitlen(n), 15))
        if nl:
            walk(lo_key, k + 1, nl)
        if n - nl:
            walk(mid, k + 1, n - nl)

    if n:
        walk(0, 0, n)
    return out


def kd_box(rc, n, refs, d, span):
    """Section 6.12 (mode 6)."""
    flags = [BM(d).get(rc, a) for a in range(d)] if d else []
    if n == 0:
        return []
    um, tables = UM(1 + d), [None] * d
    for a in range(d):
        if flags[a]:
            K = sorted({r[a] for r in refs})
            F = span[a] + 1 - len(K)
            m = um.get(rc, 0)
            assert m <= min(n, F)
            free = [v for v in range(span[a] + 1) if v not in set(K)]
            f, new = -1, []
            for _ in range(m):
                f = f + 1 + um.get(rc, 1 + a)
                assert f < F
                new.append(free[f])
            tables[a] = sorted(set(K) | set(new))
            assert tables[a]
    L = [len(tables[a]) if flags[a] else span[a] + 1 for a in range(d)]
    R = [tuple(tables[a].index(r[a]) if flags[a] else r[a] for a in range(d)) for r in refs]
    bm, um2, out = BM(928), UM(32), []

    def walk(lo, ln, c, rs):
        if all(x == 1 for x in ln):
            assert c == 1
            out.append(tuple(lo))
            return
        x = max(range(d), key=lambda a: (ln[a], -a))
        k = sum(v > 1 for v in ln)
        ncls = min(bitlen(c) - 2, 7) if c >= 2 else 0
        if c >= 8 and k >= 2 and bm.get(rc, 912 + ncls):
            others = [a for a in range(d) if a != x and ln[a] > 1]
            x = sorted(a for a in range(d) if a != x)[bm.get(rc, 920 + ncls)] if k == 3 else others[0]
        h = ln[x] // 2
        cut = lo[x] + h
        left, right = [r for r in rs if r[x] < cut], [r for r in rs if r[x] >= cut]
        cl, cr = len(left), len(right)
        rcls = 0 if cl == cr == 0 else 1 if cr == 0 else 2 if cl == 0 else 3 if cl > cr else 4 if cl < cr else 5
        if c == 1:
            nl = 1 - bm.get(rc, 816 + rcls * 16 + min(bitlen(ln[x]), 15))
        else:
            vcls = min(max(sum(bitlen(v - 1) for v in ln) - bitlen(c), 0), 15)
            if bm.get(rc, (rcls * 8 + ncls) * 16 + vcls):
                nl = c if bm.get(rc, 768 + rcls * 8 + ncls) else 0
            elif c == 2:
                nl = 1
            else:
                pred = min(max((c * (cl + 1) + (cl + cr + 2) // 2) // (cl + cr + 2), 1), c - 1)
                nl = pred + um2.sget(rc, (cl + cr > 0) * 16 + min(bitlen(c), 15))
                assert 1 <= nl <= c - 1
        lat = 1
        for a in range(d):
            lat *= ln[a] if a != x else 1
        assert nl <= lat * h and c - nl <= lat * (ln[x] - h)
        if nl:
            walk(lo, ln[:x] + [h] + ln[x + 1:], nl, left)
        if c - nl:
            walk(lo[:x] + [cut] + lo[x + 1:], ln[:x] + [ln[x] - h] + ln[x + 1:], c - nl, right)

    walk([0] * d, L, n, R)
    return [tuple(tables[a][p[a]] if flags[a] else p[a] for a in range(d)) for p in out]


def allowed_points(P, t, r2):
    (ax, ay), (bx, by), (cx, cy) = (P[i] for i in t)
    out = []
    for x in range(min(ax, bx, cx), max(ax, bx, cx) + 1):
        for y in range(min(ay, by, cy), max(ay, by, cy) + 1):
            o = lambda u, v: (v[0] - u[0]) * (y - u[1]) - (v[1] - u[1]) * (x - u[0])  # noqa: E731
            A, B, C = (ax, ay), (bx, by), (cx, cy)
            if o(A, B) >= 0 and o(B, C) >= 0 and o(C, A) >= 0 and all(
                    (x - vx) ** 2 + (y - vy) ** 2 >= r2 for vx, vy in (A, B, C)):
                out.append((x, y))
    return out


def triangles(rc, n, P, T, bits):
    r2 = UM(1).get(rc, 0)
    slots = [allowed_points(P, t, r2) for t in T]
    cm = UM(33)
    counts = [cm.get(rc, min(bitlen(len(s)), 32)) if s else 0 for s in slots]
    gap, out = UM(33), []
    for s, c in zip(slots, counts):
        r = -1
        for _ in range(c):
            r = rc.uniform(len(s)) if c == 1 else r + 1 + gap.get(rc, min(bitlen(len(s) // c), 32))
            out.append(s[r])
    return out + morton_set(rc, n - sum(counts), 2, bits), [
        t for t, c in zip(T, counts) for _ in range(c)]


def holes(rc, n, P, T, bits):
    """Section 6.13 (mode 5, format 1.4)."""
    hm = UM(2)
    r2, flags = hm.get(rc, 0), hm.get(rc, 1)
    assert 1 <= r2 and flags <= 3
    multi, loose = flags & 1, flags & 2
    slots = [allowed_points(P, t, r2) for t in T]
    order = sorted((j for j in range(len(T)) if slots[j]), key=lambda j: (j >> 12, -len(slots[j]), j))
    owners = [[] for _ in P]  # latest first, at most two
    occ, extra, gap = BM(6), UM(1), UM(33)
    out, tri_of = [], []

    def inside(t, p):
        (ax, ay), (bx, by), (cx, cy) = ((P[v][0] - p[0], P[v][1] - p[1]) for v in t)
        lift = lambda x, y: x * x + y * y  # noqa: E731
        return (lift(ax, ay) * (bx * cy - by * cx) + lift(bx, by) * (cx * ay - cy * ax)
                + lift(cx, cy) * (ax * by - ay * bx)) > 0

    for j in order:
        a, b, c = t = T[j]
        known = any(i in owners[w] and inside(t, out[i]) for u, w in ((a, b), (b, c), (c, a)) for i in owners[u])
        if known and not loose:
            continue
        k = sum(len(owners[v]) for v in t)
        if not occ.get(rc, 5 if known else min(k, 4)):
            continue
        cnt = 1 + (extra.get(rc, 0) if multi else 0)
        assert len(out) + cnt <= n
        s, r, first = slots[j], -1, len(out)
        for _ in range(cnt):
            r = rc.uniform(len(s)) if cnt == 1 else r + 1 + gap.get(rc, min(bitlen(len(s) // cnt), 32))
            out.append(s[r])
            tri_of.append(t)
        for i in range(first, len(out)):
            for v in t:
                owners[v] = [i] + owners[v][:1]
    return out + morton_set(rc, n - len(out), 2, bits), tri_of


def children(rc, n, P, d):
    cls = []
    for i, p in enumerate(P):
        d2 = min((sum((a - b) ** 2 for a, b in zip(p, o)) for j, o in enumerate(P) if j != i), default=0)
        cls.append(min((bitlen(d2) + 1) // 2, 32))
    cm, rm = UM(33), UM(33 * d)
    counts = [cm.get(rc, c) for c in cls]
    out, parents = [], []
    for i, c in enumerate(counts):
        for _ in range(c):
            out.append(tuple(P[i][a] + rm.sget(rc, cls[i] * d + a) for a in range(d)))
            parents.append(i)
    assert len(out) == n
    return out, parents


def faces4(rc, n, P, T, bits):
    """Section 6.10 (mode 4, format 1.1)."""
    assert bits <= 18
    held, opp = {}, {}
    for t in T:
        for j in range(4):
            f = tuple(sorted(t[:j] + t[j + 1:]))
            held[f] = held.get(f, 0) + 1
            opp[f] = t[j]
    faces = sorted(f for f, m in held.items() if m == 1)
    assert faces
    geo = []
    for f in faces:
        A, B, C, O = (P[v] for v in f + (opp[f],))
        e, g = [B[k] - A[k] for k in range(3)], [C[k] - A[k] for k in range(3)]
        N = [e[1] * g[2] - e[2] * g[1], e[2] * g[0] - e[0] * g[2], e[0] * g[1] - e[1] * g[0]]
        if sum(N[k] * (O[k] - A[k]) for k in range(3)) > 0:
            N = [-x for x in N]
        ax = max(range(3), key=lambda k: (abs(N[k]), -k))
        u, v = [k for k in range(3) if k != ax]
        tri = [(X[u], X[v]) for X in (A, B, C)]
        (x0, y0), (x1, y1), (x2, y2) = tri
        if (x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0) < 0:
            tri = [tri[0], tri[2], tri[1]]
        geo.append((A, N, ax, u, v, tri))
    m2 = UM(2)
    r2, rest = m2.get(rc, 0), m2.get(rc, 1)
    assert 1 <= r2 <= 2**40 and rest in (0, 1)
    cls = [min(bitlen(abs(gm[1][gm[2]])), 32) for gm in geo]
    cm = UM(33)
    counts = [cm.get(rc, c) if any(gm[1]) else 0 for c, gm in zip(cls, geo)]
    assert sum(counts) <= n
    slots = [allowed_points(gm[5], (0, 1, 2), r2) if c else [] for c, gm in zip(counts, geo)]
    gap, uvs = UM(33), []
    for f, (sl, c) in enumerate(zip(slots, counts)):
        r = -1
        for _ in range(c):
            r = rc.uniform(len(sl)) if c == 1 else r + 1 + gap.get(rc, min(bitlen(len(sl) // c), 32))
            uvs.append((f, sl[r]))
    om, out = UM(33), []
    for f, (pu, pv) in uvs:
        A, N, ax, u, v, _ = geo[f]
        s_ = om.sget(rc, cls[f] >> 3)
        num, den = N[ax] * A[ax] - N[u] * (pu - A[u]) - N[v] * (pv - A[v]), N[ax]
        if den < 0:
            num, den = -num, -den
        p = [0, 0, 0]
        p[u], p[v], p[ax] = pu, pv, (2 * num + den) // (2 * den) + s_ * (1 if N[ax] > 0 else -1)
        out.append(tuple(p))
    if rest == 0:
        return out + kd_set(rc, n - len(out), list(P) + out, 3, bits)
    return out + children(rc, n - len(out), P, 3)[0]


# ---------------------------------------------------------------- sections 4 and 5
# ---------------------------------------------------------------- section 6.11 (format 1.2)
def circumradius_within(P, t, a):
    """Section 7: R <= a, exact (Python integers and fractions)."""
    from fractions import Fraction

    o = P[t[0]]
    b, c, d = ([P[t[k]][x] - o[x] for x in range(3)] for k in (1, 2, 3))

    def cross(u, v):
        return [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]

    def dot(u, v):
        return sum(x * y for x, y in zip(u, v))

    D = dot(b, cross(c, d))
    cd, db, bc = cross(c, d), cross(d, b), cross(b, c)
    n = [dot(b, b) * cd[x] + dot(c, c) * db[x] + dot(d, d) * bc[x] for x in range(3)]
    f = Fraction(a)
    return f.denominator ** 2 * dot(n, n) <= 4 * f.numerator ** 2 * D * D


def mask_flags(block, P, full, parent=None):
    """6.11: the flags of a mask over the full tetrahedra ``full`` of points ``P`` (tuples); ``parent``: a
    linked mask's coarser level, its full tetrahedra (as sorted point tuples) -> flag (format 1.4)."""
    ref = struct.unpack("<d", block[:8])[0]
    rank = {p: r for r, p in enumerate(sorted(P))}
    tets = sorted(full, key=lambda t: sorted(rank[P[v]] for v in t))
    owner = {}
    for j, t in enumerate(tets):
        for k in range(4):
            owner.setdefault(tuple(sorted(t[:k] + t[k + 1:])), []).append(j)
    rc, probs, flags = RC(block[8:]), [1024] * (48 if parent is None else 144), []
    for j, t in enumerate(tets):
        near = [o for k in range(4) for o in owner[tuple(sorted(t[:k] + t[k + 1:]))] if o != j]
        hull = int(any(len(owner[tuple(sorted(t[:k] + t[k + 1:]))]) == 1 for k in range(4)))
        cls = next((c for c, r in ((0, ref / 2), (1, ref), (2, 2 * ref)) if circumradius_within(P, t, r)), 3)
        kept = sum(flags[o] for o in near if o < j)
        dropped = sum(1 - flags[o] for o in near if o < j)
        ctx = ((cls * 2 + hull) * 3 + min(kept, 2)) * 2 + (dropped > 0)
        up = None if parent is None else parent.get(tuple(sorted(P[v] for v in t)))
        flags.append(rc.bit(probs, ctx if up is None else 48 + 2 * ctx + up))
    assert rc.pos - len(block[8:]) <= 8  # 6.11: at most 8 zero bytes past the end
    return {tuple(sorted(P[v] for v in t)): f for t, f in zip(tets, flags)}


def alpha_block(block, P, parent=None):
    """6.11: the alpha description of a layer's params block (a mask as its set of kept tetrahedra,
    each a sorted tuple of points; the full tetrahedra come from the kernel, like the meshes)."""
    kind = block[0]
    r = Bytes(block, 1)
    if kind == 0:
        return {"mode": "hull"}
    if kind in (1, 2):
        return {"mode": "global" if kind == 1 else "fixed", "value": r.f64()}
    if kind == 3:
        g = r.varint()
        lo = [unzz(r.varint()) for _ in range(3)]
        extent = [r.varint() for _ in range(3)]
        return {"mode": "local", "grid": g, "lo": lo, "extent": extent, "values": [r.f64() for _ in range(g ** 3)]}
    if kind == 5:
        lo = [unzz(r.varint()) for _ in range(3)]
        size, cells = r.varint(), r.varint()
        raw = r.take((cells + 7) // 8)
        splits = [(raw[j // 8] >> (j % 8)) & 1 for j in range(cells)]
        return {"mode": "density", "lo": lo, "size": size, "splits": splits,
                "values": [r.f64() for _ in range(7 * sum(splits) + 1)]}
    assert kind == 4
    from hdmesh.kernel import delaunay3d

    full = [tuple(t) for t in delaunay3d(np.array(P)).tolist()]
    flags = mask_flags(block[1:], P, full, parent)
    return {"mode": "mask", "kept": {t for t, f in flags.items() if f}, "flags": flags}


def read_stream(data, meshes):
    c = read_container(data)
    d, bits = c["dim"], max(1, max(c["span"]).bit_length())
    stored = c["flags"] & 1
    q, loops, flags, levels = [], [], [], []
    for i, payload in enumerate(c["layers"]):
        mode = payload[0]
        r = Bytes(payload, 1)
        n_new = r.varint()
        assert n_new == c["counts"][i] - (c["counts"][i - 1] if i else 0)
        block = r.take(r.varint()) if c["flags"] & 4 else None
        rc = RC(payload[r.pos:])
        nc = len(q)
        ctx = [1 + f for f in flags]  # section 6.7: a node of the coarser level
        kinds = []
        if i == 0:
            chains = []
            if d == 2:
                misc = UM(4)
                lens = [misc.get(rc, 1) for _ in range(misc.get(rc, 0))]
                chains = [chain(rc, m, 2) for m in lens]
            lp_nodes = sorted({p for ch in chains for p in ch}, key=lambda p: morton(p, d, bits))
            n_int = n_new - len(lp_nodes)
            if mode == 2:
                inner = morton_set(rc, n_int, d, bits)
            elif mode == 3:
                inner = kd_set(rc, n_int, lp_nodes, d, bits)
            elif mode == 6:
                inner = kd_box(rc, n_int, lp_nodes, d, c["span"])
            else:
                idx = {p: j for j, p in enumerate(lp_nodes)}
                lloops = [np.array([idx[p] for p in ch]) for ch in chains]
                absl = np.array(lp_nodes) + np.array(c["bmin"])
                T = cdt_rebuild(absl, np.arange(len(absl)), lloops, {}).tolist()
                inner, _ = triangles(rc, n_int, [tuple(p) for p in lp_nodes], T, bits)
            allnew = lp_nodes + inner
            kinds = [0] * len(allnew)
        else:
            ins, nl_chains = [], []
            if d == 2:
                um, rm = UM(33), UM(66)
                segs = []
                for lp in loops:
                    for s in range(len(lp)):
                        a, b = q[lp[s]], q[lp[(s + 1) % len(lp)]]
                        segs.append((a, b, min(bitlen(max(abs(b[0] - a[0]), abs(b[1] - a[1]))), 32)))
                cnts = [um.get(rc, cl) for _, _, cl in segs]
                for (a, b, cl), cnt in zip(segs, cnts):
                    major = 0 if abs(b[0] - a[0]) >= abs(b[1] - a[1]) else 1
                    for j in range(1, cnt + 1):
                        pred = [(a[x] * (cnt + 1 - j) + b[x] * j + (cnt + 1) // 2) // (cnt + 1) for x in range(2)]
                        ins.append(tuple(pred[x] + rm.sget(rc, 2 * cl + (x == major)) for x in range(2)))
                misc = UM(4)
                lens = [misc.get(rc, 1) for _ in range(misc.get(rc, 0))]
                nl_chains = [chain(rc, m, 2) for m in lens]
            loop_new = ins + [p for ch in nl_chains for p in ch]
            n_int = n_new - len(set(loop_new))
            parents = None
            if mode == 0:
                inner, parents = children(rc, n_int, q, d)
            elif mode == 1:
                T = meshes[i - 1]
                inner, tri_of = triangles(rc, n_int, q, T, bits)
            elif mode == 5:
                assert d == 2
                inner, tri_of = holes(rc, n_int, q, meshes[i - 1], bits)
            elif mode == 2:
                inner = morton_set(rc, n_int, d, bits)
            elif mode == 3:
                inner = kd_set(rc, n_int, q, d, bits)
            elif mode == 6:
                inner = kd_box(rc, n_int, q, d, c["span"])
            else:
                assert mode == 4 and d == 3
                inner = faces4(rc, n_int, q, meshes[i - 1], bits)
            allnew = loop_new + inner
            kinds = [5] * len(loop_new)
            for j in range(len(inner)):
                if mode == 0:
                    kinds.append(3 + flags[parents[j]])
                elif mode in (1, 5) and j < len(tri_of):
                    kinds.append(3 + flags[tri_of[j][0]])
                else:
                    kinds.append(6)
        uniq = sorted(set(allnew))  # lexicographic: the canonical ids
        assert len(uniq) == n_new and not set(uniq) & set(q)
        ident = {p: nc + j for j, p in enumerate(uniq)}
        q = q + uniq
        ctx += [None] * (len(q) - len(ctx))
        for p, kk in zip(allnew, kinds):
            ctx[ident[p]] = kk
        if d == 2 and i == 0:
            loops = [[ident[p] for p in ch] for ch in chains]
        elif d == 2:
            out, k = [], 0
            for lp in loops:
                nl = []
                for s in range(len(lp)):
                    nl.append(lp[s])
                    for _ in range(cnts[k]):
                        nl.append(ident[ins.pop(0)])
                    k += 1
                out.append(nl)
            out += [[ident[p] for p in ch] for ch in nl_chains]
            loops = sorted(out, key=lambda a: a[0])
        if stored:
            bm = BM(7)
            flags = [bm.get(rc, ctx[j]) for j in range(len(q))]
        elif d == 2:
            on = {v for lp in loops for v in lp}
            flags = [int(j in on) for j in range(len(q))]
        else:
            flags = tets_flags(meshes[i], len(q))
        alpha = None
        if block is not None:
            # 6.11, format 1.4: a mask after a mask is linked to it (FLAG_MASK_PARENT)
            prev = levels[-1][3] if levels else None
            parent = prev["flags"] if c["flags"] & 16 and prev is not None and prev["mode"] == "mask" else None
            alpha = alpha_block(block, [tuple(int(x) for x in np.add(p, c["bmin"])) for p in q], parent)
        levels.append((len(q), [list(lp) for lp in loops], list(flags), alpha))
    pts = np.array(q) + np.array(c["bmin"])
    return pts, levels, c


def tets_flags(tets, n):
    """Section 4: a node on a face that exactly one tetrahedron holds, or in no tetrahedron."""
    faces = {}
    for t in tets:
        for f in ((t[1], t[2], t[3]), (t[0], t[2], t[3]), (t[0], t[1], t[3]), (t[0], t[1], t[2])):
            k = tuple(sorted(f))
            faces[k] = faces.get(k, 0) + 1
    used = {v for t in tets for v in t}
    on = {v for f, m in faces.items() if m == 1 for v in f}
    return [int(j in on or j not in used) for j in range(n)]


@pytest.mark.parametrize("path", sorted(GOLDEN.glob("*.hdm")), ids=lambda p: p.stem)
def test_spec_reader_matches_the_codec(path):
    data = path.read_bytes()
    g = decode(data)
    cf = g.levels[::-1]
    meshes = [lv.simplices.tolist() for lv in cf]  # the rebuild method's output (section 7)
    pts, levels, c = read_stream(data, meshes)
    assert np.array_equal(pts, g.points)
    for (n, loops, flags, alpha), lv in zip(levels, cf):
        assert n == lv.n_nodes
        assert loops == [lp.tolist() for lp in lv.loops]
        assert flags == lv.is_boundary.astype(int).tolist()
        if alpha is not None and alpha["mode"] == "mask":  # 6.11: the kept set is the level's mesh
            assert alpha["kept"] == {tuple(sorted(map(tuple, g.points[t].tolist()))) for t in lv.simplices}
        elif alpha is not None:
            assert alpha == {k: v for k, v in lv.info["alpha"].items() if k in alpha}
    if c["flags"] & 4:  # 1.2: the metadata's alpha holds only the informative keys
        infos = [{**lv.info, "alpha": {k: v for k, v in lv.info["alpha"].items()
                                       if k in ("counts", "alpha_min", "alpha_max", "global", "optimal")}} for lv in cf]
        infos = [{k: v for k, v in x.items() if k != "alpha" or v} for x in infos]
        assert c["meta"].get("levels_info", [{}] * c["L"]) == (infos if any(infos) else [{}] * c["L"])
    else:
        assert c["meta"].get("levels_info", [{}] * c["L"]) == [lv.info for lv in cf]
    assert c["meta"].get("params", {}) == g.params and c["meta"].get("meta", {}) == g.meta
    assert c["sections"] == decode_stream(data).sections
    assert [c["offset"] + c["L"] - 1 - i for i in range(c["L"])] == [lv.level for lv in cf]
