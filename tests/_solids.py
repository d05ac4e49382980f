"""Small generated solids for the solid-mesh tests: an icosphere surface, a cube, OFF writing, checks."""

from __future__ import annotations

import numpy as np


def icosphere(subdiv=2, radius=1.0, center=(0.0, 0.0, 0.0)):
    """``(vertices, faces)`` of a subdivided icosahedron on a sphere, faces oriented outward."""
    t = (1 + 5 ** 0.5) / 2
    v = [[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t], [0, -1, -t], [0, 1, -t],
         [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]]
    f = [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4], [11, 10, 2],
         [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5], [2, 4, 11],
         [6, 2, 10], [8, 6, 7], [9, 8, 1]]
    v = [np.array(p, float) / np.linalg.norm(p) for p in v]
    for _ in range(subdiv):
        mid = {}

        def m(a, b):
            key = (min(a, b), max(a, b))
            if key not in mid:
                p = v[a] + v[b]
                v.append(p / np.linalg.norm(p))
                mid[key] = len(v) - 1
            return mid[key]

        f = [g for a, b, c in f for g in ([a, m(a, b), m(c, a)], [b, m(b, c), m(a, b)], [c, m(c, a), m(b, c)],
                                           [m(a, b), m(b, c), m(c, a)])]
    return np.array(v) * radius + np.asarray(center), np.array(f, np.int64)


def cube():
    """The unit cube [0, 1]^3 as 12 outward triangles."""
    v = np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)], float)
    q = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]]
    f = [[a, b, c] for a, b, c, d in q] + [[a, c, d] for a, b, c, d in q]
    return v, np.array(f, np.int64)


def write_off(path, v, f):
    lines = [f"OFF\n{len(v)} {len(f)} 0"] + [f"{float(x)!r} {float(y)!r} {float(z)!r}" for x, y, z in v] + \
            [f"3 {a} {b} {c}" for a, b, c in f]
    path.write_text("\n".join(lines) + "\n")
    return path


def polyhedron_volume(v, f):
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6)


def check_levels(h, pieces, volume, rel_tol):
    """Every level: no node in no tetrahedron, pieces <= the object's, volume within ``rel_tol``, the
    level's tetrahedra those of the full Delaunay tetrahedralization of its nodes that its mask keeps."""
    from hdmesh.geometry.topology3d import face_components
    from hdmesh.tetra3d import level_simplices

    for lv in h.levels:
        assert lv.info["alpha"]["mode"] == "mask"
        used = np.isin(lv.node_ids, lv.simplices)
        assert used.all(), f"level {lv.level}: {int((~used).sum())} nodes in no tetrahedron"
        assert lv.info["isolated_nodes"] == 0
        assert face_components(lv.simplices)[0] == lv.info["components"] <= pieces
        assert abs(lv.info["volume"] - volume) <= rel_tol * abs(volume), (lv.level, lv.info["volume"], volume)
        assert np.array_equal(level_simplices(h.points, lv.node_ids, lv.info), lv.simplices)
