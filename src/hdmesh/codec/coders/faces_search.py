"""Mode 4's encoder-side search (docs/stream.md 6.10): for each new node the coarse boundary face whose
projected triangle holds its projection with the least offset from the face's plane.

The encoder's choice, not the format's (any face a node's projection lies in decodes); compiled, as the
trials of :func:`hdmesh.codec.coders.faces.encode_on_faces` run it and the plane predictions often.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hdmesh.codec.coders.lattice import _in_closed_ccw

#: candidate faces (nearest centroids) the encoder examines per new node (its choice, not the format's)
FACE_CANDIDATES = 32


def _faces_assign(Q, faces, N, ax, keep, P2, tri2, new_q):
    """Encoder: for each new node the face whose closed projected triangle holds its projection,
    with the least |offset| from the face's plane (lowest index on a tie; -1: none), that offset,
    the projection and its least squared distance to the projected corners."""
    from scipy.spatial import cKDTree

    nf, m = len(faces), len(new_q)
    best = np.full(m, -1, dtype=np.int64)
    boff = np.full(m, np.iinfo(np.int64).max, dtype=np.int64)
    if m and nf:
        cen = (Q[faces[:, 0]] + Q[faces[:, 1]] + Q[faces[:, 2]]).astype(np.float64) / 3.0
        k = min(FACE_CANDIDATES, nf)
        _, cand = cKDTree(cen).query(new_q.astype(np.float64), k=k)
        cand = np.ascontiguousarray(np.asarray(cand, dtype=np.int64).reshape(m, k))
        _assign_kernel(Q, np.ascontiguousarray(faces, dtype=np.int64), N, ax, keep, P2, tri2, new_q, cand, best, boff)
    on = best >= 0
    uv_all = np.zeros((m, 2), dtype=np.int64)
    d2 = np.zeros(m, dtype=np.int64)
    if on.any():
        uv_all[on] = np.take_along_axis(new_q[on], keep[best[on]], axis=1)
        d2[on] = np.iinfo(np.int64).max
        for j in range(3):
            dd = uv_all[on] - P2[tri2[best[on], j]]
            d2[on] = np.minimum(d2[on], np.sum(dd * dd, axis=1))
        # two nodes of one face with one projection: the later one is not coded on the face
        idx = np.flatnonzero(on)
        o = idx[np.lexsort((uv_all[idx, 1], uv_all[idx, 0], best[idx]))]
        dup = np.zeros(len(o), dtype=bool)
        dup[1:] = (best[o[1:]] == best[o[:-1]]) & np.all(uv_all[o[1:]] == uv_all[o[:-1]], axis=1)
        best[o[dup]] = -1
    return best, boff, uv_all, d2


@njit(cache=True)
def _predict_one(Q, faces, N, ax, keep, f, u0, u1):
    """:func:`face_prediction` of one point (the same integer arithmetic)."""
    a = ax[f]
    k0, k1 = keep[f, 0], keep[f, 1]
    A = faces[f, 0]
    den = N[f, a]
    num = den * Q[A, a] - N[f, k0] * (u0 - Q[A, k0]) - N[f, k1] * (u1 - Q[A, k1])
    if den < 0:
        num, den = -num, -den
    den = max(den, 1)
    return (2 * num + den) // (2 * den)


@njit(cache=True)
def _predict_kernel(Q, faces, N, ax, keep, f, uv, out):
    for i in range(f.shape[0]):
        out[i] = _predict_one(Q, faces, N, ax, keep, f[i], uv[i, 0], uv[i, 1])


def _predict(Q, faces, N, ax, keep, f, uv):
    """:func:`face_prediction`, compiled (the encoder's trials call it many times a layer)."""
    out = np.empty(len(f), dtype=np.int64)
    _predict_kernel(Q, np.ascontiguousarray(faces, dtype=np.int64), N, ax, keep, np.ascontiguousarray(f),
                    np.ascontiguousarray(uv, dtype=np.int64), out)
    return out


@njit(cache=True)
def _assign_kernel(Q, faces, N, ax, keep, P2, tri2, new_q, cand, best, boff):
    """:func:`_faces_assign`'s search over each node's candidate faces: a face whose closed projected
    triangle holds the node's projection, least |offset| from its plane, lowest index on a tie."""
    for i in range(cand.shape[0]):
        for j in range(cand.shape[1]):
            f = cand[i, j]
            a = ax[f]
            if N[f, a] == 0:
                continue
            u0, u1 = new_q[i, keep[f, 0]], new_q[i, keep[f, 1]]
            if not _in_closed_ccw(P2, tri2, f, u0, u1):
                continue
            off = abs(new_q[i, a] - _predict_one(Q, faces, N, ax, keep, f, u0, u1))
            if off < boff[i] or (off == boff[i] and f < best[i]):
                best[i] = f
                boff[i] = off
