"""The piecewise-linear approximation of a 2D level and the two scales of C_n."""

from __future__ import annotations

import numpy as np
import pytest

from hdmesh import OptionError
from hdmesh.image2d.approximation import level_psnr, piecewise_linear
from hdmesh.image2d.hierarchy import mesh2d
from hdmesh.image2d.saliency import cost_from_terms, gradient, node_cost, susan_response

from ._images import texture


def test_piecewise_linear_matches_barycentric_brute_force():
    rng = np.random.default_rng(0)
    pts = np.array([[1, 1], [30, 4], [12, 25], [28, 28]])
    tris = np.array([[0, 1, 2], [1, 3, 2]])
    vals = rng.random(4) * 255
    img, cov = piecewise_linear(pts, tris, vals, (32, 32))
    for y, x in zip(*np.nonzero(cov)):
        for t in tris:
            a, b, c = pts[t].astype(float)
            m = np.array([[b[0] - a[0], c[0] - a[0]], [b[1] - a[1], c[1] - a[1]]])
            u, v = np.linalg.solve(m, [x - a[0], y - a[1]])
            if u >= -1e-9 and v >= -1e-9 and u + v <= 1 + 1e-9:
                ref = (1 - u - v) * vals[t[0]] + u * vals[t[1]] + v * vals[t[2]]
                assert abs(img[y, x] - ref) < 1e-9
                break
        else:
            pytest.fail(f"pixel ({x}, {y}) marked covered but in no triangle")
    assert not cov[0, 0] and cov[10, 10]


def test_level_psnr_is_exact_on_a_linear_image_at_level_0():
    yy, xx = np.mgrid[0:60, 0:80]
    ramp = (1.5 * xx + 0.75 * yy).astype(np.float64)
    h = mesh2d(ramp.astype(np.uint8), nodes=80, levels=3)
    ps = level_psnr(h, np.clip(ramp, 0, 255).astype(np.uint8).astype(float))
    assert ps[0] > 40 and len(ps) == h.n_levels
    assert all(np.isfinite(p) or p == float("inf") for p in ps)


def test_object_scaling_puts_both_terms_on_unit_scale():
    img = texture(50, 60, 3).astype(np.float64)
    mask = np.zeros(img.shape, bool)
    mask[5:45, 8:52] = True
    gx, gy = gradient(img)
    g2 = gx * gx + gy * gy
    r = susan_response(img)
    unit = cost_from_terms(g2, r, 0.5)
    assert np.array_equal(unit, node_cost(img))  # the default is the earlier formula, bit for bit
    assert np.array_equal(unit, g2 + r / (0.5 * 37))
    obj = cost_from_terms(g2, r, 0.5, scaling="object", mask=mask)
    assert np.allclose(obj, g2 / g2[mask].max() + (r / 18.5) / (r / 18.5)[mask].max())
    assert np.array_equal(g2, gx * gx + gy * gy)  # inputs untouched
    with pytest.raises(OptionError, match="scaling"):
        cost_from_terms(g2, r, 0.5, scaling="paper")


def test_mesh2d_saliency_option():
    img = texture(70, 80, 5)
    h = mesh2d(img, nodes=90, levels=3, saliency="object")
    assert h.params["saliency"] == "object"
    assert "saliency" not in mesh2d(img, nodes=90, levels=2).params
    with pytest.raises(OptionError):
        mesh2d(img, nodes=90, saliency="loud")
