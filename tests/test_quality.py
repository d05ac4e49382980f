"""Volume Test and Angle Test against brute-force references on small meshes."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from hdmesh.quality import (angle_deviation, angle_test, circumradius, inradius, quality_summary, radius_ratio,
                            volume_test)

REGULAR = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], dtype=float)


def _brute_ratio(p):
    """3r/R by independent formulas: circumcentre by a linear solve, areas by Heron, volume by det/6."""
    a, b, c, d = p
    m = np.array([b - a, c - a, d - a])
    rhs = 0.5 * np.array([np.dot(b - a, b - a), np.dot(c - a, c - a), np.dot(d - a, d - a)])
    centre = np.linalg.solve(m, rhs)
    big_r = np.linalg.norm(centre)
    vol = abs(np.linalg.det(m)) / 6

    def heron(x, y, z):
        la, lb, lc = np.linalg.norm(x - y), np.linalg.norm(y - z), np.linalg.norm(z - x)
        s = (la + lb + lc) / 2
        return math.sqrt(max(s * (s - la) * (s - lb) * (s - lc), 0.0))

    area = sum(heron(*p[list(f)]) for f in itertools.combinations(range(4), 3))
    return 3 * (3 * vol / area) / big_r


def _brute_angles(p, tri):
    out = []
    for j in range(3):
        o, u, v = p[tri[j]], p[tri[(j + 1) % 3]], p[tri[(j + 2) % 3]]
        a2, b2, c2 = np.dot(u - o, u - o), np.dot(v - o, v - o), np.dot(u - v, u - v)
        out.append(abs(math.degrees(math.acos((a2 + b2 - c2) / (2 * math.sqrt(a2 * b2)))) - 60))
    return out


def test_regular_tetrahedron_scores_one_and_zero():
    assert radius_ratio(REGULAR, [[0, 1, 2, 3]])[0] == pytest.approx(1.0, abs=1e-12)
    assert volume_test(REGULAR, [[0, 1, 2, 3]])["mean"] == pytest.approx(1.0, abs=1e-12)
    assert angle_test(REGULAR, [[0, 1, 2, 3]])["mean"] == pytest.approx(0.0, abs=1e-9)


def test_sliver_scores_near_zero():
    sliver = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 1e-4]], dtype=float)
    assert radius_ratio(sliver, [[0, 1, 2, 3]])[0] < 1e-3


def test_random_tets_match_brute_force():
    rng = np.random.default_rng(3)
    pts = rng.normal(size=(40, 3))
    tets = np.array([rng.choice(40, 4, replace=False) for _ in range(60)])
    got = radius_ratio(pts, tets)
    ref = [_brute_ratio(pts[t]) for t in tets]
    np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-12)
    assert np.all((got >= 0) & (got <= 1))
    np.testing.assert_allclose(3 * inradius(pts, tets) / circumradius(pts, tets), ref, rtol=1e-9)


def test_angles_match_law_of_cosines():
    rng = np.random.default_rng(4)
    pts = rng.normal(size=(30, 3))
    tris = np.array([rng.choice(30, 3, replace=False) for _ in range(50)])
    got = angle_deviation(pts, tris)
    ref = np.array([_brute_angles(pts, t) for t in tris])
    np.testing.assert_allclose(got, ref, atol=1e-7)


def test_right_isosceles_triangle_angle_test():
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=float)
    dev = angle_deviation(pts, [[0, 1, 2]])
    np.testing.assert_allclose(sorted(dev[0]), [15, 15, 30], atol=1e-12)


def test_all_faces_and_boundary_faces_of_a_two_tet_mesh():
    pts = np.array([[0, 0, 0], [4, 0, 0], [0, 4, 0], [0, 0, 4], [3, 3, 3]], dtype=float)
    tets = np.array([[0, 1, 2, 3], [1, 2, 3, 4]])  # share face 1-2-3; check orientation first
    for t in tets:
        m = pts[t[1:]] - pts[t[0]]
        if np.linalg.det(m) < 0:
            t[2], t[3] = t[3], t[2]
    all_faces = [f for t in tets for f in itertools.combinations(sorted(t), 3)]
    distinct = sorted(set(all_faces))
    boundary = [f for f in distinct if all_faces.count(f) == 1]
    ref_all = np.mean([_brute_angles(pts, f) for f in distinct])
    ref_b = np.mean([_brute_angles(pts, f) for f in boundary])
    assert len(distinct) == 7 and len(boundary) == 6
    assert angle_test(pts, tets)["mean"] == pytest.approx(ref_all, abs=1e-9)
    assert angle_test(pts, tets, faces="boundary")["mean"] == pytest.approx(ref_b, abs=1e-9)
    s = quality_summary(pts, tets)
    assert s["angle_test"] == pytest.approx(ref_all, abs=1e-9)
    assert s["angle_test_boundary"] == pytest.approx(ref_b, abs=1e-9)
    assert s["volume_test"] == pytest.approx(np.mean([_brute_ratio(pts[t]) for t in tets]), rel=1e-9)
    assert s["volume_test_min"] == pytest.approx(min(_brute_ratio(pts[t]) for t in tets), rel=1e-9)
    assert sum(s["volume_histogram"]) == 2 and sum(s["angle_histogram"]) == 21


def test_bad_faces_option():
    from hdmesh.errors import OptionError

    with pytest.raises(OptionError, match="faces"):
        angle_test(REGULAR, [[0, 1, 2, 3]], faces="inner")


def test_empty_mesh_summary():
    s = volume_test(REGULAR, np.zeros((0, 4), np.int64))
    assert s["mean"] is None and s["count"] == 0
